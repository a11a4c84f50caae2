//! Crops to tensors, and the horizontal flip used as augmentation.

use crate::crop::ClassifierInput;
use burn::tensor::{Device, Int, Tensor, TensorData};

/// Mirrors every row of each `size x size` plane in `values` (channel-major).
pub fn flip_horizontal(values: &mut [f32], size: usize) {
    for row in values.chunks_mut(size) {
        row.reverse();
    }
}

/// A batch of colour and depth tensors, `[n, 3, s, s]` and `[n, 1, s, s]`, with the rows of
/// the samples whose `flip` is set mirrored.
pub fn stack(inputs: &[&ClassifierInput], flip: &[bool], device: &Device) -> (Tensor<4>, Tensor<4>) {
    let n = inputs.len();
    let s = inputs.first().map_or(0, |i| i.size as usize);
    let mut rgb = Vec::with_capacity(n * 3 * s * s);
    let mut depth = Vec::with_capacity(n * s * s);
    for (k, input) in inputs.iter().enumerate() {
        let (r0, d0) = (rgb.len(), depth.len());
        rgb.extend_from_slice(&input.rgb);
        depth.extend_from_slice(&input.depth);
        if flip.get(k).copied().unwrap_or(false) {
            flip_horizontal(&mut rgb[r0..], s);
            flip_horizontal(&mut depth[d0..], s);
        }
    }
    (
        Tensor::from_data(TensorData::new(rgb, [n, 3, s, s]), device),
        Tensor::from_data(TensorData::new(depth, [n, 1, s, s]), device),
    )
}

pub fn labels(classes: &[usize], device: &Device) -> Tensor<1, Int> {
    let values: Vec<i64> = classes.iter().map(|&c| c as i64).collect();
    Tensor::from_data(TensorData::new(values, [classes.len()]), device)
}

/// Row-wise values of a `[n, k]` tensor.
pub fn rows(t: Tensor<2>) -> Vec<Vec<f32>> {
    let [_, k] = t.dims();
    let values: Vec<f32> = t.into_data().convert::<f32>().try_to_vec().unwrap_or_default();
    values.chunks(k.max(1)).map(<[f32]>::to_vec).collect()
}

/// Index of the largest value of each row.
pub fn argmax_rows(t: Tensor<2>) -> Vec<usize> {
    rows(t)
        .iter()
        .map(|r| {
            r.iter()
                .enumerate()
                .fold((0, f32::NEG_INFINITY), |best, (i, &v)| if v > best.1 { (i, v) } else { best })
                .0
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flip_mirrors_each_row_of_each_plane_and_twice_is_identity() {
        let size = 3;
        let original: Vec<f32> = (0..2 * size * size).map(|v| v as f32).collect();
        let mut v = original.clone();
        flip_horizontal(&mut v, size);
        assert_eq!(&v[..3], &[2.0, 1.0, 0.0]);
        assert_eq!(&v[9..12], &[11.0, 10.0, 9.0]);
        flip_horizontal(&mut v, size);
        assert_eq!(v, original);
    }

    #[test]
    fn stacking_flips_only_the_marked_samples() {
        let input = ClassifierInput {
            size: 2,
            rgb: (0..12).map(|v| v as f32).collect(),
            depth: vec![0.0, 1.0, 2.0, 3.0],
        };
        let (rgb, depth) = stack(&[&input, &input], &[false, true], &Device::flex());
        assert_eq!(rgb.dims(), [2, 3, 2, 2]);
        let d: Vec<f32> = depth.into_data().try_to_vec::<f32>().expect("f32");
        assert_eq!(d, [0.0, 1.0, 2.0, 3.0, 1.0, 0.0, 3.0, 2.0]);
    }
}
