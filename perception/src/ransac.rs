//! RANSAC plane segmentation (the belt or table top), with a least-squares refit on the
//! inliers and an optional expected normal so a wall or the side of a box is not taken for
//! the support surface.

use crate::cloud::PointCloud;
use crate::error::{Error, Result};
use crate::geometry::{Plane, mean_and_covariance, principal_axes};
use crate::plane_choice::{CandidateConfig, PlaneChoice};
use crate::rng::SplitMix64;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlaneConfig {
    /// Largest point-to-plane distance of an inlier, metres (default: `0.01`).
    pub distance_threshold_m: f64,
    /// Most hypotheses drawn (default: `1000`).
    pub max_iterations: usize,
    /// Stop once a better plane is this unlikely to exist, as PCL's RANSAC does
    /// (default: `0.99`; `1.0` always runs `max_iterations`).
    pub confidence: f64,
    /// Seed of the hypothesis sampler; the same seed gives the same plane (default: `0`).
    pub seed: u64,
    /// Refit the plane to its inliers by least squares and recount them (default: `true`).
    pub refine: bool,
    /// Only accept planes whose normal is within `max_normal_angle_deg` of this direction
    /// (either sign), in the cloud's frame (default: none, the largest plane wins).
    pub expected_normal: Option<[f64; 3]>,
    /// Angle tolerance for `expected_normal`, degrees (default: `15`).
    pub max_normal_angle_deg: f64,
    /// Which plane is the support: the one objects stand on (`"support"`, the default) or the
    /// one with the most inliers (`"largest"`, PCL's); see [`crate::plane_choice`].
    pub choice: PlaneChoice,
    /// The planes `"support"` chooses among.
    pub candidates: CandidateConfig,
}

impl Default for PlaneConfig {
    fn default() -> Self {
        PlaneConfig {
            distance_threshold_m: 0.01,
            max_iterations: 1000,
            confidence: 0.99,
            seed: 0,
            refine: true,
            expected_normal: None,
            max_normal_angle_deg: 15.0,
            choice: PlaneChoice::default(),
            candidates: CandidateConfig::default(),
        }
    }
}

impl PlaneConfig {
    pub fn validate(&self) -> Result<()> {
        if !(self.distance_threshold_m.is_finite() && self.distance_threshold_m > 0.0) {
            return Err(Error::config(
                "plane.distance_threshold_m",
                format!(
                    "must be a positive distance in metres, got {}",
                    self.distance_threshold_m
                ),
            ));
        }
        if self.max_iterations == 0 {
            return Err(Error::config("plane.max_iterations", "must be at least 1"));
        }
        if !(self.confidence > 0.0 && self.confidence <= 1.0) {
            return Err(Error::config(
                "plane.confidence",
                format!("must be in (0, 1], got {}", self.confidence),
            ));
        }
        if let Some(n) = self.expected_normal {
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            if !(len.is_finite() && len > 1e-9) {
                return Err(Error::config(
                    "plane.expected_normal",
                    "must be a non-zero direction",
                ));
            }
        }
        if !(0.0..=90.0).contains(&self.max_normal_angle_deg) {
            return Err(Error::config(
                "plane.max_normal_angle_deg",
                format!(
                    "must be between 0 and 90 degrees, got {}",
                    self.max_normal_angle_deg
                ),
            ));
        }
        self.candidates.validate()
    }
}

/// The plane found and the split of the cloud's points into inliers and the rest.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaneFit {
    /// Normal turned toward the camera origin, so objects on the plane have positive distance.
    pub plane: Plane,
    pub inliers: Vec<u32>,
    /// The points off the plane that go on to clustering.
    pub outliers: Vec<u32>,
    /// The points beneath a chosen support plane, set aside (the floor under a belt); always
    /// empty for the largest plane, as PCL keeps them.
    pub beneath: Vec<u32>,
    /// Hypotheses drawn before stopping.
    pub iterations: usize,
}

impl PlaneFit {
    /// The positions of the points off the plane (what clustering takes), in order.
    pub fn outlier_points(&self, cloud: &PointCloud) -> Vec<[f32; 3]> {
        self.outliers
            .iter()
            .map(|&i| cloud.points[i as usize])
            .collect()
    }
}

/// Hypotheses are scored in fixed-size batches: the batch, not the thread count, decides when
/// the adaptive stop can happen, so results do not depend on the machine.
const BATCH: usize = 16;

