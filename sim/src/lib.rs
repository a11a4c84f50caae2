//! twinpick's twin: the conveyor cell simulated in rapier.
//! - [`scene`]: the scene file (cell geometry, robot, object placements);
//! - [`objects`]: object families from `assets/objects/`, their meshes and colliders;
//! - [`robot_model`] and [`rig`]: the UR10 and gripper from their URDF files, as one motorised
//!   multibody;
//! - [`world`]: the simulation and its clock, the commands the backends give it, ground truth;
//! - [`backend`]: `SimArm` and `SimGripper`, the robot crate's `Arm` and `Gripper` over the world;
//! - [`visual`]: the robot's looks, part by part, for the camera and for recordings, its meshes
//!   read by [`obj`];
//! - [`camera`]: `XtionSim`, the synthetic Asus Xtion rendered with wgpu, a `Camera` of
//!   `twinpick-frame` as a real device is.
//!
//! The twin stands on the robot crate, the frame types and the file readers alone: it knows
//! nothing of perception, and the training sets cut from its renders are the root's
//! (`twinpick::synth`).

#![forbid(unsafe_code)]

pub mod backend;
pub mod camera;
pub mod clutter;
pub mod convert;
pub mod error;
pub mod feeding;
pub mod fixtures;
pub mod obj;
pub mod objects;
pub mod placement;
pub mod rig;
pub mod robot_model;
pub mod scene;
pub mod scripted;
pub mod server;
pub mod truth;
pub mod visual;
pub mod world;

pub use backend::{SimArm, SimGripper};
pub use camera::XtionSim;
pub use error::{Error, Result};
pub use scene::Scene;
pub use truth::{EventKind, GroundTruth, ObjectState, WorldEvent};
pub use world::{SharedWorld, StepListener, World, share};
