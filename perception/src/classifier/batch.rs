//! Crops to tensors, and the augmentations of training: horizontal flips and, as domain
//! randomisation, colour shifts (hue rotation, saturation and value scaling).

use crate::crop::{ClassifierInput, CropConfig};
use burn::tensor::{Device, Int, Tensor, TensorData};
use serde::{Deserialize, Serialize};

/// A colour change of a whole colour crop, applied in HSV.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ColourShift {
    pub hue_deg: f32,
    pub saturation: f32,
    pub value: f32,
}

/// What one sample goes through before the network sees it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Augment {
    pub flip: bool,
    pub colour: Option<ColourShift>,
}

fn rgb_to_hsv([r, g, b]: [f32; 3]) -> [f32; 3] {
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let d = max - min;
    let h = if d <= 0.0 {
        0.0
    } else if max == r {
        60.0 * ((g - b) / d).rem_euclid(6.0)
    } else if max == g {
        60.0 * ((b - r) / d + 2.0)
    } else {
        60.0 * ((r - g) / d + 4.0)
    };
    let s = if max <= 0.0 { 0.0 } else { d / max };
    [h, s, max]
}

fn hsv_to_rgb([h, s, v]: [f32; 3]) -> [f32; 3] {
    let c = v * s;
    let hp = h.rem_euclid(360.0) / 60.0;
    let x = c * (1.0 - (hp.rem_euclid(2.0) - 1.0).abs());
    let (r, g, b) = match hp as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r + m, g + m, b + m]
}

/// Shifts the colours of a standardised `3 x size x size` crop (undoing and redoing the
/// standardisation of `crop`), clamped to the [0, 1] range a camera gives.
pub fn shift_colour(rgb: &mut [f32], crop: &CropConfig, shift: &ColourShift) {
    let plane = rgb.len() / 3;
    for i in 0..plane {
        let unit = [0, 1, 2].map(|c| rgb[c * plane + i] * crop.std_rgb[c] + crop.mean_rgb[c]);
        let [h, s, v] = rgb_to_hsv(unit);
        let shifted = hsv_to_rgb([
            h + shift.hue_deg,
            (s * shift.saturation).clamp(0.0, 1.0),
            (v * shift.value).clamp(0.0, 1.0),
        ]);
        for c in 0..3 {
            rgb[c * plane + i] = (shifted[c].clamp(0.0, 1.0) - crop.mean_rgb[c]) / crop.std_rgb[c];
        }
    }
}

/// Mirrors every row of each `size x size` plane in `values` (channel-major).
pub fn flip_horizontal(values: &mut [f32], size: usize) {
    for row in values.chunks_mut(size) {
        row.reverse();
    }
}

/// A batch of colour and depth tensors, `[n, 3, s, s]` and `[n, 1, s, s]`, each sample
/// augmented as `augment` (same order; missing entries: unchanged) says.
pub fn stack(
    inputs: &[&ClassifierInput],
    augment: &[Augment],
    crop: &CropConfig,
    device: &Device,
) -> (Tensor<4>, Tensor<4>) {
    let n = inputs.len();
    let s = inputs.first().map_or(0, |i| i.size as usize);
    let mut rgb = Vec::with_capacity(n * 3 * s * s);
    let mut depth = Vec::with_capacity(n * s * s);
    for (k, input) in inputs.iter().enumerate() {
        let (r0, d0) = (rgb.len(), depth.len());
        rgb.extend_from_slice(&input.rgb);
        depth.extend_from_slice(&input.depth);
        // Fewer augmentations than inputs (none, at inference): the rest go in as they are.
        let a = augment.get(k).copied().unwrap_or_default();
        if let Some(shift) = &a.colour {
            shift_colour(&mut rgb[r0..], crop, shift);
        }
        if a.flip {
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

/// A tensor's values as f32, in row-major order. Converted to f32 first, the data always
/// reads back as f32, so the empty default is never what a caller gets.
pub fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .convert::<f32>()
        .try_to_vec()
        .unwrap_or_default()
}

/// Row-wise values of a `[n, k]` tensor.
pub fn rows(t: Tensor<2>) -> Vec<Vec<f32>> {
    let [_, k] = t.dims();
    values(t).chunks(k.max(1)).map(<[f32]>::to_vec).collect()
}

/// Index and value of the largest element (the first of equals).
pub fn argmax(row: &[f32]) -> (usize, f32) {
    row.iter()
        .copied()
        .enumerate()
        .fold((0, f32::NEG_INFINITY), |best, (i, v)| {
            if v > best.1 { (i, v) } else { best }
        })
}

/// Index of the largest value of each row.
pub fn argmax_rows(t: Tensor<2>) -> Vec<usize> {
    rows(t).iter().map(|r| argmax(r).0).collect()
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
        let flip = Augment {
            flip: true,
            colour: None,
        };
        let (rgb, depth) = stack(
            &[&input, &input],
            &[Augment::default(), flip],
            &CropConfig::default(),
            &Device::flex(),
        );
        assert_eq!(rgb.dims(), [2, 3, 2, 2]);
        let d: Vec<f32> = depth.into_data().try_to_vec::<f32>().expect("f32");
        assert_eq!(d, [0.0, 1.0, 2.0, 3.0, 1.0, 0.0, 3.0, 2.0]);
    }

    #[test]
    fn colour_shifts_rotate_hue_and_a_full_turn_changes_nothing() {
        let crop = CropConfig::default();
        let standardise = |u: [f32; 3]| -> Vec<f32> {
            (0..3)
                .map(|c| (u[c] - crop.mean_rgb[c]) / crop.std_rgb[c])
                .collect()
        };
        let unit = |v: &[f32]| -> Vec<f32> {
            (0..3)
                .map(|c| v[c] * crop.std_rgb[c] + crop.mean_rgb[c])
                .collect()
        };
        let red = standardise([0.8, 0.1, 0.1]);
        let mut v = red.clone();
        shift_colour(
            &mut v,
            &crop,
            &ColourShift {
                hue_deg: 120.0,
                saturation: 1.0,
                value: 1.0,
            },
        );
        let green = unit(&v);
        assert!(
            (green[0] - 0.1).abs() < 1e-4
                && (green[1] - 0.8).abs() < 1e-4
                && (green[2] - 0.1).abs() < 1e-4,
            "{green:?}"
        );
        let mut w = red.clone();
        shift_colour(
            &mut w,
            &crop,
            &ColourShift {
                hue_deg: 360.0,
                saturation: 1.0,
                value: 1.0,
            },
        );
        assert!(w.iter().zip(&red).all(|(a, b)| (a - b).abs() < 1e-4));
        shift_colour(
            &mut w,
            &crop,
            &ColourShift {
                hue_deg: 0.0,
                saturation: 0.0,
                value: 0.5,
            },
        );
        let grey = unit(&w);
        assert!(grey.iter().all(|g| (g - 0.4).abs() < 1e-4), "{grey:?}");
    }
}
