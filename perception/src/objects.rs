//! What each cluster becomes: centroid (the paper's position), axis-aligned and oriented
//! extents, point count, and the image region of the pixels behind its points.

use crate::cloud::{ImageSize, mean_of};
use crate::geometry::{mean_and_covariance, principal_axes};
use serde::{Deserialize, Serialize};

/// A box along the cluster's principal axes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OrientedBox {
    pub center_m: [f64; 3],
    /// Unit axes, major first, as a right-handed frame.
    pub axes: [[f64; 3]; 3],
    /// Edge lengths along `axes`.
    pub extent_m: [f64; 3],
}

/// Pixels of the source image covered by a cluster.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageRegion {
    /// Bounding box: first column and row, and size in pixels.
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
    /// Row-major `width * height` mask of the member pixels inside the box.
    #[serde(skip)]
    pub mask: Vec<bool>,
    /// Number of member pixels.
    pub pixels: usize,
}

impl ImageRegion {
    /// The bounding box, as the classifier crop takes it.
    pub fn pixel_box(&self) -> crate::crop::PixelBox {
        crate::crop::PixelBox {
            x: self.x,
            y: self.y,
            width: self.width,
            height: self.height,
        }
    }

    /// The region of the given row-major pixel indices in an image of `size`; `None` if empty.
    pub fn from_pixels(pixels: impl Iterator<Item = u32> + Clone, size: ImageSize) -> Option<Self> {
        let w = size.width;
        let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0u32, 0u32);
        let mut any = false;
        for p in pixels.clone() {
            let (x, y) = (p % w, p / w);
            x0 = x0.min(x);
            y0 = y0.min(y);
            x1 = x1.max(x);
            y1 = y1.max(y);
            any = true;
        }
        if !any {
            return None;
        }
        let (width, height) = (x1 - x0 + 1, y1 - y0 + 1);
        let mut mask = vec![false; width as usize * height as usize];
        let mut count = 0;
        for p in pixels {
            let (x, y) = (p % w - x0, p / w - y0);
            let slot = &mut mask[(y * width + x) as usize];
            if !*slot {
                *slot = true;
                count += 1;
            }
        }
        Some(ImageRegion {
            x: x0,
            y: y0,
            width,
            height,
            mask,
            pixels: count,
        })
    }
}

/// Geometry of one cluster of points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClusterShape {
    /// Mean of the cluster's points: the paper's object position.
    pub centroid_m: [f64; 3],
    pub aabb_min_m: [f64; 3],
    pub aabb_max_m: [f64; 3],
    pub obb: OrientedBox,
    pub points: usize,
}

/// Describes a non-empty set of points.
pub fn describe(points: &[[f32; 3]]) -> Option<ClusterShape> {
    let centroid = mean_of(points.iter())?;
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(f64::from(p[k]));
            hi[k] = hi[k].max(f64::from(p[k]));
        }
    }
    let (mean, cov, _) = mean_and_covariance(points.iter().map(|p| p.map(f64::from)))?;
    let (_, axes) = principal_axes(&cov);
    // Major axis first; swapping first and last column and negating one keeps it right-handed.
    let cols = [
        axes.column(2).into_owned(),
        axes.column(1).into_owned(),
        -axes.column(0).into_owned(),
    ];
    let mut pmin = [f64::INFINITY; 3];
    let mut pmax = [f64::NEG_INFINITY; 3];
    for p in points {
        let d = nalgebra::Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])) - mean;
        for k in 0..3 {
            let s = cols[k].dot(&d);
            pmin[k] = pmin[k].min(s);
            pmax[k] = pmax[k].max(s);
        }
    }
    let mid = [0, 1, 2].map(|k| 0.5 * (pmin[k] + pmax[k]));
    let center = mean + cols[0] * mid[0] + cols[1] * mid[1] + cols[2] * mid[2];
    Some(ClusterShape {
        centroid_m: centroid,
        aabb_min_m: lo,
        aabb_max_m: hi,
        obb: OrientedBox {
            center_m: [center.x, center.y, center.z],
            axes: cols.map(|c| [c.x, c.y, c.z]),
            extent_m: [0, 1, 2].map(|k| pmax[k] - pmin[k]),
        },
        points: points.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_extents_and_region() {
        let mut pts = Vec::new();
        for i in 0..=20 {
            for j in 0..=4 {
                pts.push([0.01 * i as f32, 0.01 * j as f32, 1.0]);
            }
        }
        let shape = describe(&pts).expect("non-empty");
        assert!(
            (shape.centroid_m[0] - 0.1).abs() < 1e-6 && (shape.centroid_m[1] - 0.02).abs() < 1e-6
        );
        assert!((shape.aabb_max_m[0] - 0.2).abs() < 1e-6);
        assert!(
            (shape.obb.extent_m[0] - 0.2).abs() < 1e-5,
            "{:?}",
            shape.obb
        );
        assert!((shape.obb.extent_m[1] - 0.04).abs() < 1e-5);
        assert!(shape.obb.axes[0][0].abs() > 0.9999);

        let size = ImageSize {
            width: 10,
            height: 10,
        };
        let region =
            ImageRegion::from_pixels([12u32, 13, 34, 34].into_iter(), size).expect("non-empty");
        assert_eq!(
            (
                region.x,
                region.y,
                region.width,
                region.height,
                region.pixels
            ),
            (2, 1, 3, 3, 3)
        );
        assert_eq!(
            region.mask,
            vec![true, true, false, false, false, false, false, false, true]
        );
    }
}
