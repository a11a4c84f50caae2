//! The way home: up to the clearance height, or higher over what the camera last saw, then
//! the joint move to rest; refused before anything moves when no height clears.

use super::Cell;
use crate::cell::CellError;
use crate::cell::clock::Clock;
use crate::cell::events::{CellEvent, Observer, PickStage};
use nalgebra::{Isometry3, Translation3};
use twinpick_perception::Camera;
use twinpick_robot::{Arm, ArmError, Gripper};

impl<C: Camera, A: Arm, G: Gripper, K: Clock> Cell<'_, C, A, G, K> {
    /// Home with the gripper open, up to the clearance height first when below it; the way
    /// checked first against what the camera last saw on a still belt (a look first, when the
    /// cell has none yet and the arm is not home), raised when it would pass through an
    /// object, refused when no height clears it.
    pub fn go_home(&mut self, observer: &mut dyn Observer) -> Result<(), CellError> {
        let m = self.config.motion;
        if let Err(e) = self.gripper.open(m.gripper_timeout_s) {
            observer.event(&CellEvent::Failed {
                time_s: self.clock.now_s(),
                stage: PickStage::Release,
                reason: format!("open on the way home: {e}"),
            });
        }
        let via_z = self.clear_way_home(observer)?;
        // Up first, then home; a protective stop on the way (fingers caught on a rail) is
        // unlocked and the way tried again, twice, before the cell gives up.
        let mut last = None;
        for _ in 0..3 {
            self.heed_safety(observer)?;
            match self.up_and_rest(via_z) {
                Ok(()) => {
                    self.descent_xy = None;
                    return Ok(());
                }
                Err(e) => {
                    self.unlock_if_stopped(&e, observer)?;
                    last = Some(e);
                }
            }
        }
        Err(CellError::Arm(last.unwrap_or(ArmError::Timeout {
            timeout_secs: m.move_timeout_s,
        })))
    }

    /// The way home from joints `q` over height `via_z`, as joint positions along it: the
    /// straight line up (unless it retraces the pick's descent) and the joint move to rest.
    fn way_home(&self, q: [f64; 6], via_z: f64) -> Vec<[f64; 6]> {
        let tcp = self.planner.tcp_of(&q);
        let mut path = vec![q];
        let mut top = q;
        if tcp.translation.z < via_z - 1e-3 {
            let up = Isometry3::from_parts(
                Translation3::new(tcp.translation.x, tcp.translation.y, via_z),
                tcp.rotation,
            );
            if let Ok(line) = self
                .planner
                .line_path(q, &up, self.config.motion.linear_speed_mps)
            {
                top = line.last().map_or(q, |(_, q)| *q);
                let retraces = self.descent_xy.is_some_and(|d| {
                    (nalgebra::Point2::new(tcp.translation.x, tcp.translation.y) - d).norm() < 0.01
                });
                if !retraces {
                    path.extend(line.into_iter().map(|(_, q)| q));
                }
            }
        }
        path.extend(self.workspace.joint_path(top, self.rest_joints));
        path
    }

    /// The height the way home goes over: the clearance height, or higher where that passes
    /// through an object seen; refused (an event, then [`CellError::Refused`]) when none
    /// clears.
    fn clear_way_home(&mut self, observer: &mut dyn Observer) -> Result<f64, CellError> {
        let clearance = self.config.motion.clearance_z_m;
        if self.config.tracking.enabled {
            // On a running belt what the last frame saw has moved on; the way home stays at
            // the clearance height, over everything the belt carries.
            return Ok(clearance);
        }
        let q = self.arm.joint_positions()?;
        if self.at_rest()? {
            return Ok(clearance);
        }
        if self.seen.is_none() {
            self.capture(observer)?;
        }
        // The capture above fills it; were it still empty, the way home is checked against
        // nothing seen, as on a clear belt.
        let seen = self.seen.as_deref().unwrap_or_default();
        let mut first = None;
        for via_z in [clearance, clearance + 0.15, clearance + 0.3] {
            match self.workspace.check_path(&self.way_home(q, via_z), seen) {
                Ok(()) => return Ok(via_z),
                Err(blocked) => {
                    first.get_or_insert(blocked);
                }
            }
        }
        let reason = first.map_or_else(String::new, |b| b.to_string());
        observer.event(&CellEvent::Refused {
            time_s: self.clock.now_s(),
            motion: "home".into(),
            reason: reason.clone(),
        });
        Err(CellError::Refused {
            motion: "home".into(),
            reason,
        })
    }

    fn up_and_rest(&mut self, via_z: f64) -> Result<(), ArmError> {
        let m = self.config.motion;
        let speed = self.speed(m.linear_speed_mps);
        let tcp = self.arm.tcp_pose()?;
        if tcp.translation.z < via_z - 1e-3 {
            let up = Isometry3::from_parts(
                Translation3::new(tcp.translation.x, tcp.translation.y, via_z),
                tcp.rotation,
            );
            match self.arm.move_linear(up, speed, m.move_timeout_s) {
                // Out of reach straight up (the far end of the belt): home by the joints.
                Err(ArmError::Unreachable(_) | ArmError::LimitViolation(_)) => {}
                other => other?,
            }
        }
        self.arm
            .move_joints(self.rest_joints, speed, m.move_timeout_s)
    }

    pub(super) fn unlock_if_stopped(
        &mut self,
        e: &ArmError,
        observer: &mut dyn Observer,
    ) -> Result<(), CellError> {
        if let ArmError::ProtectiveStop(reason) = e {
            self.arm.unlock_protective_stop()?;
            observer.event(&CellEvent::Unlocked {
                time_s: self.clock.now_s(),
                reason: reason.clone(),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::fakes::{Blind, Hand, Puppet, Ticks, cell_over_the_belt, column, perceiver};
    use super::*;
    use crate::cell::events::EventLog;
    use nalgebra::Point3;

    /// Where the TCP is halfway along the way home over `via_z`.
    fn halfway_home(cell: &Cell<'_, Blind, Puppet, Hand, Ticks>, via_z: f64) -> Point3<f64> {
        let path = cell.way_home(cell.arm.q, via_z);
        let mid = path[path.len() * 3 / 4];
        Point3::from(cell.planner.tcp_of(&mid).translation.vector)
    }

    #[test]
    fn the_way_home_goes_higher_over_what_stands_in_it() {
        let p = perceiver();
        let mut cell = cell_over_the_belt(&p);
        let low = halfway_home(&cell, cell.config.motion.clearance_z_m);
        let blocker = column([low.x, low.y], low.z + 0.03);
        let higher = cell.config.motion.clearance_z_m + 0.15;
        assert!(
            cell.workspace
                .check_path(
                    &cell.way_home(cell.arm.q, higher),
                    std::slice::from_ref(&blocker)
                )
                .is_ok(),
            "the test's column should leave the higher way clear"
        );
        cell.seen = Some(vec![blocker]);
        let mut log = EventLog::default();
        cell.go_home(&mut log).expect("home by the higher way");
        assert_eq!(
            cell.arm.sent[0],
            format!("line to z {higher:.2}"),
            "{:?}",
            cell.arm.sent
        );
        assert!(
            cell.arm
                .q
                .iter()
                .zip(&cell.rest_joints)
                .all(|(a, b)| (a - b).abs() < 1e-9)
        );
        assert!(
            log.0
                .iter()
                .all(|e| !matches!(e, CellEvent::Refused { .. }))
        );
    }

    #[test]
    fn a_way_home_no_height_clears_is_refused_before_anything_moves() {
        let p = perceiver();
        let mut cell = cell_over_the_belt(&p);
        let low = halfway_home(&cell, cell.config.motion.clearance_z_m);
        cell.seen = Some(vec![column([low.x, low.y], 2.0)]);
        let mut log = EventLog::default();
        match cell.go_home(&mut log) {
            Err(CellError::Refused { motion, reason }) => {
                assert_eq!(motion, "home");
                assert!(reason.contains("soda_can"), "{reason}");
            }
            other => panic!("expected a refusal, got {other:?}"),
        }
        assert!(cell.arm.sent.is_empty(), "moved: {:?}", cell.arm.sent);
        assert!(
            log.0.iter().any(|e| matches!(e, CellEvent::Refused { .. })),
            "{:?}",
            log.0
        );
    }

    #[test]
    fn with_nothing_seen_in_the_way_the_way_home_is_the_usual_one() {
        let p = perceiver();
        let mut cell = cell_over_the_belt(&p);
        cell.seen = Some(vec![column([0.7, -0.4], 0.2)]);
        let mut log = EventLog::default();
        cell.go_home(&mut log).expect("home");
        let clearance = cell.config.motion.clearance_z_m;
        assert_eq!(cell.arm.sent[0], format!("line to z {clearance:.2}"));
        assert_eq!(cell.arm.sent.len(), 2, "{:?}", cell.arm.sent);
    }
}
