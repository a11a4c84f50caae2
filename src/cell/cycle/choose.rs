//! Which object the cell goes for: on a still belt the nearest wanted one whose grasp and
//! whole pick plan (the moves to the bin and home among its neighbours included); on a running
//! belt the tracked one the arm can meet first, at the intercept.

use super::{Cell, CellError, Decided, FAILED_HERE_M, Target};
use crate::cell::blends::BlendInput;
use crate::cell::clock::Clock;
use crate::cell::events::{CellEvent, Observer};
use crate::cell::grasp::{Grasp, plan_grasp_among};
use crate::cell::intercept::{self, Belt, Meeting};
use crate::cell::plan::{PickPlan, Step, tool_yaw};
use crate::cell::refusal::{PlanStage, Unpickable};
use crate::cell::sight::{Sight, Sighting};
use crate::cell::track::{Gate, LineFit};
use crate::cell::workspace::Obstacle;
use std::time::Instant;
use twinpick_perception::Camera;
use twinpick_robot::{Arm, Gripper};

impl<C: Camera, A: Arm, G: Gripper, K: Clock> Cell<'_, C, A, G, K> {
    /// The wanted objects of a still frame, nearest the robot first, each with the grasp and
    /// plan it would get; the first that has both is the target, the rest are reported.
    pub(super) fn choose_still(
        &mut self,
        sight: &Sight,
        q: [f64; 6],
        observer: &mut dyn Observer,
    ) -> Option<Target> {
        let yaw_now = tool_yaw(&self.planner.tcp_of(&q));
        let mut order: Vec<usize> = (0..sight.sightings.len())
            .filter(|&i| self.wanted(&sight.sightings[i]))
            .collect();
        order.sort_by(|&a, &b| {
            let d = |i: usize| sight.sightings[i].centre_m.coords.xy().norm();
            d(a).total_cmp(&d(b))
        });
        for i in order {
            let target = &sight.sightings[i];
            let failures = self
                .failed_at
                .iter()
                .filter(|p| (*p - target.centre_m).xy().norm() < FAILED_HERE_M)
                .count();
            if failures >= self.config.max_failures_per_object {
                observer.event(&CellEvent::Skipped {
                    time_s: sight.time_s,
                    class: target.class_name(),
                    position_m: target.centre_m.coords.into(),
                    reason: format!("{failures} picks failed here already"),
                });
                continue;
            }
            let others: Vec<&Sighting> = sight
                .sightings
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, s)| s)
                .collect();
            let started = Instant::now();
            // The frame's hulls, built once when it was captured, less the target's own.
            let neighbours: Vec<Obstacle> = self
                .seen
                .iter()
                .flatten()
                .filter(|o| o.centre_m != target.centre_m)
                .cloned()
                .collect();
            let planned =
                self.plan_pick(q, target, &others, yaw_now, None)
                    .and_then(|(grasp, mut plan)| {
                        self.transfer_clears(&mut plan, &neighbours)?;
                        Ok((grasp, plan))
                    });
            self.planning_s += started.elapsed().as_secs_f64();
            match planned {
                Ok((grasp, plan)) => {
                    return Some(Target {
                        sighting: target.clone(),
                        grasp,
                        plan,
                        intercept_s: None,
                        velocity: None,
                        track: None,
                    });
                }
                Err(reason) => observer.event(&CellEvent::Skipped {
                    time_s: sight.time_s,
                    class: target.class_name(),
                    position_m: target.centre_m.coords.into(),
                    reason: reason.to_string(),
                }),
            }
        }
        None
    }

    /// The grasp of `target` among `others` (the wrist at `fixed_yaw`, or the first angle that
    /// clears) and every move of its pick from joints `q`.
    fn plan_pick(
        &self,
        q: [f64; 6],
        target: &Sighting,
        others: &[&Sighting],
        yaw_now: f64,
        fixed_yaw: Option<f64>,
    ) -> Result<(Grasp, PickPlan), Unpickable> {
        let grasp = plan_grasp_among(target, others, &self.config, yaw_now, fixed_yaw)?;
        let release = self.release_z(&grasp, target);
        let m = &self.config.motion;
        // On a running belt the approach ends in a last look at the pre-grasp, timed by the
        // unblended moves; the carry may blend.
        let blends = BlendInput {
            blend_m: m.blend_m,
            speed_scale: m.speed_scale,
            held_below_tcp_m: (grasp.tcp_m.z - target.centre_m.z).max(0.0),
            others_top_z_m: others
                .iter()
                .map(|s| s.top_z_m())
                .fold(target.top_z_m(), f64::max),
        };
        let mut plan = self
            .planner
            .pick(q, &grasp, release, &self.config, Some(&blends))?;
        if self.config.tracking.enabled {
            plan.unblend_approach(None);
        }
        Ok((grasp, plan))
    }

    /// The transfer to the bin and the way home from it, held to the objects that stay on a
    /// still belt: the pick's other moves are the grasp's, checked among its neighbours there.
    /// A blended path that would pass through a neighbour is made unblended instead.
    fn transfer_clears(
        &self,
        plan: &mut PickPlan,
        neighbours: &[Obstacle],
    ) -> Result<(), Unpickable> {
        let blocked = |path: &Option<twinpick_robot::path::BlendedPath>| {
            path.as_ref().and_then(|p| {
                let joints: Vec<[f64; 6]> = p.samples.iter().map(|s| s.1).collect();
                self.workspace.check_path(&joints, neighbours).err()
            })
        };
        if let Some(b) = blocked(&plan.approach) {
            plan.unblend_approach(Some(b.to_string()));
        }
        if let Some(b) = blocked(&plan.carry) {
            plan.unblend_carry(b.to_string());
        }
        let moves = [
            (PlanStage::Transfer, plan.transfer_from, &plan.to_bin),
            (PlanStage::Home, plan.home_from, &plan.home),
        ];
        for (stage, from, step) in moves {
            if let Step::Joints { goal, .. } = step {
                self.workspace
                    .check_joint_move(from, *goal, neighbours)
                    .map_err(|blocked| Unpickable::Passes { stage, blocked })?;
            }
        }
        Ok(())
    }

    /// On a running belt: frames until the wanted objects have tracks long enough to trust
    /// their velocity, then the one the arm can meet soonest, planned at the intercept.
    pub(super) fn choose_moving(
        &mut self,
        q: [f64; 6],
        observer: &mut dyn Observer,
    ) -> Result<(Option<Target>, Option<Decided>), CellError> {
        let t = self.config.tracking;
        // Tracks carry over from the last look while the arm watches (the camera stands still),
        // so that an object's velocity comes from every frame it was seen in; what was not seen
        // again, picked or gone downstream, drops out at the next frame.
        let mut last = None;
        for k in 0..t.min_frames {
            if k > 0 {
                self.clock.wait(t.frame_interval_s);
            }
            // A running belt does not wait for whole depth: a holed object is not tracked.
            let (frame, sight) = self.capture_frame(observer)?;
            // An object entering the view grows as it comes in: its centre would lag.
            let whole: Vec<Sighting> = sight
                .sightings
                .iter()
                .filter(|s| self.whole(s))
                .cloned()
                .collect();
            let gate = Gate {
                radius_m: t.gate_m,
                along: nalgebra::Vector3::from(self.config.roi.x_axis()),
                max_speed_mps: t.max_belt_speed_mps,
            };
            self.tracker.update(sight.time_s, &whole, &gate);
            last = Some((frame, sight));
        }
        let now = self.clock.now_s();
        let region = self.config.roi;
        let belt = Belt {
            along: nalgebra::Vector3::from(self.config.roi.x_axis()),
            still_below_mps: t.still_below_mps,
            change_mps: t.belt_change_mps,
            region: &region,
            margin_s: t.intercept_margin_s,
            fingers: self.config.gripper.fingers,
        };
        let mut candidates: Vec<_> = self
            .tracker
            .tracks
            .iter()
            .filter(|tr| tr.seen.len() >= t.min_frames && self.wanted(&tr.last))
            .cloned()
            .collect();
        intercept::leaving_first(&mut candidates, &belt, now);
        let yaw_now = tool_yaw(&self.planner.tcp_of(&q));
        // The objects the cell may go for show the belt's speed: a ball rolling on it or a
        // box lying across it would only blur the estimate.
        let fits: Vec<(usize, LineFit)> = candidates
            .iter()
            .filter_map(|tr| Some((tr.id, LineFit::of(&tr.seen)?.along(&belt.along))))
            .collect();
        self.learn_belt(&fits, observer);
        for track in candidates {
            let v = intercept::meeting_velocity(&track, self.belt_velocity.mean(), &belt);
            let mut planning_s = 0.0;
            let met = intercept::meet(&track, v, now, &belt, |sighting, fixed_yaw| {
                let started = Instant::now();
                let planned = self.plan_pick(q, sighting, &[], yaw_now, fixed_yaw);
                planning_s += started.elapsed().as_secs_f64();
                planned.map(|(grasp, plan)| {
                    let to_grasp_s = plan.time_to_grasp_s();
                    ((grasp, plan), to_grasp_s)
                })
            });
            self.planning_s += planning_s;
            match met {
                Ok(Meeting {
                    sighting,
                    planned: (grasp, plan),
                    at_s,
                    velocity,
                }) => {
                    return Ok((
                        Some(Target {
                            sighting,
                            grasp,
                            plan,
                            intercept_s: at_s,
                            velocity,
                            track: at_s.map(|_| (track.id, track.seen.clone())),
                        }),
                        last,
                    ));
                }
                Err(reason) => observer.event(&CellEvent::Skipped {
                    time_s: now,
                    class: track.last.class_name(),
                    position_m: track.last.centre_m.coords.into(),
                    reason: reason.to_string(),
                }),
            }
        }
        Ok((None, last))
    }
}

