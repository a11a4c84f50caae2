//! A production line's figures: how many wanted objects the cell took a minute against what
//! the belt brought, what rode off its end unpicked, and where the cell's time went.

use super::score::ObjectOutcome;
use crate::cell::CellEvent;
use serde::{Deserialize, Serialize};

/// What a fed belt brought and what became of it, over every trial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FeedTotals {
    /// Objects that came down the belt, wanted or not.
    pub arrived: usize,
    pub wanted_arrived: usize,
    pub wanted_binned: usize,
    /// Wanted objects binned per minute of the trials' sim time, and wanted arrivals per
    /// minute over the same time (what the belt offered).
    pub picks_per_min: f64,
    pub offered_per_min: f64,
    /// Wanted objects that rode off the belt's end into the reject bin.
    pub missed: usize,
    /// Unwanted objects that did, as they should.
    pub rejected_unwanted: usize,
    /// Objects, wanted or not, that left the cell (flung out, fallen past the floor).
    #[serde(default)]
    pub lost: usize,
}

impl FeedTotals {
    /// The totals of `objects` over `sim_s` seconds of trials.
    pub fn of(objects: &[ObjectOutcome], sim_s: f64) -> Self {
        let count = |f: &dyn Fn(&ObjectOutcome) -> bool| objects.iter().filter(|o| f(o)).count();
        let minutes = sim_s / 60.0;
        let per_min = |n: usize| {
            if minutes > 0.0 {
                n as f64 / minutes
            } else {
                0.0
            }
        };
        let wanted_binned = count(&|o| o.wanted && o.in_bin);
        let wanted_arrived = count(&|o| o.wanted);
        FeedTotals {
            arrived: objects.len(),
            wanted_arrived,
            wanted_binned,
            picks_per_min: per_min(wanted_binned),
            offered_per_min: per_min(wanted_arrived),
            missed: count(&|o| o.wanted && o.rejected),
            rejected_unwanted: count(&|o| !o.wanted && o.rejected),
            lost: count(&|o| o.ended == Some(twinpick_sim::ObjectState::Lost)),
        }
    }
}

/// Where the cell's sim time went, seconds: looking (a frame captured and decided on, the
/// frames that track a moving object before it is chosen), waiting with nothing to pick,
/// moving (to the object, down to it, to the bin, home, and back after a failure), and
/// grasping (the fingers closing and the lift until the gripper reports a hold).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TimeSplit {
    pub perception_s: f64,
    pub waiting_s: f64,
    pub motion_s: f64,
    pub grasp_s: f64,
}

impl TimeSplit {
    /// The split of each trial's events, from its first event to its last, summed.
    pub fn of(trials: &[Vec<CellEvent>]) -> Self {
        let mut split = TimeSplit::default();
        for events in trials {
            for pair in events.windows(2) {
                let spent = (pair[1].time_s() - pair[0].time_s()).max(0.0);
                *split.slot(&pair[0]) += spent;
            }
        }
        split
    }

    /// What the time after `event` until the next one was spent on.
    fn slot(&mut self, event: &CellEvent) -> &mut f64 {
        match event {
            CellEvent::Perceived { .. }
            | CellEvent::Home { .. }
            | CellEvent::InBin { .. }
            | CellEvent::Skipped { .. } => &mut self.perception_s,
            CellEvent::Idle { .. }
            | CellEvent::CameraLost { .. }
            | CellEvent::DepthHoles { .. }
            | CellEvent::Safeguarded { .. }
            | CellEvent::BinFull { .. } => &mut self.waiting_s,
            CellEvent::CameraBack { .. }
            | CellEvent::BeltChanged { .. }
            | CellEvent::DepthWhole { .. } => &mut self.perception_s,
            CellEvent::AtGrasp { .. } | CellEvent::CloseIgnored { .. } => &mut self.grasp_s,
            CellEvent::Chosen { .. }
            | CellEvent::AtPreGrasp { .. }
            | CellEvent::Refined { .. }
            | CellEvent::Unblended { .. }
            | CellEvent::Lifted { .. }
            | CellEvent::Released { .. }
            | CellEvent::Failed { .. }
            | CellEvent::Unlocked { .. }
            | CellEvent::Refused { .. }
            | CellEvent::SafetyClear { .. }
            | CellEvent::BinEmptied { .. } => &mut self.motion_s,
        }
    }

    pub fn total_s(&self) -> f64 {
        self.perception_s + self.waiting_s + self.motion_s + self.grasp_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(wanted: bool, in_bin: bool, rejected: bool) -> ObjectOutcome {
        ObjectOutcome {
            trial: 0,
            object: 0,
            family: "soda_can".into(),
            instance: "soda_can_1".into(),
            name: "soda_can_1".into(),
            wanted,
            detected: true,
            frames_seen: 1,
            frames_right: 1,
            attempts: usize::from(in_bin),
            positioned: in_bin,
            position_error_m: None,
            in_bin,
            wrongly_moved: false,
            rejected,
            arrived_s: None,
            settled_s: None,
            ended: None,
            ended_xyz_m: None,
        }
    }

    #[test]
    fn a_feed_is_counted_per_minute_with_what_rode_off_the_end() {
        let lost = ObjectOutcome {
            ended: Some(twinpick_sim::ObjectState::Lost),
            ..outcome(true, false, false)
        };
        let objects = [
            outcome(true, true, false),
            outcome(true, true, false),
            outcome(true, false, true),
            outcome(false, false, true),
            outcome(false, false, false),
            lost,
        ];
        let feed = FeedTotals::of(&objects, 120.0);
        assert_eq!(feed.arrived, 6);
        assert_eq!(feed.wanted_arrived, 4);
        assert_eq!(feed.wanted_binned, 2);
        assert_eq!(feed.picks_per_min, 1.0);
        assert_eq!(feed.offered_per_min, 2.0);
        assert_eq!(feed.missed, 1);
        assert_eq!(feed.rejected_unwanted, 1);
        assert_eq!(feed.lost, 1);
        assert_eq!(FeedTotals::of(&[], 0.0).picks_per_min, 0.0);
    }

    #[test]
    fn each_stretch_of_a_cycle_counts_for_what_the_cell_was_doing() {
        let events = vec![
            CellEvent::Idle { time_s: 0.0 },
            CellEvent::Perceived {
                time_s: 2.0,
                objects: Vec::new(),
                segmentation_ms: 0.0,
                classification_ms: 0.0,
            },
            CellEvent::Chosen {
                time_s: 2.5,
                class: "soda_can".into(),
                confidence: 1.0,
                object_m: [0.0; 3],
                grasp_m: [0.0; 3],
                yaw_rad: 0.0,
                intercept_s: None,
            },
            CellEvent::AtPreGrasp { time_s: 4.0 },
            CellEvent::AtGrasp {
                time_s: 5.0,
                riding: false,
            },
            CellEvent::Lifted { time_s: 6.5 },
            CellEvent::Released { time_s: 9.0 },
            CellEvent::Home {
                time_s: 10.0,
                cycle_s: 8.0,
            },
        ];
        let split = TimeSplit::of(&[events.clone(), events]);
        assert_eq!(split.waiting_s, 4.0);
        assert_eq!(split.perception_s, 1.0);
        assert_eq!(split.grasp_s, 3.0);
        assert_eq!(split.motion_s, 2.0 * (1.5 + 1.0 + 2.5 + 1.0));
        assert_eq!(split.total_s(), 20.0);
    }
}
