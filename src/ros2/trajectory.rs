//! A `trajectory_msgs/JointTrajectory` as a joint trajectory controller takes it: points by
//! joint name in any order, each reached at its `time_from_start`, cubic between points that
//! give velocities and linear between those that do not, starting from where the arm is.
//! Sampled at the controller's period and held to the joint limits and the safety envelope
//! before anything moves; what fails is refused whole, with the controller's error code.

use twinpick_robot::planner::MotionModel;
use twinpick_robot::safety::SafetyEnvelope;
use twinpick_robot::ur::JOINT_NAMES;
use twinpick_ros2::msg::JointTrajectory;

/// Why a trajectory was refused. `code` is control_msgs/FollowJointTrajectory's result code.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrajectoryError {
    #[error("joint_names: expected the six arm joints {JOINT_NAMES:?} in any order, got {0:?}")]
    Joints(Vec<String>),
    #[error("points: empty, nothing to run")]
    Empty,
    #[error("points[{index}].{field}: {reason}")]
    Point {
        index: usize,
        field: &'static str,
        reason: String,
    },
    #[error(
        "points[0] at time 0 is {off_rad:.4} rad from where the arm is; a first point at time 0 must be the current position"
    )]
    Jump { off_rad: f64 },
    #[error("outside the safety envelope: {0}")]
    Envelope(String),
}

impl TrajectoryError {
    /// INVALID_JOINTS (-2) for the joint names, INVALID_GOAL (-1) for everything else.
    pub fn code(&self) -> i32 {
        match self {
            TrajectoryError::Joints(_) => -2,
            _ => -1,
        }
    }
}

/// How far a point at time 0 may be from the arm and still count as where it is, rad.
const SAME_POSITION_RAD: f64 = 1e-3;

struct Knot {
    t: f64,
    q: [f64; 6],
    qd: Option<[f64; 6]>,
}

/// The arm's path, `(t, q)` from now every `period_s`, for `message` with the arm at `q_now`;
/// checked against `model`'s joint limits and `envelope` (with `tool0_from_tcp`).
pub fn trajectory_path(
    message: &JointTrajectory,
    q_now: [f64; 6],
    model: &MotionModel,
    envelope: &SafetyEnvelope,
    tool0_from_tcp: &nalgebra::Isometry3<f64>,
    period_s: f64,
) -> Result<Vec<(f64, [f64; 6])>, TrajectoryError> {
    let order: Vec<usize> = JOINT_NAMES
        .iter()
        .map(|name| message.joint_names.iter().position(|n| n == name))
        .collect::<Option<_>>()
        .filter(|_| message.joint_names.len() == 6)
        .ok_or_else(|| TrajectoryError::Joints(message.joint_names.clone()))?;
    if message.points.is_empty() {
        return Err(TrajectoryError::Empty);
    }
    let mut knots = vec![Knot {
        t: 0.0,
        q: q_now,
        qd: Some([0.0; 6]),
    }];
    for (index, point) in message.points.iter().enumerate() {
        let bad = |field, reason: String| TrajectoryError::Point {
            index,
            field,
            reason,
        };
        let pick = |values: &[f64], field| -> Result<[f64; 6], TrajectoryError> {
            if values.len() != 6 {
                return Err(bad(
                    field,
                    format!("expected 6 values, one per joint, got {}", values.len()),
                ));
            }
            let picked: [f64; 6] = std::array::from_fn(|j| values[order[j]]);
            if picked.iter().any(|v| !v.is_finite()) {
                return Err(bad(
                    field,
                    format!("expected finite values, got {values:?}"),
                ));
            }
            Ok(picked)
        };
        let q = pick(&point.positions, "positions")?;
        let qd = match point.velocities.len() {
            0 => None,
            _ => Some(pick(&point.velocities, "velocities")?),
        };
        let t = point.time_from_start.as_secs();
        let last = knots.last().map_or(0.0, |k| k.t);
        if index == 0 && t == 0.0 {
            let off_rad = q
                .iter()
                .zip(&q_now)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            if off_rad > SAME_POSITION_RAD {
                return Err(TrajectoryError::Jump { off_rad });
            }
            continue;
        }
        if t <= last {
            return Err(bad(
                "time_from_start",
                format!("{t:.6} s, expected later than the point before it ({last:.6} s)"),
            ));
        }
        knots.push(Knot { t, q, qd });
    }
    let samples = sample(&knots, period_s);
    for &(t, q) in &samples {
        for j in 0..6 {
            let (lo, hi) = (model.limits.lower[j], model.limits.upper[j]);
            if q[j] < lo || q[j] > hi {
                return Err(TrajectoryError::Envelope(format!(
                    "{} at {:.4} rad at t = {t:.3} s, outside its limits [{lo:.4}, {hi:.4}]",
                    JOINT_NAMES[j], q[j]
                )));
            }
        }
    }
    envelope
        .check(&model.params, tool0_from_tcp, &samples)
        .map_err(|e| TrajectoryError::Envelope(e.to_string()))?;
    Ok(samples)
}