#[cfg(test)]
mod tests {
    use super::super::fakes::{Blind, Hand, Puppet, Ticks, cell_over_the_belt, column, perceiver};
    use crate::cell::events::{CellEvent, EventLog};
    use crate::cell::sight::{Sight, Sighting, can_at, nothing_perceived};
    use nalgebra::Point3;

    type TestCell<'p> = super::Cell<'p, Blind, Puppet, Hand, Ticks>;

    fn sight_of(sightings: Vec<Sighting>) -> Sight {
        Sight {
            time_s: 0.0,
            sightings,
            segmentation_ms: 0.0,
            classification_ms: 0.0,
            perception: nothing_perceived(),
            stages: None,
        }
    }

    fn labelled(class: &str, x: f64, y: f64) -> Sighting {
        let mut s = can_at(x, y);
        s.class = Some(class.into());
        s
    }

    fn skips(log: &EventLog) -> Vec<String> {
        log.0
            .iter()
            .filter_map(|e| match e {
                CellEvent::Skipped { reason, .. } => Some(reason.clone()),
                _ => None,
            })
            .collect()
    }

    fn wanting<'p>(cell: TestCell<'p>, classes: &[&str]) -> TestCell<'p> {
        let mut cell = cell;
        cell.config.wanted = classes.iter().map(|c| c.to_string()).collect();
        cell
    }

    #[test]
    fn the_wanted_object_nearest_the_robot_is_chosen() {
        let p = perceiver();
        let mut cell = wanting(cell_over_the_belt(&p), &["soda_can"]);
        let nearest_wanted = labelled("soda_can", 0.65, -0.15);
        let sight = sight_of(vec![
            labelled("soda_can", 0.85, 0.2),
            labelled("apple", 0.55, 0.05),
            nearest_wanted.clone(),
        ]);
        let mut log = EventLog::default();
        let q = cell.arm.q;
        let target = cell.choose_still(&sight, q, &mut log).expect("a target");
        assert_eq!(target.sighting.centre_m, nearest_wanted.centre_m);
        assert!(target.intercept_s.is_none() && target.track.is_none());
        assert!(skips(&log).is_empty(), "{:?}", log.0);
    }

    #[test]
    fn an_unsure_or_unwanted_object_is_never_chosen() {
        let p = perceiver();
        let mut cell = wanting(cell_over_the_belt(&p), &["soda_can"]);
        let mut unsure = labelled("soda_can", 0.7, 0.0);
        unsure.confidence = cell.config.min_confidence - 0.01;
        let sight = sight_of(vec![unsure, labelled("apple", 0.7, 0.3)]);
        let mut log = EventLog::default();
        let q = cell.arm.q;
        assert!(cell.choose_still(&sight, q, &mut log).is_none());
        assert!(log.0.is_empty(), "{:?}", log.0);
    }

    #[test]
    fn an_object_whose_picks_failed_too_often_is_left_for_the_next() {
        let p = perceiver();
        let mut cell = cell_over_the_belt(&p);
        let near = can_at(0.6, 0.0);
        let far = can_at(0.8, 0.2);
        let tries = cell.config.max_failures_per_object;
        cell.failed_at = vec![near.centre_m + nalgebra::Vector3::new(0.01, 0.0, 0.0); tries];
        let sight = sight_of(vec![near, far.clone()]);
        let mut log = EventLog::default();
        let q = cell.arm.q;
        let target = cell.choose_still(&sight, q, &mut log).expect("a target");
        assert_eq!(target.sighting.centre_m, far.centre_m);
        assert_eq!(
            skips(&log),
            [format!("{tries} picks failed here already")],
            "{:?}",
            log.0
        );
    }

    #[test]
    fn an_object_out_of_reach_is_reported_with_the_planners_reason() {
        let p = perceiver();
        let mut cell = cell_over_the_belt(&p);
        let sight = sight_of(vec![can_at(2.2, 0.0)]);
        let mut log = EventLog::default();
        let q = cell.arm.q;
        assert!(cell.choose_still(&sight, q, &mut log).is_none());
        let reasons = skips(&log);
        assert_eq!(reasons.len(), 1, "{:?}", log.0);
        assert!(reasons[0].starts_with("pre-grasp: "), "{}", reasons[0]);
    }

    #[test]
    fn a_pick_whose_transfer_to_the_bin_passes_through_a_neighbour_is_refused() {
        let p = perceiver();
        let mut cell = cell_over_the_belt(&p);
        let target = can_at(0.7, 0.0);
        let sight = sight_of(vec![target]);
        let mut log = EventLog::default();
        let q = cell.arm.q;
        let clear = cell
            .choose_still(&sight, q, &mut log)
            .expect("a target with nothing else about");
        // A column standing where the transfer to the bin passes halfway.
        let path = cell
            .planner
            .tcp_path(clear.plan.transfer_from, [&clear.plan.to_bin]);
        let mid: Point3<f64> = path[path.len() / 2];
        cell.seen = Some(vec![column([mid.x, mid.y], mid.z + 0.05)]);
        let mut log = EventLog::default();
        assert!(cell.choose_still(&sight, q, &mut log).is_none());
        let reasons = skips(&log);
        assert_eq!(reasons.len(), 1, "{:?}", log.0);
        assert!(reasons[0].starts_with("transfer: "), "{}", reasons[0]);
    }
}
