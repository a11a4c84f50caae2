//! Going down with a moving object: the tool hovers over where the object will be when the
//! descent begins, goes down along with it on a line that ends over it at the meeting time,
//! and rides on with it at the belt's speed while the fingers close, so that nothing runs into
//! fingers that stand still. One blended path, planned and checked before it is sent.

use super::Cell;
use super::pick::StepFailure;
use crate::cell::clock::Clock;
use crate::cell::events::{Observer, PickStage};
use crate::cell::grasp::Grasp;
use crate::cell::plan::{Step, tool_down};
use crate::cell::sight::Sighting;
use nalgebra::Vector3;
use twinpick_perception::Camera;
use twinpick_robot::{Arm, Gripper, PathMove, PathTarget};

/// A straight move's time over `length` at cruise speed `v` and acceleration `a`, seconds.
fn line_time(length: f64, v: f64, a: f64) -> f64 {
    if length >= v * v / a {
        length / v + v / a
    } else {
        2.0 * (length / a).sqrt()
    }
}

fn descend_failure(reason: impl ToString) -> StepFailure {
    StepFailure::at(PickStage::Descend, reason)
}

impl<C: Camera, A: Arm, G: Gripper, K: Clock> Cell<'_, C, A, G, K> {
    /// Down onto `sighting`, which will be under `grasp` at `at` moving at `velocity`, and on
    /// with it for `tracking.follow_s` while the fingers close.
    pub(super) fn follow_down(
        &mut self,
        sighting: &Sighting,
        grasp: &Grasp,
        at: f64,
        velocity: Vector3<f64>,
        observer: &mut dyn Observer,
    ) -> Result<(), StepFailure> {
        let m = self.config.motion;
        let t = self.config.tracking;
        let (h, down_speed) = (m.approach_height_m, m.fast_linear_speed_mps);
        let belt_speed = velocity.norm();
        // The descent's length grows with its time, the way the object goes on meanwhile.
        let mut descent_s = 0.0;
        for _ in 0..4 {
            let length = h.hypot(belt_speed * descent_s);
            descent_s = line_time(length, down_speed, m.linear_acceleration_mps2);
        }
        let down_at = grasp.tcp_m;
        let hover = down_at - velocity * descent_s + Vector3::z() * h;
        let ride_to = down_at + velocity * t.follow_s;
        let q = self.arm.joint_positions().map_err(descend_failure)?;
        let (over, q_over) = self
            .planner
            .line(q, &tool_down(hover, grasp.yaw_rad), m.fast_linear_speed_mps)
            .map_err(|e| descend_failure(format!("over the object's way: {e}")))?;
        let blend_m = 0.01_f64.min(0.45 * belt_speed * t.follow_s).min(0.45 * h);
        let moves = [
            PathMove {
                target: PathTarget::Line {
                    tcp: tool_down(down_at, grasp.yaw_rad),
                    max_speed_mps: down_speed,
                },
                blend_m,
            },
            PathMove {
                target: PathTarget::Line {
                    tcp: tool_down(ride_to, grasp.yaw_rad),
                    max_speed_mps: belt_speed.max(0.005),
                },
                blend_m: 0.0,
            },
        ];
        let path = self
            .planner
            .checked_path(q_over, &moves, m.speed_scale)
            .map_err(|e| descend_failure(format!("down with the object: {e}")))?;
        self.make(&over, PickStage::Descend, observer)?;
        let widest = sighting
            .half_long_m
            .max(sighting.half_across_m)
            .max(sighting.sphere_radius_m.unwrap_or(0.0));
        let meet_s = self.config.gripper.time_to_meet_s(widest);
        // The fingers meet it just after the TCP is down; where they close faster than the
        // descent takes, they start with it.
        let start_at = at - descent_s;
        let close_at = (at - (meet_s - m.close_margin_s).max(0.0)).min(start_at);
        let late = self.clock.now_s() - close_at;
        if late > 0.1 {
            return Err(descend_failure(format!(
                "over the object's way {late:.2} s after the descent had to begin"
            )));
        }
        self.clock.wait(close_at - self.clock.now_s());
        self.gripper
            .start_close(self.config.grasp.force_n)
            .map_err(descend_failure)?;
        self.clock.wait(start_at - self.clock.now_s());
        self.make_path(&moves, Some(&path), PickStage::Descend, observer)
    }

    /// A line straight up by the approach height from where the TCP is.
    pub(super) fn lift_from_here(&mut self) -> Result<Step, StepFailure> {
        let m = self.config.motion;
        let failure = |reason: String| StepFailure::at(PickStage::Lift, reason);
        let q = self
            .arm
            .joint_positions()
            .map_err(|e| failure(e.to_string()))?;
        let mut up = self.planner.tcp_of(&q);
        up.translation.vector.z += m.approach_height_m;
        self.planner
            .line(q, &up, m.linear_speed_mps)
            .map(|(step, _)| step)
            .map_err(|e| failure(format!("lift: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::line_time;

    #[test]
    fn a_line_s_time_is_its_ramps_and_its_cruise() {
        // 0.12 m at 1 m/s and 4 m/s²: never reaches 1 m/s, so a ramp up and one down.
        assert!((line_time(0.12, 1.0, 4.0) - 2.0 * 0.03_f64.sqrt()).abs() < 1e-12);
        // 1 m: a quarter second up, 0.75 m of cruise, a quarter second down.
        assert!((line_time(1.0, 1.0, 4.0) - 1.25).abs() < 1e-12);
    }
}
