//! A run's folder: the checkpoint after every epoch (each stage's weights and optimizer state,
//! and `progress.json`), and the metrics CSV a resumed run trims back to its checkpoint.

use super::schedule::Stage;
use crate::error::{FormatError, IoError, Location, Result};
use burn::module::Module;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochMetrics {
    pub stage: Stage,
    pub epoch: usize,
    pub learning_rate: f64,
    pub train_loss: f64,
    pub train_accuracy: f64,
    /// On the held-out samples, when there are any.
    pub test_loss: Option<f64>,
    pub test_accuracy: Option<f64>,
    pub seconds: f64,
}

pub const METRICS_HEADER: &str =
    "stage,epoch,learning_rate,train_loss,train_accuracy,test_loss,test_accuracy,seconds";

impl EpochMetrics {
    pub fn csv_row(&self) -> String {
        let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.6}"));
        format!(
            "{},{},{},{:.6},{:.6},{},{},{:.2}",
            self.stage.name(),
            self.epoch,
            self.learning_rate,
            self.train_loss,
            self.train_accuracy,
            opt(self.test_loss),
            opt(self.test_accuracy),
            self.seconds
        )
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub(super) struct Checkpoint {
    pub(super) stage: Stage,
    pub(super) epochs_done: usize,
}

const PROGRESS_FILE: &str = "progress.json";
pub const METRICS_FILE: &str = "metrics.csv";

/// Where a run keeps its checkpoints and its metrics CSV.
#[derive(Debug, Clone)]
pub struct RunDir {
    pub dir: PathBuf,
    pub metrics: PathBuf,
}

impl RunDir {
    /// Checkpoints and metrics in one folder.
    pub fn in_folder(dir: &Path) -> Self {
        RunDir {
            dir: dir.to_path_buf(),
            metrics: dir.join(METRICS_FILE),
        }
    }
}

impl RunDir {
    pub(super) fn stage_weights(&self, stage: Stage) -> PathBuf {
        self.dir.join(format!("{}.bpk", stage.name()))
    }

    pub(super) fn stage_optimizer(&self, stage: Stage) -> PathBuf {
        self.dir.join(format!("{}.optim.bpk", stage.name()))
    }

    pub(super) fn read_checkpoint(&self) -> Result<Option<Checkpoint>> {
        let path = self.dir.join(PROGRESS_FILE);
        if !path.is_file() {
            return Ok(None);
        }
        twinpick_files::read_json(&path, "read checkpoint").map(Some)
    }

    pub(super) fn write_checkpoint(&self, c: Checkpoint) -> Result<()> {
        let path = self.dir.join(PROGRESS_FILE);
        let text = serde_json::to_string(&c)
            .map_err(|e| FormatError::new(&path, Location::File, e.to_string()))?;
        Ok(twinpick_files::write(&path, "write checkpoint", text)?)
    }

    pub(super) fn append_metrics(&self, m: &EpochMetrics) -> Result<()> {
        use std::io::Write;
        let path = &self.metrics;
        let new = !path.is_file();
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(|e| IoError::new("open metrics", path, e))?;
        let text = if new {
            format!("{METRICS_HEADER}\n{}\n", m.csv_row())
        } else {
            format!("{}\n", m.csv_row())
        };
        f.write_all(text.as_bytes())
            .map_err(|e| IoError::new("write metrics", path, e).into())
    }

    /// Drops metric rows past the checkpoint (an epoch that ran but was not saved).
    pub(super) fn trim_metrics(&self, keep: &dyn Fn(Stage, usize) -> bool) -> Result<()> {
        let path = &self.metrics;
        if !path.is_file() {
            return Ok(());
        }
        let text = twinpick_files::read_text(path, "read metrics")?;
        let kept: Vec<&str> = text
            .lines()
            .filter(|line| {
                let mut f = line.split(',');
                let name = f.next();
                let stage = Stage::ALL.into_iter().find(|s| Some(s.name()) == name);
                let epoch = f.next().and_then(|e| e.parse().ok());
                match (stage, epoch) {
                    (Some(s), Some(e)) => keep(s, e),
                    _ => *line == METRICS_HEADER,
                }
            })
            .collect();
        Ok(twinpick_files::write(
            path,
            "write metrics",
            kept.join("\n") + "\n",
        )?)
    }
}

pub(super) fn save_module<M: Module>(m: &M, path: &Path) -> Result<()> {
    m.clone()
        .into_record()
        .save(path)
        .map_err(|e| FormatError::new(path, Location::File, e.to_string()).into())
}

pub(super) fn load_module<M: Module>(m: M, path: &Path) -> Result<M> {
    m.try_load_file(path)
        .map_err(|e| FormatError::new(path, Location::File, e.to_string()).into())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn metrics(stage: Stage, epoch: usize) -> EpochMetrics {
        EpochMetrics {
            stage,
            epoch,
            learning_rate: 0.01,
            train_loss: 1.5,
            train_accuracy: 0.25,
            test_loss: None,
            test_accuracy: Some(0.5),
            seconds: 2.0,
        }
    }

    #[test]
    fn a_checkpoint_reads_back_as_written() {
        let dir = tempfile::tempdir().expect("temp dir");
        let run = RunDir::in_folder(dir.path());
        assert_eq!(run.read_checkpoint().expect("none yet"), None);
        let c = Checkpoint {
            stage: Stage::Depth,
            epochs_done: 7,
        };
        run.write_checkpoint(c).expect("written");
        assert_eq!(run.read_checkpoint().expect("read"), Some(c));
    }

    #[test]
    fn metrics_past_the_checkpoint_are_trimmed_and_the_header_kept() {
        let dir = tempfile::tempdir().expect("temp dir");
        let run = RunDir::in_folder(dir.path());
        for (stage, epoch) in [(Stage::Rgb, 1), (Stage::Rgb, 2), (Stage::Depth, 1)] {
            run.append_metrics(&metrics(stage, epoch))
                .expect("appended");
        }
        run.trim_metrics(&|stage, epoch| stage == Stage::Rgb && epoch <= 1)
            .expect("trimmed");
        let text = std::fs::read_to_string(&run.metrics).expect("metrics");
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines,
            [
                METRICS_HEADER,
                "rgb,1,0.01,1.500000,0.250000,,0.500000,2.00"
            ]
        );
    }
}
