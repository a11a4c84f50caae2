//! What the cell is told about itself: which classes to pick, where its belt, bin and fixtures
//! are (its layout drawing, in the base frame), its gripper's dimensions, how fast to move and
//! how long to wait. Nothing here describes the objects on the belt; those the cell sees.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use twinpick_perception::PipelineConfig;
use twinpick_robot::safety::SafetyEnvelope;

/// A box of the cell's layout in the robot's base frame: the belt's region of interest, a
/// fixture the gripper and arm must clear.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaseBox {
    /// Centre, base frame, metres.
    pub centre_m: [f64; 3],
    /// Edge lengths along the box's own axes, metres.
    pub size_m: [f64; 3],
    /// Turn about the base's z axis, degrees.
    #[serde(default)]
    pub yaw_deg: f64,
}

impl BaseBox {
    /// The box's own x axis in the base frame (along a belt: its running direction or the
    /// opposite).
    pub fn x_axis(&self) -> [f64; 3] {
        let (s, c) = self.yaw_deg.to_radians().sin_cos();
        [c, s, 0.0]
    }

    pub fn contains(&self, p: [f64; 3]) -> bool {
        let (s, c) = self.yaw_deg.to_radians().sin_cos();
        let d = [0, 1, 2].map(|k| p[k] - self.centre_m[k]);
        let local = [c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]];
        (0..3).all(|k| local[k].abs() <= self.size_m[k] / 2.0)
    }
}

/// The gripper's geometry, as its drawing (and `assets/gripper/three_finger.urdf`) gives it:
/// what the cell needs to place the fingers and to check that they fit between neighbours.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GripperGeometry {
    /// Fingers, evenly spaced about the tool axis.
    pub fingers: usize,
    /// Hinge axis distance from the tool axis, metres.
    pub hinge_radius_m: f64,
    /// Hinge to fingertip, metres.
    pub finger_length_m: f64,
    /// Finger thickness (radial) and width (tangential), metres.
    pub finger_thickness_m: f64,
    pub finger_width_m: f64,
    /// Finger angle when open, radians (negative: swung outwards).
    pub open_rad: f64,
    /// The palm: a cylinder from `tool0` down, metres.
    pub palm_radius_m: f64,
    pub palm_length_m: f64,
    /// TCP below `tool0`, metres: where straight fingertips are.
    pub tcp_below_tool0_m: f64,
    /// Where the hinges sit below `tool0`, metres.
    pub hinge_below_tool0_m: f64,
    /// How fast a finger swings closed, rad/s.
    pub closing_speed_rad_per_s: f64,
}

impl Default for GripperGeometry {
    fn default() -> Self {
        GripperGeometry {
            fingers: 3,
            hinge_radius_m: 0.06,
            finger_length_m: 0.1,
            finger_thickness_m: 0.015,
            finger_width_m: 0.02,
            open_rad: -0.7,
            palm_radius_m: 0.065,
            palm_length_m: 0.06,
            tcp_below_tool0_m: 0.16,
            hinge_below_tool0_m: 0.06,
            closing_speed_rad_per_s: 2.0,
        }
    }
}

impl GripperGeometry {
    /// How far above the TCP the fingertip is when its inner face meets a surface `half_width_m`
    /// from the axis: closing swings the tip up on its arc.
    pub fn tip_rise_m(&self, half_width_m: f64) -> f64 {
        let s = ((self.hinge_radius_m - self.finger_thickness_m / 2.0 - half_width_m)
            / self.finger_length_m)
            .clamp(-1.0, 1.0);
        self.finger_length_m * (1.0 - (1.0 - s * s).sqrt())
    }

    /// How long the open fingers take to reach a surface `half_width_m` from the axis, s.
    pub fn time_to_meet_s(&self, half_width_m: f64) -> f64 {
        let s = ((self.hinge_radius_m - self.finger_thickness_m / 2.0 - half_width_m)
            / self.finger_length_m)
            .clamp(-1.0, 1.0);
        (s.asin() - self.open_rad).max(0.0) / self.closing_speed_rad_per_s
    }

    /// Finger k's direction in the tool's horizontal plane, angle from the tool's x axis.
    pub fn finger_angle(&self, k: usize) -> f64 {
        std::f64::consts::TAU * k as f64 / self.fingers.max(1) as f64
    }
}

