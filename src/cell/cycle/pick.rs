//! The pick's motions once a target is chosen: pre-grasp, descend (a last look first on a
//! running belt), close, lift, the grip checked, to the bin, release, retreat. A failed step
//! says where and why, and whether the arm stopped itself.

use super::{Cell, Target};
use crate::cell::clock::Clock;
use crate::cell::events::{CellEvent, Observer, PickStage};
use crate::cell::plan::{Step, tool_down};
use crate::cell::track::{LineFit, distance_to_segment};
use std::time::Instant;
use twinpick_perception::Camera;
use twinpick_robot::path::BlendedPath;
use twinpick_robot::{Arm, ArmError, Gripper, GripperError, GripperState, PathMove};

/// A failed step: where, why, and whether the arm stopped itself.
pub(super) struct StepFailure {
    pub(super) stage: PickStage,
    pub(super) reason: String,
    pub(super) protective_stop: bool,
}

impl StepFailure {
    /// A failure the arm did not stop itself for.
    pub(super) fn at(stage: PickStage, reason: impl ToString) -> StepFailure {
        StepFailure {
            stage,
            reason: reason.to_string(),
            protective_stop: false,
        }
    }
}

fn arm_failure(stage: PickStage) -> impl Fn(ArmError) -> StepFailure {
    move |e| StepFailure {
        stage,
        protective_stop: matches!(e, ArmError::ProtectiveStop(_)),
        reason: e.to_string(),
    }
}

fn gripper_failure(stage: PickStage) -> impl Fn(GripperError) -> StepFailure {
    move |e| StepFailure::at(stage, e)
}

