//! `twinpick calibrate-twin SCENARIO.toml`: the cell's marker calibration on its own, in the
//! twin: the arm shows the marker to the synthetic camera at the scenario's points, the fit is
//! written for the cell, and its error against the camera's true pose is reported.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use twinpick::cell::sight::Perceiver;
use twinpick::run::{Backend, CalibrationReport, calibrate_with_marker_in_twin};
use twinpick::scenario::Scenario;

#[derive(Debug, Args)]
pub struct CalibrateTwinArgs {
    /// Scenario file: its scene, and its `[scenario.calibration.marker]` points.
    pub scenario: PathBuf,
    /// Where to write the transform (TOML, as `twinpick calibrate` writes it).
    #[arg(long, default_value = "calibration.toml")]
    pub out: PathBuf,
    /// Seed for the sensor noise instead of the scenario's.
    #[arg(long)]
    pub seed: Option<u64>,
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &CalibrateTwinArgs) -> Result<()> {
    let scenario = Scenario::from_file(&args.scenario)?;
    // What the routine looks with before it moves: the camera where the drawing puts it.
    let cell = &scenario.cell;
    let perceiver = Perceiver::new(
        cell,
        super::classify::load_classifier(None)?,
        cell.camera_mount.base_from_camera(),
    )?;
    let (fit, truth) = calibrate_with_marker_in_twin(
        &scenario,
        args.seed.unwrap_or(scenario.seed),
        Backend::InProcess,
        &perceiver,
    )?;
    fit.calibration.save(&args.out)?;
    let report = CalibrationReport::of_marker(&fit, &truth);
    if args.json {
        return super::emit(&(serde_json::to_string_pretty(&report)? + "\n"));
    }
    let mut text = format!(
        "marker calibration, {} points: {:.2} mm and {:.3}° from the camera's true pose\n",
        report.points, report.translation_error_mm, report.rotation_error_deg
    );
    for (pair, r) in fit.pairs.iter().zip(&report.residuals_mm) {
        text += &format!(
            "  marker at base ({:+.3}, {:+.3}, {:+.3}) m: residual {r:.2} mm\n",
            pair.base[0], pair.base[1], pair.base[2]
        );
    }
    text += &format!("  rms {:.2} mm\n", report.rms_mm);
    for m in &report.missed {
        text += &format!("  not used: {m}\n");
    }
    text += &format!("  written: {}\n", args.out.display());
    super::emit(&text)
}
