//! HumanML3D / KIT-ML dataset reader (MDM `Text2MotionDatasetV2`, the on-disk layout of
//! HumanML3D): `ROOT/{train,val,test,train_val,all}.txt` list motion names, one a line;
//! `ROOT/new_joint_vecs/NAME.npy` holds the `[T, F]` features; `ROOT/texts/NAME.txt` holds
//! captions, one a line, `caption#tokens#start#end` with start/end in seconds (`0.0#0.0`: the
//! whole motion; otherwise the caption describes frames `[start*fps, end*fps)`, a sub-clip);
//! `ROOT/Mean.npy`, `ROOT/Std.npy` the normalisation statistics.
use super::{io::read_npy, normalize::Normalizer, skeleton::Skeleton};
use anyhow::{bail, ensure, Context, Result};
use ndarray::{Array2, ArrayView2, Ix2};
use std::{ops::Range, path::Path, path::PathBuf, str::FromStr, sync::Arc};

/// Which split file to read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Split {
    /// `train.txt`.
    Train,
    /// `val.txt`.
    Val,
    /// `test.txt`.
    Test,
    /// `train_val.txt`.
    TrainVal,
    /// `all.txt`.
    All,
}

impl Split {
    /// The split file's name (`train.txt`, ...).
    pub fn file_name(self) -> &'static str {
        match self {
            Split::Train => "train.txt",
            Split::Val => "val.txt",
            Split::Test => "test.txt",
            Split::TrainVal => "train_val.txt",
            Split::All => "all.txt",
        }
    }
}

impl FromStr for Split {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Ok(match s {
            "train" => Split::Train,
            "val" => Split::Val,
            "test" => Split::Test,
            "train_val" => Split::TrainVal,
            "all" => Split::All,
            _ => {
                return Err(format!(
                    "bad split {s:?}: expected train, val, test, train_val or all"
                ))
            }
        })
    }
}

/// One caption line of `texts/NAME.txt`.
#[derive(Debug, Clone, PartialEq)]
pub struct Caption {
    /// The caption's sentence.
    pub text: String,
    /// `word/POS` tokens, as in the file.
    pub tokens: Vec<String>,
    /// Start and end of the described span, seconds (both 0: the whole motion).
    pub start_s: f32,
    /// See `start_s`.
    pub end_s: f32,
}

/// A motion (or a captioned sub-clip of one) with its captions.
#[derive(Debug, Clone)]
pub struct Sample {
    /// The motion's file stem; sub-clips get `NAME#start_frame-end_frame`.
    pub name: String,
    /// The whole motion's features `[T, F]`, un-normalised, shared between its sub-clips.
    pub motion: Arc<Array2<f32>>,
    /// The frames of `motion` this sample covers.
    pub frames: Range<usize>,
    /// The captions of the span.
    pub captions: Vec<Caption>,
}

impl Sample {
    /// This sample's features `[frames, F]`.
    pub fn features(&self) -> ArrayView2<'_, f32> {
        self.motion.slice(ndarray::s![self.frames.clone(), ..])
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether it has no frames.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }
}

/// Motions (and sub-clips) outside `min_frames..max_frames` are left out, as in MDM.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LengthLimits {
    /// Shortest kept, frames (inclusive).
    pub min_frames: usize,
    /// Exclusive.
    pub max_frames: usize,
}

impl LengthLimits {
    /// MDM's limits: at least 40 frames (24 for KIT), fewer than 200.
    pub fn mdm(skel: &Skeleton) -> Self {
        LengthLimits {
            min_frames: if skel.name == "kit" { 24 } else { 40 },
            max_frames: 200,
        }
    }
}

/// A split of a HumanML3D-layout dataset, loaded into memory.
#[derive(Debug)]
pub struct Dataset {
    /// The dataset folder.
    pub root: PathBuf,
    /// The skeleton of its feature layout.
    pub skeleton: &'static Skeleton,
    /// The split loaded.
    pub split: Split,
    /// Its motions and sub-clips.
    pub samples: Vec<Sample>,
    /// From `Mean.npy` / `Std.npy`.
    pub normalizer: Normalizer,
    /// Motions and sub-clips left out for their length.
    pub skipped: usize,
}

impl Dataset {
    /// Reads `split` of the dataset at `root` with MDM's length limits.
    pub fn open(root: impl AsRef<Path>, split: Split, skel: &'static Skeleton) -> Result<Self> {
        Self::open_with(root, split, skel, LengthLimits::mdm(skel))
    }

