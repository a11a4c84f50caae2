//! Region of interest: an oriented box given by its pose in the camera frame, because the belt
//! is rarely aligned with the camera's axes.

use crate::cloud::PointCloud;
use crate::error::{Error, Result};
use crate::geometry::rotation_from_rpy_deg;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The box, in the camera frame. No ROI is the default of the pipeline (every point is kept).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoiConfig {
    /// Box centre in the camera frame, metres.
    pub center_m: [f64; 3],
    /// Box orientation in the camera frame as roll, pitch, yaw in degrees (default: `[0, 0, 0]`).
    #[serde(default)]
    pub rpy_deg: [f64; 3],
    /// Edge lengths along the box's own x, y, z axes, metres.
    pub size_m: [f64; 3],
}

impl RoiConfig {
    /// The axis-aligned box between two corners in the camera frame.
    pub fn from_corners(min_m: [f64; 3], max_m: [f64; 3]) -> Self {
        RoiConfig {
            center_m: [0, 1, 2].map(|k| 0.5 * (min_m[k] + max_m[k])),
            rpy_deg: [0.0; 3],
            size_m: [0, 1, 2].map(|k| max_m[k] - min_m[k]),
        }
    }

    pub fn validate(&self) -> Result<()> {
        if self.size_m.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(Error::config(
                "roi.size_m",
                format!(
                    "must be three positive lengths in metres, got {:?}",
                    self.size_m
                ),
            ));
        }
        if self
            .center_m
            .iter()
            .chain(&self.rpy_deg)
            .any(|v| !v.is_finite())
        {
            return Err(Error::config("roi.center_m/rpy_deg", "must be finite"));
        }
        Ok(())
    }
}

/// Indices of the points inside the box, in input order.
pub fn inside_indices(cloud: &PointCloud, roi: &RoiConfig) -> Vec<u32> {
    let box_from_camera = rotation_from_rpy_deg(roi.rpy_deg).inverse();
    let m = box_from_camera.matrix().map(|v| v as f32);
    let c = roi.center_m.map(|v| v as f32);
    let half = roi.size_m.map(|v| 0.5 * v as f32);
    const CHUNK: usize = 16384;
    if roi.rpy_deg == [0.0; 3] {
        // Aligned with the camera: a bounds test, no rotation per point.
        let lo = [0, 1, 2].map(|k| c[k] - half[k]);
        let hi = [0, 1, 2].map(|k| c[k] + half[k]);
        let inside = |p: &[f32; 3]| (0..3).all(|r| p[r] >= lo[r] && p[r] <= hi[r]);
        if rayon::current_num_threads() == 1 {
            return (0..cloud.len() as u32)
                .filter(|&i| inside(&cloud.points[i as usize]))
                .collect();
        }
        return cloud
            .points
            .par_chunks(CHUNK)
            .enumerate()
            .flat_map_iter(|(chunk, pts)| {
                pts.iter()
                    .enumerate()
                    .filter_map(move |(k, p)| inside(p).then_some((chunk * CHUNK + k) as u32))
            })
            .collect();
    }
    cloud
        .points
        .par_chunks(CHUNK)
        .enumerate()
        .flat_map_iter(|(chunk, pts)| {
            pts.iter().enumerate().filter_map(move |(k, p)| {
                let d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
                let inside = (0..3).all(|r| {
                    let q = m[(r, 0)] * d[0] + m[(r, 1)] * d[1] + m[(r, 2)] * d[2];
                    q.abs() <= half[r]
                });
                inside.then_some((chunk * CHUNK + k) as u32)
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotated_box_keeps_points_in_its_own_frame() {
        let cloud =
            PointCloud::from_points(vec![[0.0, 0.0, 1.0], [0.25, 0.0, 1.0], [0.0, 0.25, 1.0]]);
        // A thin box 0.6 long in its x, turned 90 degrees about the camera's z: long along camera y.
        let roi = RoiConfig {
            center_m: [0.0, 0.0, 1.0],
            rpy_deg: [0.0, 0.0, 90.0],
            size_m: [0.6, 0.1, 0.1],
        };
        assert_eq!(inside_indices(&cloud, &roi), vec![0, 2]);
        let aabb = RoiConfig::from_corners([-0.3, -0.05, 0.95], [0.3, 0.05, 1.05]);
        assert_eq!(inside_indices(&cloud, &aabb), vec![0, 1]);
    }

    #[test]
    fn degenerate_box_is_rejected() {
        let roi = RoiConfig {
            center_m: [0.0; 3],
            rpy_deg: [0.0; 3],
            size_m: [1.0, 0.0, 1.0],
        };
        assert!(
            roi.validate()
                .unwrap_err()
                .to_string()
                .contains("roi.size_m")
        );
    }
}
