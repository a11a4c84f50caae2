//! `twinpick render`: one synthetic Xtion frame of a scene at a sim time, written as the RGB-D
//! pair `twinpick perceive --rgb --depth` reads, with the instance-id image beside it.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;
use twinpick_perception::DepthImage;
use twinpick_perception::io::rgbd::{write_depth_png, write_rgb_png};
use twinpick_sim::world::{lock, share};
use twinpick_sim::{World, XtionSim};

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Scene file (format: assets/scenes/README.md; the camera is its `[camera]` table).
    pub scene: PathBuf,
    /// Folder for rgb.png, depth.png (16-bit millimetres, 0 = no depth), ids.png (16-bit:
    /// 0 background, 1 cell, 2 robot, 100 + i object i) and intrinsics.toml.
    #[arg(long)]
    pub out: PathBuf,
    /// Sim time to render at, seconds.
    #[arg(long, default_value_t = 0.5)]
    pub at: f64,
}

pub fn run(args: &RenderArgs) -> Result<()> {
    anyhow::ensure!(
        args.at.is_finite() && args.at >= 0.0,
        "--at: expected a time >= 0, got {}",
        args.at
    );
    let world = share(World::from_file(&args.scene)?);
    lock(&world).run_for(args.at);
    let started = Instant::now();
    let mut camera = XtionSim::new(world.clone())?;
    let (frame, ids) = camera.capture_with_ids()?;
    let took = started.elapsed().as_secs_f64();
    twinpick_files::create_dir(&args.out, "create frame folder")?;
    let k = frame.intrinsics;
    let DepthImage::Millimetres(depth) = &frame.depth else {
        anyhow::bail!("the synthetic Xtion gives millimetres");
    };
    write_depth_png(&args.out.join("depth.png"), k.width, k.height, depth)?;
    if let Some(rgb) = &frame.rgb {
        write_rgb_png(&args.out.join("rgb.png"), rgb)?;
    }
    let ids16: Vec<u16> = ids.iter().map(|&i| i.min(65535) as u16).collect();
    write_depth_png(&args.out.join("ids.png"), k.width, k.height, &ids16)?;
    let intrinsics = args.out.join("intrinsics.toml");
    twinpick_files::write(&intrinsics, "write intrinsics", toml::to_string(&k)?)?;
    let valid = depth.iter().filter(|d| **d > 0).count();
    println!(
        "{}: frame at t = {:.3} s on {} in {:.0} ms: {} of {} pixels with depth; wrote rgb.png, depth.png, ids.png, intrinsics.toml to {}",
        args.scene.display(),
        frame.timestamp_secs,
        camera.adapter_name(),
        took * 1e3,
        valid,
        depth.len(),
        args.out.display()
    );
    Ok(())
}