/// Where the layout drawing puts the camera, in the base frame: what the cell goes by before it
/// has calibrated, to see whether anything stands where the marker routine will move. The
/// calibration's fit never reads it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraMount {
    /// The optical centre, metres.
    pub position_m: [f64; 3],
    /// A point on the optical axis, metres.
    pub look_at_m: [f64; 3],
    /// Which way the image's +u points, roughly.
    pub right_m: [f64; 3],
    /// How far the real mount may be off the drawing at the belt, metres: every object seen
    /// before the calibration is kept this much further from the arm.
    pub tolerance_m: f64,
}

impl Default for CameraMount {
    fn default() -> Self {
        CameraMount {
            position_m: [0.7, 0.0, 1.3],
            look_at_m: [0.7, 0.0, 0.0],
            right_m: [0.0, -1.0, 0.0],
            tolerance_m: 0.03,
        }
    }
}

impl CameraMount {
    /// The camera's optical frame (z forward, x right, y down) in the base frame.
    pub fn base_from_camera(&self) -> nalgebra::Isometry3<f64> {
        twinpick_robot::calibration::base_from_camera_looking_at(
            self.position_m,
            self.look_at_m,
            self.right_m,
        )
    }
}

/// How the cell grasps what it has classified.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GraspConfig {
    /// The fingers close this far below the object's top, metres...
    pub from_top_m: f64,
    /// ...but never in the lowest part of the object, as a fraction of its height.
    pub lowest_fraction: f64,
    /// Per class `from_top_m`, where a class needs its own: a bottle under its shoulder (its
    /// body is what can be squeezed), a box lower down, a bowl by its rim.
    pub from_top_by_class_m: BTreeMap<String, f64>,
    /// Per class, as a fraction of the object's height instead: round things a little below
    /// their equator (squeezed above it they pop out downwards).
    pub from_top_fraction_by_class: BTreeMap<String, f64>,
    /// Fingertips stay this high above the surface the object stands on, metres.
    pub floor_clearance_m: f64,
    /// Fingers and palm must keep this far from neighbouring objects and fixtures, metres.
    pub clearance_m: f64,
    /// Clusters whose horizontal extents differ by less than this ratio are round: any yaw
    /// grasps them alike, and the tool keeps its yaw.
    pub round_ratio: f64,
    /// Fingertip force when closing, newtons.
    pub force_n: f64,
}

impl Default for GraspConfig {
    fn default() -> Self {
        GraspConfig {
            from_top_m: 0.03,
            lowest_fraction: 0.3,
            from_top_by_class_m: [("water_bottle", 0.09), ("bowl", 0.02), ("cereal_box", 0.07)]
                .into_iter()
                .map(|(c, d)| (c.to_string(), d))
                .collect(),
            from_top_fraction_by_class: ["apple", "orange", "lemon", "ball", "banana"]
                .into_iter()
                .map(|c| (c.to_string(), 0.6))
                .collect(),
            floor_clearance_m: 0.006,
            clearance_m: 0.004,
            round_ratio: 1.15,
            force_n: 6.0,
        }
    }
}

/// Speeds, heights and time limits of the cell's moves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotionConfig {
    /// Joint moves: fraction of nominal speed (the paper's cell: 0.3).
    pub speed_scale: f64,
    /// Straight moves at and near objects, m/s.
    pub linear_speed_mps: f64,
    /// Straight moves in free space, m/s.
    pub fast_linear_speed_mps: f64,
    /// Acceleration of the straight moves, m/s².
    pub linear_acceleration_mps2: f64,
    /// Pre-grasp and lift, this high above the grasp point, metres.
    pub approach_height_m: f64,
    /// Lowest TCP height for moves across the cell, base frame, metres.
    pub clearance_z_m: f64,
    pub move_timeout_s: f64,
    pub gripper_timeout_s: f64,
    /// Blend radius at the pick's corners, metres of TCP way (0: every move stops on its
    /// target, as the reference cell's did): over the object at the clearance height, at the
    /// pre-grasp, at the top of the lift, over the bin, and where the arm rises out of the bin.
    /// Each is cut to half the moves it joins and to what keeps a held object over the ones
    /// on the belt; a corner whose blended way would pass through an object seen is not
    /// blended. On a running belt the approach is not blended (the last look is taken at the
    /// pre-grasp), the transfer is.
    pub blend_m: f64,
    /// After a pick the arm stays in the bin where it let go, out of the camera's view: the
    /// next frame is taken and decided there, and the next pick starts from there (up out of
    /// the bin and on over the belt) instead of by way of home. Home is where the arm waits
    /// when there is nothing to pick, and where it goes after a failed pick.
    pub next_from_bin: bool,
    /// The arm leaves the bin as soon as the fingers are told to open (the object drops as
    /// they part) instead of once they are open; they are open before the next descent.
    pub leave_while_opening: bool,
    /// On a still belt the fingers start closing as the descent begins, where they take
    /// longer to reach the object's widest extent than the descent takes (by
    /// `close_margin_s`), so that they meet it only once the TCP is down.
    pub close_during_descent: bool,
    pub close_margin_s: f64,
}

