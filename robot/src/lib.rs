//! twinpick's robot side:
//! - [`calibration`]: the camera-to-base transform from marker positions seen by the camera and
//!   reported by the robot;
//! - [`ur`]: the UR10's closed-form kinematics (the controller's DH model);
//! - [`description`]: a URDF read into checked, typed links and joints, the project's one
//!   reading of robot descriptions (the twin's multibody is built from it too);
//! - [`chain`]: any serial chain from a URDF (`assets/ur10/ur10.urdf` for the UR10,
//!   `assets/gripper/three_finger.urdf` for the gripper): forward kinematics of every link, the
//!   geometric Jacobian, damped least-squares IK;
//! - [`motion`]: synchronised trapezoidal joint moves within velocity and acceleration limits;
//! - [`cartesian`]: straight-line TCP moves, refused where the IK branch would flip;
//! - [`planner`]: the arm's kinematics and limits together, planning joint moves and straight
//!   lines for every arm (the cell's plans, the twin, its controller, the UR client);
//! - [`section`]: an object's cross-section at the grasp height, and where the gripper's axis
//!   goes so that every finger meets it at once;
//! - [`safety`]: the envelope every plan is checked against (joints, workspace box, floor,
//!   speeds), refusing with the limit and by how much;
//! - [`arm`]: the `Arm` and `Gripper` traits the twin and the real cell implement;
//! - [`mesh`]: the generated visual meshes of the UR10's links;
//! - [`rtde`]: UR's Real-Time Data Exchange protocol as bytes, for the real controller's client
//!   and the twin that serves it;
//! - [`realtime`]: the real-time interface's fixed state packet (port 30003) as bytes;
//! - [`robot_state`]: the primary and secondary interfaces' 10 Hz robot-state package;
//! - [`urscript`]: the URScript subset the cell sends, written and read back strictly;
//! - [`script`]: the whole URScript language read and checked as a controller compiles it;
//! - [`dashboard`]: the dashboard server's commands and reply lines, and the robot and safety
//!   modes they name;
//! - [`secondary`]: the secondary interface's robot messages and how script text is cut into
//!   programs;
//! - [`ur_client`]: `Arm` and `Gripper` over a UR controller's network interfaces.

#![forbid(unsafe_code)]

pub mod arm;
pub mod blend;
pub mod calibration;
pub mod cartesian;
pub mod chain;
pub mod controller_model;
pub mod dashboard;
pub mod description;
pub mod error;
pub mod mesh;
pub mod motion;
pub mod path;
pub mod planner;
pub mod realtime;
pub mod robot_state;
pub mod rtde;
pub mod safety;
pub mod script;
pub mod secondary;
pub mod section;
pub mod ur;
pub mod ur_client;
pub mod urscript;

pub use arm::{
    Arm, ArmError, Gripper, GripperError, GripperState, MoveSpeed, PathMove, PathTarget,
    SafetyLatch, SafetyMode, SafetyReading,
};
pub use calibration::{Calibration, CalibrationMethod, PointPair};
pub use error::{Error, Result};
