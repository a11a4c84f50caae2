//! `twinpick classify CROP.png...`: class predictions for colour crops with their depth crops
//! beside them (Washington naming: `X_crop.png` and `X_depthcrop.png`), by the shipped model
//! or another.

use anyhow::{Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use twinpick_perception::classifier::{Classifier, ClassifierConfig};
use twinpick_perception::dataset::washington::load_crop_pair;

#[derive(Debug, Args)]
pub struct ClassifyArgs {
    /// Colour crops, each with its `_depthcrop.png` beside it.
    #[arg(required = true)]
    pub crops: Vec<PathBuf>,
    /// Model folder (model.json, model.bpk); default: assets/models/twinpick.
    #[arg(long)]
    pub model: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

fn depth_beside(crop: &Path) -> Result<PathBuf> {
    // A name that is not text cannot end in `_crop.png`: the empty one is refused below,
    // with the path in the message.
    let name = crop
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or_default();
    let stem = name
        .strip_suffix("_crop.png")
        .with_context(|| format!("expected a name ending in _crop.png: {}", crop.display()))?;
    Ok(crop.with_file_name(format!("{stem}_depthcrop.png")))
}

pub fn load_classifier(model: Option<&Path>) -> Result<Classifier> {
    let dir = model.map_or_else(twinpick::assets::shipped_model_dir, Path::to_path_buf);
    Ok(Classifier::load(
        &dir,
        &ClassifierConfig::default(),
        &burn::tensor::Device::flex(),
    )?)
}

pub fn run(args: &ClassifyArgs) -> Result<()> {
    let classifier = load_classifier(args.model.as_deref())?;
    let crop = ClassifierConfig::default().crop;
    let mut inputs = Vec::new();
    for path in &args.crops {
        inputs.push(load_crop_pair(path, &depth_beside(path)?, &crop)?);
    }
    let predictions = classifier.classify(&inputs)?;
    if args.json {
        let rows: Vec<_> = args
            .crops
            .iter()
            .zip(&predictions)
            .map(|(p, pr)| serde_json::json!({"crop": p, "label": pr.label, "confidence": pr.confidence}))
            .collect();
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        for (path, p) in args.crops.iter().zip(&predictions) {
            println!(
                "{}: {} ({:.1} %)",
                path.display(),
                p.label,
                p.confidence * 100.0
            );
        }
    }
    Ok(())
}
