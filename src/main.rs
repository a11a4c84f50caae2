//! `twinpick`: the cell's command line.

mod calibrate;
mod perceive;
mod render;
mod sim;

use clap::{Parser, Subcommand};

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
    /// Run the perception pipeline on a cloud (.pcd, .ply) or an RGB-D PNG pair.
    Perceive(perceive::PerceiveArgs),
    /// Fit the camera-to-base transform from marker point pairs; print it and its residuals.
    Calibrate(calibrate::CalibrateArgs),
    /// Run the twin's world from a scene file: the belt and its objects, or scripted picks of
    /// every object from its ground-truth pose.
    Sim(sim::SimArgs),
    /// Render one synthetic Xtion frame of a scene: rgb.png, depth.png, ids.png and
    /// intrinsics.toml, the pair `perceive --rgb --depth` reads.
    Render(render::RenderArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Perceive(args) => perceive::run(&args),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::Sim(args) => sim::run(&args),
        Command::Render(args) => render::run(&args),
    };
    if let Err(err) = result {
        eprintln!("error: {err:#}");
        std::process::exit(2);
    }
}
