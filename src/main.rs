//! `twinpick`: the cell's command line. Each command's arguments and its call into the
//! libraries are in `commands/`.

#![forbid(unsafe_code)]

mod commands;

use clap::{Parser, Subcommand};
use commands::*;

#[derive(Debug, Parser)]
#[command(
    name = "twinpick",
    version,
    about = "Digital twin of a UR10 pick-and-place cell with RGB-D perception"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a scenario in the twin: the cell picks from camera frames, scored against ground
    /// truth; writes report.json, report.md and pictures; exits 1 below the thresholds.
    Run(run::RunArgs),
    /// Serve the twin as a UR10 controller (secondary interface, RTDE, dashboard) and its
    /// camera, for a cell or any UR client in another process.
    Twin(twin::TwinArgs),
    /// Hardware mode: the cell on a UR10 controller over TCP (a real one or `twinpick twin`)
    /// and a camera; `--dry-run` reads state and moves nothing.
    Cell(cell::CellArgs),
    /// Save frames from a camera (the twin's, a recording, an OpenNI2 device) as a recording.
    Record(record::RecordArgs),
    /// Calibrate the camera to the robot in the twin with the marker on the gripper, as the
    /// real cell does; write the transform and its error against the true pose.
    CalibrateTwin(calibrate_twin::CalibrateTwinArgs),
    /// Run scenarios × seeds in parallel (or one slice of them on a batch engine's machine)
    /// and sum each scenario's rates with 95 % intervals; `sweep merge` joins slices.
    Sweep(sweep::SweepArgs),
    /// Run the perception pipeline on a cloud (.pcd, .ply) or an RGB-D PNG pair.
    Perceive(perceive::PerceiveArgs),
    /// Recall and precision of the segmentation at 3 and 5 cm on a labelled clutter set
    /// (`dataset clutter`) or labelled real scans.
    ScoreSegmentation(score_segmentation::ScoreSegmentationArgs),
    /// Fit the camera-to-base transform from marker point pairs; print it and its residuals.
    Calibrate(calibrate::CalibrateArgs),
    /// Run the twin's world from a scene file: the belt and its objects, or scripted picks of
    /// every object from its ground-truth pose.
    Sim(sim::SimArgs),
    /// Render one synthetic Xtion frame of a scene: rgb.png, depth.png, ids.png and
    /// intrinsics.toml, the pair `perceive --rgb --depth` reads.
    Render(render::RenderArgs),
    /// Data sets for the classifier.
    #[command(subcommand)]
    Dataset(dataset::DatasetCommand),
    /// Classify colour + depth crop pairs with the shipped model (or --model).
    Classify(classify::ClassifyArgs),
    /// The classifier network.
    #[command(subcommand)]
    Model(model::ModelCommand),
    /// Train the two-stream classifier stage-wise on a data set in the Washington RGB-D layout.
    Train(train::TrainArgs),
    /// Leave-one-instance-out evaluation: retrain per split with a model's recipe and score
    /// each stream and the fused network on the held-out instances.
    Eval(eval::EvalArgs),
}

fn main() {
    let cli = Cli::parse();
    // Every operation of the classifier's kernels returns fresh buffers; the process keeps
    // freed ones for reuse (see twinpick_kernels::reuse_freed_buffers).
    twinpick_kernels::reuse_freed_buffers();
    let result = match cli.command {
        Command::Run(args) => run::run(&args),
        Command::Twin(args) => twin::run(&args),
        Command::Cell(args) => cell::run(&args),
        Command::Record(args) => record::run(&args),
        Command::CalibrateTwin(args) => calibrate_twin::run(&args),
        Command::Sweep(args) => sweep::run(&args),
        Command::Perceive(args) => perceive::run(&args),
        Command::ScoreSegmentation(args) => score_segmentation::run(&args),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::Sim(args) => sim::run(&args),
        Command::Render(args) => render::run(&args),
        Command::Dataset(command) => dataset::run(&command),
        Command::Classify(args) => classify::run(&args),
        Command::Model(command) => model::run(&command),
        Command::Train(args) => train::run(&args),
        Command::Eval(args) => eval::run(&args),
    };
    if let Err(err) = result {
        eprintln!("error: {err:#}");
        std::process::exit(2);
    }
}
