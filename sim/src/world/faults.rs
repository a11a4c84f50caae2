//! The scene's faults as the world meets them: each comes due at its time and takes effect on
//! what it breaks (the camera's stream, the gripper's next close, the belt's drive, the arm's
//! next motion), with an event at the moment it does, which is what a score measures detection
//! and recovery from.

use super::World;
use super::drive::GripperCommand;
use crate::scene::faults::{FaultConfig, FaultKind};
use crate::truth::EventKind;

/// A fault still to come.
#[derive(Debug, Clone, PartialEq)]
struct Due {
    at_s: f64,
    config: FaultConfig,
}

/// The faults of one world: those to come, and what the ones that came left broken.
#[derive(Debug, Clone, Default)]
pub(super) struct Injector {
    /// Latest last, so the next due is popped from the end.
    due: Vec<Due>,
    /// Until when the camera sends nothing, sim seconds.
    camera_dark_until_s: Option<f64>,
    /// How many of the next close commands are lost (each gripper fault that came loses one).
    closes_to_lose: usize,
    /// Protective stops that came and wait for the arm to move.
    stops_to_trip: usize,
}

impl Injector {
    pub(super) fn new(faults: &[FaultConfig]) -> Self {
        let mut due: Vec<Due> = faults
            .iter()
            .map(|config| Due {
                at_s: config.time_s(),
                config: config.clone(),
            })
            .collect();
        due.sort_by(|a, b| b.at_s.total_cmp(&a.at_s));
        Injector {
            due,
            ..Injector::default()
        }
    }
}

impl World {
    /// Fires every fault whose time has come.
    pub(super) fn fire_due_faults(&mut self) {
        let now = self.time_s() + 1e-9;
        while self.faults.due.last().is_some_and(|d| d.at_s <= now) {
            let Some(Due { config, .. }) = self.faults.due.pop() else {
                break;
            };
            match config.kind {
                FaultKind::CameraDropout => {
                    let seconds = config.duration_s.unwrap_or(0.0);
                    let until = self.time_s() + seconds;
                    let dark = self
                        .faults
                        .camera_dark_until_s
                        .map_or(until, |u| u.max(until));
                    self.faults.camera_dark_until_s = Some(dark);
                    self.fault_event(config.kind, format!("no frames for {seconds:.1} s"));
                }
                // Its event comes when a close is lost, which may be long after.
                FaultKind::GripperNoClose => self.faults.closes_to_lose += 1,
                // It trips once the arm is under way.
                FaultKind::ProtectiveStop => self.faults.stops_to_trip += 1,
                FaultKind::BeltSpeed => {
                    let from = self.belt_speed();
                    let to = config.speed_mps.unwrap_or(0.0);
                    self.set_belt_speed(to);
                    self.fault_event(config.kind, format!("belt from {from:.3} to {to:.3} m/s"));
                }
            }
        }
    }

    /// Trips a protective stop that came while the arm was still, now that it moves.
    pub(super) fn trip_waiting_stop(&mut self) {
        if self.faults.stops_to_trip == 0
            || self.path_remaining_s() <= 0.0
            || self.protective_stop().is_some()
        {
            return;
        }
        self.faults.stops_to_trip -= 1;
        self.trip_protective_stop("an injected fault");
        self.fault_event(
            FaultKind::ProtectiveStop,
            "the safety input stopped the arm mid-move".into(),
        );
    }

    fn fault_event(&mut self, fault: FaultKind, note: String) {
        self.event(None, EventKind::Fault { fault, note });
    }

    /// Whether the camera's stream is down now (an injected dropout), and until when.
    pub fn camera_dark_until(&self) -> Option<f64> {
        self.faults
            .camera_dark_until_s
            .filter(|until| self.time_s() < *until)
    }

    /// Whether `command` is a close that a due gripper fault loses; if so the fault is spent
    /// and its event told.
    pub(super) fn loses(&mut self, command: GripperCommand) -> bool {
        if !(self.faults.closes_to_lose > 0 && matches!(command, GripperCommand::Close { .. })) {
            return false;
        }
        self.faults.closes_to_lose -= 1;
        self.fault_event(
            FaultKind::GripperNoClose,
            "a close command lost: the fingers stay as they were".into(),
        );
        true
    }

    /// Faults still to come.
    pub fn faults_due(&self) -> usize {
        self.faults.due.len() + self.faults.closes_to_lose + self.faults.stops_to_trip
    }
}