impl<C: Camera, A: Arm, G: Gripper, K: Clock> Cell<'_, C, A, G, K> {
    fn send(&mut self, step: &Step) -> Result<(), ArmError> {
        let timeout = self.config.motion.move_timeout_s;
        match *step {
            Step::Joints { goal, .. } => {
                let speed = self.speed(self.config.motion.linear_speed_mps);
                self.arm.move_joints(goal, speed, timeout)
            }
            Step::Line { tcp, speed_mps, .. } => {
                self.arm.move_linear(tcp, self.speed(speed_mps), timeout)
            }
        }
    }

    /// A move of the pick, `go` sending it (`true`: again, after a protective stop). Stopped
    /// by a protective stop once the object is in hand (or let go), the cell unlocks and sends
    /// it again, as an operator resumes a program: the rest of the way is part of the path
    /// checked before the pick, and going home instead would carry the object off and drop it
    /// there. Before, the pick fails and the cell looks again.
    fn go(
        &mut self,
        stage: PickStage,
        observer: &mut dyn Observer,
        mut go: impl FnMut(&mut Self, bool) -> Result<(), ArmError>,
    ) -> Result<(), StepFailure> {
        let in_hand = matches!(
            stage,
            PickStage::Lift | PickStage::Transfer | PickStage::Release
        );
        self.heed_safety(observer).map_err(|e| StepFailure {
            stage,
            reason: e.to_string(),
            protective_stop: false,
        })?;
        match go(self, false) {
            Err(stop @ ArmError::ProtectiveStop(_)) if in_hand => {
                self.unlock_if_stopped(&stop, observer)
                    .map_err(|e| StepFailure {
                        stage,
                        reason: e.to_string(),
                        protective_stop: true,
                    })?;
                go(self, true).map_err(arm_failure(stage))
            }
            result => result.map_err(arm_failure(stage)),
        }
    }

    /// One step of the pick, sent again whole after a protective stop (see [`go`](Self::go)).
    pub(super) fn make(
        &mut self,
        step: &Step,
        stage: PickStage,
        observer: &mut dyn Observer,
    ) -> Result<(), StepFailure> {
        self.go(stage, observer, |cell, _| cell.send(step))
    }

    /// Moves along `moves` as one path; after a protective stop with the object in hand, the
    /// moves still ahead, from the one whose stretch of `planned` the arm stopped on.
    pub(super) fn make_path(
        &mut self,
        moves: &[PathMove],
        planned: Option<&BlendedPath>,
        stage: PickStage,
        observer: &mut dyn Observer,
    ) -> Result<(), StepFailure> {
        let m = self.config.motion;
        let speed = self.speed(m.fast_linear_speed_mps);
        self.go(stage, observer, |cell, again| {
            let from = if again {
                let q = cell.arm.joint_positions()?;
                planned.map_or(0, |p| p.ahead_of(&q))
            } else {
                0
            };
            cell.arm.move_path(&moves[from..], speed, m.move_timeout_s)
        })
    }

    /// Whether the fingers, told to close as the descent begins, would still be short of the
    /// object's widest extent when the TCP is down.
    fn closes_on_the_way_down(&self, target: &Target) -> bool {
        let m = self.config.motion;
        let s = &target.sighting;
        let widest = s
            .sphere_radius_m
            .unwrap_or_else(|| s.half_long_m.hypot(s.half_across_m));
        m.close_during_descent
            && self.config.gripper.time_to_meet_s(widest) - m.close_margin_s
                >= target.plan.descend.duration_s()
    }

    /// The fingers open: at once, or told to and left to it when the arm may leave meanwhile.
    fn release_grip(&mut self, stage: PickStage) -> Result<(), StepFailure> {
        if self.config.motion.leave_while_opening {
            self.gripper.start_open().map_err(gripper_failure(stage))
        } else {
            self.gripper
                .open(self.config.motion.gripper_timeout_s)
                .map(|_| ())
                .map_err(gripper_failure(stage))
        }
    }

    pub(super) fn pick(
        &mut self,
        target: &Target,
        observer: &mut dyn Observer,
    ) -> Result<(), StepFailure> {
        let m = self.config.motion;
        let plan = &target.plan;
        self.release_grip(PickStage::PreGrasp)?;
        if plan.approach_is_a_path() && !self.config.tracking.enabled {
            let moves = plan.approach_moves();
            self.make_path(
                &moves,
                plan.approach.as_ref(),
                PickStage::PreGrasp,
                observer,
            )?;
        } else {
            if let Some(rise) = &plan.rise {
                self.make(rise, PickStage::PreGrasp, observer)?;
            }
            self.make(&plan.to_high, PickStage::PreGrasp, observer)?;
            self.make(&plan.to_pre_grasp, PickStage::PreGrasp, observer)?;
        }
        // Told to open as the arm left the bin, the fingers are open by now; not down on an
        // object before they are.
        if m.leave_while_opening {
            self.gripper
                .open(m.gripper_timeout_s)
                .map_err(gripper_failure(PickStage::PreGrasp))?;
        }
        observer.event(&CellEvent::AtPreGrasp {
            time_s: self.clock.now_s(),
        });
        let mut followed = false;
        match (target.intercept_s, target.velocity) {
            (Some(at), Some(v)) => followed = self.descend_to_meet(target, at, v, observer)?,
            _ => {
                if self.closes_on_the_way_down(target) {
                    self.gripper
                        .start_close(self.config.grasp.force_n)
                        .map_err(gripper_failure(PickStage::Descend))?;
                }
                self.make(&plan.descend, PickStage::Descend, observer)?
            }
        }
        if let Some(at) = target.intercept_s.filter(|_| !followed) {
            let meet = self.config.gripper.time_to_meet_s(
                target
                    .sighting
                    .half_across_m
                    .min(target.sighting.half_long_m),
            );
            let lead = meet + self.config.tracking.close_lead_s;
            let wait = at - lead - self.clock.now_s();
            if wait < -0.5 {
                return Err(StepFailure {
                    stage: PickStage::Descend,
                    reason: format!("arrived {:.2} s after the object passed", -wait),
                    protective_stop: false,
                });
            }
            self.clock.wait(wait.max(0.0));
        }
        observer.event(&CellEvent::AtGrasp {
            time_s: self.clock.now_s(),
            riding: followed,
        });
        let mut state = self
            .gripper
            .close(self.config.grasp.force_n, m.gripper_timeout_s)
            .map_err(gripper_failure(PickStage::Close))?;
        if state == GripperState::Open {
            // Fingers that never moved say the command was lost, not that the object was
            // missed (those close on nothing): once more, where the arm stands.
            observer.event(&CellEvent::CloseIgnored {
                time_s: self.clock.now_s(),
            });
            state = self
                .gripper
                .close(self.config.grasp.force_n, m.gripper_timeout_s)
                .map_err(gripper_failure(PickStage::Close))?;
        }
        if state != GripperState::Holding {
            return Err(StepFailure {
                stage: PickStage::Close,
                reason: "empty grip: the fingers closed on nothing".into(),
                protective_stop: false,
            });
        }
        if followed {
            // Gone down with the object, the fingers hold it downstream of where the plan met
            // it: straight up from there.
            let lift = self.lift_from_here()?;
            self.make(&lift, PickStage::Lift, observer)?;
        } else {
            self.make(&plan.lift, PickStage::Lift, observer)?;
        }
        self.check_grip(PickStage::Lift)?;
        observer.event(&CellEvent::Lifted {
            time_s: self.clock.now_s(),
        });
        let room_in_bin = |cell: &mut Self, observer: &mut dyn Observer| {
            cell.wait_for_bin(observer)
                .map_err(|e| StepFailure::at(PickStage::Transfer, e))
        };
        if plan.carry_is_blended() {
            // One path to the bin: its sensor is read before it leaves, with the object lifted.
            room_in_bin(self, observer)?;
            let moves = plan.carry_moves();
            self.make_path(&moves, plan.carry.as_ref(), PickStage::Transfer, observer)?;
            self.check_grip(PickStage::Transfer)?;
        } else {
            // The grip is checked after each move of the transfer: what slipped out is looked
            // for again from home at once, not after the rest of the way to the bin.
            for (k, step) in [&plan.clear, &plan.to_bin, &plan.lower]
                .into_iter()
                .enumerate()
            {
                if k == 2 {
                    // Over the bin, with the object in hand: it goes in only once there is room.
                    room_in_bin(self, observer)?;
                }
                self.make(step, PickStage::Transfer, observer)?;
                self.check_grip(PickStage::Transfer)?;
            }
        }
        self.release_grip(PickStage::Release)?;
        observer.event(&CellEvent::Released {
            time_s: self.clock.now_s(),
        });
        self.clock.wait(self.config.bin.settle_s);
        // Staying in the bin, the arm rises out of it as the next pick's first move.
        if !m.next_from_bin {
            self.make(&plan.retreat, PickStage::Release, observer)?;
        }
        Ok(())
    }

    /// Over the intercept, a last look: the object, now near the image's middle and still
    /// upstream of the arm, is located again in a few frames, and the grasp moved by as much as
    /// its predicted place at the intercept moved; then down.
    fn descend_to_meet(
        &mut self,
        target: &Target,
        at: f64,
        v: nalgebra::Vector3<f64>,
        observer: &mut dyn Observer,
    ) -> Result<bool, StepFailure> {
        let t = self.config.tracking;
        let m = self.config.motion;
        let failed = |reason: String| StepFailure {
            stage: PickStage::Descend,
            reason,
            protective_stop: false,
        };
        let planned = target.sighting.centre_m;
        let (track_id, mut seen) = target.track.clone().unwrap_or_default();
        let watched = seen.len();
        let last_watched = seen.last().map(|(_, p)| *p);
        // Something seen on the object's own path but not where its track puts it: the object
        // lags or leads its prediction (the belt stopped or changed speed, it was knocked).
        let mut off_its_track = false;
        for k in 0..t.refine_frames {
            if k > 0 {
                self.clock.wait(t.refine_interval_s);
            }
            let (_, sight) = self
                .capture_once(observer)
                .map_err(|e| failed(format!("last look: {e}")))?;
            let expected = planned - v * (at - sight.time_s);
            // Not held to whole depth as a decision is: the arm hovers over the intercept and
            // its depth shadow falls about the object, so the share of its box without depth
            // tells of the arm, not of holes over the object, which the gate around where its
            // track puts it keeps apart from anything else.
            let nearest = sight
                .sightings
                .iter()
                .filter(|s| !s.at_image_edge)
                .map(|s| (s.centre_m, (s.centre_m - expected).xy().norm()))
                .filter(|(_, d)| *d <= t.gate_m)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((centre, _)) = nearest {
                seen.push((sight.time_s, centre));
            } else if let Some(from) = last_watched {
                // Far enough off to be another speed, not a centroid pulled aside by the arm's
                // shadow or a finger in view: a quarter of the way it was to travel.
                let travel = (expected - from).xy().norm();
                let far_m = (2.0 * t.gate_m).max(0.25 * travel);
                let beyond = expected + (expected - from);
                off_its_track |= sight
                    .sightings
                    .iter()
                    .filter(|s| !s.at_image_edge)
                    .filter(|s| (s.centre_m - expected).xy().norm() >= far_m)
                    .any(|s| distance_to_segment(&s.centre_m, &from, &beyond) <= t.gate_m);
            }
        }
        // The watch and the last look together span seconds, where either alone spans a
        // fraction of one: the line through both carries a few millimetres of noise over the
        // last second, where the watch's velocity alone carries several percent.
        let along = v
            .try_normalize(1e-9)
            .unwrap_or_else(nalgebra::Vector3::zeros);
        let found = seen.len() - watched;
        let mut grasp = target.grasp;
        let mut moved = [0.0; 2];
        if found == 0 && off_its_track {
            // Going down on the prediction would be going down where the object is not.
            observer.event(&CellEvent::Refined {
                time_s: self.clock.now_s(),
                found,
                shift_m: [0.0; 2],
            });
            return Err(failed(
                "last look: the object was not where its track put it".into(),
            ));
        }
        let fit = match found {
            // Not seen at all (the arm over it, say): the watch's prediction stands.
            0 => None,
            _ => LineFit::of(&seen).map(|f| f.along(&along)),
        };
        if let Some(fit) = fit {
            self.learn_belt(&[(track_id, fit)], observer);
            let mut shift = fit.at(at) - planned;
            shift.z = 0.0;
            grasp.tcp_m += shift;
            moved = [shift.x, shift.y];
        }
        observer.event(&CellEvent::Refined {
            time_s: self.clock.now_s(),
            found,
            shift_m: moved,
        });
        if t.follow_belt {
            let velocity = fit.map_or(v, |f| f.velocity);
            self.follow_down(&target.sighting, &grasp, at, velocity, observer)?;
            return Ok(true);
        }
        let q = self
            .arm
            .joint_positions()
            .map_err(arm_failure(PickStage::Descend))?;
        let pre = grasp.tcp_m + nalgebra::Vector3::z() * m.approach_height_m;
        let started = Instant::now();
        let (over, q_over) = self
            .planner
            .line(q, &tool_down(pre, grasp.yaw_rad), m.fast_linear_speed_mps)
            .map_err(|e| failed(format!("correction: {e}")))?;
        let (down, _) = self
            .planner
            .line(
                q_over,
                &tool_down(grasp.tcp_m, grasp.yaw_rad),
                m.linear_speed_mps,
            )
            .map_err(|e| failed(format!("descend: {e}")))?;
        self.planning_s += started.elapsed().as_secs_f64();
        if observer.wants_detail() {
            observer.planned(&self.planner.tcp_path(q, [&over, &down]));
        }
        self.make(&over, PickStage::Descend, observer)?;
        self.make(&down, PickStage::Descend, observer)?;
        Ok(false)
    }

    fn check_grip(&mut self, stage: PickStage) -> Result<(), StepFailure> {
        match self.gripper.state().map_err(gripper_failure(stage))? {
            GripperState::Holding => Ok(()),
            other => Err(StepFailure {
                stage,
                reason: format!("slip: the gripper reports {other:?} instead of holding"),
                protective_stop: false,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::cell::track::distance_to_segment;
    use nalgebra::Point3;

    #[test]
    fn a_point_is_measured_to_the_nearest_place_on_the_segment() {
        let (a, b) = (Point3::new(0.0, 0.0, 0.0), Point3::new(0.0, 1.0, 0.5));
        let d = |x: f64, y: f64| distance_to_segment(&Point3::new(x, y, 9.0), &a, &b);
        assert!((d(0.03, 0.5) - 0.03).abs() < 1e-12);
        assert!((d(0.0, 1.2) - 0.2).abs() < 1e-12);
        assert!((d(0.0, -0.1) - 0.1).abs() < 1e-12);
        assert_eq!(distance_to_segment(&b, &a, &a), 1.0);
    }
}
