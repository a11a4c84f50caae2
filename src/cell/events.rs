//! What the cell reports as it works: each step of the cycle, with the reason when one fails.
//! Scoring, logs and recordings listen to these; the cell never learns what they do with them.

use super::sight::Sight;
use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};
use twinpick_perception::RgbdFrame;

/// Where a pick stopped, for the log and the score.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PickStage {
    Plan,
    PreGrasp,
    Descend,
    Close,
    Lift,
    Transfer,
    Release,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum CellEvent {
    /// A frame was captured and perceived.
    Perceived {
        time_s: f64,
        objects: Vec<SeenObject>,
        /// Segmentation and classification wall time for the frame, milliseconds.
        segmentation_ms: f64,
        classification_ms: f64,
    },
    /// Nothing wanted in view; the cell waits at home.
    Idle { time_s: f64 },
    /// The object the cell goes for, and where it aims the TCP (base frame).
    Chosen {
        time_s: f64,
        class: String,
        confidence: f32,
        /// Where the cell places the object (its support centre, base frame).
        object_m: [f64; 3],
        grasp_m: [f64; 3],
        yaw_rad: f64,
        /// Where the object is expected at the grasp (a moving object: at the intercept).
        intercept_s: Option<f64>,
    },
    /// A wanted object left alone, and why (no yaw clears its neighbours, out of reach).
    Skipped {
        time_s: f64,
        class: String,
        position_m: [f64; 3],
        reason: String,
    },
    /// The TCP is over the object, ready to descend.
    AtPreGrasp { time_s: f64 },
    /// A moving object looked at again from over the intercept: in how many frames it was
    /// found, and how far the grasp moved for it (base frame x, y).
    Refined {
        time_s: f64,
        found: usize,
        shift_m: [f64; 2],
    },
    /// The TCP is at the grasp pose, fingers about to close.
    /// Down at the grasp; `riding`: gone down with a moving object and riding on with it while
    /// the fingers close.
    AtGrasp {
        time_s: f64,
        #[serde(default)]
        riding: bool,
    },
    /// The gripper still reported open after a close: the command was lost, and the cell
    /// sends it again where the arm stands.
    CloseIgnored { time_s: f64 },
    /// The gripper says it holds something after the lift.
    Lifted { time_s: f64 },
    /// Released over the bin.
    Released { time_s: f64 },
    /// A pick that failed, at which step and why; the arm has gone home.
    Failed {
        time_s: f64,
        stage: PickStage,
        reason: String,
    },
    /// A protective stop the cell unlocked before going on.
    Unlocked { time_s: f64, reason: String },
    /// A motion of the cell's own (not a pick planned from a frame: going home, the marker
    /// routine) that it would not send, because it would pass through an object it sees.
    Refused {
        time_s: f64,
        motion: String,
        reason: String,
    },
    /// Back home after a pick, with how long it took.
    Home { time_s: f64, cycle_s: f64 },
    /// A path of the pick chosen runs unblended: its blended way failed a check.
    Unblended {
        time_s: f64,
        path: String,
        reason: String,
    },
    /// A pick's cycle ended in the bin, where the object was let go and where the next one
    /// starts (`motion.next_from_bin`), with how long it took.
    InBin { time_s: f64, cycle_s: f64 },
    /// Every object in a frame moved at another speed than the belt's tracks before them
    /// showed: the belt changed speed (m/s in the belt plane).
    BeltChanged {
        time_s: f64,
        from_mps: f64,
        to_mps: f64,
    },
    /// A capture gave no frame; the cell waits and asks again.
    CameraLost { time_s: f64, reason: String },
    /// Frames again after a loss, and how long they were gone on the cell's clock.
    CameraBack { time_s: f64, outage_s: f64 },
    /// A frame in which objects' depth has holes past `max_depth_missing`: how many, and the
    /// worst share missing. The cell takes the frame again.
    DepthHoles {
        time_s: f64,
        objects: usize,
        worst_missing: f64,
    },
    /// A frame without such holes after them, and how long the cell waited for it.
    DepthWhole { time_s: f64, waited_s: f64 },
    /// The controller's safety system slowed or held the arm (RTDE's names: `REDUCED`,
    /// `SAFEGUARD_STOP`): someone in the safety scanner's fields. Told as the cell reads it,
    /// before its next move, and again where a reading is more restrictive than the last told.
    Safeguarded { time_s: f64, mode: String },
    /// The bin's fill-level sensor says full: the cell waits before it begins a pick, or over
    /// the bin with the object in hand.
    BinFull { time_s: f64, input: u8 },
    /// The sensor clear again (the bin emptied), and how long the cell waited for it.
    BinEmptied { time_s: f64, waited_s: f64 },
    /// The fields clear again: how long after the cell first saw them taken, and how long of
    /// that it waited at a standstill for a safeguard stop to clear before a move.
    SafetyClear {
        time_s: f64,
        after_s: f64,
        waited_s: f64,
    },
}

