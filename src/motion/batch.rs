//! Random training batches from a [`Dataset`]: a motion and one of its captions per item, long
//! motions randomly cropped (MDM's HumanML3D loader), normalised and padded.
use super::{dataset::Dataset, normalize::Normalizer, padding::pad_batch};
use anyhow::ensure;
use tch::{Device, Tensor};

/// A padded batch of normalised motions with their captions.
#[derive(Debug)]
pub struct Batch {
    /// Normalised features `[B, L, F]`, zero past each length.
    pub x0: Tensor,
    /// `[B, L]`, true on valid frames.
    pub mask: Tensor,
    /// Valid frames per motion.
    pub lengths: Vec<usize>,
    /// One caption per motion.
    pub texts: Vec<String>,
}

/// Draws `size` samples uniformly (with replacement), a random caption of each and a random
/// window of at most `max_frames` frames. `uniform` yields floats in `[0, 1)`, so the caller's
/// seeded generator decides everything and a run is reproducible.
pub fn sample_batch(
    data: &Dataset,
    norm: &Normalizer,
    size: usize,
    max_frames: usize,
    mut uniform: impl FnMut() -> f64,
    device: Device,
) -> anyhow::Result<Batch> {
    ensure!(
        !data.is_empty(),
        "{}: the dataset has no usable motions",
        data.root.display()
    );
    ensure!(
        size > 0 && max_frames > 0,
        "batch size and max_frames must be positive"
    );
    let mut pick = |n: usize| ((uniform() * n as f64) as usize).min(n - 1);
    let mut motions = Vec::with_capacity(size);
    let mut texts = Vec::with_capacity(size);
    for _ in 0..size {
        let s = &data.samples[pick(data.len())];
        texts.push(s.captions[pick(s.captions.len())].text.clone());
        let f = s.features();
        let len = f.nrows().min(max_frames);
        let start = pick(f.nrows() - len + 1);
        let crop = f.slice(ndarray::s![start..start + len, ..]).to_owned();
        motions.push(norm.normalize(&Tensor::try_from(crop)?));
    }
    let (x0, mask, lengths) = pad_batch(&motions, max_frames);
    Ok(Batch {
        x0: x0.to_device(device),
        mask: mask.to_device(device),
        lengths,
        texts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::dataset::{Caption, Sample, Split};
    use crate::motion::skeleton::T2M;
    use std::sync::Arc;

    fn dataset() -> Dataset {
        let f = T2M.feature_dim();
        let sample = |name: &str, t: usize, text: &str| {
            let motion = ndarray::Array2::from_shape_fn((t, f), |(i, j)| (i * 1000 + j) as f32);
            let cap = Caption {
                text: text.into(),
                tokens: vec![],
                start_s: 0.0,
                end_s: 0.0,
            };
            Sample {
                name: name.into(),
                motion: Arc::new(motion),
                frames: 0..t,
                captions: vec![cap],
            }
        };
        Dataset {
            root: "mem".into(),
            skeleton: &T2M,
            split: Split::Train,
            samples: vec![sample("a", 50, "short"), sample("b", 300, "long")],
            normalizer: Normalizer::new(&vec![0.0; f], &vec![2.0; f]).unwrap(),
            skipped: 0,
        }
    }

    #[test]
    fn batches_are_cropped_normalised_padded_and_reproducible() {
        let data = dataset();
        let draws = [0.9, 0.0, 0.5, 0.1, 0.0, 0.0];
        let run = || {
            let mut it = draws.iter().copied().cycle();
            sample_batch(
                &data,
                &data.normalizer,
                2,
                196,
                || it.next().unwrap(),
                Device::Cpu,
            )
            .unwrap()
        };
        let b = run();
        // Item 0: motion "b" (300 frames) cropped to 196 from frame int(0.5 * 105) = 52.
        assert_eq!(b.texts, ["long", "short"]);
        assert_eq!(b.lengths, [196, 50]);
        assert_eq!(b.x0.size(), [2, 196, 263]);
        assert_eq!(b.x0.double_value(&[0, 0, 0]), 52.0 * 1000.0 / 2.0);
        assert_eq!(b.x0.double_value(&[1, 60, 3]), 0.0, "padding is zero");
        assert_eq!(
            (b.mask.int64_value(&[1, 49]), b.mask.int64_value(&[1, 50])),
            (1, 0)
        );
        assert!(b.x0.equal(&run().x0));
    }
}
