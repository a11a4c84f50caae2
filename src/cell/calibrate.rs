//! Camera-to-base calibration as the cell does it on the real robot: the arm carries the
//! marker on its gripper to N non-coplanar points; at each the camera's frame is searched for
//! the marker by its colour, its centre found from the depth of its pixels (a sphere of known
//! radius fitted to them), and paired with where the arm reports the marker to be (its TCP
//! pose and the marker's place on the gripper's drawing). The pairs go to the robot crate's fit.

use super::clock::Clock;
use super::plan::tool_down;
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use twinpick_perception::{Camera, CameraError, RgbdFrame};
use twinpick_robot::{Arm, ArmError, Calibration, CalibrationMethod, MoveSpeed, PointPair};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MarkerConfig {
    /// The marker's centre in the TCP frame, metres (`assets/gripper/three_finger.urdf`).
    pub tcp_from_marker_m: [f64; 3],
    pub radius_m: f64,
    /// Where the TCP goes, base frame, metres: at least 4 points, not all in one plane.
    pub points_m: Vec<[f64; 3]>,
    /// Tool yaw at every point, degrees: which way the marker faces.
    pub yaw_deg: f64,
    /// A detection needs this many marker pixels with depth.
    pub min_pixels: usize,
    /// Pause at each point before the frames, seconds.
    pub settle_s: f64,
    /// Frames taken at each point; the marker's centre is their detections' mean.
    pub frames_per_point: usize,
    pub method: CalibrationMethod,
    /// Joint speed while calibrating, fraction of nominal.
    pub speed_scale: f64,
}

impl Default for MarkerConfig {
    fn default() -> Self {
        MarkerConfig {
            tcp_from_marker_m: [0.0, 0.1, -0.14],
            radius_m: 0.02,
            // The marker rides 0.14 m above the TCP and must stay beyond the Xtion's 0.8 m near
            // limit from the camera 1.3 m over the belt: TCP heights 0.1 to 0.3 m.
            points_m: vec![
                [0.55, -0.3, 0.12],
                [0.85, -0.3, 0.28],
                [0.55, 0.3, 0.28],
                [0.85, 0.3, 0.12],
                [0.7, 0.0, 0.2],
                [0.6, 0.15, 0.16],
                [0.8, -0.15, 0.24],
                [0.7, 0.35, 0.2],
            ],
            yaw_deg: 90.0,
            min_pixels: 40,
            settle_s: 0.3,
            frames_per_point: 4,
            method: CalibrationMethod::LeastSquares,
            speed_scale: 0.5,
        }
    }
}

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    #[error("camera: {0}")]
    Camera(#[from] CameraError),
    #[error("arm: {0}")]
    Arm(#[from] ArmError),
    #[error(
        "the marker was found at {found} of the {tried} points; a fit needs at least 4 ({reasons})"
    )]
    TooFewPoints {
        found: usize,
        tried: usize,
        reasons: String,
    },
    #[error("fit: {0}")]
    Fit(#[from] twinpick_robot::Error),
}

/// The fit, and the points it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerCalibration {
    pub calibration: Calibration,
    pub pairs: Vec<PointPair>,
    /// Points where the marker was not found, and why.
    pub missed: Vec<([f64; 3], String)>,
}

/// The marker's colour: strong red and blue, little green (shading scales all three).
fn is_marker(p: [u8; 3]) -> bool {
    let [r, g, b] = p.map(f64::from);
    let low = r.min(b);
    low > 50.0 && g < 0.35 * low && (r - b).abs() < 0.5 * r.max(b)
}