impl Default for MotionConfig {
    fn default() -> Self {
        MotionConfig {
            speed_scale: 0.3,
            linear_speed_mps: 0.15,
            fast_linear_speed_mps: 0.5,
            linear_acceleration_mps2: 1.0,
            approach_height_m: 0.12,
            clearance_z_m: 0.5,
            move_timeout_s: 30.0,
            gripper_timeout_s: 3.0,
            blend_m: 0.0,
            next_from_bin: false,
            leave_while_opening: false,
            close_during_descent: false,
            close_margin_s: 0.05,
        }
    }
}

/// The bin the cell drops into.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BinConfig {
    /// Where the TCP crosses over the bin, base frame, metres.
    pub over_m: [f64; 3],
    /// Height of the bin's rim, base frame, metres.
    pub rim_z_m: f64,
    /// A held object's underside is lowered to this height above the rim before release.
    pub release_above_rim_m: f64,
    /// Time given to a released object to fall before the next capture, seconds.
    pub settle_s: f64,
    /// The controller's digital input the bin's fill-level sensor is wired to, high when
    /// full; none: the cell has no sensor and does not look.
    pub full_input: Option<u8>,
}

impl Default for BinConfig {
    fn default() -> Self {
        BinConfig {
            over_m: [-0.4, 0.6, 0.5],
            rim_z_m: -0.1,
            release_above_rim_m: 0.05,
            settle_s: 0.3,
            full_input: None,
        }
    }
}

/// Moving-belt picking: tracking over frames and the intercept.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackingConfig {
    /// The belt runs while the cell picks: follow objects over frames and meet them on the way.
    pub enabled: bool,
    /// Where the TCP waits between picks, tool down, base frame, metres: over the belt above the
    /// region of interest, nearer where objects are met than home is (default: home).
    pub watch_m: Option<[f64; 3]>,
    /// A sighting joins a track when it lies this close to the track's prediction, metres.
    pub gate_m: f64,
    /// The fastest the belt runs, m/s: a track seen once may have gone on downstream by as
    /// much as this allows (its gate stretched along the belt), since it has no velocity yet.
    pub max_belt_speed_mps: f64,
    /// Go down with the object instead of waiting for it at the intercept: down along its way
    /// to be over it at the meeting time, then on with it at the belt's speed for `follow_s`
    /// while the fingers close.
    pub follow_belt: bool,
    pub follow_s: f64,
    /// Frames a track needs before its velocity is trusted.
    pub min_frames: usize,
    /// Time between the frames that estimate velocities, seconds.
    pub frame_interval_s: f64,
    /// Objects slower than this are still, m/s.
    pub still_below_mps: f64,
    /// Extra time allowed on top of the planned moves before the object's arrival, seconds:
    /// the last look from over the intercept and the correction it calls for.
    pub intercept_margin_s: f64,
    /// The last look: this many frames, this far apart, seconds.
    pub refine_frames: usize,
    pub refine_interval_s: f64,
    /// The fingers start closing as long before the object reaches the TCP as they take to
    /// meet its sides, plus this, seconds.
    pub close_lead_s: f64,
    /// A track whose velocity is off the belt's by more than this (plus a quarter of the belt's
    /// speed) moves on its own; when every track of a frame is, and they agree with each
    /// other, the belt changed speed, m/s.
    pub belt_change_mps: f64,
}

impl Default for TrackingConfig {
    fn default() -> Self {
        TrackingConfig {
            enabled: false,
            watch_m: None,
            gate_m: 0.05,
            max_belt_speed_mps: 0.35,
            follow_belt: false,
            follow_s: 0.4,
            min_frames: 3,
            frame_interval_s: 0.25,
            still_below_mps: 0.01,
            intercept_margin_s: 1.0,
            refine_frames: 3,
            refine_interval_s: 0.1,
            close_lead_s: 0.0,
            belt_change_mps: 0.02,
        }
    }
}