pub fn fit_plane(cloud: &PointCloud, config: &PlaneConfig) -> Result<PlaneFit> {
    config.validate()?;
    let n = cloud.len();
    if n < 3 {
        return Err(Error::TooFewPoints {
            stage: "plane",
            reason: format!("needs at least 3 points, the cloud has {n}"),
        });
    }
    let pts = &cloud.points;
    let expected = config.expected_normal.map(|e| {
        let len = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
        e.map(|v| v / len)
    });
    let min_cos = config.max_normal_angle_deg.to_radians().cos();
    let threshold = config.distance_threshold_m as f32;
    let mut rng = SplitMix64::new(config.seed);
    let mut best: Option<(usize, Plane)> = None;
    let mut needed = config.max_iterations;
    let mut drawn = 0usize;
    while drawn < needed.min(config.max_iterations) {
        let batch: Vec<Option<Plane>> = (0..BATCH.min(config.max_iterations - drawn))
            .map(|_| {
                let (a, b, c) = (rng.below(n), rng.below(n), rng.below(n));
                plane_through(pts[a], pts[b], pts[c])
                    .filter(|p| expected.is_none_or(|e| dot(p.normal, e).abs() >= min_cos))
            })
            .collect();
        drawn += batch.len();
        let scored: Vec<(usize, usize, Plane)> = batch
            .par_iter()
            .enumerate()
            .filter_map(|(k, p)| p.map(|p| (k, count_inliers(pts, &p, threshold), p)))
            .collect();
        for (_, count, plane) in scored {
            if best.is_none_or(|(c, _)| count > c) {
                best = Some((count, plane));
                let w = count as f64 / n as f64;
                needed = iterations_for(config.confidence, w).unwrap_or(config.max_iterations);
            }
        }
    }
    let Some((_, mut plane)) = best else {
        return Err(Error::Stage {
            stage: "plane",
            reason: match expected {
                Some(e) => format!(
                    "no plane within {} degrees of the expected normal {e:?} in {drawn} hypotheses",
                    config.max_normal_angle_deg
                ),
                None => format!("all {drawn} hypotheses were degenerate (colinear points)"),
            },
        });
    };
    let mut inliers = inlier_indices(pts, &plane, threshold);
    if config.refine
        && let Some(refit) = least_squares_plane(inliers.iter().map(|&i| pts[i as usize]))
        && expected.is_none_or(|e| dot(refit.normal, e).abs() >= min_cos)
    {
        plane = refit;
        inliers = inlier_indices(pts, &plane, threshold);
    }
    let plane = plane.facing([0.0; 3]);
    let mut is_inlier = vec![false; n];
    for &i in &inliers {
        is_inlier[i as usize] = true;
    }
    let outliers = (0..n as u32).filter(|&i| !is_inlier[i as usize]).collect();
    Ok(PlaneFit {
        plane,
        inliers,
        outliers,
        beneath: Vec::new(),
        iterations: drawn,
    })
}

