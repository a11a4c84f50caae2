//! Hardware mode: the cell's parts over the network instead of in the process. The arm and
//! gripper are the robot crate's UR client; the camera is the twin's (served beside its
//! controller), a folder of recorded frames, or an OpenNI2 device; the clock is the
//! controller's. The same parts drive a twin served on loopback and the real cell.

pub mod camera;
pub mod clock;
#[cfg(feature = "openni2")]
pub mod openni2;
pub mod recorded;
pub mod session;

pub use camera::{AnyCamera, CameraChoice};
pub use clock::ControllerClock;
pub use recorded::{FrameWriter, RecordedCamera};

use crate::cell::CellConfig;
use std::time::Duration;
use twinpick_robot::ur_client::{LinkError, UrArm, UrConfig, UrGripper, UrRobot};
use twinpick_sim::server::TwinServer;
use twinpick_sim::server::camera::TwinCamera;

/// How long the twin camera may take to render and send a frame (software Vulkan, dev build).
pub const CAMERA_TIMEOUT: Duration = Duration::from_secs(20);

/// A UR client's settings for a cell: the controller at `host`, every plan held to the
/// cell's own envelope.
pub fn ur_config(host: &str, cell: &CellConfig) -> UrConfig {
    UrConfig {
        host: host.to_string(),
        envelope: cell.envelope,
        ..UrConfig::default()
    }
}

/// The four parts of a cell over the network.
#[derive(Debug)]
pub struct NetworkParts<C> {
    pub camera: C,
    pub arm: UrArm,
    pub gripper: UrGripper,
    pub clock: ControllerClock,
    pub robot: UrRobot,
}

/// Connects a cell to a twin served on this machine, on the ports it listens on.
pub fn connect_to_twin(
    server: &TwinServer,
    cell: &CellConfig,
) -> Result<NetworkParts<TwinCamera>, crate::Error> {
    let config = UrConfig {
        secondary_port: server.ports.secondary,
        rtde_port: server.ports.rtde,
        dashboard_port: server.ports.dashboard,
        ..ur_config(&server.listen.to_string(), cell)
    };
    let robot = UrRobot::connect(config).map_err(link_error)?;
    let camera = TwinCamera::connect(server.addr(server.ports.camera), CAMERA_TIMEOUT)
        .map_err(crate::cell::CellError::Camera)?;
    Ok(NetworkParts {
        camera,
        arm: robot.arm(),
        gripper: robot.gripper(),
        clock: ControllerClock::new(robot.clone()),
        robot,
    })
}

pub fn link_error(e: LinkError) -> crate::Error {
    crate::cell::CellError::Arm(twinpick_robot::ArmError::ConnectionLost(e.0)).into()
}
