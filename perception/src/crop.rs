//! Classifier input from an object's image region (spec section 3), identical for colour and
//! depth: cut the box, nearest-neighbour rescale keeping the aspect ratio so the long side is
//! `size`, centre it on a `size x size` canvas and fill the short axis by repeating the border
//! pixels; then scale to [0, 1] and standardise.
//!
//! Depth is scaled per crop, `(d - d_min) / (d_max - d_min)` over its valid pixels. Pixels
//! without a reading take the value of the nearest valid pixel (grown outward in 4-neighbour
//! steps) before scaling, so a hole looks like the surface around it instead of a spike to 0
//! or 1. A crop with no valid depth at all is uniformly 0 before standardisation.

use crate::error::{Error, Result};
use crate::frame::{DepthImage, RgbImage};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CropConfig {
    /// Side of the square crop in pixels (default: `64`).
    pub size: u32,
    /// Data-set mean of the colour channels in [0, 1] (default: `[0.5446, 0.5227, 0.4804]`).
    pub mean_rgb: [f32; 3],
    /// Data-set standard deviation of the colour channels (default: `[0.2094, 0.2139, 0.2612]`).
    pub std_rgb: [f32; 3],
    /// Mean of the scaled depth (default: `0.5106`).
    pub mean_depth: f32,
    /// Standard deviation of the scaled depth (default: `0.3380`).
    pub std_depth: f32,
}

impl Default for CropConfig {
    fn default() -> Self {
        CropConfig {
            size: 64,
            mean_rgb: [0.5446, 0.5227, 0.4804],
            std_rgb: [0.2094, 0.2139, 0.2612],
            mean_depth: 0.5106,
            std_depth: 0.3380,
        }
    }
}

impl CropConfig {
    pub fn validate(&self) -> Result<()> {
        if self.size == 0 {
            return Err(Error::config("crop.size", "must be at least 1 pixel"));
        }
        if self
            .std_rgb
            .iter()
            .chain([&self.std_depth])
            .any(|s| !(s.is_finite() && *s > 0.0))
        {
            return Err(Error::config("crop.std_rgb/std_depth", "must be positive"));
        }
        Ok(())
    }
}

/// A pixel rectangle: first column and row, and size.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct PixelBox {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

/// Standardised classifier input, channel-major (`[channel][row][column]`).
#[derive(Debug, Clone, PartialEq)]
pub struct ClassifierInput {
    pub size: u32,
    /// `3 * size * size` values.
    pub rgb: Vec<f32>,
    /// `size * size` values.
    pub depth: Vec<f32>,
}

/// For each canvas position along one axis, the source offset inside the region: the nearest
/// neighbour of the rescaled image, clamped at its ends (the border repetition).
fn axis_map(region_len: u32, scaled_len: u32, canvas: u32) -> Vec<u32> {
    let offset = (canvas - scaled_len) / 2;
    (0..canvas)
        .map(|c| {
            let s = c.saturating_sub(offset).min(scaled_len - 1);
            // Centre of scaled pixel s, mapped back into the region.
            let src = ((f64::from(s) + 0.5) * f64::from(region_len) / f64::from(scaled_len)).floor()
                as u32;
            src.min(region_len - 1)
        })
        .collect()
}

/// Rescaled length of each side: the long side becomes `size`, the short keeps the ratio.
fn scaled_sides(width: u32, height: u32, size: u32) -> (u32, u32) {
    let long = width.max(height);
    let scale = |side: u32| {
        if side == long {
            size
        } else {
            ((f64::from(side) * f64::from(size) / f64::from(long)).round() as u32).clamp(1, size)
        }
    };
    (scale(width), scale(height))
}

/// Canvas-to-image pixel map for a region: `maps.0[x]` is the image column of canvas column x.
fn canvas_maps(region: PixelBox, size: u32) -> (Vec<u32>, Vec<u32>) {
    let (sw, sh) = scaled_sides(region.width, region.height, size);
    let xs = axis_map(region.width, sw, size)
        .into_iter()
        .map(|o| region.x + o)
        .collect();
    let ys = axis_map(region.height, sh, size)
        .into_iter()
        .map(|o| region.y + o)
        .collect();
    (xs, ys)
}

