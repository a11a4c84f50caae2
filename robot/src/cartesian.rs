//! Straight-line TCP moves: position interpolated linearly, orientation by slerp, timed by a
//! trapezoidal profile along the path, and turned into joint waypoints by IK at every step,
//! each solution taken nearest the previous one. The IK branch (shoulder, elbow, wrist) must
//! not change along the line: a flip means the line crosses a singularity, and is refused.

use crate::error::{Error, Result};
use crate::motion::DynamicLimits;
use crate::ur::{JointLimits, UrParameters, branch, forward, inverse_nearest};
use nalgebra::Isometry3;

/// Parameters of a linear move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearMove {
    /// Cruise speed of the TCP, m/s.
    pub max_speed_mps: f64,
    /// TCP acceleration, m/s².
    pub max_acceleration_mps2: f64,
    /// Path step between IK waypoints, metres.
    pub step_m: f64,
    /// A rotation of 1 rad counts as this many metres of path (so pure rotations take time).
    pub rotation_radius_m: f64,
}

impl Default for LinearMove {
    fn default() -> Self {
        LinearMove {
            max_speed_mps: 0.25,
            max_acceleration_mps2: 1.0,
            step_m: 0.005,
            rotation_radius_m: 0.1,
        }
    }
}

impl LinearMove {
    /// A move at this cruise speed (m/s) and acceleration (m/s²), as URScript's `movel` takes
    /// `v` and `a`, with the default path step.
    pub fn at(max_speed_mps: f64, max_acceleration_mps2: f64) -> Self {
        LinearMove {
            max_speed_mps,
            max_acceleration_mps2,
            ..LinearMove::default()
        }
    }
}

/// Largest joint change between neighbouring waypoints that still counts as continuous.
const MAX_STEP_RAD: f64 = 0.3;

/// Joint waypoints `(t, q)` moving `tool0` from `forward(start)` to `goal` in a straight line.
pub fn plan_linear_move(
    params: &UrParameters,
    limits: &JointLimits,
    dynamics: &DynamicLimits,
    start: [f64; 6],
    goal: &Isometry3<f64>,
    motion: &LinearMove,
) -> Result<Vec<(f64, [f64; 6])>> {
    let from = forward(params, &start);
    let dp = goal.translation.vector - from.translation.vector;
    let angle = (from.rotation.inverse() * goal.rotation).angle();
    let length = dp.norm().max(angle * motion.rotation_radius_m);
    if length < 1e-9 {
        return Ok(vec![(0.0, start)]);
    }
    let (v, a) = (motion.max_speed_mps, motion.max_acceleration_mps2);
    let (ta, duration) = if length >= v * v / a {
        (v / a, length / v + v / a)
    } else {
        let ta = (length / a).sqrt();
        (ta, 2.0 * ta)
    };
    let cruise = a * ta;
    let s_at = |t: f64| -> f64 {
        let d = if t < ta {
            0.5 * a * t * t
        } else if t < duration - ta {
            0.5 * a * ta * ta + cruise * (t - ta)
        } else {
            length - 0.5 * a * (duration - t).powi(2)
        };
        (d / length).clamp(0.0, 1.0)
    };
    // Waypoints every `step_m` of path at cruise speed (finer in time where it is slower).
    let steps = (length / motion.step_m).ceil().max(1.0) as usize;
    tool_waypoints(params, limits, dynamics, start, duration, steps, |t| {
        let s = s_at(t);
        let pose = Isometry3::from_parts(
            (from.translation.vector + dp * s).into(),
            from.rotation.slerp(&goal.rotation, s),
        );
        (pose, s)
    })
}

