//! twinpick's robot side. So far: the camera-to-base calibration of the cell ([`calibration`]),
//! from marker positions seen by the camera and reported by the robot. The UR10 model,
//! kinematics, motion and the `Arm`/`Gripper` traits come with the robot issue.

pub mod calibration;
pub mod error;
pub mod ur;

pub use calibration::{Calibration, CalibrationMethod, PointPair};
pub use error::{Error, Result};
