//! `.npy` input/output through `ndarray-npy` (no hand parser). Reads accept float32 and float64
//! (HumanML3D ships both); writes are float32 and atomic (temporary file, then rename).
use super::{recover::recover_from_ric_array, skeleton::Skeleton, stats::FeatureStats};
use anyhow::{bail, ensure, Context, Result};
use ndarray::{Array2, Array3, ArrayD, Ix2, Ix3};
use ndarray_npy::{ReadNpyError, ReadNpyExt, WriteNpyExt};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Reads an `.npy` file of float32 or float64 values as `f32`.
///
/// Errors name the file and the problem: missing, empty, not an npy file, a dtype that is not
/// a float, or a truncated payload.
pub fn read_npy(path: impl AsRef<Path>) -> Result<ArrayD<f32>> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))?;
    if bytes.is_empty() {
        bail!("{}: empty file (expected an .npy array)", path.display());
    }
    if !bytes.starts_with(b"\x93NUMPY") {
        bail!(
            "{}: not an .npy file (missing the \\x93NUMPY magic)",
            path.display()
        );
    }
    check_npy_sizes(&bytes)
        .map_err(|e| anyhow::anyhow!("{}: malformed .npy file: {e}", path.display()))?;
    let parsed = match ArrayD::<f32>::read_npy(&bytes[..]) {
        Err(ReadNpyError::WrongDescriptor(_)) => {
            ArrayD::<f64>::read_npy(&bytes[..]).map(|a| a.mapv(|x| x as f32))
        }
        other => other,
    };
    parsed.map_err(|e| match e {
        ReadNpyError::WrongDescriptor(d) => {
            anyhow::anyhow!(
                "{}: unsupported dtype {d} (expected float32 or float64)",
                path.display()
            )
        }
        e => anyhow::anyhow!("{}: malformed .npy file: {e}", path.display()),
    })
}

/// Checks the sizes an `.npy` header announces against the bytes there are, before
/// `ndarray-npy` allocates by them: it makes a buffer of the header length and one of the
/// shape's element count, so a corrupt header (a length or a dimension of 2^40) would abort
/// the process on the allocation instead of failing. The layout is numpy's (`numpy/lib/format.py`):
/// the magic, the version (major, minor), the header length (u16 little-endian in 1.0, u32 in
/// 2.0 and 3.0), the header (a Python dict literal with `descr`, `fortran_order`, `shape`), the
/// data. A header this cannot read (no `shape` key) is left to `ndarray-npy`, which refuses it.
fn check_npy_sizes(bytes: &[u8]) -> Result<()> {
    /// The magic and the two version bytes.
    const PREAMBLE_BYTES: usize = 8;
    let major = *bytes.get(6).context("no version after the magic")?;
    let len_bytes = if major == 1 { 2 } else { 4 };
    let start = PREAMBLE_BYTES + len_bytes;
    let len_field = bytes
        .get(PREAMBLE_BYTES..start)
        .context("truncated before the header length")?;
    let header_len = len_field
        .iter()
        .rev()
        .fold(0usize, |n, &b| (n << 8) | b as usize);
    let header = bytes
        .get(start..start.saturating_add(header_len))
        .with_context(|| {
            format!(
                "the header length {header_len} runs past the end of the file ({} bytes)",
                bytes.len()
            )
        })?;
    let data_bytes = bytes.len() - start - header_len;
    let header = String::from_utf8_lossy(header);
    let Some(shape) = npy_header_shape(&header) else {
        return Ok(());
    };
    // ndarray refuses (by a panic inside ndarray-npy) a shape whose non-zero lengths multiply
    // past isize::MAX, even when a zero length makes the array empty.
    let nonzero = shape
        .iter()
        .filter(|&&d| d != 0)
        .try_fold(1u64, |n, &d| n.checked_mul(d))
        .filter(|&n| n <= isize::MAX as u64);
    ensure!(
        nonzero.is_some(),
        "the header's shape {shape:?} is too large for an array (its lengths multiply past \
         2^63)"
    );
    // Every dtype this reads takes at least one byte an element; `<f8` takes 8.
    let item_bytes = npy_header_item_bytes(&header).unwrap_or(1);
    let needed = shape.iter().try_fold(item_bytes, |n, &d| n.checked_mul(d));
    match needed {
        Some(n) if n <= data_bytes as u64 => Ok(()),
        _ => bail!(
            "the header's shape {shape:?} needs more than the {data_bytes} bytes of data after it \
             (truncated file or corrupt header)"
        ),
    }
}

