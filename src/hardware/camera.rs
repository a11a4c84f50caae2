//! Which camera a cell in hardware mode reads: `twin` (the twin server's Xtion, on the
//! robot's host), `recorded:DIR` (frames saved by `twinpick record`), or `openni2` (an Xtion
//! or another PrimeSense-family sensor, in builds with the `openni2` feature).

use super::recorded::RecordedCamera;
use std::net::{SocketAddr, ToSocketAddrs};
use std::path::PathBuf;
use twinpick_perception::{Camera, CameraError, RgbdFrame};
use twinpick_sim::server::CAMERA_PORT;
use twinpick_sim::server::camera::TwinCamera;

#[derive(Debug, Clone, PartialEq)]
pub enum CameraChoice {
    /// The twin's camera at the robot's host, on the camera port plus this offset.
    Twin {
        port_offset: u16,
    },
    Recorded(PathBuf),
    OpenNi2,
}

/// A camera's name that is none of those hardware mode reads.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("camera {0:?}: expected twin, recorded:DIR or openni2")]
pub struct UnknownCamera(pub String);

impl std::str::FromStr for CameraChoice {
    type Err = UnknownCamera;

    fn from_str(s: &str) -> Result<Self, UnknownCamera> {
        match s {
            "twin" => Ok(CameraChoice::Twin { port_offset: 0 }),
            "openni2" => Ok(CameraChoice::OpenNi2),
            other => match other.strip_prefix("recorded:") {
                Some(dir) if !dir.is_empty() => Ok(CameraChoice::Recorded(PathBuf::from(dir))),
                _ => Err(UnknownCamera(other.to_string())),
            },
        }
    }
}

/// Any of the cameras hardware mode reads, as one type the cell can hold.
#[derive(Debug)]
pub enum AnyCamera {
    Twin(TwinCamera),
    Recorded(RecordedCamera),
    #[cfg(feature = "openni2")]
    OpenNi2(super::openni2::OpenNi2Camera),
}

impl Camera for AnyCamera {
    fn capture(&mut self) -> Result<RgbdFrame, CameraError> {
        match self {
            AnyCamera::Twin(c) => c.capture(),
            AnyCamera::Recorded(c) => c.capture(),
            #[cfg(feature = "openni2")]
            AnyCamera::OpenNi2(c) => c.capture(),
        }
    }
}

impl CameraChoice {
    /// Opens the camera; `host` is the robot's (where a twin serves its camera).
    pub fn open(&self, host: &str) -> Result<AnyCamera, CameraError> {
        match self {
            CameraChoice::Twin { port_offset } => {
                let port = CAMERA_PORT.saturating_add(*port_offset);
                let addr: SocketAddr = (host, port)
                    .to_socket_addrs()
                    .map_err(|e| CameraError::Disconnected(format!("{host}: {e}")))?
                    .next()
                    .ok_or_else(|| {
                        CameraError::Disconnected(format!("{host} resolves to no address"))
                    })?;
                TwinCamera::connect(addr, super::CAMERA_TIMEOUT).map(AnyCamera::Twin)
            }
            CameraChoice::Recorded(dir) => RecordedCamera::open(dir, false)
                .map(AnyCamera::Recorded)
                .map_err(|e| CameraError::Device(e.to_string())),
            #[cfg(feature = "openni2")]
            CameraChoice::OpenNi2 => super::openni2::OpenNi2Camera::open().map(AnyCamera::OpenNi2),
            #[cfg(not(feature = "openni2"))]
            CameraChoice::OpenNi2 => Err(CameraError::Device(
                "this build has no OpenNI2 support: build with `--features openni2` (needs Debian's libopenni2-dev)".into(),
            )),
        }
    }
}
