//! `twinpick cell --robot HOST`: hardware mode. The same cycle as `twinpick run`, on a UR10
//! controller over TCP (the real one, or `twinpick twin`) and a camera: the twin's, recorded
//! frames, or an OpenNI2 device. `--dry-run` reads state and one frame and moves nothing.

use super::classify::load_classifier;
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use twinpick::cell::sight::Perceiver;
use twinpick::cell::{CellEvent, Observer};
use twinpick::hardware::session::{calibration_for, dry_run, run_session};
use twinpick::hardware::{CameraChoice, ControllerClock, ur_config};
use twinpick::scenario::Scenario;
use twinpick_robot::ur_client::{UrConfig, UrRobot};

#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  twinpick cell --robot 192.168.1.10 --dry-run\n  twinpick cell --robot 192.168.1.10 --camera openni2 --calibration calibration.toml --scenario cell.toml\n  twinpick cell --robot 127.0.0.1 --camera twin --scenario scenarios/mixed_static.toml   (against twinpick twin)"
)]
pub struct CellArgs {
    /// The controller's host name or address.
    #[arg(long)]
    pub robot: String,
    /// `twin` (the twin server's camera on the robot's host), `recorded:DIR` or `openni2`.
    #[arg(long, default_value = "twin")]
    pub camera: CameraChoice,
    /// The camera-to-base calibration (TOML, from `twinpick calibrate`); without it the cell
    /// runs the marker routine first, after a look at the belt: its points are moved clear of
    /// what stands there, or it refuses before moving.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Where to save a calibration the marker routine made.
    #[arg(long)]
    pub save_calibration: Option<PathBuf>,
    /// The cell's layout and task (a scenario file's scene and `[cell]` tables; its objects
    /// are not read). Default: the shipped cell's layout and every class wanted.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Classifier model folder (default: the shipped one).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// The UR client's settings (TOML: ports, timeouts, speed_scale, the envelope, the
    /// gripper's I/O; see robot/src/ur_client/config.rs); `--robot` sets the host.
    #[arg(long)]
    pub robot_config: Option<PathBuf>,
    /// Added to the controller's ports, for a twin served with --port-offset.
    #[arg(long, default_value_t = 0)]
    pub port_offset: u16,
    /// Power the arm on and release its brakes first if it is not running.
    #[arg(long)]
    pub power_on: bool,
    /// Read the robot's state and one frame, print them, and move nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Run for this many seconds of the controller's time (default: the scenario's limit).
    #[arg(long = "for", value_name = "SECONDS")]
    pub run_for: Option<f64>,
}

/// Prints each event as one JSON line.
struct JsonLines;

impl Observer for JsonLines {
    fn event(&mut self, event: &CellEvent) {
        if let Ok(line) = serde_json::to_string(event) {
            let _ = super::emit(&(line + "\n"));
        }
    }
}

pub fn run(args: &CellArgs) -> Result<()> {
    let scenario = match &args.scenario {
        Some(path) => Scenario::from_file(path)?,
        // The shipped cell's layout (assets/scenes' defaults), with the scenario defaults.
        None => Scenario::from_toml("[scenario]\n", std::path::Path::new("the shipped cell"))?,
    };
    let mut config = match &args.robot_config {
        Some(path) => {
            let c: UrConfig =
                twinpick_files::read_toml::<_, twinpick::Error>(path, "read the robot's settings")?;
            c.validate()
                .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            UrConfig {
                host: args.robot.clone(),
                ..c
            }
        }
        None => ur_config(&args.robot, &scenario.cell),
    };
    for port in [
        &mut config.secondary_port,
        &mut config.rtde_port,
        &mut config.dashboard_port,
    ] {
        *port = port
            .checked_add(args.port_offset)
            .context("--port-offset: past the last port")?;
    }
    let robot = UrRobot::connect(config)
        .with_context(|| format!("cannot reach the controller at {}", args.robot))?;
    let camera_choice = match &args.camera {
        CameraChoice::Twin { .. } => CameraChoice::Twin {
            port_offset: args.port_offset,
        },
        other => other.clone(),
    };
    if args.dry_run {
        let mut camera = camera_choice.open(&args.robot).ok();
        let report = dry_run(&robot, camera.as_mut())?;
        super::emit(&(serde_json::to_string_pretty(&report)? + "\n"))?;
        if camera.is_none() {
            eprintln!("camera {:?}: could not be opened", args.camera);
        }
        return Ok(());
    }
    let mut camera = camera_choice
        .open(&args.robot)
        .with_context(|| format!("camera {:?}", args.camera))?;
    let mut arm = robot.arm();
    if args.power_on {
        arm.bring_up(30.0)?;
    }
    let mut clock = ControllerClock::new(robot.clone());
    let classifier = load_classifier(args.model.as_deref())?;
    // Before the calibration, the camera is where the cell's drawing puts it.
    let cell = &scenario.cell;
    let mut perceiver = Perceiver::new(cell, classifier, cell.camera_mount.base_from_camera())?;
    let calibration = calibration_for(
        args.calibration.as_deref(),
        &mut camera,
        &mut arm,
        &mut clock,
        &scenario.calibration.marker,
        cell,
        &perceiver,
    )?;
    if let (None, Some(path)) = (&args.calibration, &args.save_calibration) {
        calibration.save(path)?;
    }
    perceiver.repose(cell, calibration.base_from_camera)?;
    let summary = run_session(
        camera,
        arm,
        robot.gripper(),
        clock,
        cell,
        &perceiver,
        args.run_for.unwrap_or(scenario.time_limit_s),
        &mut JsonLines,
    )?;
    eprintln!(
        "cell: {} picked, {} failed, {} idle cycles in {:.1} s of the controller's time",
        summary.picked, summary.failed, summary.idle, summary.controller_s
    );
    Ok(())
}
