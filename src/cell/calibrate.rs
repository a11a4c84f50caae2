//! Camera-to-base calibration as the cell does it on the real robot: the arm carries the
//! marker on its gripper to N non-coplanar points; at each the camera's frame is searched for
//! the marker by its colour, its centre found from the depth of its pixels (a sphere of known
//! radius fitted to them), and paired with where the arm reports the marker to be (its TCP
//! pose and the marker's place on the gripper's drawing). The pairs go to the robot crate's fit.

use super::arm_body::ArmBody;
use super::clock::Clock;
use super::config::GripperGeometry;
use super::plan::tool_down;
use super::sight::Perceiver;
use super::workspace::{Obstacle, Workspace, WorkspaceConfig};
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use twinpick_perception::{Camera, CameraError, RgbdFrame};
use twinpick_robot::ur::{JointLimits, UrParameters, forward, inverse_on_branch};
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
    /// A point with something standing in the way is raised, up to this TCP height (base
    /// frame, metres), until the arm and gripper clear it: the marker, 0.14 m over the TCP,
    /// must stay beyond the sensor's 0.8 m near limit from a camera 1.3 m over the belt.
    pub max_tcp_z_m: f64,
    /// Raised by this much at a time, metres.
    pub raise_step_m: f64,
    /// Before raising, a point is moved sideways at its own height, in steps of
    /// `shift_step_m` up to `max_shift_m` (metres) in eight directions, within the box the
    /// points span.
    pub max_shift_m: f64,
    pub shift_step_m: f64,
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
            max_tcp_z_m: 0.34,
            raise_step_m: 0.02,
            max_shift_m: 0.15,
            shift_step_m: 0.05,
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
    #[error("looking at the belt before moving: {0}")]
    Perception(#[from] twinpick_perception::Error),
    #[error(
        "the marker routine would drive the arm through what the camera sees, and only {clear} \
         of its {tried} points (at least 4, not in one plane) can be reached clear of it: \
         {reasons}. Nothing was moved. Clear the belt and run it again, or give a calibration \
         file (--calibration)"
    )]
    Blocked {
        clear: usize,
        tried: usize,
        reasons: String,
    },
}

/// What the routine looks with before it moves: perception posed at the camera's place on the
/// layout drawing (there is no calibration yet), and the arm's and gripper's shapes with the
/// margin, widened by how far the drawing may be off.
pub struct MarkerGuard<'p> {
    pub perceiver: &'p Perceiver,
    pub body: Arc<ArmBody>,
    pub gripper: GripperGeometry,
    pub workspace: WorkspaceConfig,
}

impl std::fmt::Debug for MarkerGuard<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MarkerGuard")
            .field("workspace", &self.workspace)
            .finish_non_exhaustive()
    }
}

impl<'p> MarkerGuard<'p> {
    /// The guard for a cell of `config`, `perceiver` posed at `config.camera_mount`.
    pub fn for_cell(
        perceiver: &'p Perceiver,
        config: &super::CellConfig,
    ) -> Result<Self, super::CellError> {
        let mut workspace = config.workspace;
        workspace.margin_m += config.camera_mount.tolerance_m;
        Ok(MarkerGuard {
            perceiver,
            body: Arc::new(super::arm_body::ArmBody::for_cell(config)?),
            gripper: config.gripper,
            workspace,
        })
    }
}

/// Points left out of the routine, and why.
type LeftOut = Vec<([f64; 3], String)>;

/// A point of the routine as it will be visited: where the config asked, where the TCP goes
/// (moved aside or raised, if need be), and the joints it goes to.
#[derive(Debug, Clone, PartialEq)]
struct Visit {
    asked_m: [f64; 3],
    tcp_m: [f64; 3],
    /// Joints the arm goes through first, over where it was, when the straight way is not
    /// clear.
    via: Option<[f64; 6]>,
    q: [f64; 6],
}

/// Where the routine may take the TCP for the point `p`, in the order it tries them: the point
/// itself; moved sideways at its own height (which keeps the points' spread in height, and so
/// the fit's geometry), within the box the configured points span; then raised over what
/// stands there.
fn candidates(config: &MarkerConfig, p: [f64; 3]) -> Vec<[f64; 3]> {
    let mut out = vec![p];
    let (lo, hi) = config.points_m.iter().fold(
        ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
        |(lo, hi), q| {
            (
                [lo[0].min(q[0]), lo[1].min(q[1])],
                [hi[0].max(q[0]), hi[1].max(q[1])],
            )
        },
    );
    let step = config.shift_step_m.max(1e-3);
    let rings = (config.max_shift_m / step).floor() as usize;
    for ring in 1..=rings {
        let r = step * ring as f64;
        for k in 0..8 {
            let a = std::f64::consts::TAU * f64::from(k) / 8.0;
            let q = [p[0] + r * a.cos(), p[1] + r * a.sin(), p[2]];
            if (0..2).all(|i| q[i] >= lo[i] - 1e-9 && q[i] <= hi[i] + 1e-9) {
                out.push(q);
            }
        }
    }
    let rise = config.raise_step_m.max(1e-3);
    let mut z = p[2] + rise;
    while z <= config.max_tcp_z_m + 1e-9 {
        out.push([p[0], p[1], z]);
        z += rise;
    }
    out
}

