//! `twinpick run SCENARIO.toml`: the cell in the twin, scored against ground truth, with its
//! report written and a non-zero exit when the scenario's thresholds fail.

use super::classify::load_classifier;
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use twinpick::record::{RecordConfig, RecordTarget, Recorder};
use twinpick::report::{table, write_report};
use twinpick::ros2::{BagRecorder, TopicWatcher};
use twinpick::run::{Backend, Faults, Progress, Watchers, run_scenario_on};
use twinpick::scenario::Scenario;
use twinpick_ros2::camera::DepthEncoding;
use twinpick_ros2::{Participant, ParticipantConfig, Topics, TopicsConfig};

#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  twinpick run scenarios/mixed_static.toml\n  twinpick run scenarios/trials_50.toml --seed 3 --report out/trials\n  twinpick run scenarios/moving_belt.toml --json > report.json\n  twinpick run scenarios/mixed_static.toml --rerun run.rrd   (then: rerun run.rrd)\n  twinpick run scenarios/mixed_static.toml --mcap run.mcap   (then: ros2 bag play run.mcap)\n  twinpick run scenarios/moving_belt.toml --rerun-connect   (to a viewer started with: rerun)"
)]
pub struct RunArgs {
    /// Scenario file (format: scenarios/README.md).
    pub scenario: PathBuf,
    /// Folder for report.json, report.md and the pictures (default: reports/NAME).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Seed instead of the scenario's own.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Run this many trials instead of the scenario's number.
    #[arg(long)]
    pub trials: Option<usize>,
    /// Print report.json to stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Classifier model folder (default: the shipped one).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Record the run to this file for the rerun viewer (`rerun FILE.rrd`, viewer 0.36).
    #[arg(long, value_name = "FILE.rrd", conflicts_with = "rerun_connect")]
    pub rerun: Option<PathBuf>,
    /// Stream the run to a running rerun viewer instead, at its gRPC proxy address.
    #[arg(
        long,
        value_name = "ADDR",
        num_args = 0..=1,
        default_missing_value = "rerun+http://127.0.0.1:9876/proxy"
    )]
    pub rerun_connect: Option<String>,
    /// Write the run as a ROS 2 bag too (MCAP, CDR): the topics `twinpick twin --ros2`
    /// publishes (docs/ros2.md), for `ros2 bag play`, Foxglove or rerun.
    #[arg(long, value_name = "FILE.mcap")]
    pub mcap: Option<PathBuf>,
    /// The bag's (and --ros2's) joint states, transforms, clock and ground truth, per sim
    /// second.
    #[arg(long, value_name = "HZ", default_value_t = 125.0)]
    pub mcap_state_hz: f64,
    /// Publish the run's topics on ROS 2 as it goes (those of `twinpick twin --ros2`, and the
    /// camera's calibrated pose), loopback only (docs/ros2.md).
    #[arg(long)]
    pub ros2: bool,
    /// With --ros2: the DDS domain (`ROS_DOMAIN_ID`).
    #[arg(long, value_name = "ID", default_value_t = 0, requires = "ros2")]
    pub ros2_domain: u16,
    /// The bag's depth images in metres (32FC1) instead of millimetres (16UC1).
    #[arg(long)]
    pub mcap_depth_metres: bool,
    /// How often a recording poses the arm, the gripper and the objects, per sim second (240
    /// poses them at every physics step).
    #[arg(long, value_name = "HZ", default_value_t = 30.0)]
    pub rerun_pose_hz: f64,
    /// Where the cell's parts are: `in-process`, or `tcp`: the twin served as a UR controller
    /// on loopback and the cell on the UR client (hardware mode against the twin).
    #[arg(long, value_name = "BACKEND", default_value = "in-process")]
    pub backend: BackendName,
    /// With `--backend tcp`: sim seconds per wall second of the served twin (default: as fast
    /// as it steps).
    #[arg(long, value_name = "FACTOR")]
    pub twin_speed: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendName {
    InProcess,
    Tcp,
}

struct Bar(indicatif::ProgressBar);

impl Progress for Bar {
    fn trial_done(&mut self, trial: usize, _of: usize) {
        self.0.set_position(trial as u64);
    }
}

/// Exit status of a scenario below its thresholds (2 is every other error's).
pub const BELOW_THRESHOLDS: i32 = 1;