/// The `shape` tuple of an `.npy` header (`'shape': (170, 22, 3)`); `None` when there is no
/// `shape` key, and a dimension that is not a non-negative integer reads as `u64::MAX` (so the
/// size check refuses it).
fn npy_header_shape(header: &str) -> Option<Vec<u64>> {
    let at = header
        .find("'shape'")
        .or_else(|| header.find("\"shape\""))?;
    let rest = &header[at + "'shape'".len()..];
    let open = rest.find('(')?;
    let close = rest[open..].find(')')? + open;
    Some(
        rest[open + 1..close]
            .split(',')
            .map(str::trim)
            .filter(|d| !d.is_empty())
            .map(|d| d.parse::<u64>().unwrap_or(u64::MAX))
            .collect(),
    )
}

/// The element size of an `.npy` header's `descr` (`'<f4'`: 4 bytes), if it ends in digits.
fn npy_header_item_bytes(header: &str) -> Option<u64> {
    let at = header.find("'descr'")?;
    let rest = &header[at + "'descr'".len()..];
    let open = rest.find(':')? + 1;
    let value = rest[open..].trim_start().strip_prefix('\'')?;
    let value = &value[..value.find('\'')?];
    let digits = value.trim_start_matches(|c: char| !c.is_ascii_digit());
    digits.parse().ok().filter(|&n| n > 0)
}

/// Reads a `[N, D]` matrix (float32 or float64) such as a set of embeddings.
pub fn read_matrix(path: impl AsRef<Path>) -> Result<ndarray::Array2<f32>> {
    let path = path.as_ref();
    let a = read_npy(path)?;
    let shape = a.shape().to_vec();
    a.into_dimensionality::<ndarray::Ix2>().map_err(|_| {
        anyhow::anyhow!(
            "{}: expected a 2-d [N, D] array, got shape {shape:?}",
            path.display()
        )
    })
}

/// Writes `array` as a float32 `.npy` file: to a temporary file next to `path`, then renamed, so a
/// reader never sees a half-written file.
pub fn write_npy(path: impl AsRef<Path>, array: &ArrayD<f32>) -> Result<()> {
    let path = path.as_ref();
    write_atomic_with(path, |w| {
        // `write_npy` needs standard layout; `as_standard_layout` copies only when needed.
        array
            .as_standard_layout()
            .write_npy(w)
            .with_context(|| format!("{}: cannot write npy data", path.display()))
    })
}

/// Writes `bytes` to `path` atomically (temporary file in the same folder, then rename).
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path.as_ref(), |w| Ok(w.write_all(bytes)?))
}

/// Runs `write` on a buffered temporary file next to `path`, then renames it into place: a reader
/// never sees a half-written file, and a failed write leaves the old file untouched.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<&std::fs::File>) -> Result<()>,
) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let tmp = tempfile::NamedTempFile::new_in(dir).with_context(|| {
        format!(
            "{}: cannot create a temporary file in {}",
            path.display(),
            dir.display()
        )
    })?;
    {
        let mut w = BufWriter::new(tmp.as_file());
        write(&mut w)?;
        w.flush()
            .with_context(|| format!("{}: cannot write", path.display()))?;
    }
    tmp.persist(path).with_context(|| {
        format!(
            "{}: cannot rename the temporary file into place",
            path.display()
        )
    })?;
    Ok(())
}

/// Builds a whole folder atomically: `fill` writes into `DIR.tmp`, which then replaces `dir`
/// (the previous `dir` is moved to `DIR.old` for the instant of the swap). A failure or crash in
/// `fill` leaves the previous folder untouched: the last good checkpoint survives.
pub fn write_dir_atomic(dir: &Path, fill: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let name = dir
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.with_file_name(format!("{name}.tmp"));
    let old = dir.with_file_name(format!("{name}.old"));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp)
            .with_context(|| format!("removing stale {}", tmp.display()))?;
    }
    std::fs::create_dir_all(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    fill(&tmp)?;
    if dir.exists() {
        if old.exists() {
            std::fs::remove_dir_all(&old).with_context(|| format!("removing {}", old.display()))?;
        }
        std::fs::rename(dir, &old).with_context(|| format!("moving {} aside", dir.display()))?;
    }
    std::fs::rename(&tmp, dir)
        .with_context(|| format!("renaming {} to {}", tmp.display(), dir.display()))?;
    if old.exists() {
        std::fs::remove_dir_all(&old).with_context(|| format!("removing {}", old.display()))?;
    }
    Ok(())
}

