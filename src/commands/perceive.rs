//! `twinpick perceive`: segmentation of one cloud or RGB-D frame, printed for people or as JSON.

use super::classify::load_classifier;
use anyhow::{Result, bail};
use clap::Args;
use std::path::PathBuf;
use twinpick::perception_report;
use twinpick_perception::cluster::ClusteringMode;
use twinpick_perception::io::{read_cloud, rgbd};
use twinpick_perception::pipeline::StageTimes;
use twinpick_perception::{CameraIntrinsics, Pipeline, PipelineConfig};

#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  twinpick perceive ../shared/data/mOSD/test55.pcd --clustering separate\n  twinpick perceive --rgb rgb.png --depth depth.png --intrinsics intrinsics.toml --json\n  twinpick perceive --print-config > perception.toml"
)]
pub struct PerceiveArgs {
    /// A point cloud: .pcd (ascii, binary, binary_compressed) or .ply (ascii, binary_little_endian).
    #[arg(required_unless_present_any = ["depth", "print_config"], conflicts_with_all = ["rgb", "depth"])]
    pub input: Option<PathBuf>,
    /// Colour PNG registered to --depth (optional: without it objects have no colour).
    #[arg(long, requires = "depth")]
    pub rgb: Option<PathBuf>,
    /// 16-bit depth PNG in millimetres, 0 = no reading.
    #[arg(long)]
    pub depth: Option<PathBuf>,
    /// Camera intrinsics for --depth (.toml or .json with fx, fy, cx, cy, width, height);
    /// default: the Asus Xtion's (fx = fy = 570.3422, cx = 319.5, cy = 239.5, 640x480).
    #[arg(long, requires = "depth")]
    pub intrinsics: Option<PathBuf>,
    /// Pipeline settings (TOML); missing keys take their defaults, see --print-config.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Clustering algorithm, overriding the config: `euclidean` (the paper's) or `separate`
    /// (also splits objects that touch).
    #[arg(long)]
    pub clustering: Option<ClusteringMode>,
    /// Classify each object with the two-stream network (needs --rgb): the shipped model, or
    /// --model.
    #[arg(long, requires = "rgb")]
    pub classify: bool,
    /// Model folder for --classify (default: assets/models/twinpick).
    #[arg(long, requires = "classify")]
    pub model: Option<PathBuf>,
    /// Print one JSON object (objects, stage_ms, total_ms) instead of text.
    #[arg(long)]
    pub json: bool,
    /// Write the colour image with each object's box outlined and numbered (needs --rgb).
    #[arg(long, requires = "rgb")]
    pub annotate: Option<PathBuf>,
    /// Run the pipeline N more times in this process after the first (warm: files read, memory
    /// touched) and report each stage's median over those N, as the benches measure. Set
    /// RAYON_NUM_THREADS=1 for one thread, as PCL's harness runs.
    #[arg(long, value_name = "N")]
    pub repeat: Option<usize>,
    /// Print the configuration that would be used, as TOML, and exit.
    #[arg(long)]
    pub print_config: bool,
}

pub fn run(args: &PerceiveArgs) -> Result<()> {
    let mut config = match &args.config {
        Some(path) => PipelineConfig::from_file(path)?,
        None => PipelineConfig::default(),
    };
    if let Some(mode) = args.clustering {
        config.clustering.mode = mode;
    }
    if args.print_config {
        print!("{}", toml::to_string(&config)?);
        return Ok(());
    }
    let pipeline = Pipeline::new(config)?;
    if args.repeat == Some(0) {
        bail!("--repeat: expected at least 1 run");
    }
    let mut labels = Vec::new();
    let (source, result) = match (&args.input, &args.depth) {
        (Some(path), _) => {
            let cloud = read_cloud(path)?;
            let mut result = pipeline.run_cloud(&cloud)?;
            if let Some(n) = args.repeat {
                let runs = (0..n)
                    .map(|_| pipeline.run_cloud(&cloud).map(|r| r.times))
                    .collect::<Result<Vec<_>, _>>()?;
                result.times = StageTimes::median_of(&runs).unwrap_or(result.times);
            }
            (path.display().to_string(), result)
        }
        (None, Some(depth)) => {
            let intrinsics = match &args.intrinsics {
                Some(p) => rgbd::read_intrinsics(p)?,
                None => CameraIntrinsics::XTION,
            };
            let frame = rgbd::read_rgbd_pair(args.rgb.as_deref(), depth, intrinsics)?;
            let mut result = pipeline.run_frame(&frame)?;
            if let Some(n) = args.repeat {
                let runs = (0..n)
                    .map(|_| pipeline.run_frame(&frame).map(|r| r.times))
                    .collect::<Result<Vec<_>, _>>()?;
                result.times = StageTimes::median_of(&runs).unwrap_or(result.times);
            }
            if args.classify {
                labels =
                    load_classifier(args.model.as_deref())?.classify_objects(&frame, &result)?;
            }
            if let (Some(out), Some(rgb)) = (&args.annotate, &frame.rgb) {
                rgbd::write_rgb_png(out, &perception_report::annotate(rgb, &result))?;
            }
            (depth.display().to_string(), result)
        }
        (None, None) => bail!("give a cloud file, or --depth (and optionally --rgb)"),
    };
    if args.json {
        let value = perception_report::to_json(&source, &result, &labels);
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        print!("{}", perception_report::to_text(&source, &result, &labels));
    }
    Ok(())
}
