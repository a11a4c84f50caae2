//! Ground truth, for scoring and for labelling data: where every object is and what state it
//! is in, the robot's pose, and what happened when. The cell never reads it to decide.

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

/// Where an object is, as scoring counts it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectState {
    /// On the belt or against its rails.
    OnBelt,
    /// In the gripper, touching at least two fingers and no support.
    Held,
    InBin,
    /// In the bin under the belt's downstream end: carried off the belt unpicked.
    InRejectBin,
    OnFloor,
    /// In flight or not yet settled anywhere.
    Moving,
    /// At rest somewhere else: on another object, on a bin's rim.
    Elsewhere,
    /// Out of the cell: below its floor (past the floor's edge, or flung through it). It is no
    /// longer simulated.
    Lost,
}

/// A pose as files and reports write it: position in metres, rotation as a unit quaternion
/// `[x, y, z, w]`, and its yaw about the vertical in degrees for people.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseRecord {
    pub xyz_m: [f64; 3],
    pub quat_xyzw: [f64; 4],
    pub yaw_deg: f64,
}

impl PoseRecord {
    /// How far the object's own vertical axis is tipped from the world's, degrees: 0 standing
    /// as modelled, 90 on its side.
    pub fn tilt_deg(&self) -> f64 {
        let [x, y, _, _] = self.quat_xyzw;
        // The z component of the rotated z axis, from the unit quaternion.
        (1.0 - 2.0 * (x * x + y * y))
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    }
}

impl From<&Isometry3<f64>> for PoseRecord {
    fn from(iso: &Isometry3<f64>) -> Self {
        let t = iso.translation.vector;
        let q = iso.rotation.coords;
        let (_, _, yaw) = iso.rotation.euler_angles();
        PoseRecord {
            xyz_m: [t.x, t.y, t.z],
            quat_xyzw: [q.x, q.y, q.z, q.w],
            yaw_deg: yaw.to_degrees(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectTruth {
    pub id: usize,
    pub family: String,
    pub instance: String,
    pub pose: PoseRecord,
    pub linvel_mps: [f64; 3],
    pub angvel_radps: [f64; 3],
    /// Highest point of its collider, base-frame z, metres.
    pub top_z_m: f64,
    pub state: ObjectState,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    pub time_s: f64,
    pub objects: Vec<ObjectTruth>,
    pub tcp: PoseRecord,
    pub joints_rad: [f64; 6],
    pub fingers_rad: Vec<f64>,
    pub protective_stop: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EventKind {
    Spawned,
    /// A settled change of state (held for `SETTLE_S`).
    StateChanged {
        from: ObjectState,
        to: ObjectState,
    },
    /// Fell out of the gripper while it was still closed.
    Slipped,
    /// The arm stopped itself on contact.
    ProtectiveStop {
        link: String,
        other: String,
        force_n: f64,
    },
    /// A robot link started touching something (fingers on objects are not reported).
    RobotContact {
        link: String,
        other: String,
    },
    /// An injected fault took effect.
    Fault {
        fault: crate::scene::faults::FaultKind,
        note: String,
        /// How long it lasts, seconds, for a fault that ends by itself (the camera's
        /// dropout, a spell of depth holes).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        lasts_s: Option<f64>,
    },
    /// The safety scanner's fields put the controller in another safety mode (RTDE's names:
    /// `NORMAL`, `REDUCED`, `SAFEGUARD_STOP`), with the nearest person's distance from the
    /// base's axis, and the path time the arm has lost to the scanner so far.
    SafetyMode {
        mode: String,
        separation_m: Option<f64>,
        slowed_s: f64,
    },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldEvent {
    pub time_s: f64,
    /// The object concerned, if any.
    pub object: Option<usize>,
    #[serde(flatten)]
    pub kind: EventKind,
}