/// The folder a crash during [`write_dir_atomic`]'s swap left behind: `dir` itself, or `DIR.old`
/// when the crash fell between its two renames.
pub fn recover_dir(dir: &Path) -> Option<PathBuf> {
    if dir.is_dir() {
        return Some(dir.to_path_buf());
    }
    let name = dir.file_name()?.to_string_lossy().into_owned();
    let old = dir.with_file_name(format!("{name}.old"));
    old.is_dir().then_some(old)
}

/// What a motion file holds, told apart by its shape.
#[derive(Debug, Clone)]
pub enum MotionData {
    /// Joint positions `[T, J, 3]`, metres, y up.
    Joints(Array3<f32>),
    /// HumanML3D features `[T, F]` (normalised or not: the file does not say).
    Features(Array2<f32>),
}

/// A validated motion file: at least one frame, finite values, a known skeleton.
#[derive(Debug, Clone)]
pub struct MotionFile {
    /// The file read (for messages).
    pub path: PathBuf,
    /// The skeleton its shape names.
    pub skeleton: &'static Skeleton,
    /// Joints or features.
    pub data: MotionData,
}

/// Reads joints (`[T, 22, 3]` t2m, `[T, 21, 3]` KIT) or features (`[T, 263]`, `[T, 251]`).
/// Errors name the file and the problem (shape, no frames, NaN).
pub fn read_motion(path: impl AsRef<Path>) -> Result<MotionFile> {
    let path = path.as_ref();
    let a = read_npy(path)?;
    let shape = a.shape().to_vec();
    let skeleton = match shape[..] {
        [_, j, 3] => Skeleton::for_num_joints(j),
        [_, f] => Skeleton::for_feature_dim(f),
        _ => None,
    }
    .with_context(|| {
        format!(
            "{}: shape {shape:?} is neither joints [T, 22, 3] / [T, 21, 3] nor features [T, 263] / [T, 251]",
            path.display()
        )
    })?;
    ensure!(
        shape[0] > 0,
        "{}: no frames (shape {shape:?})",
        path.display()
    );
    if let Some(i) = a.iter().position(|x| !x.is_finite()) {
        bail!(
            "{}: contains NaN or infinite values (first at flat index {i})",
            path.display()
        );
    }
    let data = if shape.len() == 3 {
        MotionData::Joints(a.into_dimensionality::<Ix3>()?)
    } else {
        MotionData::Features(a.into_dimensionality::<Ix2>()?)
    };
    Ok(MotionFile {
        path: path.to_path_buf(),
        skeleton,
        data,
    })
}

/// Reads one motion's joint positions `[T, J, 3]` (metres, y up) from a `.npy` that holds either
/// one motion `[T, J, 3]` or a batch `[N, T, J, 3]` (`reindiffuse generate`'s output), picking
/// sample `index` of a batch (a single motion is sample 0). Errors name the file and say what it
/// holds: a wrong shape, an index out of range, no frames, NaN.
pub fn read_motion_joints(path: impl AsRef<Path>, index: usize) -> Result<Array3<f32>> {
    let path = path.as_ref();
    let a = read_npy(path)?;
    let shape = a.shape().to_vec();
    let joints = match shape[..] {
        [_, _, 3] => {
            ensure!(
                index == 0,
                "{}: --index {index} is out of range: the file holds one motion {shape:?} \
                 (index 0)",
                path.display()
            );
            a.into_dimensionality::<Ix3>()?
        }
        [n, _, _, 3] => {
            ensure!(
                index < n,
                "{}: --index {index} is out of range: the file holds {n} motions {shape:?} \
                 (indices 0..{n})",
                path.display()
            );
            a.index_axis_move(ndarray::Axis(0), index)
                .into_dimensionality::<Ix3>()?
        }
        _ => bail!(
            "{}: expected joints of shape [T, 22, 3] or a batch [N, T, 22, 3], got {shape:?}",
            path.display()
        ),
    };
    ensure!(
        joints.dim().0 > 0,
        "{}: the motion has zero frames (shape {shape:?})",
        path.display()
    );
    if let Some(((t, j, k), _)) = joints.indexed_iter().find(|(_, v)| !v.is_finite()) {
        bail!(
            "{}: non-finite joint coordinate at [frame {t}, joint {j}, axis {k}] of motion {index}",
            path.display()
        );
    }
    Ok(joints)
}

