//! Joint-space moves with synchronised trapezoidal velocity profiles: every joint starts and
//! stops together, none exceeds its velocity or acceleration limit (times a global speed
//! scale; the paper's cell ran at 30 %).

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Velocity and acceleration limits per joint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicLimits {
    /// rad/s.
    pub max_velocity: [f64; 6],
    /// rad/s².
    pub max_acceleration: [f64; 6],
}

impl DynamicLimits {
    /// UR10: 120°/s on the base and shoulder, 180°/s on the others (ROS-I `joint_limits.yaml`).
    /// UR publishes no acceleration limits; 4 rad/s² is well inside what the controller's
    /// `movej` accepts (its clamp is 40) and what a loaded arm does smoothly.
    pub const UR10: DynamicLimits = DynamicLimits {
        max_velocity: [2.0 * PI / 3.0, 2.0 * PI / 3.0, PI, PI, PI, PI],
        max_acceleration: [4.0; 6],
    };
}

/// One joint's trapezoid: accelerate for `ta`, cruise at `v` until `duration − ta`, decelerate.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Profile {
    start: f64,
    distance: f64,
    v: f64,
    a: f64,
    ta: f64,
}

impl Profile {
    fn position(&self, t: f64, duration: f64) -> f64 {
        let sign = self.distance.signum();
        let (v, a, ta) = (self.v, self.a, self.ta);
        let s = if self.distance == 0.0 || duration == 0.0 || t <= 0.0 {
            0.0
        } else if t < ta {
            0.5 * a * t * t
        } else if t < duration - ta {
            0.5 * a * ta * ta + v * (t - ta)
        } else if t < duration {
            let r = duration - t;
            self.distance.abs() - 0.5 * a * r * r
        } else {
            self.distance.abs()
        };
        self.start + sign * s
    }

    fn velocity(&self, t: f64, duration: f64) -> f64 {
        let sign = self.distance.signum();
        let s = if self.distance == 0.0 || t <= 0.0 || t >= duration {
            0.0
        } else if t < self.ta {
            self.a * t
        } else if t < duration - self.ta {
            self.v
        } else {
            self.a * (duration - t)
        };
        sign * s
    }
}

/// A planned joint move: `position(t)` for t in `[0, duration_secs]`.
#[derive(Debug, Clone, PartialEq)]
pub struct JointTrajectory {
    pub start: [f64; 6],
    pub goal: [f64; 6],
    pub duration_secs: f64,
    profiles: [Profile; 6],
}

impl JointTrajectory {
    pub fn position(&self, t: f64) -> [f64; 6] {
        [0, 1, 2, 3, 4, 5].map(|j| self.profiles[j].position(t, self.duration_secs))
    }

    pub fn velocity(&self, t: f64) -> [f64; 6] {
        [0, 1, 2, 3, 4, 5].map(|j| self.profiles[j].velocity(t, self.duration_secs))
    }

    /// Positions every `dt_secs`, the last exactly at the goal.
    pub fn samples(&self, dt_secs: f64) -> Vec<(f64, [f64; 6])> {
        let steps = (self.duration_secs / dt_secs).ceil().max(1.0) as usize;
        (0..=steps)
            .map(|k| {
                let t = (k as f64 * dt_secs).min(self.duration_secs);
                (t, self.position(t))
            })
            .collect()
    }
}

/// Shortest time for one joint to travel `d` (>= 0) at limits v, a.
fn min_time(d: f64, v: f64, a: f64) -> f64 {
    if d <= 0.0 {
        return 0.0;
    }
    if d >= v * v / a {
        d / v + v / a
    } else {
        2.0 * (d / a).sqrt()
    }
}

/// Plans `start → goal` so that all joints arrive together at the slowest joint's time.
pub fn plan_joint_move(
    start: [f64; 6],
    goal: [f64; 6],
    limits: &DynamicLimits,
    speed_scale: f64,
) -> Result<JointTrajectory> {
    if !(speed_scale > 0.0 && speed_scale <= 1.0) {
        return Err(Error::LimitViolation(format!(
            "speed scale must be in (0, 1], got {speed_scale}"
        )));
    }
    if start.iter().chain(&goal).any(|v| !v.is_finite()) {
        return Err(Error::LimitViolation("joint targets must be finite".into()));
    }
    // Scaling velocity by s and acceleration by s² scales time by 1/s, as a speed slider does.
    let v: [f64; 6] = [0, 1, 2, 3, 4, 5].map(|j| limits.max_velocity[j] * speed_scale);
    let a: [f64; 6] =
        [0, 1, 2, 3, 4, 5].map(|j| limits.max_acceleration[j] * speed_scale * speed_scale);
    let d: [f64; 6] = [0, 1, 2, 3, 4, 5].map(|j| goal[j] - start[j]);
    let duration = (0..6)
        .map(|j| min_time(d[j].abs(), v[j], a[j]))
        .fold(0.0, f64::max);
    let profiles = [0, 1, 2, 3, 4, 5].map(|j| {
        let dist = d[j].abs();
        if dist == 0.0 || duration == 0.0 {
            return Profile {
                start: start[j],
                distance: d[j],
                v: 0.0,
                a: a[j],
                ta: 0.0,
            };
        }
        // Cruise velocity that covers `dist` in `duration` with acceleration a: the smaller root
        // of v² − a·T·v + a·d = 0 (real because T is at least this joint's own minimum time).
        let disc = (a[j] * duration).powi(2) - 4.0 * a[j] * dist;
        let vj = 0.5 * (a[j] * duration - disc.max(0.0).sqrt());
        Profile {
            start: start[j],
            distance: d[j],
            v: vj,
            a: a[j],
            ta: vj / a[j],
        }
    });
    Ok(JointTrajectory {
        start,
        goal,
        duration_secs: duration,
        profiles,
    })
}