impl CellEvent {
    /// When it happened, on the cell's clock.
    pub fn time_s(&self) -> f64 {
        match self {
            CellEvent::Perceived { time_s, .. }
            | CellEvent::Idle { time_s }
            | CellEvent::Chosen { time_s, .. }
            | CellEvent::Skipped { time_s, .. }
            | CellEvent::AtPreGrasp { time_s }
            | CellEvent::Refined { time_s, .. }
            | CellEvent::AtGrasp { time_s, .. }
            | CellEvent::CloseIgnored { time_s }
            | CellEvent::Lifted { time_s }
            | CellEvent::Released { time_s }
            | CellEvent::Failed { time_s, .. }
            | CellEvent::Unlocked { time_s, .. }
            | CellEvent::Refused { time_s, .. }
            | CellEvent::Home { time_s, .. }
            | CellEvent::InBin { time_s, .. }
            | CellEvent::Unblended { time_s, .. }
            | CellEvent::BeltChanged { time_s, .. }
            | CellEvent::CameraLost { time_s, .. }
            | CellEvent::CameraBack { time_s, .. }
            | CellEvent::DepthHoles { time_s, .. }
            | CellEvent::DepthWhole { time_s, .. }
            | CellEvent::Safeguarded { time_s, .. }
            | CellEvent::BinFull { time_s, .. }
            | CellEvent::BinEmptied { time_s, .. }
            | CellEvent::SafetyClear { time_s, .. } => *time_s,
        }
    }
}

/// An object in a frame, as the cell saw it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeenObject {
    pub class: Option<String>,
    pub confidence: f32,
    /// Its support centre, base frame, metres.
    pub position_m: [f64; 3],
    /// Cut by the image's border: the cell does not act on it.
    pub at_image_edge: bool,
    /// The share of its box in the image without depth.
    #[serde(default)]
    pub depth_missing: f64,
}

/// Who hears the cell's events. A recording also takes the frames and the planned paths,
/// which an event log does without.
pub trait Observer {
    fn event(&mut self, event: &CellEvent);

    /// Whether it wants the detail a recording shows, which costs time to make: the cloud
    /// after each stage of segmentation in [`Observer::frame`], and the planned paths.
    fn wants_detail(&self) -> bool {
        false
    }

    /// Each frame the cell perceived, what it saw in it, and the calibration it saw it with
    /// (the camera's pose in the base frame).
    fn frame(&mut self, _frame: &RgbdFrame, _sight: &Sight, _base_from_camera: &Isometry3<f64>) {}

    /// The path the TCP is planned to take, base frame, before the arm sets off on it.
    fn planned(&mut self, _tcp_path_m: &[Point3<f64>]) {}
}

/// Hears nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct Silent;

impl Observer for Silent {
    fn event(&mut self, _: &CellEvent) {}
}

/// Keeps every event.
#[derive(Debug, Default, Clone)]
pub struct EventLog(pub Vec<CellEvent>);

impl Observer for EventLog {
    fn event(&mut self, event: &CellEvent) {
        self.0.push(event.clone());
    }
}