/// The largest connected blob of marker-coloured pixels, as indices.
fn largest_blob(frame: &RgbdFrame) -> Vec<usize> {
    let Some(rgb) = &frame.rgb else {
        return Vec::new();
    };
    let (w, h) = (rgb.width as usize, rgb.height as usize);
    let mask: Vec<bool> = rgb.pixels.iter().map(|p| is_marker(*p)).collect();
    let mut seen = vec![false; mask.len()];
    let mut best: Vec<usize> = Vec::new();
    for start in 0..mask.len() {
        if !mask[start] || seen[start] {
            continue;
        }
        let mut blob = vec![start];
        seen[start] = true;
        let mut k = 0;
        while k < blob.len() {
            let i = blob[k];
            k += 1;
            let (x, y) = (i % w, i / w);
            let neighbours = [
                (x > 0).then(|| i - 1),
                (x + 1 < w).then(|| i + 1),
                (y > 0).then(|| i - w),
                (y + 1 < h).then(|| i + w),
            ];
            for j in neighbours.into_iter().flatten() {
                if mask[j] && !seen[j] {
                    seen[j] = true;
                    blob.push(j);
                }
            }
        }
        if blob.len() > best.len() {
            best = blob;
        }
    }
    best
}

/// Centre of a sphere of `radius` through `points` (least squares on the distance to its
/// surface), starting behind their mean as seen from the camera.
fn fit_sphere_of_radius(points: &[Point3<f64>], radius: f64) -> Option<Point3<f64>> {
    let n = points.len() as f64;
    let mean = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    // Seen from the optical centre, the visible cap's mean lies 2/3 of a radius before the centre.
    let mut c = Point3::from(mean + mean.try_normalize(1e-9)? * (2.0 * radius / 3.0));
    for _ in 0..20 {
        let mut jtj = nalgebra::Matrix3::<f64>::zeros();
        let mut jtr = Vector3::<f64>::zeros();
        for p in points {
            let d = c - p;
            let dist = d.norm().max(1e-9);
            let j = d / dist;
            let r = dist - radius;
            jtj += j * j.transpose();
            jtr += j * r;
        }
        let step = jtj.lu().solve(&jtr)?;
        c -= step;
        if step.norm() < 1e-7 {
            break;
        }
    }
    Some(c)
}

/// The marker's centre in the camera frame, or why it was not found.
pub fn detect_marker(frame: &RgbdFrame, config: &MarkerConfig) -> Result<Point3<f64>, String> {
    let blob = largest_blob(frame);
    let k = &frame.intrinsics;
    let w = k.width as usize;
    let mut depths: Vec<f64> = blob
        .iter()
        .filter_map(|&i| frame.depth.metres_at(i).map(f64::from))
        .collect();
    depths.sort_by(f64::total_cmp);
    let median = depths.get(depths.len() / 2).copied().unwrap_or(0.0);
    // Pixels at the marker's rim may carry the depth of what lies behind it.
    let points: Vec<Point3<f64>> = blob
        .iter()
        .filter_map(|&i| {
            let z = f64::from(frame.depth.metres_at(i)?);
            ((z - median).abs() <= 2.0 * config.radius_m)
                .then(|| Point3::from(k.back_project((i % w) as f64, (i / w) as f64, z)))
        })
        .collect();
    if points.len() < config.min_pixels {
        return Err(format!(
            "{} marker pixels with depth (of {} by colour), expected at least {}",
            points.len(),
            blob.len(),
            config.min_pixels
        ));
    }
    let first = fit_sphere_of_radius(&points, config.radius_m).ok_or("sphere fit failed")?;
    let n = points.len() as f64;
    let mean = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    if (first.coords - mean).norm() > 2.0 * config.radius_m {
        return Err(format!(
            "the sphere fit left its pixels ({:.0} mm from their mean)",
            (first.coords - mean).norm() * 1e3
        ));
    }
    // Depth at the marker's rim mixes in the background: fit again without the worst points.
    let residual = |p: &Point3<f64>| ((p - first).norm() - config.radius_m).abs();
    let rms =
        (points.iter().map(|p| residual(p).powi(2)).sum::<f64>() / points.len() as f64).sqrt();
    let kept: Vec<Point3<f64>> = points
        .iter()
        .copied()
        .filter(|p| residual(p) <= 2.5 * rms.max(1e-4))
        .collect();
    if kept.len() < config.min_pixels {
        return Ok(first);
    }
    fit_sphere_of_radius(&kept, config.radius_m).ok_or_else(|| "sphere refit failed".into())
}

