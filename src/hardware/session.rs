//! A cell session in hardware mode: what `twinpick cell` does once connected. A dry run reads
//! the robot's state and one camera frame and moves nothing; a session calibrates (or loads
//! a calibration), then runs the same cycle as the twin's runs until its time is up.

use super::ControllerClock;
use crate::cell::calibrate::{MarkerConfig, MarkerGuard, calibrate_with_marker};
use crate::cell::sight::Perceiver;
use crate::cell::{Cell, CellConfig, Clock, Cycle, Observer};
use serde::Serialize;
use twinpick_perception::Camera;
use twinpick_robot::dashboard::{RobotMode, SafetyMode};
use twinpick_robot::ur_client::arm::pose_vector;
use twinpick_robot::ur_client::{UrArm, UrGripper, UrRobot};
use twinpick_robot::{Calibration, Gripper};

/// What a dry run saw: the robot's state and one frame's worth of camera.
#[derive(Debug, Clone, Serialize)]
pub struct DryRun {
    pub controller_time_s: f64,
    pub robot_mode: String,
    pub safety_mode: String,
    pub program_running: bool,
    pub joints_rad: [f64; 6],
    /// `p[x, y, z, rx, ry, rz]` of the TCP, as the controller reports it.
    pub tcp_pose: [f64; 6],
    pub gripper: String,
    pub frame: Option<FrameSummary>,
    /// Why the arm would not move now, if it would not.
    pub not_ready: Option<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct FrameSummary {
    pub width: u32,
    pub height: u32,
    pub timestamp_s: f64,
    /// Share of pixels with a depth reading.
    pub depth_coverage: f64,
    pub colour: bool,
}

fn name_of<T: Copy>(code: i32, from: fn(i32) -> Option<T>, name: fn(T) -> &'static str) -> String {
    from(code).map_or_else(|| format!("unknown ({code})"), |m| name(m).to_string())
}

/// Reads state and one frame; sends nothing that moves.
pub fn dry_run<C: Camera>(robot: &UrRobot, camera: Option<&mut C>) -> Result<DryRun, crate::Error> {
    let state = robot.link.state().map_err(super::link_error)?;
    let gripper = robot
        .gripper()
        .state()
        .map(|s| format!("{s:?}"))
        .unwrap_or_else(|e| e.to_string());
    let robot_mode = name_of(state.robot_mode, RobotMode::from_code, RobotMode::name);
    let safety_mode = name_of(state.safety_mode, SafetyMode::from_code, SafetyMode::name);
    let not_ready = match (
        RobotMode::from_code(state.robot_mode),
        SafetyMode::from_code(state.safety_mode),
    ) {
        (Some(RobotMode::Running), Some(SafetyMode::Normal | SafetyMode::Reduced)) => None,
        _ => Some(format!(
            "robot mode {robot_mode}, safety mode {safety_mode}: a cell needs RUNNING and NORMAL"
        )),
    };
    let frame = match camera {
        Some(c) => {
            let f = c.capture().map_err(crate::cell::CellError::Camera)?;
            let n = f.depth.len().max(1);
            let with_depth = (0..f.depth.len())
                .filter(|&i| f.depth.metres_at(i).is_some())
                .count();
            Some(FrameSummary {
                width: f.intrinsics.width,
                height: f.intrinsics.height,
                timestamp_s: f.timestamp_secs,
                depth_coverage: with_depth as f64 / n as f64,
                colour: f.rgb.is_some(),
            })
        }
        None => None,
    };
    Ok(DryRun {
        controller_time_s: state.timestamp_s,
        robot_mode,
        safety_mode,
        program_running: state.runtime_state == twinpick_robot::ur_client::link::PLAYING,
        joints_rad: state.q,
        tcp_pose: pose_vector(&twinpick_robot::ur_client::arm::pose_of(&state.tcp)),
        gripper,
        frame,
        not_ready,
    })
}

/// The calibration a session uses: a file's, or the marker routine run now, which looks at
/// the belt through `perceiver` (posed at the cell's drawn camera mount) before it moves and
/// refuses when what it sees is in the way.
#[allow(clippy::too_many_arguments)]
pub fn calibration_for<C: Camera>(
    file: Option<&std::path::Path>,
    camera: &mut C,
    arm: &mut UrArm,
    clock: &mut ControllerClock,
    marker: &MarkerConfig,
    config: &CellConfig,
    perceiver: &Perceiver,
) -> Result<Calibration, crate::Error> {
    match file {
        Some(path) => Ok(Calibration::load(path)?),
        None => {
            let guard = MarkerGuard::for_cell(perceiver, config)?;
            let timeout = config.motion.move_timeout_s;
            Ok(calibrate_with_marker(camera, arm, clock, marker, &guard, timeout)?.calibration)
        }
    }
}

/// How a session went, cycle by cycle.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SessionSummary {
    pub picked: usize,
    pub failed: usize,
    pub idle: usize,
    pub controller_s: f64,
}

/// Runs the cycle until `duration_s` of the controller's time has passed (or the cell stops
/// with an error), telling `observer` of every event; `perceiver` holds the calibration.
#[allow(clippy::too_many_arguments)]
pub fn run_session<C: Camera>(
    camera: C,
    arm: UrArm,
    gripper: UrGripper,
    clock: ControllerClock,
    config: &CellConfig,
    perceiver: &Perceiver,
    duration_s: f64,
    observer: &mut dyn Observer,
) -> Result<SessionSummary, crate::Error> {
    let mut cell = Cell::new(camera, arm, gripper, clock, perceiver, config.clone())?;
    let start = cell.clock.now_s();
    let mut summary = SessionSummary::default();
    cell.go_home(observer)?;
    while cell.clock.now_s() - start < duration_s {
        match cell.cycle(observer)? {
            Cycle::Picked => summary.picked += 1,
            Cycle::Failed { .. } => summary.failed += 1,
            Cycle::Idle => summary.idle += 1,
        }
    }
    summary.controller_s = cell.clock.now_s() - start;
    Ok(summary)
}
