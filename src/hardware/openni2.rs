//! An OpenNI2 sensor as the cell's camera: the binding (`twinpick-openni2`) gives registered depth
//! and colour at 640x480; the intrinsics come from the depth stream's fields of view, as
//! OpenNI2 reports them for the device.

use twinpick_openni2::Device;
use twinpick_perception::{Camera, CameraError, CameraIntrinsics, DepthImage, RgbImage, RgbdFrame};

#[derive(Debug)]
pub struct OpenNi2Camera {
    device: Device,
    pub intrinsics: CameraIntrinsics,
}

impl OpenNi2Camera {
    pub fn open() -> Result<OpenNi2Camera, CameraError> {
        let device = Device::open_first().map_err(|e| CameraError::Device(e.to_string()))?;
        let (w, h) = (f64::from(device.width), f64::from(device.height));
        let focal = |half_extent: f64, fov: f32| half_extent / (f64::from(fov) / 2.0).tan();
        let intrinsics = CameraIntrinsics {
            fx: focal(w / 2.0, device.horizontal_fov_rad),
            fy: focal(h / 2.0, device.vertical_fov_rad),
            cx: (w - 1.0) / 2.0,
            cy: (h - 1.0) / 2.0,
            width: device.width,
            height: device.height,
        };
        intrinsics.validate().map_err(|e| {
            CameraError::Device(format!("OpenNI2 reported fields of view that give {e}"))
        })?;
        Ok(OpenNi2Camera { device, intrinsics })
    }
}

impl Camera for OpenNi2Camera {
    fn capture(&mut self) -> Result<RgbdFrame, CameraError> {
        let f = self
            .device
            .frames()
            .map_err(|e| CameraError::Device(e.to_string()))?;
        let k = CameraIntrinsics {
            width: f.width,
            height: f.height,
            ..self.intrinsics
        };
        let rgb = RgbImage {
            width: f.width,
            height: f.height,
            pixels: f.rgb.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        };
        RgbdFrame::new(
            k,
            DepthImage::Millimetres(f.depth_mm),
            Some(rgb),
            f.timestamp_us as f64 * 1e-6,
        )
        .map_err(|e| CameraError::Device(format!("OpenNI2 frame: {e}")))
    }
}