fn check_region(region: PixelBox, width: u32, height: u32, what: &'static str) -> Result<()> {
    let fits = region.width > 0
        && region.height > 0
        && region
            .x
            .checked_add(region.width)
            .is_some_and(|e| e <= width)
        && region
            .y
            .checked_add(region.height)
            .is_some_and(|e| e <= height);
    if fits {
        Ok(())
    } else {
        Err(Error::Mismatch {
            what,
            reason: format!(
                "region {}x{} at ({}, {}) does not fit in the {width}x{height} image",
                region.width, region.height, region.x, region.y
            ),
        })
    }
}

/// Colour crop scaled to [0, 1] (before standardisation), channel-major.
pub fn rgb_crop_unit(image: &RgbImage, region: PixelBox, size: u32) -> Result<Vec<f32>> {
    check_region(region, image.width, image.height, "colour crop")?;
    let (xs, ys) = canvas_maps(region, size);
    let plane = (size * size) as usize;
    let mut out = vec![0.0f32; 3 * plane];
    for (cy, &y) in ys.iter().enumerate() {
        for (cx, &x) in xs.iter().enumerate() {
            let px = image.pixels[(y * image.width + x) as usize];
            for ch in 0..3 {
                out[ch * plane + cy * size as usize + cx] = f32::from(px[ch]) / 255.0;
            }
        }
    }
    Ok(out)
}

/// Depth crop scaled to [0, 1] over its valid pixels, holes filled from their neighbours.
pub fn depth_crop_unit(
    depth: &DepthImage,
    image_width: u32,
    region: PixelBox,
    size: u32,
) -> Result<Vec<f32>> {
    let image_height = if image_width == 0 {
        0
    } else {
        (depth.len() / image_width as usize) as u32
    };
    check_region(region, image_width, image_height, "depth crop")?;
    let (xs, ys) = canvas_maps(region, size);
    let s = size as usize;
    let mut values: Vec<Option<f32>> = Vec::with_capacity(s * s);
    for &y in &ys {
        for &x in &xs {
            values.push(depth.metres_at((y * image_width + x) as usize));
        }
    }
    let (lo, hi) = values
        .iter()
        .flatten()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return Ok(vec![0.0; s * s]);
    }
    fill_holes(&mut values, s);
    let span = hi - lo;
    Ok(values
        .into_iter()
        .map(|v| {
            let v = v.unwrap_or(lo);
            if span > 0.0 { (v - lo) / span } else { 0.0 }
        })
        .collect())
}

/// Grows valid values into holes, one 4-neighbour ring per pass (mean of valid neighbours).
fn fill_holes(values: &mut [Option<f32>], side: usize) {
    loop {
        let mut changed = false;
        let snapshot = values.to_vec();
        for y in 0..side {
            for x in 0..side {
                if snapshot[y * side + x].is_some() {
                    continue;
                }
                let mut sum = 0.0;
                let mut n = 0;
                let mut take = |xx: usize, yy: usize| {
                    if let Some(v) = snapshot[yy * side + xx] {
                        sum += v;
                        n += 1;
                    }
                };
                if x > 0 {
                    take(x - 1, y);
                }
                if x + 1 < side {
                    take(x + 1, y);
                }
                if y > 0 {
                    take(x, y - 1);
                }
                if y + 1 < side {
                    take(x, y + 1);
                }
                if n > 0 {
                    values[y * side + x] = Some(sum / n as f32);
                    changed = true;
                }
            }
        }
        if !changed {
            return;
        }
    }
}

