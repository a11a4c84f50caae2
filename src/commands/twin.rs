//! `twinpick twin SCENARIO.toml`: the twin served as a UR10 controller, for a cell (or any UR
//! client) in another process or on another machine. It serves until stopped (Ctrl-C) or for
//! `--for` wall seconds, printing the controller's log as it goes.

use anyhow::{Context, Result};
use clap::Args;
use std::net::IpAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};
use twinpick::ros2::{Ros2Options, Ros2Server};
use twinpick::scenario::Scenario;
use twinpick_robot::controller_model::ControllerModel;
use twinpick_ros2::camera::DepthEncoding;
use twinpick_ros2::{ParticipantConfig, TopicsConfig};
use twinpick_sim::World;
use twinpick_sim::server::{ServerConfig, TwinServer, scene_for};
use twinpick_sim::world::share;

#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  twinpick twin scenarios/mixed_static.toml\n  twinpick twin scenarios/clutter.toml --port-offset 100 --speed 4\n  (then: twinpick cell --robot 127.0.0.1 --port-offset 100 --scenario scenarios/clutter.toml)\n  twinpick twin scenarios/mixed_static.toml --ros2   (then, with ROS 2: ros2 topic list)"
)]
pub struct TwinArgs {
    /// Scenario file: the scene of the world served (its first trial's).
    pub scenario: PathBuf,
    /// Address to listen on; anything but loopback lets other machines drive the twin.
    #[arg(long, default_value = "127.0.0.1")]
    pub listen: IpAddr,
    /// Added to every port: 30001-30003 (primary, secondary, real-time), 30004 (RTDE),
    /// 30011-30013 (read-only), 29999 (dashboard), 30100 (camera).
    #[arg(long, default_value_t = 0)]
    pub port_offset: u16,
    /// Sim seconds per wall second, or `max` to step as fast as the machine allows.
    #[arg(long, default_value = "1")]
    pub speed: String,
    /// Seed instead of the scenario's own.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Which trial's scene to serve.
    #[arg(long, default_value_t = 0)]
    pub trial: usize,
    /// The controller to stand for: `cb3` (3.15, a UR10) or `e-series` (5.11, a UR10e, RTDE
    /// and the real-time interface at 500 Hz, the physics at its 2 ms period).
    #[arg(long, default_value = "cb3", value_parser = parse_controller)]
    pub controller: ControllerModel,
    /// Boot with the arm powered off, brakes on, as a real controller does.
    #[arg(long)]
    pub powered_off: bool,
    /// Folder of URScript programs the dashboard's `load` finds (`load pick.urp` reads
    /// `pick.urp` or `pick.script` in it), as programs saved on a controller.
    #[arg(long, value_name = "DIR")]
    pub programs: Option<PathBuf>,
    /// What the dashboard's `get serial number` answers (digits).
    #[arg(long, default_value = "20183000001")]
    pub serial_number: String,
    /// Stop after this many wall seconds.
    #[arg(long = "for", value_name = "SECONDS")]
    pub run_for: Option<f64>,
    /// Be a ROS 2 node too: the camera, joints, transforms, clock and robot description as
    /// topics, joint trajectories and gripper commands taken (docs/ros2.md). Pure Rust DDS:
    /// no ROS installation needed.
    #[arg(long)]
    pub ros2: bool,
    /// With --ros2: the DDS domain (`ROS_DOMAIN_ID`).
    #[arg(long, value_name = "ID", default_value_t = 0, requires = "ros2")]
    pub ros2_domain: u16,
    /// With --ros2: be seen on every network of this machine, not on loopback only.
    #[arg(long, requires = "ros2")]
    pub ros2_everywhere: bool,
    /// With --ros2: camera frames per sim second.
    #[arg(long, value_name = "HZ", default_value_t = 5.0, requires = "ros2")]
    pub ros2_camera_hz: f64,
    /// With --ros2: joint states, /tf and /clock per sim second (default: the controller's
    /// rate, 125 Hz on a CB3, 500 Hz on an e-Series).
    #[arg(long, value_name = "HZ", requires = "ros2")]
    pub ros2_state_hz: Option<f64>,
    /// With --ros2: depth images in metres (32FC1) instead of millimetres (16UC1).
    #[arg(long, requires = "ros2")]
    pub ros2_depth_metres: bool,
    /// With --ros2: the camera's namespace and frame prefix.
    #[arg(long, value_name = "NAME", default_value = "camera", requires = "ros2")]
    pub ros2_camera: String,
}

