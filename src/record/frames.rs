//! A camera frame and what the cell saw in it: the colour and depth images under the camera's
//! pinhole, the cloud after each stage (camera frame), and each detection's box with its class
//! and confidence (base frame).

use super::convert::{cluster_colour, colour, transform};
use super::rerun::{self, RecordingStream};
use super::{Clock, log};
use crate::cell::sight::Sight;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use twinpick_perception::{DepthImage, RgbdFrame};

/// Where the cell believes the camera is: its images and clouds hang from here.
pub fn log_camera_pose(stream: &RecordingStream, c: &mut Clock, base_from_camera: &Isometry3<f64>) {
    log(
        stream,
        c,
        "world/camera",
        &transform(base_from_camera),
        false,
    );
}

fn pinhole(frame: &RgbdFrame) -> rerun::Pinhole {
    let k = &frame.intrinsics;
    rerun::Pinhole::from_focal_length_and_resolution(
        [k.fx as f32, k.fy as f32],
        [k.width as f32, k.height as f32],
    )
    .with_principal_point([k.cx as f32, k.cy as f32])
}

/// Depth as millimetres, 0 where there is no reading: what the sensor gives.
fn depth_mm(depth: &DepthImage) -> Vec<u8> {
    match depth {
        DepthImage::Millimetres(d) => d.iter().flat_map(|v| v.to_le_bytes()).collect(),
        DepthImage::Metres(d) => d
            .iter()
            .flat_map(|&z| {
                let mm = if z.is_finite() && z > 0.0 {
                    (z * 1000.0).round().clamp(0.0, f32::from(u16::MAX)) as u16
                } else {
                    0
                };
                mm.to_le_bytes()
            })
            .collect(),
    }
}

pub fn log_frame(
    stream: &RecordingStream,
    c: &mut Clock,
    frame: &RgbdFrame,
    sight: &Sight,
    base_from_camera: &Isometry3<f64>,
    full: bool,
) {
    log_camera_pose(stream, c, base_from_camera);
    if c.frames == 1 {
        // The intrinsics hold for the whole run, and images in a 3D view need their pinhole at
        // every time, before the first frame too. The true camera gets its frustum beside.
        log(stream, c, "world/camera/image", &pinhole(frame), true);
        log(stream, c, "world/camera_true/image", &pinhole(frame), true);
    }
    let size = [frame.intrinsics.width, frame.intrinsics.height];
    if full {
        if let Some(rgb) = &frame.rgb {
            let bytes: Vec<u8> = rgb.pixels.iter().flatten().copied().collect();
            log(
                stream,
                c,
                "world/camera/image/colour",
                &rerun::Image::from_rgb24(bytes, [rgb.width, rgb.height]),
                false,
            );
        }
        log(
            stream,
            c,
            "world/camera/image/depth",
            &rerun::DepthImage::from_gray16(depth_mm(&frame.depth), size).with_meter(1000.0),
            false,
        );
        if let Some(stages) = &sight.stages {
            for (name, cloud, rgb) in [
                ("roi", &stages.roi, [0.6, 0.6, 0.6]),
                ("voxels", &stages.voxels, [0.3, 0.5, 0.9]),
                ("plane_inliers", &stages.plane_inliers, [0.2, 0.2, 0.25]),
            ] {
                log(
                    stream,
                    c,
                    &format!("world/camera/cloud/{name}"),
                    &rerun::Points3D::new(cloud.iter().copied())
                        .with_radii([0.0015])
                        .with_colors([colour(rgb)]),
                    false,
                );
            }
        }
        let (positions, colours): (Vec<[f32; 3]>, Vec<rerun::Color>) = sight
            .perception
            .object_points
            .iter()
            .enumerate()
            .flat_map(|(k, pts)| pts.iter().map(move |p| (*p, cluster_colour(k))))
            .unzip();
        log(
            stream,
            c,
            "world/camera/cloud/clusters",
            &rerun::Points3D::new(positions)
                .with_colors(colours)
                .with_radii([0.003]),
            false,
        );
    }
    // Every detection, whole frame or not: they are small, and the decisions ride on them.
    let mut centres = Vec::new();
    let mut half_sizes = Vec::new();
    let mut rotations = Vec::new();
    let mut labels = Vec::new();
    for s in &sight.sightings {
        let half_height = s.height_m / 2.0;
        centres.push([
            s.centre_m.x as f32,
            s.centre_m.y as f32,
            (s.centre_m.z + half_height) as f32,
        ]);
        half_sizes.push([
            s.half_long_m as f32,
            s.half_across_m as f32,
            half_height as f32,
        ]);
        let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), s.long_yaw_rad).coords;
        rotations.push(rerun::Quaternion::from_xyzw([
            q.x as f32, q.y as f32, q.z as f32, q.w as f32,
        ]));
        labels.push(format!(
            "{} {:.2}{}",
            s.class.as_deref().unwrap_or("?"),
            s.confidence,
            if s.at_image_edge {
                " (at the edge)"
            } else {
                ""
            }
        ));
    }
    log(
        stream,
        c,
        "world/detections",
        &rerun::Boxes3D::from_centers_and_half_sizes(centres, half_sizes)
            .with_quaternions(rotations)
            .with_labels(labels)
            .with_colors([colour([1.0, 0.55, 0.0])]),
        false,
    );
}
