//! The cell's arm and gripper on a real UR10 (CB3) controller, over its network interfaces:
//! URScript programs on the secondary interface (30002), state from RTDE (30004) at 125 Hz,
//! and the dashboard server (29999) for power, brakes and protective stops. The twin serves
//! the same interfaces, so the same client drives both.

pub mod arm;
pub mod config;
pub mod gripper;
pub mod link;

pub use arm::UrArm;
pub use config::{GripperIo, UrConfig};
pub use gripper::UrGripper;
pub use link::{LinkError, RobotState, UrLink};

use std::sync::Arc;

/// One controller's arm and gripper, sharing one connection.
#[derive(Debug, Clone)]
pub struct UrRobot {
    pub link: Arc<UrLink>,
}

impl UrRobot {
    pub fn connect(config: UrConfig) -> Result<UrRobot, LinkError> {
        Ok(UrRobot {
            link: UrLink::connect(config)?,
        })
    }

    pub fn arm(&self) -> UrArm {
        UrArm::new(Arc::clone(&self.link))
    }

    pub fn gripper(&self) -> UrGripper {
        UrGripper::new(Arc::clone(&self.link))
    }

    /// The controller's clock, seconds: the latest state's stamp.
    pub fn time_s(&self) -> Result<f64, LinkError> {
        Ok(self.link.state()?.timestamp_s)
    }
}
