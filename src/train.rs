//! `twinpick train DATA/ --out DIR`: stage-wise training of the two-stream classifier, with
//! progress bars, a metrics CSV, per-epoch checkpoints, resume, and the recipe saved beside
//! the weights.

use crate::progress;
use anyhow::{Context, Result};
use clap::Args;
use indicatif::ProgressBar;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;
use twinpick_perception::classifier::device;
use twinpick_perception::classifier::store::{self, ModelMeta, Precision};
use twinpick_perception::classifier::train::{
    self, EpochMetrics, Progress, RunDir, Stage, TrainConfig,
};
use twinpick_perception::crop::CropConfig;
use twinpick_perception::dataset::Dataset;
use twinpick_perception::dataset::washington::{self, LoadConfig};

pub const RECIPE_FILE: &str = "train.json";

/// The data set and the device, as `train` and `eval` both take them.
#[derive(Debug, Args)]
pub struct DataArgs {
    /// Data set folder in the Washington RGB-D layout (`twinpick dataset synth` writes one);
    /// `eval` needs its testinstance_ids.txt.
    pub data: PathBuf,
    /// Keep every n-th frame (default: the data set's manifest.json, else 5 as in the paper).
    #[arg(long)]
    pub every: Option<usize>,
    /// Where to train: `cpu` (burn's flex backend), or `gpu` in a build with the `gpu` feature.
    #[arg(long, default_value = "cpu")]
    pub device: String,
}

#[derive(Debug, Args)]
pub struct TrainArgs {
    #[command(flatten)]
    pub source: DataArgs,
    /// Folder for the model (model.json, model.bpk), train.json, metrics.csv, checkpoints/.
    #[arg(long)]
    pub out: PathBuf,
    /// Training settings, TOML (fields of TrainConfig); flags below override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    #[arg(long)]
    pub epochs: Option<usize>,
    #[arg(long)]
    pub batch_size: Option<usize>,
    #[arg(long)]
    pub learning_rate: Option<f64>,
    #[arg(long)]
    pub late_learning_rate: Option<f64>,
    /// Epoch after which the late learning rate applies.
    #[arg(long)]
    pub drop_epoch: Option<usize>,
    #[arg(long)]
    pub momentum: Option<f64>,
    #[arg(long)]
    pub seed: Option<u64>,
    /// Train without random horizontal flips.
    #[arg(long)]
    pub no_flip: bool,
    /// Hold out this trial's instances (1-based, from testinstance_ids.txt) and report their
    /// accuracy after each epoch.
    #[arg(long)]
    pub test_trial: Option<usize>,
    /// Store the weights in half precision.
    #[arg(long)]
    pub half: bool,
    /// Continue an interrupted run in --out from its last finished epoch, with its saved recipe.
    #[arg(long)]
    pub resume: bool,
}

/// What a model folder records of how it was trained.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Recipe {
    pub data: PathBuf,
    pub every: usize,
    pub config: TrainConfig,
    pub test_trial: Option<usize>,
    pub train_samples: usize,
    pub test_samples: usize,
    pub seconds: Option<f64>,
    pub threads: usize,
}

/// Frames to keep: the flag, else the data set's manifest, else the paper's 5.
pub fn every_for(data: &Path, flag: Option<usize>) -> Result<usize> {
    if let Some(n) = flag {
        return Ok(n);
    }
    let manifest = data.join(crate::synth::MANIFEST_FILE);
    if !manifest.is_file() {
        return Ok(LoadConfig::default().every);
    }
    let text = std::fs::read_to_string(&manifest)
        .with_context(|| format!("cannot read {}", manifest.display()))?;
    let value: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", manifest.display()))?;
    value["every"]
        .as_u64()
        .map(|n| n as usize)
        .with_context(|| {
            format!(
                "{}: `every` is missing or not a whole number",
                manifest.display()
            )
        })
}

pub fn load_data(data: &Path, every: usize) -> Result<Dataset> {
    let started = Instant::now();
    let dataset = washington::load(
        data,
        &LoadConfig {
            every,
            crop: CropConfig::default(),
        },
    )?;
    eprintln!(
        "{}: {} crops of {} classes, {} trials, loaded in {:.1} s",
        data.display(),
        dataset.samples.len(),
        dataset.classes.len(),
        dataset.trials.len(),
        started.elapsed().as_secs_f64()
    );
    Ok(dataset)
}

/// Train and test indices for a 1-based trial (none: everything is training).
pub fn split_for(data: &Dataset, trial: Option<usize>) -> Result<(Vec<usize>, Vec<usize>)> {
    match trial {
        None => Ok(((0..data.samples.len()).collect(), Vec::new())),
        Some(k) => {
            let held = data.trials.get(k.wrapping_sub(1)).with_context(|| {
                format!(
                    "trial {k}: the data set's {} lists {} trials",
                    washington::TRIALS_FILE,
                    data.trials.len()
                )
            })?;
            Ok(data.split(held))
        }
    }
}

