//! `twinpick calibrate`: the camera-to-base transform from marker point pairs.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use twinpick_robot::calibration::read_points;
use twinpick_robot::{Calibration, CalibrationMethod};

#[derive(Debug, Args)]
#[command(
    after_help = "POINTS.toml holds one [[pair]] table per marker position, in metres:\n  [[pair]]\n  camera = [0.12, -0.05, 1.03]   # seen by the camera (its optical frame)\n  base = [0.61, 0.20, 0.05]      # the TCP as the robot reports it (base frame)"
)]
pub struct CalibrateArgs {
    /// Point pairs (TOML, `[[pair]]` tables with `camera` and `base`).
    pub points: PathBuf,
    /// `least-squares` over all pairs (Kabsch; default) or `four-point` (the paper's
    /// construction from exactly four pairs).
    #[arg(long, default_value = "least-squares")]
    pub method: CalibrationMethod,
    /// Where to write the transform for the cell (TOML).
    #[arg(long, default_value = "calibration.toml")]
    pub out: PathBuf,
}

/// Values that print as zero at six decimals print without a minus sign.
fn tidy(v: f64) -> f64 {
    if v.abs() < 5e-7 { 0.0 } else { v }
}

pub fn run(args: &CalibrateArgs) -> Result<()> {
    let pairs = read_points(&args.points)?;
    let cal = Calibration::fit(&pairs, args.method)?;
    println!(
        "base_from_camera ({:?}, {} pairs):",
        args.method,
        pairs.len()
    );
    for row in cal.matrix().map(|r| r.map(tidy)) {
        println!(
            "  [{:+.6} {:+.6} {:+.6} {:+.6}]",
            row[0], row[1], row[2], row[3]
        );
    }
    let p = cal.ur_pose().map(tidy);
    println!(
        "UR pose: p[{:.6}, {:.6}, {:.6}, {:.6}, {:.6}, {:.6}]",
        p[0], p[1], p[2], p[3], p[4], p[5]
    );
    for (i, r) in cal.residuals_m.iter().enumerate() {
        println!("  pair {:>2}: residual {:.2} mm", i + 1, r * 1e3);
    }
    println!("RMS residual {:.2} mm", cal.rms_m() * 1e3);
    cal.save(&args.out)?;
    println!("written to {}", args.out.display());
    Ok(())
}