impl MotionFile {
    /// Number of frames.
    pub fn frames(&self) -> usize {
        match &self.data {
            MotionData::Joints(j) => j.dim().0,
            MotionData::Features(f) => f.nrows(),
        }
    }

    /// Joint positions `[T, J, 3]`: as stored, or recovered from the features
    /// (`recover_from_ric`), de-normalised first when `norm` is given (joint files ignore it).
    pub fn into_joints(self, norm: Option<&FeatureStats>) -> Result<Array3<f32>> {
        let feats = match self.data {
            MotionData::Joints(j) => return Ok(j),
            MotionData::Features(f) => f,
        };
        let feats = match norm {
            None => feats,
            Some(n) => {
                ensure!(
                    n.dim() == feats.ncols(),
                    "{}: {} features but the mean/std have {}",
                    self.path.display(),
                    feats.ncols(),
                    n.dim()
                );
                n.denormalize(feats.view())
            }
        };
        let joints = recover_from_ric_array(feats.view(), self.skeleton);
        ensure!(
            joints.iter().all(|v| v.is_finite()),
            "{}: recovered joints are not finite (normalised features read without --mean/--std?)",
            self.path.display()
        );
        Ok(joints)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{array, IxDyn};

    #[test]
    fn round_trips_and_reads_f64() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.npy");
        let a = array![[1.5f32, -2.0], [3.0, 4.25]].into_dyn();
        write_npy(&p, &a).unwrap();
        assert_eq!(read_npy(&p).unwrap(), a);
        // Only the target file remains (the temporary one was renamed).
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);

