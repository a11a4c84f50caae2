//! Labelled crops for the classifier: the Washington RGB-D Object layout, read and written, and
//! the leave-one-instance-out splits over it.

pub mod manifest;
pub mod washington;

use crate::crop::{ClassifierInput, CropConfig};
use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// One crop pair, pre-processed exactly as inference crops are.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub class: usize,
    /// Instance id, `<category>_<n>` (`apple_2`).
    pub instance: String,
    /// The video of the instance its frame came from (in the twin's sets, the pose it rests
    /// in: [`Dataset::videos`]).
    pub video: u32,
    pub input: ClassifierInput,
    /// The colour crop's file, for messages.
    pub source: PathBuf,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Dataset {
    /// Category names, sorted; a sample's `class` indexes this list.
    pub classes: Vec<String>,
    pub samples: Vec<Sample>,
    /// Leave-one-instance-out trials: for each, the instance held out of every category.
    pub trials: Vec<Vec<String>>,
    /// The pre-processing the samples went through.
    pub crop: CropConfig,
    /// What each video holds, as the set's manifest names them; empty when it does not.
    pub videos: BTreeMap<u32, String>,
}

impl Dataset {
    /// Sample indices for training and for testing when `held_out` instances are left out.
    pub fn split(&self, held_out: &[String]) -> (Vec<usize>, Vec<usize>) {
        (0..self.samples.len()).partition(|&i| !held_out.contains(&self.samples[i].instance))
    }

    /// Training and test indices for the 1-based `trial` of the set's trials file; without a
    /// trial everything is training.
    pub fn split_trial(&self, trial: Option<usize>) -> Result<(Vec<usize>, Vec<usize>)> {
        let Some(k) = trial else {
            return Ok(((0..self.samples.len()).collect(), Vec::new()));
        };
        let held = self
            .trials
            .get(k.wrapping_sub(1))
            .ok_or_else(|| Error::Mismatch {
                what: "trial",
                reason: format!(
                    "trial {k} asked for; the data set's {} lists {}",
                    washington::TRIALS_FILE,
                    self.trials.len()
                ),
            })?;
        Ok(self.split(held))
    }
}
