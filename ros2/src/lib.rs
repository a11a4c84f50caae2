//! A ROS 2 participant in pure Rust: a cell's camera, joints, transforms and clock as the
//! topics a UR10's and an RGB-D camera's ROS 2 drivers publish, joint trajectories and
//! gripper commands in, and the same topics written as an MCAP bag. No ROS installation and
//! no C++ toolchain: DDS is RustDDS, under ros2-client.
//!
//! - `msg`: the ROS 2 messages, CDR-encoded as ROS 2 encodes them, with their definitions;
//! - `topics`: the names and the quality of service of each topic;
//! - `camera`: an RGB-D frame as a camera driver's images, camera infos and cloud;
//! - `robot`: joint states and transforms;
//! - `participant`: the live side, a node on a DDS domain;
//! - `bag`: the recorded side, an MCAP file;
//! - `action`: the FollowJointTrajectory action's server (and a client of it);
//! - `sink`: what both take.

#![forbid(unsafe_code)]

pub mod action;
mod bag;
pub mod camera;
mod error;
pub mod msg;
mod participant;
pub mod robot;
mod sink;
pub mod topics;

pub use bag::Bag;
pub use error::Ros2Error;
pub use participant::{Participant, ParticipantConfig};
pub use ros2_client::action::{GoalId, GoalStatusEnum};
pub use sink::Sink;
pub use topics::{Delivery, Topic, Topics, TopicsConfig};