/// Every point of the routine planned from joints `start` before anything moves: for each,
/// the first of its [`candidates`] whose pose clears `obstacles` and that the arm reaches from
/// the last clear of them, straight or by way of a point over where it is; the points none of
/// whose candidates do, with the first reason, left out.
fn plan_visits(
    config: &MarkerConfig,
    workspace: &Workspace,
    obstacles: &[Obstacle],
    start: [f64; 6],
    tool0_from_tcp: &nalgebra::Isometry3<f64>,
) -> (Vec<Visit>, LeftOut) {
    let yaw = config.yaw_deg.to_radians();
    let joints_at = |tcp: [f64; 3], near: &[f64; 6]| {
        let goal = tool_down(Point3::from(tcp), yaw) * tool0_from_tcp.inverse();
        inverse_on_branch(&UrParameters::UR10, &JointLimits::UR10, &goal, near)
            .map_err(|e| format!("unreachable: {e}"))
    };
    let mut visits = Vec::new();
    let mut left_out = Vec::new();
    let mut q_now = start;
    for &p in &config.points_m {
        let tries = if obstacles.is_empty() {
            vec![p]
        } else {
            candidates(config, p)
        };
        // Over where the arm is now, as high as the marker may go: the way round what stands
        // between here and there.
        let tcp_now = forward(&UrParameters::UR10, &q_now) * tool0_from_tcp;
        let t = tcp_now.translation.vector;
        let over_here = joints_at([t.x, t.y, config.max_tcp_z_m.max(t.z)], &q_now).ok();
        let mut first_reason = None;
        let mut found = None;
        for tcp in tries {
            let q = match joints_at(tcp, &q_now) {
                Ok(q) => q,
                Err(why) => {
                    first_reason.get_or_insert(why);
                    continue;
                }
            };
            let direct = workspace.check_joint_move(q_now, q, obstacles);
            let via = match (&direct, over_here) {
                (Ok(()), _) => Some(None),
                (Err(_), Some(up)) => (workspace.check_joint_move(q_now, up, obstacles).is_ok()
                    && workspace.check_joint_move(up, q, obstacles).is_ok())
                .then_some(Some(up)),
                (Err(_), None) => None,
            };
            match via {
                Some(via) => {
                    found = Some(Visit {
                        asked_m: p,
                        tcp_m: tcp,
                        via,
                        q,
                    });
                    break;
                }
                None => {
                    if let Err(blocked) = direct {
                        first_reason.get_or_insert_with(|| blocked.to_string());
                    }
                }
            }
        }
        match found {
            Some(visit) => {
                q_now = visit.q;
                visits.push(visit);
            }
            None => left_out.push((p, first_reason.unwrap_or_else(|| "no place clears".into()))),
        }
    }
    (visits, left_out)
}

/// How far the points stand out of the plane that fits them best, metres (their smallest
/// spread): a fit needs them off one plane.
fn spread_out_of_plane(points: &[[f64; 3]]) -> f64 {
    if points.len() < 4 {
        return 0.0;
    }
    let n = points.len() as f64;
    let mean = points
        .iter()
        .fold(Vector3::zeros(), |a, p| a + Vector3::from(*p))
        / n;
    let mut cov = nalgebra::Matrix3::<f64>::zeros();
    for p in points {
        let d = Vector3::from(*p) - mean;
        cov += d * d.transpose();
    }
    (cov / n).symmetric_eigenvalues().min().max(0.0).sqrt()
}

/// The fit, and the points it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerCalibration {
    pub calibration: Calibration,
    pub pairs: Vec<PointPair>,
    /// Points where the marker was not found or that could not be reached clear of what
    /// stands on the belt, and why.
    pub missed: Vec<([f64; 3], String)>,
    /// Points moved aside or raised, clear of what stands on the belt: asked, then where the
    /// TCP went.
    pub moved: Vec<([f64; 3], [f64; 3])>,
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

/// Why the marker was not found in a frame.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MarkerMiss {
    #[error(
        "{with_depth} marker pixels with depth (of {by_colour} by colour), expected at least {needed}"
    )]
    TooFewPixels {
        with_depth: usize,
        by_colour: usize,
        needed: usize,
    },
    #[error("sphere fit failed")]
    NoSphere,
    /// The second fit, without the rim's worst pixels, found no sphere.
    #[error("sphere refit failed")]
    NoRefit,
    /// The fitted centre lies further from the pixels than the marker is wide.
    #[error("the sphere fit left its pixels ({away_mm:.0} mm from their mean)")]
    FitLeftPixels { away_mm: f64 },
}