pub fn run(args: &RunArgs) -> Result<()> {
    let mut scenario = Scenario::from_file(&args.scenario)?;
    if let Some(n) = args.trials {
        anyhow::ensure!(n >= 1, "--trials: expected at least 1");
        scenario.trials = n;
    }
    let backend = match args.backend {
        BackendName::InProcess => {
            anyhow::ensure!(
                args.twin_speed.is_none(),
                "--twin-speed: only with --backend tcp"
            );
            Backend::InProcess
        }
        BackendName::Tcp => Backend::Served {
            speed: args.twin_speed,
            faults: Faults::default(),
        },
    };
    let classifier = load_classifier(args.model.as_deref())?;
    let bar = super::progress::bar(scenario.trials as u64, "trials");
    bar.set_message(scenario.name.clone());
    let mut progress = Bar(bar);
    let target = match (&args.rerun, &args.rerun_connect) {
        (Some(path), _) => {
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).with_context(|| {
                    format!("cannot create the recording's folder {}", dir.display())
                })?;
            }
            Some(RecordTarget::File(path.clone()))
        }
        (None, Some(url)) => Some(RecordTarget::Connect(url.clone())),
        (None, None) => None,
    };
    let mut recorder = match &target {
        Some(target) => {
            anyhow::ensure!(
                args.rerun_pose_hz.is_finite() && args.rerun_pose_hz > 0.0,
                "--rerun-pose-hz: expected a rate above 0, got {}",
                args.rerun_pose_hz
            );
            let config = RecordConfig {
                pose_every_s: 1.0 / args.rerun_pose_hz,
                ..RecordConfig::default()
            };
            Some(Recorder::new(&scenario.name, target, config)?)
        }
        None => None,
    };
    let mut bag = match &args.mcap {
        Some(path) => {
            anyhow::ensure!(
                args.mcap_state_hz.is_finite() && args.mcap_state_hz > 0.0,
                "--mcap-state-hz: expected a rate above 0, got {}",
                args.mcap_state_hz
            );
            let depth = if args.mcap_depth_metres {
                DepthEncoding::Metres
            } else {
                DepthEncoding::Millimetres
            };
            Some(BagRecorder::create(
                path,
                TopicsConfig::default(),
                depth,
                1.0 / args.mcap_state_hz,
            )?)
        }
        None => None,
    };
    let mut live = match args.ros2 {
        true => {
            let participant = Participant::new(
                &ParticipantConfig {
                    domain_id: args.ros2_domain,
                    ..ParticipantConfig::default()
                },
                Topics::default(),
            )?;
            Some(TopicWatcher::new(
                participant,
                TopicsConfig::default(),
                DepthEncoding::Millimetres,
                1.0 / args.mcap_state_hz,
            ))
        }
        false => None,
    };
    let mut watchers = Watchers(Vec::new());
    if let Some(r) = recorder.as_mut() {
        watchers.0.push(r);
    }
    if let Some(b) = bag.as_mut() {
        watchers.0.push(b);
    }
    if let Some(l) = live.as_mut() {
        watchers.0.push(l);
    }
    let output = run_scenario_on(
        backend,
        &scenario,
        args.seed,
        classifier,
        &mut progress,
        &mut watchers,
    )?;
    drop(watchers);
    if let Some(recorder) = recorder {
        recorder.finish()?;
    }
    if let Some(live) = live {
        live.finish()?;
    }
    let bag_written = bag.map(BagRecorder::close).transpose()?;
    progress.0.finish_and_clear();
    let dir = args
        .report
        .clone()
        .unwrap_or_else(|| PathBuf::from("reports").join(&scenario.name));
    let written = write_report(&dir, &output)?;
    if args.json {
        super::emit(&(serde_json::to_string_pretty(&output.report)? + "\n"))?;
    } else {
        super::emit(&table(&output.report))?;
        super::emit(&format!("  report: {}\n", written.markdown.display()))?;
        if let Some(path) = &args.rerun {
            super::emit(&format!(
                "  recording: {} (rerun {})\n",
                path.display(),
                path.display()
            ))?;
        }
        if let Some((path, messages)) = &bag_written {
            super::emit(&format!(
                "  bag: {} ({messages} messages, ROS 2 MCAP)\n",
                path.display()
            ))?;
        }
    }
    if !output.report.passed {
        std::process::exit(BELOW_THRESHOLDS);
    }
    Ok(())
}
