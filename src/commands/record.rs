//! `twinpick record --camera KIND OUT/`: frames from any camera saved as a recording (colour
//! and 16-bit depth PNGs, intrinsics, timestamps) that `--camera recorded:OUT` plays back.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::time::Duration;
use twinpick::hardware::{CameraChoice, FrameWriter};
use twinpick_perception::Camera;

#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  twinpick record --camera twin frames/   (from twinpick twin on this machine)\n  twinpick record --camera openni2 frames/ --frames 300 --interval 0.1"
)]
pub struct RecordArgs {
    /// `twin` (a twin server's camera at --host), `recorded:DIR` or `openni2`.
    #[arg(long)]
    pub camera: CameraChoice,
    /// The folder to write (created; its frames.csv is replaced).
    pub out: PathBuf,
    /// How many frames to save.
    #[arg(long, default_value_t = 30)]
    pub frames: usize,
    /// Wall seconds between frames.
    #[arg(long, default_value_t = 0.0)]
    pub interval: f64,
    /// Where a twin serves its camera.
    #[arg(long, default_value = "127.0.0.1")]
    pub host: String,
    /// The twin's port offset.
    #[arg(long, default_value_t = 0)]
    pub port_offset: u16,
}

pub fn run(args: &RecordArgs) -> Result<()> {
    anyhow::ensure!(args.frames >= 1, "--frames: expected at least 1");
    anyhow::ensure!(
        args.interval.is_finite() && args.interval >= 0.0,
        "--interval: expected seconds, not below 0, got {}",
        args.interval
    );
    let choice = match &args.camera {
        CameraChoice::Twin { .. } => CameraChoice::Twin {
            port_offset: args.port_offset,
        },
        other => other.clone(),
    };
    let mut camera = choice
        .open(&args.host)
        .with_context(|| format!("camera {:?}", args.camera))?;
    let mut writer = FrameWriter::create(&args.out)?;
    for k in 0..args.frames {
        if k > 0 && args.interval > 0.0 {
            std::thread::sleep(Duration::from_secs_f64(args.interval));
        }
        let frame = camera
            .capture()
            .with_context(|| format!("frame {k} of {}", args.frames))?;
        writer.write(&frame)?;
    }
    super::emit(&format!(
        "{} frames in {} (play back with --camera recorded:{})\n",
        writer.written(),
        args.out.display(),
        args.out.display()
    ))
}
