//! Back-projection of an RGB-D frame to a cloud. The frame types and the `Camera` trait are
//! `twinpick-frame`'s, re-exported here and at the crate root.

use crate::cloud::PointCloud;
use crate::error::{Error, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
pub use twinpick_frame::{Camera, CameraError, CameraIntrinsics, DepthImage, RgbImage, RgbdFrame};

/// Which depths back-projection keeps.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BackProjectConfig {
    /// Nearest depth kept, metres (default: `0.0`: the sensor's own range limit applies).
    pub min_depth_m: f32,
    /// Farthest depth kept, metres (default: `10.0`).
    pub max_depth_m: f32,
}

impl Default for BackProjectConfig {
    fn default() -> Self {
        BackProjectConfig {
            min_depth_m: 0.0,
            max_depth_m: 10.0,
        }
    }
}

impl BackProjectConfig {
    pub fn validate(&self) -> Result<()> {
        if !(self.min_depth_m >= 0.0 && self.max_depth_m > self.min_depth_m) {
            return Err(Error::config(
                "back_project.min_depth_m/max_depth_m",
                format!(
                    "must satisfy 0 <= min < max, got {} and {}",
                    self.min_depth_m, self.max_depth_m
                ),
            ));
        }
        Ok(())
    }
}

/// Depth frame to a dense cloud in the camera's optical frame (x right, y down, z forward).
/// Each point keeps its pixel index and, when the frame has colour, its colour.
pub fn back_project(frame: &RgbdFrame, config: &BackProjectConfig) -> PointCloud {
    let k = frame.intrinsics;
    let width = k.width as usize;
    let (inv_fx, inv_fy) = (1.0 / k.fx as f32, 1.0 / k.fy as f32);
    let (cx, cy) = (k.cx as f32, k.cy as f32);
    let rows: Vec<(Vec<[f32; 3]>, Vec<u32>)> = (0..k.height as usize)
        .into_par_iter()
        .map(|v| {
            let mut pts = Vec::with_capacity(width);
            let mut pix = Vec::with_capacity(width);
            let y_scale = (v as f32 - cy) * inv_fy;
            for u in 0..width {
                let i = v * width + u;
                let Some(z) = frame.depth.metres_at(i) else {
                    continue;
                };
                if z < config.min_depth_m || z > config.max_depth_m {
                    continue;
                }
                pts.push([(u as f32 - cx) * inv_fx * z, y_scale * z, z]);
                pix.push(i as u32);
            }
            (pts, pix)
        })
        .collect();
    let n = rows.iter().map(|r| r.0.len()).sum();
    let mut points = Vec::with_capacity(n);
    let mut pixels = Vec::with_capacity(n);
    for (p, i) in rows {
        points.extend(p);
        pixels.extend(i);
    }
    let colors = frame
        .rgb
        .as_ref()
        .map(|rgb| pixels.iter().map(|&i| rgb.pixels[i as usize]).collect());
    PointCloud {
        points,
        colors,
        pixels: Some(pixels),
        image_size: Some(k.size()),
        fields: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn back_projection_inverts_projection() {
        let k = CameraIntrinsics::XTION;
        let mut depth = vec![0u16; k.size().pixel_count()];
        let (u, v) = (100usize, 400usize);
        depth[v * 640 + u] = 1234;
        let frame =
            RgbdFrame::new(k, DepthImage::Millimetres(depth), None, 0.0).expect("valid frame");
        let cloud = back_project(&frame, &BackProjectConfig::default());
        assert_eq!(cloud.len(), 1);
        assert_eq!(cloud.pixels.as_deref(), Some(&[(v * 640 + u) as u32][..]));
        let p = cloud.points[0].map(f64::from);
        let px = k.project(p).expect("in front");
        assert!((px[0] - u as f64).abs() < 1e-3 && (px[1] - v as f64).abs() < 1e-3);
        assert!((p[2] - 1.234).abs() < 1e-6);
    }
}
