//! The classifier as the cell uses it: a stored model, checked against what the cell expects,
//! turning pre-processed crops into class predictions.

use super::batch::{argmax, rows, stack};
use super::fused::{self, FoldedTwoStream};
use super::model::TwoStream;
use super::store::{self, ModelMeta};
use crate::crop::{ClassifierInput, CropConfig, PixelBox, classifier_input};
use crate::error::{Error, Result};
use crate::frame::RgbdFrame;
use crate::pipeline::Perception;
use burn::module::Module;
use burn::tensor::Device;
use burn::tensor::activation::softmax;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What the cell expects of its model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClassifierConfig {
    /// The model folder (default: empty, the shipped model the caller resolves).
    pub model: PathBuf,
    /// The classes the model must output, in order (default: empty, whatever it has).
    pub classes: Vec<String>,
    /// The crop pre-processing the cell feeds it.
    pub crop: CropConfig,
}

impl Default for ClassifierConfig {
    fn default() -> Self {
        ClassifierConfig {
            model: PathBuf::new(),
            classes: Vec::new(),
            crop: CropConfig::default(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Prediction {
    pub class: usize,
    pub label: String,
    /// Softmax probability of `class`.
    pub confidence: f32,
    pub probabilities: Vec<f32>,
}

#[derive(Debug)]
pub struct Classifier {
    model: TwoStream,
    /// The same network with batch norm folded into fused convolutions, where the device
    /// runs them.
    folded: Option<FoldedTwoStream>,
    meta: ModelMeta,
    device: Device,
}

impl Classifier {
    /// Loads the model in `dir` and refuses it when its classes or inputs differ from `config`.
    pub fn load(dir: &Path, config: &ClassifierConfig, device: &Device) -> Result<Self> {
        let (model, meta) = store::load(dir, device)?;
        let where_ = dir.join(store::META_FILE);
        if !config.classes.is_empty() && config.classes != meta.classes {
            return Err(Error::Mismatch {
                what: "classifier classes",
                reason: format!(
                    "the config expects [{}], the model in {} has [{}]",
                    config.classes.join(", "),
                    where_.display(),
                    meta.classes.join(", ")
                ),
            });
        }
        if config.crop != meta.crop {
            return Err(Error::Mismatch {
                what: "classifier input",
                reason: format!(
                    "the config makes crops {:?}, the model in {} was trained on {:?}",
                    config.crop,
                    where_.display(),
                    meta.crop
                ),
            });
        }
        Ok(Self::from_model(model, meta, device.clone()))
    }

    pub fn from_model(model: TwoStream, meta: ModelMeta, device: Device) -> Self {
        let model = model.valid();
        Classifier {
            folded: fused::supports(&device).then(|| FoldedTwoStream::fold(&model)),
            model,
            meta,
            device,
        }
    }

    pub fn meta(&self) -> &ModelMeta {
        &self.meta
    }

    pub fn model(&self) -> &TwoStream {
        &self.model
    }

    /// One prediction per crop, in order; all crops go through the network as one batch.
    pub fn classify(&self, inputs: &[ClassifierInput]) -> Result<Vec<Prediction>> {
        if inputs.is_empty() {
            return Ok(Vec::new());
        }
        if let Some(bad) = inputs.iter().find(|i| i.size != self.meta.input_size) {
            return Err(Error::Mismatch {
                what: "classifier input",
                reason: format!(
                    "a {0}x{0} crop for a {1}x{1} network",
                    bad.size, self.meta.input_size
                ),
            });
        }
        let refs: Vec<&ClassifierInput> = inputs.iter().collect();
        let (rgb, depth) = stack(&refs, &[], &self.meta.crop, &self.device);
        let logits = match &self.folded {
            Some(folded) => folded.forward(rgb, depth),
            None => self.model.forward(rgb, depth),
        };
        let probabilities = rows(softmax(logits, 1));
        Ok(probabilities
            .into_iter()
            .map(|p| {
                let (class, confidence) = argmax(&p);
                Prediction {
                    class,
                    label: self.meta.classes[class].clone(),
                    confidence,
                    probabilities: p,
                }
            })
            .collect())
    }
    /// The class of each detected object with an image region, in the detections' order
    /// (`None` for objects from a cloud without pixels); one batch for the frame.
    pub fn classify_objects(
        &self,
        frame: &RgbdFrame,
        perception: &Perception,
    ) -> Result<Vec<Option<Prediction>>> {
        let rgb = frame.rgb.as_ref().ok_or_else(|| Error::Mismatch {
            what: "frame",
            reason: "the classifier needs its colour image".into(),
        })?;
        let mut inputs = Vec::new();
        let mut owners = Vec::new();
        for (i, o) in perception.objects.iter().enumerate() {
            if let Some(r) = &o.image_region {
                let region = PixelBox {
                    x: r.x,
                    y: r.y,
                    width: r.width,
                    height: r.height,
                };
                inputs.push(classifier_input(
                    rgb,
                    &frame.depth,
                    region,
                    &self.meta.crop,
                )?);
                owners.push(i);
            }
        }
        let mut labels = vec![None; perception.objects.len()];
        for (i, p) in owners.into_iter().zip(self.classify(&inputs)?) {
            labels[i] = Some(p);
        }
        Ok(labels)
    }
}
