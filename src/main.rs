//! `twinpick`: the cell's command line.

mod perceive;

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
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Perceive(args) => perceive::run(&args),
    };
    if let Err(err) = result {
        eprintln!("error: {err:#}");
        std::process::exit(2);
    }
}
