//! twinpick's cell: the logic that joins perception, the robot and a world (the twin's or the
//! real one), and the runs and reports built on it. The `twinpick` binary's commands are thin
//! layers over this library and the three crates below it.
//!
//! - [`cell`]: the pick cycle over the `Camera`, `Arm` and `Gripper` traits, written once for
//!   the twin and the real robot, and its marker calibration;
//! - [`scenario`]: scenario files, parsed strictly and validated;
//! - [`twin`]: the twin's camera, arm, gripper and clock, the parts a cell runs on in simulation;
//! - [`hardware`]: the same parts over the network (the UR client, the twin's camera served
//!   beside it, recorded frames, the controller's clock), for a real cell or a served twin;
//! - [`run`]: a scenario's trials in the twin, scored against ground truth;
//! - [`report`]: a run's report as JSON, Markdown and pictures;
//! - [`record`]: a run recorded for the rerun viewer;
//! - [`sweep`]: scenarios × seeds in parallel, in slices for a batch engine, summed;
//! - [`scene_run`]: a scene run in the twin for a while, or with every object picked from
//!   ground truth over several seeds, scored per family;
//! - [`synth`]: the classifier's training sets, rendered in the twin and cut by perception;
//! - [`segmentation_score`]: the twin's labelled clutter sets, and segmentation scored on
//!   them and on labelled real scans (recall and precision at 3 and 5 cm);
//! - [`perception_report`]: what perception found in a frame or cloud, for people and as
//!   JSON;
//! - [`assets`]: where the shipped assets are.

#![forbid(unsafe_code)]

pub mod assets;
pub mod cell;
pub mod error;
pub mod hardware;
pub mod perception_report;
pub mod record;
pub mod report;
pub mod ros2;
pub mod run;
pub mod scenario;
pub mod scene_run;
pub mod segmentation_score;
pub mod sweep;
pub mod synth;
pub mod twin;

pub use error::{Error, Result};