/// Joint waypoints at `steps` even times over `duration`, `tool0` where `pose_at(t)` puts it
/// (with the fraction of the path it has covered, for the messages): each IK solution nearest
/// the one before, refused where the path crosses a singularity or a joint would turn faster
/// than its limit.
pub(crate) fn tool_waypoints(
    params: &UrParameters,
    limits: &JointLimits,
    dynamics: &DynamicLimits,
    start: [f64; 6],
    duration: f64,
    steps: usize,
    pose_at: impl Fn(f64) -> (Isometry3<f64>, f64),
) -> Result<Vec<(f64, [f64; 6])>> {
    let dt = duration / steps as f64;
    let start_branch = branch(params, &start);
    let mut q = start;
    let mut out = vec![(0.0, start)];
    for k in 1..=steps {
        let t = (k as f64 * dt).min(duration);
        let (pose, s) = pose_at(t);
        let next = inverse_nearest(params, limits, &pose, &q).map_err(|e| match e {
            Error::Unreachable(m) | Error::Singular(m) => Error::Unreachable(format!(
                "the line leaves the reachable set at {:.1} % of its length: {m}",
                100.0 * s
            )),
            other => other,
        })?;
        if branch(params, &next) != start_branch {
            return Err(Error::Singular(format!(
                "the IK branch flips at {:.1} % of the line: it crosses a singularity",
                100.0 * s
            )));
        }
        // Near a singularity the nearest solution can jump (joints 4 and 6 by half a turn)
        // between neighbouring waypoints: a discontinuity, whatever the speed limits.
        if let Some(j) = (0..6).find(|&j| (next[j] - q[j]).abs() > MAX_STEP_RAD) {
            return Err(Error::Singular(format!(
                "joint {} jumps by {:.2} rad between waypoints at {:.1} % of the line: it passes a singularity",
                j + 1,
                (next[j] - q[j]).abs(),
                100.0 * s
            )));
        }
        for j in 0..6 {
            let w = (next[j] - q[j]).abs() / dt;
            if w > dynamics.max_velocity[j] {
                return Err(Error::LimitViolation(format!(
                    "joint {} would turn at {w:.2} rad/s at {:.1} % of the line, above its {:.2} rad/s; slow the move down",
                    j + 1,
                    100.0 * s,
                    dynamics.max_velocity[j]
                )));
            }
        }
        q = next;
        out.push((t, q));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    const START: [f64; 6] = [0.3, -1.4, 1.6, -1.8, -1.57, 0.2];

    #[test]
    fn the_tcp_stays_on_the_line_and_ends_on_the_goal() {
        let p = UrParameters::UR10;
        let from = forward(&p, &START);
        let goal = Isometry3::from_parts(
            (from.translation.vector + Vector3::new(0.0, 0.0, -0.2)).into(),
            from.rotation,
        );
        let path = plan_linear_move(
            &p,
            &JointLimits::UR10,
            &DynamicLimits::UR10,
            START,
            &goal,
            &LinearMove::default(),
        )
        .expect("plans");
        let end = forward(&p, &path.last().expect("waypoints").1);
        assert!((end.translation.vector - goal.translation.vector).norm() < 1e-9);
        for (_, q) in &path {
            let off = forward(&p, q).translation.vector - from.translation.vector;
            assert!(off.x.abs() < 1e-9 && off.y.abs() < 1e-9, "{off:?}");
        }
        // 0.2 m at 0.25 m/s with 1 m/s² ramps: 0.8 s + 0.25 s.
        let duration = path.last().expect("waypoints").0;
        assert!((duration - 1.05).abs() < 1e-9, "{duration}");
    }

    #[test]
    fn a_line_through_the_wrist_singularity_is_refused() {
        let p = UrParameters::UR10;
        // Rotating the tool about its own y axis by 1.2 rad carries joint 5 through zero.
        let start = [0.3, -1.4, 1.6, -1.8, 0.6, 0.2];
        let from = forward(&p, &start);
        let goal = Isometry3::from_parts(
            from.translation,
            from.rotation * nalgebra::UnitQuaternion::from_euler_angles(0.0, 1.2, 0.0),
        );
        let plan = |dynamics: &DynamicLimits| {
            plan_linear_move(
                &p,
                &JointLimits::UR10,
                dynamics,
                start,
                &goal,
                &LinearMove::default(),
            )
        };
        // With the real limits the wrist's joints run too fast before the singularity is reached.
        match plan(&DynamicLimits::UR10) {
            Err(Error::LimitViolation(m)) => assert!(m.contains("rad/s"), "{m}"),
            other => panic!("expected a joint speed refusal, got {other:?}"),
        }
        // Without speed limits the branch flip itself is caught.
        let unbounded = DynamicLimits {
            max_velocity: [1e9; 6],
            ..DynamicLimits::UR10
        };
        match plan(&unbounded) {
            Err(Error::Singular(m)) => assert!(m.contains("singularity"), "{m}"),
            other => panic!("expected a refused singularity, got {other:?}"),
        }
    }
}
