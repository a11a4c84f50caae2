//! The safety envelope every plan must stay in: joint limits, a workspace box, a floor under
//! the TCP (the belt), and caps on TCP and joint speed. A plan that would leave it is refused
//! with the limit and by how much; nothing is clipped.

use crate::error::{Error, Result};
use crate::motion::DynamicLimits;
use crate::ur::{JointLimits, UrParameters, forward};
use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SafetyEnvelope {
    pub joint_limits: JointLimits,
    /// The TCP stays inside this box of the base frame, metres.
    pub workspace_min_m: [f64; 3],
    pub workspace_max_m: [f64; 3],
    /// Lowest TCP height in the base frame (the belt's surface plus a margin), metres.
    pub min_tcp_height_m: f64,
    /// Fastest TCP speed, m/s.
    pub max_tcp_speed_mps: f64,
    /// Fastest joint speeds, rad/s.
    pub max_joint_speed: [f64; 6],
}

impl Default for SafetyEnvelope {
    /// The UR10's joint limits and velocities, a 2.6 m box around its 1.3 m reach, the base
    /// plane as the floor, 1 m/s at the TCP.
    fn default() -> Self {
        SafetyEnvelope {
            joint_limits: JointLimits::UR10,
            workspace_min_m: [-1.3, -1.3, -0.2],
            workspace_max_m: [1.3, 1.3, 1.5],
            min_tcp_height_m: 0.0,
            max_tcp_speed_mps: 1.0,
            max_joint_speed: DynamicLimits::UR10.max_velocity,
        }
    }
}

impl SafetyEnvelope {
    /// Checks a sampled joint path `(t, q)` with `tool0_from_tcp` the gripper's TCP offset.
    pub fn check(
        &self,
        params: &UrParameters,
        tool0_from_tcp: &Isometry3<f64>,
        path: &[(f64, [f64; 6])],
    ) -> Result<()> {
        let axes = ["x", "y", "z"];
        let mut last: Option<(f64, [f64; 6], Point3<f64>)> = None;
        for &(t, q) in path {
            let bounds = self.joint_limits.lower.iter().zip(&self.joint_limits.upper);
            for (j, (&qj, (&lo, &hi))) in q.iter().zip(bounds).enumerate() {
                if qj < lo || qj > hi {
                    let by = if qj < lo { lo - qj } else { qj - hi };
                    return Err(Error::LimitViolation(format!(
                        "joint {} at {qj:.4} rad at t = {t:.3} s, {by:.4} rad beyond its limit [{lo:.4}, {hi:.4}]",
                        j + 1
                    )));
                }
            }
            let tcp = (forward(params, &q) * tool0_from_tcp) * Point3::origin();
            for k in 0..3 {
                if tcp[k] < self.workspace_min_m[k] || tcp[k] > self.workspace_max_m[k] {
                    let by =
                        (self.workspace_min_m[k] - tcp[k]).max(tcp[k] - self.workspace_max_m[k]);
                    return Err(Error::LimitViolation(format!(
                        "TCP {} = {:.4} m at t = {t:.3} s, {by:.4} m outside the workspace box",
                        axes[k], tcp[k]
                    )));
                }
            }
            if tcp.z < self.min_tcp_height_m {
                return Err(Error::LimitViolation(format!(
                    "TCP at height {:.4} m at t = {t:.3} s, {:.4} m below the minimum {:.4} m",
                    tcp.z,
                    self.min_tcp_height_m - tcp.z,
                    self.min_tcp_height_m
                )));
            }
            if let Some((t0, q0, p0)) = last
                && t > t0
            {
                let dt = t - t0;
                let speed = (tcp - p0).norm() / dt;
                if speed > self.max_tcp_speed_mps * (1.0 + 1e-9) {
                    return Err(Error::LimitViolation(format!(
                        "TCP speed {speed:.3} m/s at t = {t:.3} s, {:.3} m/s above the cap",
                        speed - self.max_tcp_speed_mps
                    )));
                }
                for j in 0..6 {
                    let w = (q[j] - q0[j]).abs() / dt;
                    if w > self.max_joint_speed[j] * (1.0 + 1e-9) {
                        return Err(Error::LimitViolation(format!(
                            "joint {} speed {w:.3} rad/s at t = {t:.3} s, {:.3} rad/s above its cap",
                            j + 1,
                            w - self.max_joint_speed[j]
                        )));
                    }
                }
            }
            last = Some((t, q, tcp));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::plan_joint_move;

    const HOME: [f64; 6] = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0];

    #[test]
    fn a_planned_move_inside_passes_and_each_limit_is_named() {
        let p = UrParameters::UR10;
        let tcp = Isometry3::translation(0.0, 0.0, 0.15);
        let env = SafetyEnvelope::default();
        let goal = [0.5, -1.4, 1.4, -1.57, -1.57, 0.3];
        let path = plan_joint_move(HOME, goal, &DynamicLimits::UR10, 0.3)
            .expect("plans")
            .samples(0.01);
        env.check(&p, &tcp, &path).expect("inside the envelope");

        let high_floor = SafetyEnvelope {
            min_tcp_height_m: 2.0,
            workspace_max_m: [3.0; 3],
            ..env
        };
        let err = high_floor.check(&p, &tcp, &path).unwrap_err().to_string();
        assert!(err.contains("below the minimum"), "{err}");
        let home_x = ((forward(&p, &HOME) * tcp) * Point3::origin()).x;
        let small_box = SafetyEnvelope {
            workspace_max_m: [home_x - 0.01, 1.3, 1.5],
            ..env
        };
        let err = small_box.check(&p, &tcp, &path).unwrap_err().to_string();
        assert!(
            err.contains("TCP x") && err.contains("outside the workspace box"),
            "{err}"
        );
        let beyond = [(0.0, [0.0, -1.57, 3.5, -1.57, -1.57, 0.0])];
        let err = env.check(&p, &tcp, &beyond).unwrap_err().to_string();
        assert!(
            err.contains("joint 3") && err.contains("0.3584 rad beyond"),
            "{err}"
        );
        let fast = plan_joint_move(HOME, goal, &DynamicLimits::UR10, 1.0)
            .expect("plans")
            .samples(0.01);
        let slow_cap = SafetyEnvelope {
            max_tcp_speed_mps: 0.05,
            ..env
        };
        let err = slow_cap.check(&p, &tcp, &fast).unwrap_err().to_string();
        assert!(err.contains("above the cap"), "{err}");
    }
}
