//! What a camera gives and what takes frames from it: an RGB-D frame (depth in millimetres
//! or metres, registered colour, the pinhole intrinsics they share, a timestamp) and the
//! `Camera` trait the synthetic Xtion, the twin's served camera, recorded frames and a real
//! device implement. Perception reads these frames; the twin writes them; neither needs the
//! other for it.

#![forbid(unsafe_code)]

use serde::{Deserialize, Serialize};

/// A frame or intrinsics that do not hold together. The words are perception's: it re-exports
/// these types and passes this error on as its own.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FrameError {
    /// An intrinsics value outside what a camera can have.
    #[error("invalid config: `{field}` {reason}")]
    Config { field: String, reason: String },
    /// Images and intrinsics that disagree in size.
    #[error("{what}: {reason}")]
    Mismatch { what: &'static str, reason: String },
}

type Result<T> = std::result::Result<T, FrameError>;

/// Width and height of an image, pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ImageSize {
    pub width: u32,
    pub height: u32,
}

impl ImageSize {
    pub fn pixel_count(self) -> usize {
        self.width as usize * self.height as usize
    }
}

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
        let config = |field: &str, reason: String| FrameError::Config {
            field: field.into(),
            reason,
        };
        for (name, v) in [("fx", self.fx), ("fy", self.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(config(
                    name,
                    format!("must be a positive focal length in pixels, got {v}"),
                ));
            }
        }
        for (name, v) in [("cx", self.cx), ("cy", self.cy)] {
            if !v.is_finite() {
                return Err(config(name, format!("must be finite, got {v}")));
            }
        }
        if self.width == 0 || self.height == 0 {
            return Err(config(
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
            return Err(FrameError::Mismatch {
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
            return Err(FrameError::Mismatch {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_and_back_projection_agree() {
        let k = CameraIntrinsics::XTION;
        let p = k.back_project(100.0, 400.0, 1.234);
        let px = k.project(p).expect("in front");
        assert!((px[0] - 100.0).abs() < 1e-9 && (px[1] - 400.0).abs() < 1e-9);
        assert!(k.project([0.0, 0.0, -1.0]).is_none());
    }

    #[test]
    fn mismatched_sizes_are_rejected() {
        let k = CameraIntrinsics::XTION;
        let err = RgbdFrame::new(k, DepthImage::Millimetres(vec![0; 10]), None, 0.0).unwrap_err();
        assert!(err.to_string().contains("307200"), "{err}");
    }

    #[test]
    fn impossible_intrinsics_name_the_field() {
        let k = CameraIntrinsics {
            fy: 0.0,
            ..CameraIntrinsics::XTION
        };
        let err = k.validate().unwrap_err().to_string();
        assert!(err.starts_with("invalid config: `fy`"), "{err}");
    }
}