fn config_from(args: &TrainArgs) -> Result<TrainConfig> {
    let mut c = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            toml::from_str(&text)
                .with_context(|| format!("{}: bad training config", path.display()))?
        }
        None => TrainConfig::default(),
    };
    let set = |slot: &mut usize, v: Option<usize>| {
        if let Some(v) = v {
            *slot = v;
        }
    };
    set(&mut c.epochs, args.epochs);
    set(&mut c.batch_size, args.batch_size);
    set(&mut c.drop_epoch, args.drop_epoch);
    if let Some(v) = args.learning_rate {
        c.learning_rate = v;
    }
    if let Some(v) = args.late_learning_rate {
        c.late_learning_rate = v;
    }
    if let Some(v) = args.momentum {
        c.momentum = v;
    }
    if let Some(v) = args.seed {
        c.seed = v;
    }
    if args.no_flip {
        c.flip = false;
    }
    c.validate()?;
    Ok(c)
}

pub fn read_recipe(dir: &Path) -> Result<Recipe> {
    let path = dir.join(RECIPE_FILE);
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text)
        .with_context(|| format!("{}: not a training recipe", path.display()))
}

fn write_recipe(dir: &Path, recipe: &Recipe) -> Result<()> {
    let path = dir.join(RECIPE_FILE);
    std::fs::write(&path, serde_json::to_string_pretty(recipe)?)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Progress bars, one per stage, and a line per epoch.
#[derive(Debug, Default)]
pub struct Bars {
    bar: Option<ProgressBar>,
    epochs: usize,
    pub prefix: String,
}

impl Bars {
    pub fn with_prefix(prefix: String) -> Self {
        Bars {
            prefix,
            ..Bars::default()
        }
    }
}

impl Progress for Bars {
    fn stage_started(&mut self, stage: Stage, epochs: usize, batches: usize, first_epoch: usize) {
        let bar = progress::bar((epochs * batches) as u64, "batches");
        bar.set_position(((first_epoch - 1) * batches) as u64);
        bar.set_message(format!("{}{}", self.prefix, stage.name()));
        self.bar = Some(bar);
        self.epochs = epochs;
    }

    fn batch_done(&mut self, stage: Stage, epoch: usize, _batch: usize, loss: f64, accuracy: f64) {
        if let Some(bar) = &self.bar {
            bar.inc(1);
            bar.set_message(format!(
                "{}{} epoch {epoch}/{} loss {loss:.3} acc {:.1} %",
                self.prefix,
                stage.name(),
                self.epochs,
                accuracy * 100.0
            ));
        }
    }

    fn epoch_done(&mut self, m: &EpochMetrics) {
        let test = match (m.test_loss, m.test_accuracy) {
            (Some(l), Some(a)) => format!(", held out: loss {l:.3} acc {:.1} %", a * 100.0),
            _ => String::new(),
        };
        let line = format!(
            "{}{} epoch {}/{}: lr {} loss {:.3} acc {:.1} %{test} ({:.1} s)",
            self.prefix,
            m.stage.name(),
            m.epoch,
            self.epochs,
            m.learning_rate,
            m.train_loss,
            m.train_accuracy * 100.0,
            m.seconds
        );
        // Printed even when the bar is hidden (stderr not a terminal, as in CI logs).
        match &self.bar {
            Some(bar) => bar.suspend(|| eprintln!("{line}")),
            None => eprintln!("{line}"),
        }
        if m.epoch == self.epochs
            && let Some(bar) = self.bar.take()
        {
            bar.finish_and_clear();
        }
    }
}

pub fn run(args: &TrainArgs) -> Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut recipe = if args.resume {
        read_recipe(&args.out).context("--resume needs the train.json of the interrupted run")?
    } else {
        let config = config_from(args)?;
        Recipe {
            data: args.source.data.clone(),
            every: every_for(&args.source.data, args.source.every)?,
            config,
            test_trial: args.test_trial,
            train_samples: 0,
            test_samples: 0,
            seconds: None,
            threads: rayon::current_num_threads(),
        }
    };
    let data = load_data(&args.source.data, recipe.every)?;
    let (train_idx, test_idx) = split_for(&data, recipe.test_trial)?;
    recipe.train_samples = train_idx.len();
    recipe.test_samples = test_idx.len();
    write_recipe(&args.out, &recipe)?;
    let started = Instant::now();
    let run = RunDir {
        dir: args.out.join("checkpoints"),
        metrics: args.out.join(train::METRICS_FILE),
    };
    let device = device::by_name(&args.source.device)?;
    let job = train::Job {
        data: &data,
        train: &train_idx,
        test: &test_idx,
        config: &recipe.config,
        run: &run,
        resume: args.resume,
        device: &device,
    };
    let trained = train::train(job, &mut Bars::default())?;
    let mut meta = ModelMeta::new(data.classes.clone(), CropConfig::default());
    if args.half {
        meta.precision = Precision::F16;
    }
    store::save(&trained.model, &meta, &args.out)?;
    recipe.seconds = Some(started.elapsed().as_secs_f64());
    write_recipe(&args.out, &recipe)?;
    println!(
        "{}: trained on {} crops of {} classes in {:.0} s; model.json, model.bpk, metrics.csv, train.json",
        args.out.display(),
        train_idx.len(),
        data.classes.len(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