/// Iterations after which a sample of three inliers was drawn with probability `confidence`.
fn iterations_for(confidence: f64, inlier_ratio: f64) -> Option<usize> {
    let p_good = inlier_ratio.powi(3);
    if p_good >= 1.0 {
        return Some(1);
    }
    if p_good <= 0.0 {
        return None;
    }
    let k = (1.0 - confidence).ln() / (1.0 - p_good).ln();
    k.is_finite().then(|| k.ceil().max(1.0) as usize)
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn plane_through(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> Option<Plane> {
    let a = a.map(f64::from);
    let u = [0, 1, 2].map(|k| f64::from(b[k]) - a[k]);
    let v = [0, 1, 2].map(|k| f64::from(c[k]) - a[k]);
    let n = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    let len = dot(n, n).sqrt();
    let scale = dot(u, u).sqrt() * dot(v, v).sqrt();
    if len.is_nan() || len <= 1e-9 * scale.max(1e-12) || len < 1e-12 {
        return None;
    }
    let normal = n.map(|x| x / len);
    Some(Plane {
        normal,
        offset: -dot(normal, a),
    })
}

/// The signed distance to `plane` in single precision, as every inlier test computes it, so
/// that a point is an inlier or not the same way wherever it is asked.
pub(crate) fn distance_to(plane: &Plane) -> impl Fn(&[f32; 3]) -> f32 + use<> {
    let n = plane.normal.map(|v| v as f32);
    let d = plane.offset as f32;
    move |p| n[0] * p[0] + n[1] * p[1] + n[2] * p[2] + d
}

fn count_inliers(pts: &[[f32; 3]], plane: &Plane, threshold: f32) -> usize {
    let distance = distance_to(plane);
    pts.iter()
        .filter(|p| distance(p).abs() <= threshold)
        .count()
}

fn inlier_indices(pts: &[[f32; 3]], plane: &Plane, threshold: f32) -> Vec<u32> {
    let distance = distance_to(plane);
    pts.iter()
        .enumerate()
        .filter(|(_, p)| distance(p).abs() <= threshold)
        .map(|(i, _)| i as u32)
        .collect()
}

/// Total least squares plane (normal = axis of least variance); `None` for fewer than 3 points.
pub fn least_squares_plane<'a>(points: impl Iterator<Item = [f32; 3]> + 'a) -> Option<Plane> {
    let (mean, cov, n) = mean_and_covariance(points.map(|p| p.map(f64::from)))?;
    if n < 3 {
        return None;
    }
    let (_, axes) = principal_axes(&cov);
    let normal = axes.column(0).into_owned();
    Some(Plane {
        normal: [normal.x, normal.y, normal.z],
        offset: -normal.dot(&mean),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tilted plane z = 1 + 0.2 x with noise-free inliers, plus outliers above it.
    fn scene() -> (PointCloud, usize) {
        let mut rng = SplitMix64::new(7);
        let mut pts = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                let x = -0.4 + 0.02 * f64::from(i);
                let y = -0.4 + 0.02 * f64::from(j);
                pts.push([x as f32, y as f32, (1.0 + 0.2 * x) as f32]);
            }
        }
        let inliers = pts.len();
        for _ in 0..600 {
            let x = rng.below(1000) as f32 / 1000.0 - 0.5;
            let y = rng.below(1000) as f32 / 1000.0 - 0.5;
            let z = 0.5 + rng.below(400) as f32 / 1000.0;
            pts.push([x, y, z]);
        }
        (PointCloud::from_points(pts), inliers)
    }

    #[test]
    fn recovers_a_known_plane_among_outliers() {
        let (cloud, n_in) = scene();
        let fit = fit_plane(&cloud, &PlaneConfig::default()).expect("plane found");
        let truth = [-0.2f64, 0.0, 1.0];
        let len = dot(truth, truth).sqrt();
        let cos = dot(fit.plane.normal, truth.map(|v| v / len)).abs();
        assert!(cos > 0.99999, "normal {:?}", fit.plane.normal);
        assert!(
            fit.inliers.len() >= n_in && fit.inliers.len() < n_in + 30,
            "{}",
            fit.inliers.len()
        );
        assert_eq!(fit.inliers.len() + fit.outliers.len(), cloud.len());
        // Turned toward the camera at the origin.
        assert!(fit.plane.offset > 0.0);
    }

    #[test]
    fn same_seed_same_plane_other_seed_still_finds_it() {
        let (cloud, _) = scene();
        let a = fit_plane(&cloud, &PlaneConfig::default()).expect("plane");
        let b = fit_plane(&cloud, &PlaneConfig::default()).expect("plane");
        assert_eq!(a, b);
        let c = fit_plane(
            &cloud,
            &PlaneConfig {
                seed: 99,
                ..Default::default()
            },
        )
        .expect("plane");
        assert_eq!(a.inliers, c.inliers);
    }

    #[test]
    fn expected_normal_rejects_the_largest_plane() {
        // A large wall x = 0.5 and a smaller floor z = 1.
        let mut pts = Vec::new();
        for i in 0..50 {
            for j in 0..50 {
                pts.push([0.5, -0.5 + 0.02 * i as f32, 0.5 + 0.02 * j as f32]);
            }
        }
        for i in 0..30 {
            for j in 0..30 {
                pts.push([-0.5 + 0.03 * i as f32, -0.5 + 0.03 * j as f32, 2.0]);
            }
        }
        let cloud = PointCloud::from_points(pts);
        let largest = fit_plane(&cloud, &PlaneConfig::default()).expect("plane");
        assert!(largest.plane.normal[0].abs() > 0.999);
        let config = PlaneConfig {
            expected_normal: Some([0.0, 0.0, 1.0]),
            ..Default::default()
        };
        let floor = fit_plane(&cloud, &config).expect("plane");
        assert!(floor.plane.normal[2].abs() > 0.999);
        assert_eq!(floor.inliers.len(), 900);
    }

    #[test]
    fn bad_configs_and_tiny_clouds_are_errors() {
        let bad = PlaneConfig {
            distance_threshold_m: 0.0,
            ..Default::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("distance_threshold_m")
        );
        let tiny = PointCloud::from_points(vec![[0.0; 3]; 2]);
        assert!(fit_plane(&tiny, &PlaneConfig::default()).is_err());
    }
}