/// Both crops of one object, standardised as the network expects.
pub fn classifier_input(
    rgb: &RgbImage,
    depth: &DepthImage,
    region: PixelBox,
    config: &CropConfig,
) -> Result<ClassifierInput> {
    config.validate()?;
    if depth.len() != rgb.pixels.len() {
        return Err(Error::Mismatch {
            what: "rgb-d crop",
            reason: format!(
                "colour has {} pixels, depth {}",
                rgb.pixels.len(),
                depth.len()
            ),
        });
    }
    let mut rgb_out = rgb_crop_unit(rgb, region, config.size)?;
    let plane = (config.size * config.size) as usize;
    for (ch, chunk) in rgb_out.chunks_mut(plane).enumerate() {
        for v in chunk {
            *v = (*v - config.mean_rgb[ch]) / config.std_rgb[ch];
        }
    }
    let mut depth_out = depth_crop_unit(depth, rgb.width, region, config.size)?;
    for v in &mut depth_out {
        *v = (*v - config.mean_depth) / config.std_depth;
    }
    Ok(ClassifierInput {
        size: config.size,
        rgb: rgb_out,
        depth: depth_out,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Worked example: a 4x2 region of a 6x3 image with values 10*row + column, cropped to 8.
    /// Scale 2: the region becomes 8x4, centred with 2 rows of offset; rows 0-1 repeat the
    /// region's top row, rows 6-7 its bottom row, and each source pixel covers 2x2.
    #[test]
    fn crop_tiling_matches_the_worked_example() {
        let image = RgbImage {
            width: 6,
            height: 3,
            pixels: (0..18).map(|i| [(10 * (i / 6) + i % 6) as u8; 3]).collect(),
        };
        let region = PixelBox {
            x: 1,
            y: 1,
            width: 4,
            height: 2,
        };
        let unit = rgb_crop_unit(&image, region, 8).expect("fits");
        let red: Vec<u8> = unit[..64]
            .iter()
            .map(|v| (v * 255.0).round() as u8)
            .collect();
        let row = |r: usize| red[r * 8..r * 8 + 8].to_vec();
        let top = vec![11, 11, 12, 12, 13, 13, 14, 14];
        let bottom = vec![21, 21, 22, 22, 23, 23, 24, 24];
        for r in 0..4 {
            assert_eq!(row(r), top, "row {r}");
        }
        for r in 4..8 {
            assert_eq!(row(r), bottom, "row {r}");
        }
        // A tall region: the columns repeat instead.
        let tall = PixelBox {
            x: 2,
            y: 0,
            width: 1,
            height: 3,
        };
        let unit = rgb_crop_unit(&image, tall, 3).expect("fits");
        let red: Vec<u8> = unit[..9]
            .iter()
            .map(|v| (v * 255.0).round() as u8)
            .collect();
        assert_eq!(red, vec![2, 2, 2, 12, 12, 12, 22, 22, 22]);
    }

    #[test]
    fn depth_holes_take_their_neighbours_values() {
        // 4x1 image: 1.0 m, hole, 2.0 m, hole.
        let depth = DepthImage::Millimetres(vec![1000, 0, 2000, 0]);
        let region = PixelBox {
            x: 0,
            y: 0,
            width: 4,
            height: 1,
        };
        let out = depth_crop_unit(&depth, 4, region, 4).expect("fits");
        // Rows repeat the single source row; row 0: 0.0, 0.5, 1.0, 1.0.
        assert_eq!(&out[..4], &[0.0, 0.5, 1.0, 1.0]);
        assert!(out.iter().all(|v| (0.0..=1.0).contains(v)));
        let empty = DepthImage::Millimetres(vec![0; 4]);
        assert!(
            depth_crop_unit(&empty, 4, region, 4)
                .expect("fits")
                .iter()
                .all(|v| *v == 0.0)
        );
    }

    #[test]
    fn standardised_output_and_bad_regions() {
        let image = RgbImage {
            width: 2,
            height: 2,
            pixels: vec![[255, 0, 128]; 4],
        };
        let depth = DepthImage::Millimetres(vec![900, 900, 950, 1000]);
        let config = CropConfig::default();
        let input = classifier_input(
            &image,
            &depth,
            PixelBox {
                x: 0,
                y: 0,
                width: 2,
                height: 2,
            },
            &config,
        )
        .expect("fits");
        assert_eq!(input.rgb.len(), 3 * 64 * 64);
        assert!((input.rgb[0] - (1.0 - 0.5446) / 0.2094).abs() < 1e-5);
        assert!((input.depth[0] - (0.0 - 0.5106) / 0.3380).abs() < 1e-5);
        let outside = PixelBox {
            x: 1,
            y: 1,
            width: 2,
            height: 2,
        };
        assert!(classifier_input(&image, &depth, outside, &config).is_err());
    }
}