    /// Reads `split` of the dataset at `root`, keeping motions within `limits`.
    pub fn open_with(
        root: impl AsRef<Path>,
        split: Split,
        skel: &'static Skeleton,
        limits: LengthLimits,
    ) -> Result<Self> {
        let root = root.as_ref().to_path_buf();
        let normalizer = Normalizer::from_dir(&root)?;
        ensure!(
            normalizer.dim() == skel.feature_dim(),
            "{}: Mean/Std have {} features, the {} skeleton needs {}",
            root.display(),
            normalizer.dim(),
            skel.name,
            skel.feature_dim()
        );
        let split_path = root.join(split.file_name());
        let list = std::fs::read_to_string(&split_path)
            .with_context(|| format!("{}: cannot read the split file", split_path.display()))?;
        let names: Vec<(usize, &str)> = list
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty())
            .collect();

        let bar = indicatif::ProgressBar::new(names.len() as u64)
            .with_message(format!("reading {}", split_path.display()));
        let (mut samples, mut skipped) = (Vec::new(), 0);
        for (line, name) in names {
            bar.inc(1);
            let feat_path = root.join("new_joint_vecs").join(format!("{name}.npy"));
            let motion = read_features(&feat_path, skel)
                .with_context(|| format!("{}:{line}: motion {name:?}", split_path.display()))?;
            let captions = read_captions(&root.join("texts").join(format!("{name}.txt")))?;
            let t = motion.nrows();
            if !(limits.min_frames..limits.max_frames).contains(&t) {
                skipped += 1;
                continue;
            }
            let motion = Arc::new(motion);
            let mut whole = Vec::new();
            for c in captions {
                if c.start_s == 0.0 && c.end_s == 0.0 {
                    whole.push(c);
                    continue;
                }
                // int(start * fps) : int(end * fps), as MDM.
                let frames = ((c.start_s * skel.fps) as usize).min(t)
                    ..((c.end_s * skel.fps) as usize).min(t);
                if !(limits.min_frames..limits.max_frames).contains(&frames.len()) {
                    skipped += 1;
                    continue;
                }
                let name = format!("{name}#{}-{}", frames.start, frames.end);
                samples.push(Sample {
                    name,
                    motion: motion.clone(),
                    frames,
                    captions: vec![c],
                });
            }
            if !whole.is_empty() {
                samples.push(Sample {
                    name: name.to_string(),
                    motion,
                    frames: 0..t,
                    captions: whole,
                });
            }
        }
        bar.finish_and_clear();
        Ok(Dataset {
            root,
            skeleton: skel,
            split,
            samples,
            normalizer,
            skipped,
        })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether it has no samples.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }
}

fn read_features(path: &Path, skel: &Skeleton) -> Result<Array2<f32>> {
    let a = read_npy(path)?;
    let shape = a.shape().to_vec();
    let a = a.into_dimensionality::<Ix2>().map_err(|_| {
        anyhow::anyhow!(
            "{}: expected features [T, {}], got shape {shape:?}",
            path.display(),
            skel.feature_dim()
        )
    })?;
    ensure!(
        a.ncols() == skel.feature_dim(),
        "{}: expected features [T, {}], got shape {shape:?}",
        path.display(),
        skel.feature_dim()
    );
    ensure!(
        a.iter().all(|x| x.is_finite()),
        "{}: features contain NaN or infinite values",
        path.display()
    );
    Ok(a)
}

/// Parses `texts/NAME.txt`; errors name the file and the line.
pub fn read_captions(path: &Path) -> Result<Vec<Caption>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read the captions", path.display()))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        out.push(
            parse_caption(line)
                .with_context(|| format!("{}:{}: {line:?}", path.display(), i + 1))?,
        );
    }
    ensure!(!out.is_empty(), "{}: no captions", path.display());
    Ok(out)
}