/// The marker's centre in the camera frame, or why it was not found.
pub fn detect_marker(frame: &RgbdFrame, config: &MarkerConfig) -> Result<Point3<f64>, MarkerMiss> {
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
        return Err(MarkerMiss::TooFewPixels {
            with_depth: points.len(),
            by_colour: blob.len(),
            needed: config.min_pixels,
        });
    }
    let first = fit_sphere_of_radius(&points, config.radius_m).ok_or(MarkerMiss::NoSphere)?;
    let n = points.len() as f64;
    let mean = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    if (first.coords - mean).norm() > 2.0 * config.radius_m {
        return Err(MarkerMiss::FitLeftPixels {
            away_mm: (first.coords - mean).norm() * 1e3,
        });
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
    fit_sphere_of_radius(&kept, config.radius_m).ok_or(MarkerMiss::NoRefit)
}

/// The routine's points as it will visit them, checked against what the camera sees now;
/// refused, before anything moves, when fewer than four can be reached clear of it.
fn plan_clear_of_what_is_seen<C: Camera + ?Sized, A: Arm + ?Sized>(
    camera: &mut C,
    arm: &mut A,
    config: &MarkerConfig,
    guard: &MarkerGuard<'_>,
) -> Result<(Vec<Visit>, LeftOut), CalibrationError> {
    let start = arm.joint_positions()?;
    let tool0_from_tcp = forward(&UrParameters::UR10, &start).inverse() * arm.tcp_pose()?;
    let frame = camera.capture()?;
    let sight = guard.perceiver.look(&frame, false)?;
    let obstacles = Obstacle::all(&sight.sightings);
    let workspace = Workspace::new(
        guard.body.clone(),
        guard.gripper,
        tool0_from_tcp,
        guard.workspace,
    );
    let (visits, left_out) = plan_visits(config, &workspace, &obstacles, start, &tool0_from_tcp);
    let tcps: Vec<[f64; 3]> = visits.iter().map(|v| v.tcp_m).collect();
    if visits.len() < 4 || spread_out_of_plane(&tcps) < 0.01 {
        let mut reasons: Vec<String> = left_out
            .iter()
            .map(|(p, why)| format!("{p:?}: {why}"))
            .collect();
        if reasons.is_empty() {
            reasons.push("the points it can reach lie in one plane".into());
        }
        let seen: Vec<&str> = obstacles.iter().map(|o| o.label.as_str()).collect();
        return Err(CalibrationError::Blocked {
            clear: visits.len(),
            tried: config.points_m.len(),
            reasons: format!("{} (in view: {})", reasons.join("; "), seen.join(", ")),
        });
    }
    Ok((visits, left_out))
}

