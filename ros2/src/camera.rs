//! An RGB-D frame as an RGB-D camera's ROS 2 driver publishes it: the colour image, the
//! registered depth image, their camera infos, and the organised registered cloud.

use crate::msg::{CameraInfo, Header, Image, PointCloud2, PointField, Time};
use serde::{Deserialize, Serialize};
use twinpick_frame::{CameraIntrinsics, DepthImage, RgbdFrame};

/// How depth images are encoded: as the Xtion's driver gives them, or in metres.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DepthEncoding {
    /// `16UC1`, millimetres, 0 where there is no reading.
    #[default]
    Millimetres,
    /// `32FC1`, metres, NaN where there is no reading (REP 118).
    Metres,
}

/// The camera's optical frames, as RGB-D drivers name them under the camera's name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CameraFrames {
    pub color: String,
    pub depth: String,
}

impl CameraFrames {
    pub fn named(camera: &str) -> CameraFrames {
        CameraFrames {
            color: format!("{camera}_color_optical_frame"),
            depth: format!("{camera}_depth_optical_frame"),
        }
    }
}

/// One frame's messages.
#[derive(Debug, Clone)]
pub struct CameraMessages {
    pub color: Option<Image>,
    pub color_info: CameraInfo,
    pub depth: Image,
    pub depth_info: CameraInfo,
    pub cloud: PointCloud2,
}

/// The messages of `frame`, stamped with its capture time. Depth is registered to colour,
/// so both images share the colour camera's pinhole; the depth's frame id is its own, as
/// drivers give it, at the same pose.
pub fn camera_messages(
    frame: &RgbdFrame,
    frames: &CameraFrames,
    depth_encoding: DepthEncoding,
) -> CameraMessages {
    let stamp = Time::from_secs(frame.timestamp_secs);
    let k = &frame.intrinsics;
    let color = frame.rgb.as_ref().map(|rgb| Image {
        header: Header::new(stamp, &frames.color),
        height: rgb.height,
        width: rgb.width,
        encoding: "rgb8".into(),
        is_bigendian: 0,
        step: rgb.width * 3,
        data: rgb.pixels.iter().flatten().copied().collect(),
    });
    CameraMessages {
        color,
        color_info: camera_info(k, Header::new(stamp, &frames.color)),
        depth: depth_image(
            k,
            &frame.depth,
            depth_encoding,
            Header::new(stamp, &frames.depth),
        ),
        depth_info: camera_info(k, Header::new(stamp, &frames.depth)),
        cloud: registered_cloud(frame, Header::new(stamp, &frames.color)),
    }
}