/// Every `period_s` from 0 to the last knot, and the last knot itself.
fn sample(knots: &[Knot], period_s: f64) -> Vec<(f64, [f64; 6])> {
    let end = knots.last().map_or(0.0, |k| k.t);
    let steps = (end / period_s).ceil().max(1.0) as usize;
    let mut segment = 0;
    (0..=steps)
        .map(|k| {
            let t = (k as f64 * period_s).min(end);
            while segment + 2 < knots.len() && knots[segment + 1].t < t {
                segment += 1;
            }
            (t, between(&knots[segment], &knots[segment + 1], t))
        })
        .collect()
}

fn between(a: &Knot, b: &Knot, t: f64) -> [f64; 6] {
    let h = b.t - a.t;
    let s = ((t - a.t) / h).clamp(0.0, 1.0);
    match (a.qd, b.qd) {
        (Some(va), Some(vb)) => {
            // Cubic Hermite: positions and velocities at both ends.
            let (h00, h10, h01, h11) = (
                2.0 * s.powi(3) - 3.0 * s * s + 1.0,
                s.powi(3) - 2.0 * s * s + s,
                -2.0 * s.powi(3) + 3.0 * s * s,
                s.powi(3) - s * s,
            );
            std::array::from_fn(|j| h00 * a.q[j] + h10 * h * va[j] + h01 * b.q[j] + h11 * h * vb[j])
        }
        _ => std::array::from_fn(|j| a.q[j] + (b.q[j] - a.q[j]) * s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Isometry3;

    const HOME: [f64; 6] = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0];

    fn message(names: &[&str], points: &[(f64, [f64; 6])]) -> JointTrajectory {
        let points: Vec<(f64, &[f64])> = points.iter().map(|(t, q)| (*t, &q[..])).collect();
        JointTrajectory::through(names, &points)
    }

    fn path(m: &JointTrajectory) -> Result<Vec<(f64, [f64; 6])>, TrajectoryError> {
        trajectory_path(
            m,
            HOME,
            &MotionModel::UR10,
            &SafetyEnvelope::default(),
            &Isometry3::translation(0.0, 0.0, 0.16),
            0.008,
        )
    }

    #[test]
    fn points_are_reached_at_their_times_in_the_names_order() {
        let mut goal = HOME;
        goal[0] = 0.3;
        goal[5] = -0.2;
        // The names reversed: the values follow their names.
        let names: Vec<&str> = JOINT_NAMES.iter().rev().copied().collect();
        let reversed: [f64; 6] = std::array::from_fn(|j| goal[5 - j]);
        let samples = path(&message(&names, &[(2.0, reversed)])).expect("runs");
        let (t, q) = samples.last().copied().expect("samples");
        assert!((t - 2.0).abs() < 1e-12);
        assert!(
            q.iter().zip(&goal).all(|(a, b)| (a - b).abs() < 1e-12),
            "{q:?}"
        );
        assert_eq!(samples[0].1, HOME);
        assert!((samples[125].1[0] - 0.15).abs() < 1e-9, "linear halfway");
    }

    #[test]
    fn velocities_make_the_segments_cubic() {
        let mut m = message(
            &JOINT_NAMES,
            &[(1.0, {
                let mut q = HOME;
                q[0] = 0.2;
                q
            })],
        );
        m.points[0].velocities = vec![0.0; 6];
        let samples = path(&m).expect("runs");
        // Starting and ending at rest: a quarter of the way in time is under a quarter of
        // the way in position.
        let quarter = samples[31].1[0];
        assert!(quarter > 0.0 && quarter < 0.05, "{quarter}");
    }

    #[test]
    fn what_cannot_run_is_refused_with_its_reason() {
        let mut far = HOME;
        far[1] = -7.0;
        let e = path(&message(&JOINT_NAMES, &[(2.0, far)])).expect_err("past a limit");
        assert!(e.to_string().contains("shoulder_lift_joint"), "{e}");
        assert_eq!(e.code(), -1);
        let e = path(&message(&JOINT_NAMES[..5], &[(1.0, HOME)])).expect_err("five names");
        assert_eq!(e.code(), -2);
        let mut quick = HOME;
        quick[0] = 2.0;
        let e = path(&message(&JOINT_NAMES, &[(0.1, quick)])).expect_err("too fast");
        assert!(e.to_string().contains("speed"), "{e}");
        let e = path(&message(&JOINT_NAMES, &[(1.0, HOME), (1.0, HOME)])).expect_err("same time");
        assert!(e.to_string().contains("points[1].time_from_start"), "{e}");
        let e = path(&message(&JOINT_NAMES, &[(0.0, quick)])).expect_err("a jump");
        assert!(matches!(e, TrajectoryError::Jump { .. }), "{e}");
        assert_eq!(
            path(&message(&JOINT_NAMES, &[])),
            Err(TrajectoryError::Empty)
        );
    }
}