/// A controller's `movej(q, a, v)`: the leading axis (the one with the farthest to go) at
/// acceleration `a` and speed `v`, the others arriving with it. What the twin runs when a
/// client sends `movej`.
pub fn plan_movej(start: [f64; 6], goal: [f64; 6], a: f64, v: f64) -> Result<JointTrajectory> {
    if !(a > 0.0 && a.is_finite() && v > 0.0 && v.is_finite()) {
        return Err(Error::LimitViolation(format!(
            "movej needs a and v above 0, got a = {a}, v = {v}"
        )));
    }
    let limits = DynamicLimits {
        max_velocity: [v; 6],
        max_acceleration: [a; 6],
    };
    plan_joint_move(start, goal, &limits, 1.0)
}

/// The `a` and `v` a client sends with `movej` so that no joint exceeds its own limits (times
/// `speed_scale`) while the leading axis goes as fast as they allow.
///
/// Under [`plan_movej`] a joint with a shorter way than the leading one cruises at most at `v`
/// times the ratio of the two distances (the cruise speed grows convexly with distance at a
/// fixed time), so capping `v` by each joint's limit over that ratio keeps every joint in its.
pub fn movej_arguments(
    start: [f64; 6],
    goal: [f64; 6],
    limits: &DynamicLimits,
    speed_scale: f64,
) -> (f64, f64) {
    let d: [f64; 6] = [0, 1, 2, 3, 4, 5].map(|j| (goal[j] - start[j]).abs());
    let lead = d.iter().copied().fold(0.0, f64::max);
    let mut v = f64::INFINITY;
    for (dj, vmax) in d.iter().zip(&limits.max_velocity) {
        if *dj > 0.0 {
            v = v.min(vmax * lead / dj);
        }
    }
    if !v.is_finite() {
        v = limits
            .max_velocity
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
    }
    let a = limits
        .max_acceleration
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    (a * speed_scale * speed_scale, v * speed_scale)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn slowest_joint_sets_the_time_and_all_arrive_together() {
        let limits = DynamicLimits::UR10;
        let start = [0.0; 6];
        let goal = [1.0, -0.5, 0.2, 0.0, 2.0, -3.0];
        let traj = plan_joint_move(start, goal, &limits, 1.0).expect("plans");
        // Joint 6 (3 rad at π rad/s, 4 rad/s²) is the slowest: 3/π + π/4.
        let expect = 3.0 / PI + PI / 4.0;
        assert!(
            (traj.duration_secs - expect).abs() < 1e-9,
            "{}",
            traj.duration_secs
        );
        let end = traj.position(traj.duration_secs);
        assert!((0..6).all(|j| (end[j] - goal[j]).abs() < 1e-9), "{end:?}");
        assert_eq!(traj.position(0.0), start);
    }

    #[test]
    fn speed_scale_stretches_time() {
        let limits = DynamicLimits::UR10;
        let goal = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let full = plan_joint_move([0.0; 6], goal, &limits, 1.0).expect("plans");
        let slow = plan_joint_move([0.0; 6], goal, &limits, 0.3).expect("plans");
        assert!((slow.duration_secs * 0.3 - full.duration_secs).abs() < 1e-9);
        assert!(plan_joint_move([0.0; 6], goal, &limits, 0.0).is_err());
        assert!(plan_joint_move([0.0; 6], goal, &limits, 1.5).is_err());
    }

    proptest! {
        #[test]
        fn a_movej_with_the_client_arguments_keeps_every_joint_in_its_limits(
            start in prop::array::uniform6(-6.0f64..6.0),
            goal in prop::array::uniform6(-6.0f64..6.0),
            scale in 0.05f64..1.0,
        ) {
            let limits = DynamicLimits::UR10;
            let (a, v) = movej_arguments(start, goal, &limits, scale);
            let traj = plan_movej(start, goal, a, v).expect("plans");
            let end = traj.position(traj.duration_secs);
            prop_assert!((0..6).all(|j| (end[j] - goal[j]).abs() < 1e-9));
            for k in 0..=400 {
                let vel = traj.velocity(k as f64 * traj.duration_secs / 400.0);
                for (j, (v, vmax)) in vel.iter().zip(&limits.max_velocity).enumerate() {
                    prop_assert!(v.abs() <= vmax * scale + 1e-9, "joint {} at {}", j, v);
                }
            }
        }

        #[test]
        fn limits_hold_and_the_goal_is_reached(
            start in prop::array::uniform6(-6.0f64..6.0),
            goal in prop::array::uniform6(-6.0f64..6.0),
            scale in 0.05f64..1.0,
        ) {
            let limits = DynamicLimits::UR10;
            let traj = plan_joint_move(start, goal, &limits, scale).expect("plans");
            let end = traj.position(traj.duration_secs);
            prop_assert!((0..6).all(|j| (end[j] - goal[j]).abs() < 1e-9));
            let dt = traj.duration_secs / 400.0;
            let mut last = traj.velocity(0.0);
            for k in 1..=400 {
                let t = k as f64 * dt;
                let v = traj.velocity(t);
                for j in 0..6 {
                    prop_assert!(v[j].abs() <= limits.max_velocity[j] * scale + 1e-9);
                    // Finite-difference acceleration, with slack for the sampling of the corners.
                    prop_assert!((v[j] - last[j]).abs() <= limits.max_acceleration[j] * scale * scale * dt + 1e-9);
                }
                last = v;
            }
        }
    }
}