fn ros2_options(args: &TwinArgs, scenario: &Scenario) -> Result<Ros2Options> {
    for (flag, hz) in [
        ("--ros2-camera-hz", Some(args.ros2_camera_hz)),
        ("--ros2-state-hz", args.ros2_state_hz),
    ] {
        if let Some(hz) = hz {
            anyhow::ensure!(
                hz.is_finite() && hz > 0.0,
                "{flag}: expected a rate above 0, got {hz}"
            );
        }
    }
    Ok(Ros2Options {
        participant: ParticipantConfig {
            domain_id: args.ros2_domain,
            localhost_only: !args.ros2_everywhere,
            ..ParticipantConfig::default()
        },
        topics: TopicsConfig {
            camera: args.ros2_camera.clone(),
            ..TopicsConfig::default()
        },
        depth: if args.ros2_depth_metres {
            DepthEncoding::Metres
        } else {
            DepthEncoding::Millimetres
        },
        state_hz: args.ros2_state_hz,
        camera_hz: args.ros2_camera_hz,
        envelope: scenario.cell.envelope,
    })
}

fn parse_controller(name: &str) -> Result<ControllerModel, String> {
    ControllerModel::from_name(name)
        .ok_or_else(|| format!("expected cb3 or e-series, got {name:?}"))
}

pub fn run(args: &TwinArgs) -> Result<()> {
    let scenario = Scenario::from_file(&args.scenario)?;
    let speed = match args.speed.as_str() {
        "max" => None,
        s => Some(
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v > 0.0)
                .with_context(|| format!("--speed: expected a factor above 0 or max, got {s:?}"))?,
        ),
    };
    anyhow::ensure!(
        args.trial < scenario.trials,
        "--trial: the scenario has {} trials (0 to {})",
        scenario.trials,
        scenario.trials - 1
    );
    let seed = args.seed.unwrap_or(scenario.seed);
    let scene = scene_for(scenario.trial_scene(seed, args.trial), args.controller);
    let world = share(World::new(scene)?);
    let config = ServerConfig {
        listen: args.listen,
        port_offset: Some(args.port_offset),
        speed,
        powered_on: !args.powered_off,
        programs: args.programs.clone(),
        serial_number: args.serial_number.clone(),
        controller: args.controller,
        ..ServerConfig::default()
    };
    let server = Arc::new(TwinServer::start(world, &config)?);
    let p = server.ports;
    super::emit(&format!(
        "twin of {}, a {} controller ({}, {}), on {}: primary {}, secondary {}, real-time {}, RTDE {}, dashboard {}, camera {} ({})\n",
        scenario.name,
        args.controller.name(),
        args.controller.version().map(|k| k.to_string())[..2].join("."),
        args.controller.robot_model(),
        args.listen,
        p.primary,
        p.secondary,
        p.realtime,
        p.rtde,
        p.dashboard,
        p.camera,
        speed.map_or("as fast as it steps".to_string(), |s| format!(
            "{s}x real time"
        ))
    ))?;
    let ros2 = match args.ros2 {
        true => {
            let node = Ros2Server::start(
                server.clone(),
                args.controller,
                ros2_options(args, &scenario)?,
            )?;
            super::emit(&format!(
                "  ROS 2: node /twinpick on domain {} ({}), camera under /{}\n",
                args.ros2_domain,
                if args.ros2_everywhere {
                    "every network"
                } else {
                    "loopback only"
                },
                args.ros2_camera.trim_matches('/')
            ))?;
            Some(node)
        }
        false => None,
    };
    let started = Instant::now();
    let (mut printed, mut printed_ros2) = (0, 0);
    loop {
        let log = server.log();
        for line in &log[printed.min(log.len())..] {
            super::emit(&format!("  {line}\n"))?;
        }
        printed = log.len();
        if let Some(node) = &ros2 {
            let log = node.log();
            for line in &log[printed_ros2.min(log.len())..] {
                super::emit(&format!("  ROS 2: {line}\n"))?;
            }
            printed_ros2 = log.len();
        }
        if args
            .run_for
            .is_some_and(|s| started.elapsed().as_secs_f64() >= s)
        {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}
