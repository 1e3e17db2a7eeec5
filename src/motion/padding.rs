//! Padding and masking of variable-length motions into batches (HumanML3D / MDM: at most
//! [`MAX_FRAMES`] frames, zeros after the end, a boolean mask of the valid frames).
use tch::{Device, Kind, Tensor};

/// Longest motion HumanML3D models see (`max_motion_length = 196`).
pub const MAX_FRAMES: usize = 196;

/// `[B, L]` boolean mask, true on the first `lengths[b]` frames of each row.
pub fn length_mask(lengths: &[usize], max_len: usize, device: Device) -> Tensor {
    let len = Tensor::from_slice(&lengths.iter().map(|&l| l as i64).collect::<Vec<_>>())
        .to_device(device);
    let frames = Tensor::arange(max_len as i64, (Kind::Int64, device));
    frames.unsqueeze(0).lt_tensor(&len.unsqueeze(1))
}

/// Stacks motions `[T_b, F]` into `[B, L, F]` with zeros after each motion's end, cropping any
/// longer than `max_len` to its first `max_len` frames; `L = min(max_len, longest)`. Returns the
/// batch, the mask `[B, L]` and the lengths after cropping.
pub fn pad_batch(motions: &[Tensor], max_len: usize) -> (Tensor, Tensor, Vec<usize>) {
    assert!(!motions.is_empty(), "pad_batch: no motions");
    let lengths: Vec<usize> = motions
        .iter()
        .map(|m| (m.size()[0] as usize).min(max_len))
        .collect();
    let l = *lengths.iter().max().unwrap() as i64;
    let rows: Vec<Tensor> = motions
        .iter()
        .zip(&lengths)
        .map(|(m, &n)| pad_to(&m.narrow(0, 0, n as i64), l))
        .collect();
    let device = motions[0].device();
    (
        Tensor::stack(&rows, 0),
        length_mask(&lengths, l as usize, device),
        lengths,
    )
}

/// `[T, ...]` -> `[len, ...]`: zero-padded at the end, or cropped.
pub fn pad_to(x: &Tensor, len: i64) -> Tensor {
    let t = x.size()[0];
    if t >= len {
        return x.narrow(0, 0, len);
    }
    let mut shape = x.size();
    shape[0] = len - t;
    Tensor::cat(
        &[
            x.shallow_clone(),
            Tensor::zeros(shape, (x.kind(), x.device())),
        ],
        0,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pads_crops_and_masks() {
        let a = Tensor::ones([3, 2], (Kind::Float, Device::Cpu));
        let b = Tensor::ones([250, 2], (Kind::Float, Device::Cpu)) * 2.0;
        let (batch, mask, lengths) = pad_batch(&[a, b], MAX_FRAMES);
        assert_eq!(batch.size(), vec![2, 196, 2]);
        assert_eq!(lengths, vec![3, 196]);
        assert_eq!(mask.sum(Kind::Int64).int64_value(&[]), 3 + 196);
        assert_eq!(batch.get(0).get(2).double_value(&[0]), 1.0);
        assert_eq!(batch.get(0).get(3).double_value(&[0]), 0.0);
        assert_eq!(batch.get(1).get(195).double_value(&[1]), 2.0);
        // The mask is exactly where the batch is non-zero.
        let nonzero = batch.ne(0.0).all_dim(-1, false);
        assert!(nonzero.eq_tensor(&mask).all().int64_value(&[]) == 1);
        let m = length_mask(&[0, 2], 3, Device::Cpu);
        assert_eq!(
            Vec::<bool>::try_from(m.reshape([-1])).unwrap(),
            vec![false, false, false, true, true, false]
        );
    }
}
