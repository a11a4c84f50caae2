//! `twinpick score-segmentation PATH...`: recall and precision of the segmentation at 3 and
//! 5 cm on a clutter set (its tuning and held-out parts apart) or on labelled real scans.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use twinpick::segmentation_score::{score_paths, table};
use twinpick_perception::PipelineConfig;
use twinpick_perception::cluster::ClusteringMode;

#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  twinpick dataset clutter /tmp/clutter --frames 40\n  twinpick score-segmentation /tmp/clutter --config docs/twin_frame.toml --clustering separate\n  twinpick score-segmentation ../shared/data/mOSD/test*.pcd --clustering separate"
)]
pub struct ScoreSegmentationArgs {
    /// Clutter set folders (`twinpick dataset clutter`) or clouds with a mOSD label field.
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// Pipeline settings (TOML); missing keys take their defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    #[arg(long)]
    pub clustering: Option<ClusteringMode>,
    /// Print JSON instead of the table.
    #[arg(long)]
    pub json: bool,
    /// List every labelled object missed, and every cluster left over, at 3 cm.
    #[arg(long)]
    pub misses: bool,
}

pub fn run(args: &ScoreSegmentationArgs) -> Result<()> {
    let mut config = match &args.config {
        Some(path) => PipelineConfig::from_file(path)?,
        None => PipelineConfig::default(),
    };
    if let Some(mode) = args.clustering {
        config.clustering.mode = mode;
    }
    let parts = score_paths(&args.paths, &config)?;
    if args.json {
        return super::emit(&(serde_json::to_string_pretty(&parts)? + "\n"));
    }
    let mut out = table(&parts);
    if args.misses {
        for p in &parts {
            for m in &p.misses {
                out += &format!("missed in {}: {m}\n", p.part);
            }
            for e in &p.extras {
                out += &format!("extra in {}: {e}\n", p.part);
            }
        }
    }
    super::emit(&out)
}
