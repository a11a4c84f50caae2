//! Surface normals and curvature from the principal axes of each point's neighbourhood,
//! turned toward the viewpoint (the camera at the origin).

use crate::geometry::{mean_and_covariance, principal_axes, smallest_axis};
use crate::search::NeighbourIndex;
use rayon::prelude::*;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceNormal {
    pub normal: [f32; 3],
    /// λ0 / (λ0 + λ1 + λ2): 0 on a plane, 1/3 for isotropic scatter.
    pub curvature: f32,
}

/// One normal per point of the index, from the neighbours within `radius_m`. Points with fewer
/// than three neighbours get the view direction and curvature 1 (the least trusted value).
pub fn estimate_normals(
    index: &NeighbourIndex<'_>,
    radius_m: f32,
    viewpoint: [f32; 3],
) -> Vec<SurfaceNormal> {
    // A growth exponent of 0 keeps the radius fixed at every distance.
    estimate_normals_by_distance(index, radius_m, 1.0, 0.0, viewpoint)
}

/// As [`estimate_normals`], with the radius growing with each point's distance from the
/// viewpoint: `radius_m` up to `reference_m`, times `(distance / reference_m)^exponent`
/// beyond. The sensor's depth steps grow with the square of the depth, so a fixed radius that
/// spans several steps near the camera spans too few far from it.
pub fn estimate_normals_by_distance(
    index: &NeighbourIndex<'_>,
    radius_m: f32,
    reference_m: f32,
    exponent: f32,
    viewpoint: [f32; 3],
) -> Vec<SurfaceNormal> {
    index
        .points()
        .par_iter()
        .map_init(Vec::new, |scratch, p| {
            let d = ((p[0] - viewpoint[0]).powi(2)
                + (p[1] - viewpoint[1]).powi(2)
                + (p[2] - viewpoint[2]).powi(2))
            .sqrt();
            let r = radius_m * (d / reference_m).max(1.0).powf(exponent);
            normal_at(index, p, r, viewpoint, scratch)
        })
        .collect()
}

/// The normals of the index's points at `which` only, in that order: the same as
/// [`estimate_normals`] gives them, for a caller that needs a few.
pub fn estimate_normals_at(
    index: &NeighbourIndex<'_>,
    which: &[usize],
    radius_m: f32,
    viewpoint: [f32; 3],
) -> Vec<SurfaceNormal> {
    let points = index.points();
    let mut scratch = Vec::new();
    which
        .iter()
        .map(|&i| normal_at(index, &points[i], radius_m, viewpoint, &mut scratch))
        .collect()
}

fn normal_at(
    index: &NeighbourIndex<'_>,
    p: &[f32; 3],
    radius_m: f32,
    viewpoint: [f32; 3],
    scratch: &mut Vec<u32>,
) -> SurfaceNormal {
    let points = index.points();
    index.within(p, radius_m, scratch);
    let to_view = [
        viewpoint[0] - p[0],
        viewpoint[1] - p[1],
        viewpoint[2] - p[2],
    ];
    let fallback = || {
        let len = (to_view[0].powi(2) + to_view[1].powi(2) + to_view[2].powi(2))
            .sqrt()
            .max(1e-12);
        SurfaceNormal {
            normal: to_view.map(|v| v / len),
            curvature: 1.0,
        }
    };
    if scratch.len() < 3 {
        return fallback();
    }
    let Some((_, cov, _)) =
        mean_and_covariance(scratch.iter().map(|&i| points[i as usize].map(f64::from)))
    else {
        return fallback();
    };
    let (values, axis) = match smallest_axis(&cov) {
        Some(found) => found,
        None => {
            // Degenerate spreads (a line, repeated points): the iterative decomposition still
            // picks an axis.
            let (values, axes) = principal_axes(&cov);
            (values, axes.column(0).into_owned())
        }
    };
    let sum = values[0] + values[1] + values[2];
    if sum <= 0.0 {
        return fallback();
    }
    let mut n = [axis.x as f32, axis.y as f32, axis.z as f32];
    if n[0] * to_view[0] + n[1] * to_view[1] + n[2] * to_view[2] < 0.0 {
        n = n.map(|v| -v);
    }
    SurfaceNormal {
        normal: n,
        curvature: (values[0] / sum) as f32,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_at_a_few_points_are_those_of_the_whole() {
        let pts: Vec<[f32; 3]> = (0..400)
            .map(|i| {
                let (x, y) = (0.004 * (i % 20) as f32, 0.004 * (i / 20) as f32);
                [x, y, 1.0 + 0.3 * x * x + 0.1 * y]
            })
            .collect();
        let index = NeighbourIndex::new(&pts);
        let all = estimate_normals(&index, 0.012, [0.0; 3]);
        let which = [0, 7, 199, 399];
        let some = estimate_normals_at(&index, &which, 0.012, [0.0; 3]);
        for (k, &i) in which.iter().enumerate() {
            assert_eq!(some[k], all[i]);
        }
    }

    #[test]
    fn plane_normals_face_the_camera() {
        let pts: Vec<[f32; 3]> = (0..100)
            .map(|i| [0.005 * (i % 10) as f32, 0.005 * (i / 10) as f32, 1.0])
            .collect();
        let index = NeighbourIndex::new(&pts);
        let normals = estimate_normals(&index, 0.012, [0.0; 3]);
        for n in normals {
            assert!((n.normal[2] + 1.0).abs() < 1e-5, "{n:?}");
            assert!(n.curvature < 1e-6);
        }
    }
}
