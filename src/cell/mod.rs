//! The cell: one pick cycle, generic over the `Camera`, `Arm` and `Gripper` traits (and a
//! `Clock`), written once for the twin and the real robot. It never reads ground truth: all it
//! knows of the objects comes through the camera.
//!
//! - `config.rs`: what the cell is told about itself (wanted classes, layout, gripper, speeds);
//! - `sight.rs`: frame → segmentation → classification → objects in the base frame;
//! - `grasp.rs`: where and at which yaw to grasp, clear of neighbours and fixtures (parry3d);
//! - `plan.rs`: the whole pick planned and held to the safety envelope before it moves, the
//!   arm's links kept clear of the fixtures along it (`arm_body.rs`);
//! - `workspace.rs`: the objects seen, which every motion of the cell's own (home, the marker
//!   routine, the transfer) is checked against before it is sent;
//! - `track.rs`: objects followed over frames on a running belt;
//! - `intercept.rs`: where and when a tracked object is met, and with which wrist angle;
//! - `cycle.rs`: the state machine;
//! - `calibrate.rs`: camera-to-base calibration with the marker on the gripper;
//! - `events.rs`, `clock.rs`: what it reports, and the time it runs on.

pub mod arm_body;
pub mod blends;
pub mod calibrate;
pub mod clock;
pub mod config;
pub mod cycle;
pub mod events;
pub mod grasp;
pub mod intercept;
pub mod plan;
pub mod refusal;
pub mod sight;
pub mod track;
pub mod workspace;

pub use clock::{Clock, WallClock};
pub use config::CellConfig;
pub use cycle::{Cell, CellError, Cycle};
pub use events::{CellEvent, EventLog, Observer, PickStage, Silent};