        let p64 = dir.path().join("b.npy");
        let b = ArrayD::<f64>::from_shape_vec(IxDyn(&[3]), vec![0.1, 0.2, 1e10]).unwrap();
        b.write_npy(std::fs::File::create(&p64).unwrap()).unwrap();
        let r = read_npy(&p64).unwrap();
        assert_eq!(r.shape(), &[3]);
        assert!((r[1] - 0.2).abs() < 1e-7 && r[2] == 1e10);
    }

    /// A header announcing more than the file holds fails before `ndarray-npy` allocates by it
    /// (a 2^40-element shape aborted the process on the allocation; found by
    /// tests/fuzz_loaders.rs).
    #[test]
    fn a_header_larger_than_the_file_is_refused_before_allocating() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("good.npy");
        let a = ArrayD::<f32>::zeros(IxDyn(&[4, 22, 3]));
        write_npy(&p, &a).unwrap();
        let good = std::fs::read(&p).unwrap();
        let text = String::from_utf8_lossy(&good).into_owned();
        let header_end = 10 + u16::from_le_bytes([good[8], good[9]]) as usize;
        let header = &text[10..header_end];
        let huge = header.replace("(4, 22, 3)", "(1099511627776, 22, 3)");
        let short = header.replace("(4, 22, 3)", "(5, 22, 3)");
        // Empty (a zero length) but past isize: ndarray-npy panicked on it (the fuzzer's).
        let empty_huge = header.replace("(4, 22, 3)", "(0, 9223372036854775807, 21)");
        let cases: [(&str, Vec<u8>, &str); 4] = [
            (
                "empty_huge.npy",
                [&good[..10], empty_huge.as_bytes(), &good[header_end..]].concat(),
                "too large for an array",
            ),
            (
                "huge.npy",
                [&good[..10], huge.as_bytes(), &good[header_end..]].concat(),
                "needs more than the",
            ),
            (
                "short.npy",
                [&good[..10], short.as_bytes(), &good[header_end..]].concat(),
                "shape [5, 22, 3]",
            ),
            (
                "len.npy",
                [&good[..8], &[0xff, 0xff], &good[10..]].concat(),
                "header length 65535 runs past",
            ),
        ];
        for (name, bytes, want) in cases {
            let p = dir.path().join(name);
            std::fs::write(&p, bytes).unwrap();
            let e = format!("{:#}", read_npy(&p).unwrap_err());
            assert!(
                e.contains(name) && e.contains("malformed") && e.contains(want),
                "{e}"
            );
        }
    }

    #[test]
    fn bad_files_are_named_and_explained() {
        let dir = tempfile::tempdir().unwrap();
        let cases: [(&str, &[u8], &str); 3] = [
            ("empty.npy", b"", "empty file"),
            ("text.npy", b"hello world", "not an .npy file"),
            ("trunc.npy", b"\x93NUMPY\x01\x00", "malformed"),
        ];
        for (name, bytes, want) in cases {
            let p = dir.path().join(name);
            std::fs::write(&p, bytes).unwrap();
            let e = format!("{:#}", read_npy(&p).unwrap_err());
            assert!(e.contains(name) && e.contains(want), "{e}");
        }
        let p = dir.path().join("ints.npy");
        ArrayD::<i64>::zeros(IxDyn(&[2]))
            .write_npy(std::fs::File::create(&p).unwrap())
            .unwrap();
        let e = format!("{:#}", read_npy(&p).unwrap_err());
        assert!(
            e.contains("ints.npy") && e.contains("unsupported dtype"),
            "{e}"
        );
        let e = format!(
            "{:#}",
            read_npy(dir.path().join("missing.npy")).unwrap_err()
        );
        assert!(
            e.contains("missing.npy") && e.contains("cannot read"),
            "{e}"
        );
    }

    #[test]
    fn joints_come_from_a_motion_or_a_batch() {
        let dir = tempfile::tempdir().unwrap();
        let batch = ndarray::Array4::<f32>::from_shape_fn((2, 4, 22, 3), |(n, t, j, k)| {
            (n * 1000 + t * 100 + j * 3 + k) as f32
        });
        let p = dir.path().join("batch.npy");
        write_npy(&p, &batch.clone().into_dyn()).unwrap();
        let one = read_motion_joints(&p, 1).unwrap();
        assert_eq!(one, batch.index_axis(ndarray::Axis(0), 1));
        let e = format!("{:#}", read_motion_joints(&p, 2).unwrap_err());
        assert!(
            e.contains("--index 2") && e.contains("holds 2 motions"),
            "{e}"
        );
        let single = dir.path().join("one.npy");
        write_npy(&single, &one.clone().into_dyn()).unwrap();
        assert_eq!(read_motion_joints(&single, 0).unwrap(), one);
        let e = format!("{:#}", read_motion_joints(&single, 1).unwrap_err());
        assert!(e.contains("one motion"), "{e}");
        let flat = dir.path().join("flat.npy");
        write_npy(&flat, &ndarray::Array2::<f32>::zeros((4, 263)).into_dyn()).unwrap();
        let e = format!("{:#}", read_motion_joints(&flat, 0).unwrap_err());
        assert!(e.contains("[N, T, 22, 3]"), "{e}");
    }

    #[test]
    fn motion_files_are_told_apart_by_shape() {
        let dir = tempfile::tempdir().unwrap();
        let write = |name: &str, shape: &[usize], fill: f32| {
            let p = dir.path().join(name);
            write_npy(&p, &ArrayD::from_elem(ndarray::IxDyn(shape), fill)).unwrap();
            p
        };
        let m = read_motion(write("j.npy", &[4, 22, 3], 0.0)).unwrap();
        assert!(
            matches!(m.data, MotionData::Joints(_)) && m.skeleton.name == "t2m" && m.frames() == 4
        );
        let m = read_motion(write("k.npy", &[5, 251], 0.0)).unwrap();
        assert!(matches!(m.data, MotionData::Features(_)) && m.skeleton.name == "kit");
        assert_eq!(m.into_joints(None).unwrap().dim(), (5, 21, 3));
        for (name, shape, fill, want) in [
            ("bad.npy", &[4, 20, 3][..], 0.0, "neither joints"),
            ("none.npy", &[0, 263][..], 0.0, "no frames"),
            ("nan.npy", &[3, 263][..], f32::NAN, "NaN"),
        ] {
            let e = format!("{:#}", read_motion(write(name, shape, fill)).unwrap_err());
            assert!(e.contains(name) && e.contains(want), "{e}");
        }
    }
}