/// Segmentation as the cell runs it: the pipeline's defaults with a 2 cm cluster radius, since
/// a standing bottle's cap is seen apart from its shoulder over a neck whose sides the camera
/// above hardly sees (1.5 cm cuts it off as an object of its own).
fn cell_perception() -> PipelineConfig {
    let mut config = PipelineConfig::default();
    config.clustering.euclidean.radius_m = 0.02;
    config
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CellConfig {
    /// Classes to pick, as the classifier names them; empty: every class.
    pub wanted: Vec<String>,
    /// Least classifier confidence for a pick.
    pub min_confidence: f32,
    /// The belt's region of interest in the base frame; carried into the camera frame with the
    /// calibration, as the paper's cell does.
    pub roi: BaseBox,
    /// The rest of the segmentation's settings (its `roi` is replaced by the one above).
    pub perception: PipelineConfig,
    /// Fixed parts of the cell: the belt, its rails, the bin's walls.
    pub fixtures: Vec<BaseBox>,
    pub gripper: GripperGeometry,
    pub grasp: GraspConfig,
    pub motion: MotionConfig,
    pub bin: BinConfig,
    pub tracking: TrackingConfig,
    /// Joint angles of home, radians: out of the camera's view of the belt.
    pub home_joints: [f64; 6],
    /// The arm's URDF, whose links are kept `link_clearance_m` from the fixtures along every
    /// move (default, when empty: the shipped UR10's).
    pub arm_urdf: std::path::PathBuf,
    pub link_clearance_m: f64,
    /// What every plan is held to before the arm moves; its floor is the bin's rim, where the
    /// TCP goes lowest (over the belt the grasp's own floor clearance keeps it higher).
    pub envelope: SafetyEnvelope,
    /// An object whose pick failed this many times at the same place is left alone after.
    pub max_failures_per_object: usize,
    /// The camera's place as the layout drawing gives it, for the checks before calibration.
    pub camera_mount: CameraMount,
    /// How the cell's own motions keep clear of the objects it sees.
    pub workspace: super::workspace::WorkspaceConfig,
    /// With nothing wanted in view, wait this long before the next capture, seconds (watching a
    /// running belt: `tracking.frame_interval_s`).
    pub idle_wait_s: f64,
    /// A capture that gives no frame (a lost stream, a stalled read) is tried again after this
    /// long, seconds.
    pub camera_retry_s: f64,
    /// The longest the cell waits for frames to come back before it stops, seconds.
    pub max_camera_outage_s: f64,
    /// An object whose box in the image has more than this share of its pixels without depth
    /// is not acted on: its points, and so its place and size, are not all there.
    pub max_depth_missing: f64,
    /// A frame with such an object is taken again every `camera_retry_s` for up to this long,
    /// seconds; then the cell goes on with the rest of what it sees.
    pub max_holed_wait_s: f64,
    /// The longest the cell waits, before a move, for a safeguard stop to clear (someone in
    /// the scanner's protective field), asking every `camera_retry_s`; then the move is sent
    /// and meets the stop itself, seconds.
    pub max_safeguard_wait_s: f64,
    /// The longest the cell waits for a full bin to be emptied, seconds; then it stops.
    pub max_bin_wait_s: f64,
}

impl Default for CellConfig {
    fn default() -> Self {
        CellConfig {
            wanted: Vec::new(),
            min_confidence: 0.5,
            roi: BaseBox {
                centre_m: [0.7, 0.0, 0.14],
                size_m: [0.56, 2.4, 0.32],
                yaw_deg: 0.0,
            },
            perception: cell_perception(),
            fixtures: Vec::new(),
            gripper: GripperGeometry::default(),
            grasp: GraspConfig::default(),
            motion: MotionConfig::default(),
            bin: BinConfig::default(),
            tracking: TrackingConfig::default(),
            home_joints: twinpick_robot::ur::HOME_JOINTS,
            idle_wait_s: 1.0,
            camera_retry_s: 0.5,
            max_camera_outage_s: 30.0,
            max_depth_missing: 0.45,
            max_holed_wait_s: 10.0,
            max_safeguard_wait_s: 600.0,
            max_bin_wait_s: 600.0,
            max_failures_per_object: 2,
            camera_mount: CameraMount::default(),
            workspace: super::workspace::WorkspaceConfig::default(),
            arm_urdf: std::path::PathBuf::new(),
            link_clearance_m: 0.01,
            envelope: SafetyEnvelope {
                min_tcp_height_m: -0.1,
                ..SafetyEnvelope::default()
            },
        }
    }
}
