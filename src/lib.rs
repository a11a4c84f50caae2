//! twinpick's cell: the logic that joins perception, the robot and a world (the twin's or the
//! real one), and the runs and reports built on it. The `twinpick` binary's commands are thin
//! layers over this library and the three crates below it.
//!
//! - [`scene_run`]: a scene run in the twin for a while, or with every object picked from
//!   ground truth over several seeds, scored per family;
//! - [`perception_report`]: what perception found in a frame or cloud, for people and as
//!   JSON;
//! - [`assets`]: where the shipped assets are.
//!
//! The pick cycle driven by camera frames, scenario files and their scoring come next, here.

#![forbid(unsafe_code)]

pub mod assets;
pub mod error;
pub mod perception_report;
pub mod scene_run;

pub use error::{Error, Result};
