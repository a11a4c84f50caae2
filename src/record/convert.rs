//! Poses, points and colours as rerun takes them (single precision).

use super::rerun;
use nalgebra::{Isometry3, Point3};

/// A pose as a parent-from-child transform.
pub fn transform(pose: &Isometry3<f64>) -> rerun::Transform3D {
    let t = pose.translation.vector;
    let q = pose.rotation.coords;
    rerun::Transform3D::from_translation_rotation(
        [t.x as f32, t.y as f32, t.z as f32],
        rerun::Quaternion::from_xyzw([q.x as f32, q.y as f32, q.z as f32, q.w as f32]),
    )
}

pub fn points(path: &[Point3<f64>]) -> Vec<[f32; 3]> {
    path.iter()
        .map(|p| [p.x as f32, p.y as f32, p.z as f32])
        .collect()
}

/// RGB in [0, 1] as the viewer's 8-bit colour.
pub fn colour(rgb: [f32; 3]) -> rerun::Color {
    let [r, g, b] = bytes(rgb);
    rerun::Color::from_rgb(r, g, b)
}

pub fn bytes(rgb: [f32; 3]) -> [u8; 3] {
    rgb.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// A colour per cluster, the same cluster index always the same colour.
pub fn cluster_colour(k: usize) -> rerun::Color {
    const PALETTE: [[u8; 3]; 8] = [
        [230, 25, 75],
        [60, 180, 75],
        [255, 225, 25],
        [0, 130, 200],
        [245, 130, 48],
        [145, 30, 180],
        [70, 240, 240],
        [240, 50, 230],
    ];
    let [r, g, b] = PALETTE[k % PALETTE.len()];
    rerun::Color::from_rgb(r, g, b)
}
