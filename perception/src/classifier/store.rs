//! A model on disk: a folder with `model.json` (what the network classifies and how its
//! inputs are made), `model.bpk` (burn's burnpack weights, f32 or f16) and `train.json` (the
//! recipe it was trained with, which evaluation retrains by).

use super::model::{INPUT_SIZE, TwoStream, Weights};
use super::train::TrainConfig;
use crate::crop::CropConfig;
use crate::error::{Error, FormatError, IoError, Location, Result};
use burn::module::{Module, ModuleMapper, Param};
use burn::tensor::{DType, Device, Tensor};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub const META_FILE: &str = "model.json";
pub const WEIGHTS_FILE: &str = "model.bpk";
pub const RECIPE_FILE: &str = "train.json";
pub const ARCHITECTURE: &str = "two-stream-rgbd-cnn";

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    F32,
    F16,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelMeta {
    pub architecture: String,
    /// Class names in output order.
    pub classes: Vec<String>,
    /// Side of the square crops the network takes.
    pub input_size: u32,
    /// The crop pre-processing the weights were trained with.
    pub crop: CropConfig,
    /// How the weights are stored; they are computed in f32 whatever this is.
    pub precision: Precision,
}

impl ModelMeta {
    pub fn new(classes: Vec<String>, crop: CropConfig) -> Self {
        ModelMeta {
            architecture: ARCHITECTURE.to_string(),
            classes,
            input_size: crop.size,
            crop,
            precision: Precision::F32,
        }
    }
}

/// What a model folder records of how it was trained: the data, the settings, the split, and
/// how long it took.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recipe {
    pub data: PathBuf,
    /// Frames of the set that were kept.
    pub every: usize,
    pub config: TrainConfig,
    /// The 1-based trial held out of training, if one was.
    pub test_trial: Option<usize>,
    pub train_samples: usize,
    pub test_samples: usize,
    /// Wall time of the whole run, once it has finished.
    pub seconds: Option<f64>,
    pub threads: usize,
}

impl Recipe {
    /// `dir/train.json`.
    pub fn read(dir: &Path) -> Result<Self> {
        twinpick_files::read_json(&dir.join(RECIPE_FILE), "read training recipe")
    }

    pub fn write(&self, dir: &Path) -> Result<()> {
        let path = dir.join(RECIPE_FILE);
        let text = serde_json::to_string_pretty(self).map_err(|e| record_error(&path, e))?;
        Ok(twinpick_files::write(&path, "write training recipe", text)?)
    }
}

struct CastTo(DType);

impl ModuleMapper for CastTo {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let dtype = self.0;
        param.map(|t| t.cast(dtype))
    }
}

fn record_error(path: &Path, e: impl std::fmt::Display) -> Error {
    FormatError::new(path, Location::File, e.to_string()).into()
}

/// `model` with every weight rounded to f16 and widened back: what a half-precision model file
/// loads as.
pub fn rounded_to_f16(model: TwoStream) -> TwoStream {
    model
        .map(&mut CastTo(DType::F16))
        .map(&mut CastTo(DType::F32))
}

/// Writes `model` and `meta` into `dir` (created if needed).
pub fn save(model: &TwoStream, meta: &ModelMeta, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| IoError::new("create model folder", dir, e))?;
    let weights = dir.join(WEIGHTS_FILE);
    let stored = match meta.precision {
        Precision::F32 => model.clone(),
        Precision::F16 => model.clone().map(&mut CastTo(DType::F16)),
    };
    stored
        .into_record()
        .save(&weights)
        .map_err(|e| record_error(&weights, e))?;
    let meta_path = dir.join(META_FILE);
    let text = serde_json::to_string_pretty(meta).map_err(|e| record_error(&meta_path, e))?;
    Ok(twinpick_files::write(
        &meta_path,
        "write model description",
        text,
    )?)
}

/// Reads `dir/model.json`, checking what can be checked without the weights.
pub fn read_meta(dir: &Path) -> Result<ModelMeta> {
    let path = dir.join(META_FILE);
    let meta: ModelMeta = twinpick_files::read_json::<_, Error>(&path, "read model description")?;
    let bad = |field: &str, reason: String| -> Error {
        FormatError::new(&path, Location::field(field), reason).into()
    };
    if meta.architecture != ARCHITECTURE {
        return Err(bad(
            "architecture",
            format!("expected `{ARCHITECTURE}`, got `{}`", meta.architecture),
        ));
    }
    if meta.classes.len() < 2 {
        return Err(bad(
            "classes",
            format!("expected at least 2 classes, got {}", meta.classes.len()),
        ));
    }
    if meta.input_size as usize != INPUT_SIZE || meta.crop.size != meta.input_size {
        return Err(bad(
            "input_size",
            format!(
                "the network takes {INPUT_SIZE}x{INPUT_SIZE} crops; the file says {} (crop size {})",
                meta.input_size, meta.crop.size
            ),
        ));
    }
    Ok(meta)
}

/// Loads the model in `dir` onto `device`, in f32.
pub fn load(dir: &Path, device: &Device) -> Result<(TwoStream, ModelMeta)> {
    let meta = read_meta(dir)?;
    let weights: PathBuf = dir.join(WEIGHTS_FILE);
    if !weights.is_file() {
        return Err(IoError::new(
            "read model weights",
            &weights,
            std::io::Error::from(std::io::ErrorKind::NotFound),
        )
        .into());
    }
    let record = burn::store::ModuleRecord::load(&weights)
        .map_err(|e| record_error(&weights, e))?
        .cast_to_module_dtype();
    let model = TwoStream::starting(meta.classes.len(), Weights::ToLoad, device)
        .try_load_record(record)
        .map_err(|e| {
            record_error(
                &weights,
                format!(
                    "weights do not fit a {}-class network: {e}",
                    meta.classes.len()
                ),
            )
        })?;
    Ok((model, meta))
}