/// A pinhole without distortion: the twin's images are ideal, and a real Xtion's driver
/// reports its factory intrinsics the same way.
pub fn camera_info(k: &CameraIntrinsics, header: Header) -> CameraInfo {
    CameraInfo {
        header,
        height: k.height,
        width: k.width,
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k: [k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [
            k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0,
        ],
        binning_x: 0,
        binning_y: 0,
        roi: Default::default(),
    }
}

fn depth_image(
    k: &CameraIntrinsics,
    depth: &DepthImage,
    encoding: DepthEncoding,
    header: Header,
) -> Image {
    let (name, bytes_per_pixel, data): (&str, u32, Vec<u8>) = match encoding {
        DepthEncoding::Millimetres => (
            "16UC1",
            2,
            match depth {
                DepthImage::Millimetres(mm) => mm.iter().flat_map(|d| d.to_le_bytes()).collect(),
                DepthImage::Metres(m) => m
                    .iter()
                    .flat_map(|&z| {
                        let mm = if z.is_finite() && z > 0.0 {
                            (z * 1000.0).round().min(f32::from(u16::MAX)) as u16
                        } else {
                            0
                        };
                        mm.to_le_bytes()
                    })
                    .collect(),
            },
        ),
        DepthEncoding::Metres => (
            "32FC1",
            4,
            (0..depth.len())
                .flat_map(|i| depth.metres_at(i).unwrap_or(f32::NAN).to_le_bytes())
                .collect(),
        ),
    };
    Image {
        header,
        height: k.height,
        width: k.width,
        encoding: name.into(),
        is_bigendian: 0,
        step: k.width * bytes_per_pixel,
        data,
    }
}

/// Bytes per point of the cloud: x, y, z and rgb, each a float32, rgb packed as PCL packs it
/// (0x00RRGGBB in the float's bits).
pub const CLOUD_POINT_STEP: u32 = 16;

/// The organised cloud in the colour camera's optical frame, NaN where depth has no reading.
pub fn registered_cloud(frame: &RgbdFrame, header: Header) -> PointCloud2 {
    let k = &frame.intrinsics;
    let (width, height) = (k.width, k.height);
    let mut data = Vec::with_capacity((width * height * CLOUD_POINT_STEP) as usize);
    let mut dense = true;
    for i in 0..frame.depth.len() {
        let (u, v) = ((i as u32 % width) as f64, (i as u32 / width) as f64);
        let xyz = match frame.depth.metres_at(i) {
            Some(z) => k.back_project(u, v, f64::from(z)).map(|c| c as f32),
            None => {
                dense = false;
                [f32::NAN; 3]
            }
        };
        let [r, g, b] = frame
            .rgb
            .as_ref()
            .and_then(|rgb| rgb.pixels.get(i).copied())
            .unwrap_or([255, 255, 255]);
        let packed = f32::from_bits(u32::from_be_bytes([0, r, g, b]));
        for value in [xyz[0], xyz[1], xyz[2], packed] {
            data.extend(value.to_le_bytes());
        }
    }
    let field = |name: &str, offset: u32| PointField {
        name: name.into(),
        offset,
        datatype: PointField::FLOAT32,
        count: 1,
    };
    PointCloud2 {
        header,
        height,
        width,
        fields: vec![
            field("x", 0),
            field("y", 4),
            field("z", 8),
            field("rgb", 12),
        ],
        is_bigendian: false,
        point_step: CLOUD_POINT_STEP,
        row_step: width * CLOUD_POINT_STEP,
        data,
        is_dense: dense,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use twinpick_frame::RgbImage;

    fn frame() -> RgbdFrame {
        let k = CameraIntrinsics {
            width: 4,
            height: 2,
            fx: 500.0,
            fy: 500.0,
            cx: 1.5,
            cy: 0.5,
        };
        let mut depth = vec![1000u16; 8];
        depth[3] = 0;
        let rgb = RgbImage {
            width: 4,
            height: 2,
            pixels: (0..8).map(|i| [i as u8, 10, 200]).collect(),
        };
        RgbdFrame::new(k, DepthImage::Millimetres(depth), Some(rgb), 2.5).expect("a frame")
    }

    #[test]
    fn images_are_as_the_drivers_give_them() {
        let m = camera_messages(
            &frame(),
            &CameraFrames::named("camera"),
            DepthEncoding::Millimetres,
        );
        let color = m.color.expect("colour");
        assert_eq!(
            (color.encoding.as_str(), color.step, color.data.len()),
            ("rgb8", 12, 24)
        );
        assert_eq!(&color.data[3..6], &[1, 10, 200]);
        assert_eq!(color.header.frame_id, "camera_color_optical_frame");
        assert_eq!(
            color.header.stamp,
            Time {
                sec: 2,
                nanosec: 500_000_000
            }
        );
        assert_eq!((m.depth.encoding.as_str(), m.depth.step), ("16UC1", 8));
        assert_eq!(&m.depth.data[0..2], &1000u16.to_le_bytes());
        assert_eq!(
            m.color_info.k,
            [500.0, 0.0, 1.5, 0.0, 500.0, 0.5, 0.0, 0.0, 1.0]
        );
        let metres = camera_messages(
            &frame(),
            &CameraFrames::named("camera"),
            DepthEncoding::Metres,
        );
        assert_eq!(metres.depth.encoding, "32FC1");
        assert_eq!(&metres.depth.data[0..4], &1.0f32.to_le_bytes());
        assert!(
            f32::from_le_bytes(metres.depth.data[12..16].try_into().expect("4 bytes")).is_nan()
        );
    }

    #[test]
    fn the_cloud_is_organised_with_holes_as_nan() {
        let cloud = registered_cloud(&frame(), Header::default());
        assert_eq!((cloud.width, cloud.height, cloud.row_step), (4, 2, 64));
        assert_eq!(cloud.data.len(), 8 * 16);
        assert!(!cloud.is_dense);
        let float = |p: usize, f: usize| {
            let at = p * 16 + f * 4;
            f32::from_le_bytes(cloud.data[at..at + 4].try_into().expect("4 bytes"))
        };
        // Pixel 0 is at u = 0, v = 0: 1.5 and 0.5 pixels left of and above the centre, at 1 m.
        assert!((float(0, 0) + 0.003).abs() < 1e-6 && (float(0, 1) + 0.001).abs() < 1e-6);
        assert_eq!(float(0, 2), 1.0);
        assert!(float(3, 2).is_nan());
        assert_eq!(float(1, 3).to_bits(), 0x0001_0AC8);
    }
}
