//! What watches a run besides its scorer, a recording say: it hears the cell as the scorer
//! does and is shown each trial's world, and changes nothing of what happens.

use super::CalibrationReport;
use super::score::{Attempt, ObjectOutcome};
use crate::cell::sight::Sight;
use crate::cell::{CellEvent, Observer, Silent};
use nalgebra::{Isometry3, Point3};
use twinpick_perception::RgbdFrame;
use twinpick_sim::SharedWorld;

pub trait RunWatcher: Observer {
    /// The calibration the cell will use, beside the camera's true pose.
    fn calibrated(
        &mut self,
        _estimate: &Isometry3<f64>,
        _truth: &Isometry3<f64>,
        _report: &CalibrationReport,
    ) {
    }

    /// A trial's world, before the cell starts on it.
    fn trial_started(&mut self, _trial: usize, _world: &SharedWorld) {}

    /// How the trial went: its objects at the end, the cell's attempts, and the error that
    /// ended it early, if one did.
    fn trial_ended(
        &mut self,
        _trial: usize,
        _outcomes: &[ObjectOutcome],
        _attempts: &[Attempt],
        _error: Option<&str>,
    ) {
    }
}

impl RunWatcher for Silent {}

/// The scorer and a watcher, hearing the cell together.
pub(crate) struct Both<'a> {
    pub first: &'a mut dyn Observer,
    pub second: &'a mut dyn Observer,
}

impl Observer for Both<'_> {
    fn event(&mut self, event: &CellEvent) {
        self.first.event(event);
        self.second.event(event);
    }

    fn wants_detail(&self) -> bool {
        self.first.wants_detail() || self.second.wants_detail()
    }

    fn frame(&mut self, frame: &RgbdFrame, sight: &Sight, base_from_camera: &Isometry3<f64>) {
        self.first.frame(frame, sight, base_from_camera);
        self.second.frame(frame, sight, base_from_camera);
    }

    fn planned(&mut self, tcp_path_m: &[Point3<f64>]) {
        self.first.planned(tcp_path_m);
        self.second.planned(tcp_path_m);
    }
}

/// Several watchers of one run (a rerun recording, a bag, the live topics), each hearing
/// everything, in order.
pub struct Watchers<'a>(pub Vec<&'a mut dyn RunWatcher>);

impl std::fmt::Debug for Watchers<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("Watchers").field(&self.0.len()).finish()
    }
}

impl Observer for Watchers<'_> {
    fn event(&mut self, event: &CellEvent) {
        self.0.iter_mut().for_each(|w| w.event(event));
    }

    fn wants_detail(&self) -> bool {
        self.0.iter().any(|w| w.wants_detail())
    }

    fn frame(&mut self, frame: &RgbdFrame, sight: &Sight, base_from_camera: &Isometry3<f64>) {
        self.0
            .iter_mut()
            .for_each(|w| w.frame(frame, sight, base_from_camera));
    }

    fn planned(&mut self, tcp_path_m: &[Point3<f64>]) {
        self.0.iter_mut().for_each(|w| w.planned(tcp_path_m));
    }
}

impl RunWatcher for Watchers<'_> {
    fn calibrated(
        &mut self,
        estimate: &Isometry3<f64>,
        truth: &Isometry3<f64>,
        report: &CalibrationReport,
    ) {
        self.0
            .iter_mut()
            .for_each(|w| w.calibrated(estimate, truth, report));
    }

    fn trial_started(&mut self, trial: usize, world: &SharedWorld) {
        self.0
            .iter_mut()
            .for_each(|w| w.trial_started(trial, world));
    }

    fn trial_ended(
        &mut self,
        trial: usize,
        outcomes: &[ObjectOutcome],
        attempts: &[Attempt],
        error: Option<&str>,
    ) {
        self.0
            .iter_mut()
            .for_each(|w| w.trial_ended(trial, outcomes, attempts, error));
    }
}
