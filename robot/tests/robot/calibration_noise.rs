//! Calibration under sensor noise: the error of the fitted transform stays within a bound
//! derived from the noise and the spread of the points.
//!
//! Camera points carry isotropic Gaussian noise of sigma = 2 mm per axis (the robot's reported
//! positions are exact to its 0.1 mm repeatability, negligible here). For least squares over N
//! points with RMS distance s from their centroid, the fitted translation at the centroid has
//! about sigma / sqrt(N) of error per axis and the rotation about sigma / (s sqrt(N)) rad per
//! axis. A point at distance L from the centroid is then mapped within
//! k · sigma · sqrt(3 / N) · (1 + L / s); k = 5 leaves a failure chance far below one in a
//! million per case. The four-point construction trusts a for the origin, a−b for the first
//! axis and so on; its error at the points is bounded by k · sigma · sqrt(3) · (1 + 2 L / e),
//! with e the shortest of the construction's edges (|a−b| and the rejected lengths).

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use twinpick_robot::{Calibration, CalibrationMethod, PointPair};

const SIGMA: f64 = 0.002;
const K: f64 = 5.0;

fn gaussian(u1: f64, u2: f64) -> f64 {
    (-2.0 * (u1.max(1e-12)).ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

fn transform(t: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(Vector3::from(t)),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

/// Worst distance between where the fit and the truth map the given camera points.
fn worst_error(fit: &Isometry3<f64>, truth: &Isometry3<f64>, points: &[[f64; 3]]) -> f64 {
    points
        .iter()
        .map(|p| (fit * Point3::from(*p) - truth * Point3::from(*p)).norm())
        .fold(0.0, f64::max)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn least_squares_error_within_the_noise_bound(
        t in prop::array::uniform3(-1.5f64..1.5),
        rpy in prop::array::uniform3(-3.1f64..3.1),
        grid in prop::collection::vec(prop::array::uniform3(-0.3f64..0.3), 12..30),
        noise in prop::collection::vec((0.0f64..1.0, 0.0f64..1.0), 90),
    ) {
        let truth = transform(t, rpy);
        let camera: Vec<[f64; 3]> = grid.iter().map(|g| [g[0], g[1], 1.0 + g[2]]).collect();
        let pairs: Vec<PointPair> = camera
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let noisy = [0, 1, 2].map(|k| {
                    let (u1, u2) = noise[(3 * i + k) % noise.len()];
                    c[k] + SIGMA * gaussian(u1, u2)
                });
                PointPair { camera: noisy, base: (truth * Point3::from(*c)).coords.into() }
            })
            .collect();
        let n = camera.len() as f64;
        let mean = camera.iter().map(|c| Vector3::from(*c)).sum::<Vector3<f64>>() / n;
        let s = (camera.iter().map(|c| (Vector3::from(*c) - mean).norm_squared()).sum::<f64>() / n).sqrt();
        let l = camera.iter().map(|c| (Vector3::from(*c) - mean).norm()).fold(0.0, f64::max);
        prop_assume!(s > 0.1);
        let fit = Calibration::fit(&pairs, CalibrationMethod::LeastSquares).expect("fits");
        let bound = K * SIGMA * (3.0 / n).sqrt() * (1.0 + l / s);
        let err = worst_error(&fit.base_from_camera, &truth, &camera);
        prop_assert!(err < bound, "error {err} above bound {bound}");
        // The residuals see the noise itself: about sigma sqrt(3) per point.
        prop_assert!(fit.rms_m() < K * SIGMA * 3f64.sqrt());
    }

    #[test]
    fn four_point_error_within_its_bound(
        t in prop::array::uniform3(-1.5f64..1.5),
        rpy in prop::array::uniform3(-3.1f64..3.1),
        noise in prop::collection::vec((0.0f64..1.0, 0.0f64..1.0), 12),
    ) {
        let truth = transform(t, rpy);
        let camera = [[0.25, 0.0, 1.0], [-0.25, 0.0, 1.0], [0.0, 0.3, 1.1], [0.05, 0.05, 1.4]];
        let pairs: Vec<PointPair> = camera
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let noisy = [0, 1, 2].map(|k| {
                    let (u1, u2) = noise[3 * i + k];
                    c[k] + SIGMA * gaussian(u1, u2)
                });
                PointPair { camera: noisy, base: (truth * Point3::from(*c)).coords.into() }
            })
            .collect();
        let fit = Calibration::fit(&pairs, CalibrationMethod::FourPoint).expect("fits");
        // Edges of the construction for these corners: |a−b| = 0.5, the rejection of a−c
        // from x is 0.3, of a−d from x and y 0.4; L = 0.5 (a to b).
        let (e, l) = (0.3, 0.5);
        let bound = K * SIGMA * 3f64.sqrt() * (1.0 + 2.0 * l / e);
        let err = worst_error(&fit.base_from_camera, &truth, &camera);
        prop_assert!(err < bound, "error {err} above bound {bound}");
    }
}