/// Moves the marker through `config.points_m`, pairs what the camera sees with what the arm
/// reports, and fits. Before the first move it looks: every point and the way to it is
/// planned clear of the objects on the belt (a point moved aside or raised), and the
/// routine refuses, moving nothing, when too few points can be. Leaves the arm at the last
/// point.
pub fn calibrate_with_marker<C: Camera + ?Sized, A: Arm + ?Sized, K: Clock + ?Sized>(
    camera: &mut C,
    arm: &mut A,
    clock: &mut K,
    config: &MarkerConfig,
    guard: &MarkerGuard<'_>,
    move_timeout_s: f64,
) -> Result<MarkerCalibration, CalibrationError> {
    let speed = MoveSpeed {
        scale: config.speed_scale,
        max_tool_speed_mps: 0.25,
        ..MoveSpeed::default()
    };
    let (visits, mut missed) = plan_clear_of_what_is_seen(camera, arm, config, guard)?;
    let mut pairs = Vec::new();
    let mut moved = Vec::new();
    for visit in &visits {
        if visit.tcp_m != visit.asked_m {
            moved.push((visit.asked_m, visit.tcp_m));
        }
        if let Some(via) = visit.via {
            arm.move_joints(via, speed, move_timeout_s)?;
        }
        arm.move_joints(visit.q, speed, move_timeout_s)?;
        clock.wait(config.settle_s);
        let mut seen_in = Vec::new();
        let mut why = String::new();
        for _ in 0..config.frames_per_point.max(1) {
            let frame = camera.capture()?;
            match detect_marker(&frame, config) {
                Ok(p) => seen_in.push(p.coords),
                Err(miss) => why = miss.to_string(),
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
            Err(reason) => missed.push((visit.asked_m, reason)),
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
        moved,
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

    fn workspace() -> (Workspace, nalgebra::Isometry3<f64>) {
        let urdf = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/ur10/ur10.urdf");
        let body = ArmBody::from_urdf(&urdf).unwrap_or_else(|e| panic!("{e}"));
        let tool0_from_tcp = nalgebra::Isometry3::translation(0.0, 0.0, 0.16);
        let w = Workspace::new(
            Arc::new(body),
            GripperGeometry::default(),
            tool0_from_tcp,
            WorkspaceConfig::default(),
        );
        (w, tool0_from_tcp)
    }

    const HOME: [f64; 6] = twinpick_robot::ur::HOME_JOINTS;

    #[test]
    fn on_a_clear_belt_every_point_is_visited_where_asked() {
        let (w, tool0_from_tcp) = workspace();
        let config = MarkerConfig::default();
        let (visits, left_out) = plan_visits(&config, &w, &[], HOME, &tool0_from_tcp);
        assert!(left_out.is_empty(), "{left_out:?}");
        assert_eq!(visits.len(), config.points_m.len());
        assert!(
            visits
                .iter()
                .all(|v| v.tcp_m == v.asked_m && v.via.is_none())
        );
        assert!(spread_out_of_plane(&config.points_m) > 0.05);
    }

    /// A bottle-tall can `off_m` from the point along base y, where finger 0 points at the
    /// routine's yaw of 90 degrees.
    fn tall_can_beside(p: [f64; 3], off_m: f64, height_m: f64) -> crate::cell::sight::Sighting {
        let mut can = crate::cell::sight::can_at(p[0], p[1] + off_m);
        for q in &mut can.points_m {
            q.z = height_m;
        }
        can.height_m = height_m;
        can
    }

    #[test]
    fn a_point_with_a_bottle_under_a_finger_is_moved_clear_of_it() {
        let (w, tool0_from_tcp) = workspace();
        let config = MarkerConfig::default();
        let p = config.points_m[0];
        let bottle = tall_can_beside(p, 0.12, 0.2);
        let obstacles = Obstacle::all([&bottle]);
        assert!(
            w.contact(&joints_over(p, &tool0_from_tcp), &obstacles)
                .is_some()
        );
        let (visits, _) = plan_visits(&config, &w, &obstacles, HOME, &tool0_from_tcp);
        let first = visits
            .iter()
            .find(|v| v.asked_m == p)
            .expect("the first point is kept, moved");
        assert_ne!(first.tcp_m, p);
        // Sideways at its own height first, which keeps the points' spread in height.
        assert_eq!(first.tcp_m[2], p[2], "{first:?}");
        assert!(w.contact(&first.q, &obstacles).is_none());
    }

    #[test]
    fn with_no_room_beside_it_a_point_is_raised_over_the_bottle() {
        let (w, tool0_from_tcp) = workspace();
        let config = MarkerConfig {
            max_shift_m: 0.0,
            ..MarkerConfig::default()
        };
        let p = config.points_m[0];
        let bottle = tall_can_beside(p, 0.12, 0.2);
        let obstacles = Obstacle::all([&bottle]);
        let (visits, _) = plan_visits(&config, &w, &obstacles, HOME, &tool0_from_tcp);
        let first = visits
            .iter()
            .find(|v| v.asked_m == p)
            .expect("the first point is kept, raised");
        assert!(first.tcp_m[2] > p[2], "{first:?}");
        // Just high enough: the open fingertips ride 2.4 cm over the TCP, the margin is 2 cm.
        assert!(first.tcp_m[2] > 0.2 - 0.03, "{first:?}");
        assert!(first.tcp_m[2] <= config.max_tcp_z_m + 1e-9);
        assert!(w.contact(&first.q, &obstacles).is_none());
    }

    fn joints_over(p: [f64; 3], tool0_from_tcp: &nalgebra::Isometry3<f64>) -> [f64; 6] {
        let goal = tool_down(Point3::from(p), 90f64.to_radians()) * tool0_from_tcp.inverse();
        inverse_on_branch(&UrParameters::UR10, &JointLimits::UR10, &goal, &HOME).expect("reachable")
    }

    #[test]
    fn a_point_buried_beside_a_tall_box_is_left_out_with_the_reason() {
        let (w, tool0_from_tcp) = workspace();
        let config = MarkerConfig::default();
        let tall = tall_can_beside(config.points_m[0], 0.12, 0.6);
        let (visits, left_out) =
            plan_visits(&config, &w, &Obstacle::all([&tall]), HOME, &tool0_from_tcp);
        assert!(visits.iter().all(|v| v.asked_m != config.points_m[0]));
        let (p, why) = &left_out[0];
        assert_eq!(*p, config.points_m[0]);
        assert!(why.contains("soda_can"), "{why}");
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
