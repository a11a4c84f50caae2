//! `twinpick train DATA/ --out DIR`: stage-wise training of the two-stream classifier, with
//! progress bars, a metrics CSV, per-epoch checkpoints, resume, and the recipe saved beside
//! the weights.

use super::progress::Bars;
use anyhow::{Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use std::time::Instant;
use twinpick_perception::classifier::device;
use twinpick_perception::classifier::store::{self, ModelMeta, Precision, Recipe};
use twinpick_perception::classifier::train::{self, RunDir, TrainConfig};
use twinpick_perception::crop::CropConfig;
use twinpick_perception::dataset::Dataset;
use twinpick_perception::dataset::washington::{self, LoadConfig};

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

/// The data set at `data`, keeping every `every`-th frame; says what it loaded.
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

/// The config file's settings, then the flags over them.
fn config_from(args: &TrainArgs) -> Result<TrainConfig> {
    let mut c = match &args.config {
        Some(path) => TrainConfig::from_file(path)?,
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
    for (slot, v) in [
        (&mut c.learning_rate, args.learning_rate),
        (&mut c.late_learning_rate, args.late_learning_rate),
        (&mut c.momentum, args.momentum),
    ] {
        if let Some(v) = v {
            *slot = v;
        }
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

pub fn run(args: &TrainArgs) -> Result<()> {
    twinpick_files::create_dir(&args.out, "create model folder")?;
    let mut recipe = if args.resume {
        Recipe::read(&args.out).context("--resume needs the train.json of the interrupted run")?
    } else {
        Recipe {
            data: args.source.data.clone(),
            every: washington::every_for(&args.source.data, args.source.every)?,
            config: config_from(args)?,
            test_trial: args.test_trial,
            train_samples: 0,
            test_samples: 0,
            seconds: None,
            threads: rayon::current_num_threads(),
        }
    };
    let data = load_data(&args.source.data, recipe.every)?;
    let (train_idx, test_idx) = data.split_trial(recipe.test_trial)?;
    recipe.train_samples = train_idx.len();
    recipe.test_samples = test_idx.len();
    recipe.write(&args.out)?;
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
    recipe.write(&args.out)?;
    println!(
        "{}: trained on {} crops of {} classes in {:.0} s; model.json, model.bpk, metrics.csv, train.json",
        args.out.display(),
        train_idx.len(),
        data.classes.len(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
