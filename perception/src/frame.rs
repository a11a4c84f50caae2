//! RGB-D frames, the camera model, the `Camera` trait and back-projection to a cloud.

use crate::cloud::{ImageSize, PointCloud};
use crate::error::{Error, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Pinhole intrinsics of the depth camera (colour is registered to depth).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraIntrinsics {
    /// Focal length along x in pixels (default: `570.3422`, the Asus Xtion Pro).
    pub fx: f64,
    /// Focal length along y in pixels (default: `570.3422`).
    pub fy: f64,
    /// Principal point x in pixels (default: `319.5`).
    pub cx: f64,
    /// Principal point y in pixels (default: `239.5`).
    pub cy: f64,
    /// Image width in pixels (default: `640`).
    pub width: u32,
    /// Image height in pixels (default: `480`).
    pub height: u32,
}

impl Default for CameraIntrinsics {
    fn default() -> Self {
        CameraIntrinsics::XTION
    }
}

impl CameraIntrinsics {
    pub const XTION: CameraIntrinsics = CameraIntrinsics {
        fx: 570.3422,
        fy: 570.3422,
        cx: 319.5,
        cy: 239.5,
        width: 640,
        height: 480,
    };

    pub fn size(&self) -> ImageSize {
        ImageSize {
            width: self.width,
            height: self.height,
        }
    }

    pub fn validate(&self) -> Result<()> {
        for (name, v) in [("fx", self.fx), ("fy", self.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::config(
                    name,
                    format!("must be a positive focal length in pixels, got {v}"),
                ));
            }
        }
        for (name, v) in [("cx", self.cx), ("cy", self.cy)] {
            if !v.is_finite() {
                return Err(Error::config(name, format!("must be finite, got {v}")));
            }
        }
        if self.width == 0 || self.height == 0 {
            return Err(Error::config(
                "width/height",
                format!("must be positive, got {}x{}", self.width, self.height),
            ));
        }
        Ok(())
    }

    /// Pixel (u, v) of a point in the camera's optical frame; `None` behind the camera.
    pub fn project(&self, p_in_camera: [f64; 3]) -> Option<[f64; 2]> {
        let [x, y, z] = p_in_camera;
        (z > 0.0).then(|| [self.fx * x / z + self.cx, self.fy * y / z + self.cy])
    }

    /// The point at depth `z_m` seen through pixel (u, v).
    pub fn back_project(&self, u: f64, v: f64, z_m: f64) -> [f64; 3] {
        [
            (u - self.cx) * z_m / self.fx,
            (v - self.cy) * z_m / self.fy,
            z_m,
        ]
    }
}

/// Depth as the sensor delivers it: millimetres in u16 (0 = no reading) or metres in f32
/// (0 or non-finite = no reading).
#[derive(Debug, Clone, PartialEq)]
pub enum DepthImage {
    Millimetres(Vec<u16>),
    Metres(Vec<f32>),
}

impl DepthImage {
    pub fn len(&self) -> usize {
        match self {
            DepthImage::Millimetres(d) => d.len(),
            DepthImage::Metres(d) => d.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Depth of pixel `i` in metres; `None` where there is no reading.
    pub fn metres_at(&self, i: usize) -> Option<f32> {
        match self {
            DepthImage::Millimetres(d) => (d[i] != 0).then(|| f32::from(d[i]) * 0.001),
            DepthImage::Metres(d) => {
                let z = d[i];
                (z.is_finite() && z > 0.0).then_some(z)
            }
        }
    }
}

/// 8-bit RGB image, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[u8; 3]>,
}

/// One capture: colour registered to depth, with the intrinsics they share.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbdFrame {
    pub intrinsics: CameraIntrinsics,
    pub depth: DepthImage,
    /// Registered colour, when the sensor gives one.
    pub rgb: Option<RgbImage>,
    /// Capture time in seconds on the source's clock (sim time in the twin).
    pub timestamp_secs: f64,
}

impl RgbdFrame {
    /// Checks that images and intrinsics agree in size.
    pub fn new(
        intrinsics: CameraIntrinsics,
        depth: DepthImage,
        rgb: Option<RgbImage>,
        timestamp_secs: f64,
    ) -> Result<Self> {
        intrinsics.validate()?;
        let expected = intrinsics.size().pixel_count();
        if depth.len() != expected {
            return Err(Error::Mismatch {
                what: "depth image",
                reason: format!(
                    "has {} pixels, intrinsics say {}x{} = {expected}",
                    depth.len(),
                    intrinsics.width,
                    intrinsics.height
                ),
            });
        }
        if let Some(rgb) = &rgb
            && (rgb.width != intrinsics.width
                || rgb.height != intrinsics.height
                || rgb.pixels.len() != expected)
        {
            return Err(Error::Mismatch {
                what: "colour image",
                reason: format!(
                    "is {}x{}, depth is {}x{}",
                    rgb.width, rgb.height, intrinsics.width, intrinsics.height
                ),
            });
        }
        Ok(RgbdFrame {
            intrinsics,
            depth,
            rgb,
            timestamp_secs,
        })
    }
}

/// What the cell reads frames from: the synthetic Xtion in the twin, a real device in the cell.
pub trait Camera: Send {
    fn capture(&mut self) -> std::result::Result<RgbdFrame, CameraError>;
}

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CameraError {
    #[error("camera disconnected: {0}")]
    Disconnected(String),
    #[error("no frame within {timeout_secs} s")]
    Timeout { timeout_secs: f64 },
    #[error("camera failed: {0}")]
    Device(String),
}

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

    #[test]
    fn mismatched_sizes_are_rejected() {
        let k = CameraIntrinsics::XTION;
        let err = RgbdFrame::new(k, DepthImage::Millimetres(vec![0; 10]), None, 0.0).unwrap_err();
        assert!(err.to_string().contains("307200"), "{err}");
    }
}