/// One `caption#tokens#start#end` line. NaN times count as 0 (as MDM does).
pub fn parse_caption(line: &str) -> Result<Caption> {
    // From the right, so that a '#' inside the caption cannot shift the fields.
    let mut fields = line.rsplitn(4, '#');
    let (Some(end), Some(start), Some(tokens), Some(text)) =
        (fields.next(), fields.next(), fields.next(), fields.next())
    else {
        bail!("expected caption#tokens#start#end");
    };
    let time = |s: &str, what: &str| -> Result<f32> {
        let v: f32 = s
            .trim()
            .parse()
            .with_context(|| format!("bad {what} time {s:?}"))?;
        ensure!(v.is_nan() || v >= 0.0, "negative {what} time {v}");
        Ok(if v.is_nan() { 0.0 } else { v })
    };
    let (start_s, end_s) = (time(start, "start")?, time(end, "end")?);
    ensure!(
        (start_s == 0.0 && end_s == 0.0) || end_s > start_s,
        "end time {end_s} s is not after start time {start_s} s"
    );
    Ok(Caption {
        text: text.trim().to_string(),
        tokens: tokens.split_whitespace().map(str::to_string).collect(),
        start_s,
        end_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::{io::write_npy, skeleton::T2M};
    use ndarray::{Array1, ArrayD};

    /// A small HumanML3D-layout folder: motions a (60 frames), b (100), short (10).
    fn build(root: &Path) {
        for d in ["new_joint_vecs", "texts"] {
            std::fs::create_dir_all(root.join(d)).unwrap();
        }
        let f = T2M.feature_dim();
        write_npy(root.join("Mean.npy"), &Array1::<f32>::zeros(f).into_dyn()).unwrap();
        write_npy(root.join("Std.npy"), &Array1::<f32>::ones(f).into_dyn()).unwrap();
        for (name, t) in [("a", 60), ("b", 100), ("short", 10)] {
            let m = ArrayD::from_shape_fn(ndarray::IxDyn(&[t, f]), |ix| ix[0] as f32);
            write_npy(root.join(format!("new_joint_vecs/{name}.npy")), &m).unwrap();
        }
        std::fs::write(root.join("texts/a.txt"), "a person walks.#a/DET person/NOUN walk/VERB#0.0#0.0\n\na man waves#a/DET man/NOUN wave/VERB#nan#nan\n").unwrap();
        // b: one whole caption, one 1 s .. 3.5 s sub-clip (frames 20..70), one too short (0.5 s).
        std::fs::write(
            root.join("texts/b.txt"),
            "jumps#jump/VERB#0.0#0.0\nturns #1 around#turn/VERB#1.0#3.5\nhops#hop/VERB#2.0#2.5\n",
        )
        .unwrap();
        std::fs::write(root.join("texts/short.txt"), "x#x/X#0.0#0.0\n").unwrap();
        std::fs::write(root.join("train.txt"), "a\nb\n\nshort\n").unwrap();
    }

    #[test]
    fn reads_motions_sub_clips_and_stats() {
        let dir = tempfile::tempdir().unwrap();
        build(dir.path());
        let ds = Dataset::open(dir.path(), Split::Train, &T2M).unwrap();
        let names: Vec<&str> = ds.samples.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["a", "b#20-70", "b"]);
        assert_eq!(
            ds.skipped, 2,
            "the 10-frame motion and the 10-frame sub-clip"
        );
        let a = &ds.samples[0];
        assert_eq!(a.len(), 60);
        assert_eq!(a.captions.len(), 2);
        assert_eq!(a.captions[1].text, "a man waves");
        assert_eq!(a.captions[0].tokens, ["a/DET", "person/NOUN", "walk/VERB"]);
        let clip = &ds.samples[1];
        assert_eq!(clip.captions[0].text, "turns #1 around");
        assert_eq!(clip.features().dim(), (50, 263));
        assert_eq!(
            clip.features()[[0, 0]],
            20.0,
            "the sub-clip starts at frame 1.0 s * 20 fps"
        );
        assert_eq!(ds.normalizer.dim(), 263);
        // Relaxed limits keep the short motion.
        let all = Dataset::open_with(
            dir.path(),
            Split::Train,
            &T2M,
            LengthLimits {
                min_frames: 1,
                max_frames: 196,
            },
        )
        .unwrap();
        assert_eq!(all.len(), 5);
    }

    #[test]
    fn errors_name_the_file_and_line() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        build(root);
        let err = |split| format!("{:#}", Dataset::open(root, split, &T2M).unwrap_err());
        let e = err(Split::Test);
        assert!(e.contains("test.txt") && e.contains("cannot read"), "{e}");

        std::fs::write(
            root.join("texts/b.txt"),
            "jumps#jump/VERB#0.0#0.0\nbroken line\n",
        )
        .unwrap();
        let e = err(Split::Train);
        assert!(
            e.contains("b.txt:2") && e.contains("caption#tokens#start#end"),
            "{e}"
        );
        std::fs::write(root.join("texts/b.txt"), "jumps#jump/VERB#zero#0.0\n").unwrap();
        let e = err(Split::Train);
        assert!(e.contains("b.txt:1") && e.contains("bad start time"), "{e}");
        std::fs::write(root.join("texts/b.txt"), "jumps#jump/VERB#0.0#0.0\n").unwrap();

        std::fs::write(root.join("train.txt"), "a\nmissing\n").unwrap();
        let e = err(Split::Train);
        assert!(
            e.contains("train.txt:2") && e.contains("missing.npy"),
            "{e}"
        );

        std::fs::write(root.join("train.txt"), "a\n").unwrap();
        write_npy(
            root.join("new_joint_vecs/a.npy"),
            &ArrayD::zeros(ndarray::IxDyn(&[60, 251])),
        )
        .unwrap();
        let e = err(Split::Train);
        assert!(e.contains("a.npy") && e.contains("[T, 263]"), "{e}");

        std::fs::remove_file(root.join("Std.npy")).unwrap();
        let e = err(Split::Train);
        assert!(e.contains("Std.npy"), "{e}");
    }
}