/// Moves the marker through `config.points_m`, pairs what the camera sees with what the arm
/// reports, and fits. Leaves the arm at the last point.
pub fn calibrate_with_marker<C: Camera, A: Arm, K: Clock>(
    camera: &mut C,
    arm: &mut A,
    clock: &mut K,
    config: &MarkerConfig,
    move_timeout_s: f64,
) -> Result<MarkerCalibration, CalibrationError> {
    let speed = MoveSpeed {
        scale: config.speed_scale,
        max_tool_speed_mps: 0.25,
        ..MoveSpeed::default()
    };
    let yaw = config.yaw_deg.to_radians();
    let mut pairs = Vec::new();
    let mut missed = Vec::new();
    for &p in &config.points_m {
        let q_now = arm.joint_positions()?;
        let tcp_now = arm.tcp_pose()?;
        let tool0_from_tcp =
            twinpick_robot::ur::forward(&twinpick_robot::ur::UrParameters::UR10, &q_now).inverse()
                * tcp_now;
        let goal = tool_down(Point3::from(p), yaw) * tool0_from_tcp.inverse();
        let q = match twinpick_robot::ur::inverse_on_branch(
            &twinpick_robot::ur::UrParameters::UR10,
            &twinpick_robot::ur::JointLimits::UR10,
            &goal,
            &q_now,
        ) {
            Ok(q) => q,
            Err(e) => {
                missed.push((p, format!("unreachable: {e}")));
                continue;
            }
        };
        arm.move_joints(q, speed, move_timeout_s)?;
        clock.wait(config.settle_s);
        let mut seen_in = Vec::new();
        let mut why = String::new();
        for _ in 0..config.frames_per_point.max(1) {
            let frame = camera.capture()?;
            match detect_marker(&frame, config) {
                Ok(p) => seen_in.push(p.coords),
                Err(reason) => why = reason,
            }
        }
        let found = if seen_in.is_empty() {
            Err(why)
        } else {
            let n = seen_in.len() as f64;
            Ok(Point3::from(seen_in.iter().sum::<Vector3<f64>>() / n))
        };
        match found {
            Ok(seen) => {
                let reported = arm.tcp_pose()? * Point3::from(config.tcp_from_marker_m);
                pairs.push(PointPair {
                    camera: seen.coords.into(),
                    base: reported.coords.into(),
                });
            }
            Err(reason) => missed.push((p, reason)),
        }
    }
    if pairs.len() < 4 {
        return Err(CalibrationError::TooFewPoints {
            found: pairs.len(),
            tried: config.points_m.len(),
            reasons: missed
                .iter()
                .map(|(p, r)| format!("{p:?}: {r}"))
                .collect::<Vec<_>>()
                .join("; "),
        });
    }
    let calibration = Calibration::fit(&pairs, config.method)?;
    Ok(MarkerCalibration {
        calibration,
        pairs,
        missed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sphere_seen_from_one_side_is_found_at_its_centre() {
        let centre = Point3::new(0.1, -0.05, 1.1);
        let r = 0.02;
        // The cap facing the camera at the origin, sampled on a grid across the image.
        let mut points = Vec::new();
        for i in -10..=10 {
            for j in -10..=10 {
                let (x, y) = (f64::from(i) * r / 10.0, f64::from(j) * r / 10.0);
                if x * x + y * y < r * r {
                    let z = -(r * r - x * x - y * y).sqrt();
                    points.push(centre + Vector3::new(x, y, z));
                }
            }
        }
        let found = fit_sphere_of_radius(&points, r).expect("fit");
        assert!((found - centre).norm() < 1e-3, "{found:?}");
    }

    #[test]
    fn only_magenta_is_the_marker() {
        assert!(is_marker([240, 12, 230]));
        assert!(is_marker([90, 8, 85]));
        // The purple checker of a cereal box, a red apple, white.
        assert!(!is_marker([153, 77, 166]));
        assert!(!is_marker([217, 13, 20]));
        assert!(!is_marker([240, 240, 240]));
    }
}
