//! A scenario run in the twin: the cell, given only the twin's camera, arm, gripper and
//! clock, works through every trial; the scorer compares what it did with ground truth; the
//! result is one [`RunReport`], the same for the same file and seed (timings aside).
//!
//! - `trials.rs`: the trials, on the twin's parts in this process or served over TCP;
//! - `calibration.rs`: the scenario's marker calibration in the twin;
//! - `score.rs`: what ground truth says of each attempt and object;
//! - `summary.rs`: the report: totals, the scenario's thresholds checked;
//! - `feed.rs`: a fed belt's figures and where the cell's time went;
//! - `watch.rs`: what a recording hears of the run;
//! - `stats.rs`: rates with their intervals.

mod calibration;
pub mod faults;
pub mod feed;
pub mod score;
pub mod stats;
mod summary;
mod trials;
pub mod watch;

pub use calibration::{calibrate_with_marker_in, calibrate_with_marker_in_twin};
#[cfg(test)]
pub(crate) use summary::summarise;
pub use summary::{CalibrationReport, Check, FirstFrame, RunOutput, RunReport, Totals, WallSplit};
pub use trials::{Backend, Faults, Progress, run_scenario, run_scenario_on};
pub use watch::{RunWatcher, Watchers};
