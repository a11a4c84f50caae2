//! Stage-wise training (spec section 4): the colour stream with a head of its own, then the
//! depth stream the same way, then the fusion layers over both streams, frozen.
//!
//! Frozen streams run in inference mode (batch norm on its running statistics, dropout off),
//! so a crop's features do not change during fusion training. They are computed once per
//! crop and per flip and cached; fusion epochs then cost only the two fully connected layers.
//!
//! After every epoch the stage's weights and optimizer state are written to the checkpoint
//! folder with `progress.json`; a resumed run continues after the last finished epoch. Shuffles,
//! flips and dropout draw from generators seeded by (seed, stage, epoch), so a resumed run takes
//! the same batches a run without the interruption would have taken.

use super::batch::{argmax_rows, labels, stack};
use super::model::{Fusion, StreamClassifier, TwoStream};
use crate::dataset::Dataset;
use crate::error::{Error, Location, Result};
use crate::rng::SplitMix64;
use burn::module::Module;
use burn::nn::loss::CrossEntropyLossConfig;
use burn::optim::decay::WeightDecayConfig;
use burn::optim::momentum::MomentumConfig;
use burn::optim::{GradientsParams, ModuleOptimizer, SgdConfig};
use burn::tensor::{Device, Int, Tensor, TensorData};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Seeds initialisation, shuffles, flips and dropout.
    pub seed: u64,
    pub batch_size: usize,
    /// Epochs of each stage.
    pub epochs: usize,
    pub learning_rate: f64,
    /// The rate from `drop_epoch` on (1-based: epochs after the `drop_epoch`-th use it).
    pub late_learning_rate: f64,
    pub drop_epoch: usize,
    pub momentum: f64,
    /// PyTorch's and the paper's 0; burn's own default would be 0.1.
    pub dampening: f64,
    pub weight_decay: f64,
    /// Random horizontal flips, each crop with probability one half.
    pub flip: bool,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            seed: 1,
            batch_size: 64,
            epochs: 50,
            learning_rate: 0.01,
            late_learning_rate: 0.001,
            drop_epoch: 30,
            momentum: 0.9,
            dampening: 0.0,
            weight_decay: 0.0,
            flip: true,
        }
    }
}

impl TrainConfig {
    pub fn validate(&self) -> Result<()> {
        let positive = |field: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::config(field, format!("must be a positive number, got {v}")))
            }
        };
        if self.batch_size == 0 {
            return Err(Error::config("batch_size", "must be at least 1"));
        }
        if self.epochs == 0 {
            return Err(Error::config("epochs", "must be at least 1"));
        }
        positive("learning_rate", self.learning_rate)?;
        positive("late_learning_rate", self.late_learning_rate)?;
        if !(0.0..1.0).contains(&self.momentum) {
            return Err(Error::config("momentum", format!("must be in [0, 1), got {}", self.momentum)));
        }
        if !(0.0..=1.0).contains(&self.dampening) {
            return Err(Error::config("dampening", format!("must be in [0, 1], got {}", self.dampening)));
        }
        if !(self.weight_decay.is_finite() && self.weight_decay >= 0.0) {
            return Err(Error::config("weight_decay", format!("must be >= 0, got {}", self.weight_decay)));
        }
        Ok(())
    }

    /// Learning rate of a 1-based epoch.
    pub fn learning_rate_at(&self, epoch: usize) -> f64 {
        if epoch > self.drop_epoch {
            self.late_learning_rate
        } else {
            self.learning_rate
        }
    }

    fn optimizer(&self) -> ModuleOptimizer {
        let momentum = MomentumConfig::new()
            .with_momentum(self.momentum)
            .with_dampening(self.dampening);
        let decay = (self.weight_decay > 0.0).then(|| WeightDecayConfig::new(self.weight_decay as f32));
        SgdConfig::new()
            .with_momentum((self.momentum > 0.0).then_some(momentum))
            .with_weight_decay(decay)
            .init()
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stage {
    Rgb,
    Depth,
    Fusion,
}

impl Stage {
    pub const ALL: [Stage; 3] = [Stage::Rgb, Stage::Depth, Stage::Fusion];

    pub fn name(self) -> &'static str {
        match self {
            Stage::Rgb => "rgb",
            Stage::Depth => "depth",
            Stage::Fusion => "fusion",
        }
    }

    fn code(self) -> u64 {
        self as u64 + 1
    }
}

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

/// What the caller shows while training runs.
pub trait Progress {
    fn stage_started(&mut self, stage: Stage, epochs: usize, batches_per_epoch: usize, first_epoch: usize);
    fn batch_done(&mut self, stage: Stage, epoch: usize, batch: usize, loss: f64, accuracy: f64);
    fn epoch_done(&mut self, metrics: &EpochMetrics);
}

/// Shows nothing.
#[derive(Debug, Default)]
pub struct Quiet;

impl Progress for Quiet {
    fn stage_started(&mut self, _: Stage, _: usize, _: usize, _: usize) {}
    fn batch_done(&mut self, _: Stage, _: usize, _: usize, _: f64, _: f64) {}
    fn epoch_done(&mut self, _: &EpochMetrics) {}
}

/// The trained network and the stream heads of the first stages (for per-stream accuracy).
#[derive(Debug, Clone)]
pub struct Trained {
    pub rgb: StreamClassifier,
    pub depth: StreamClassifier,
    pub model: TwoStream,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
struct Checkpoint {
    stage: Stage,
    epochs_done: usize,
}

const PROGRESS_FILE: &str = "progress.json";
pub const METRICS_FILE: &str = "metrics.csv";

/// Where a run keeps its checkpoints and metrics.
#[derive(Debug, Clone)]
pub struct RunDir {
    pub dir: PathBuf,
}

impl RunDir {
    fn stage_weights(&self, stage: Stage) -> PathBuf {
        self.dir.join(format!("{}.bpk", stage.name()))
    }

    fn stage_optimizer(&self, stage: Stage) -> PathBuf {
        self.dir.join(format!("{}.optim.bpk", stage.name()))
    }

    fn read_checkpoint(&self) -> Result<Option<Checkpoint>> {
        let path = self.dir.join(PROGRESS_FILE);
        if !path.is_file() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&path).map_err(|e| Error::io("read checkpoint", &path, e))?;
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| Error::format(&path, Location::Line(e.line()), e.to_string()))
    }

    fn write_checkpoint(&self, c: Checkpoint) -> Result<()> {
        let path = self.dir.join(PROGRESS_FILE);
        let text = serde_json::to_string(&c).map_err(|e| Error::format(&path, Location::File, e.to_string()))?;
        std::fs::write(&path, text).map_err(|e| Error::io("write checkpoint", &path, e))
    }

    fn append_metrics(&self, m: &EpochMetrics) -> Result<()> {
        use std::io::Write;
        let path = self.dir.join(METRICS_FILE);
        let new = !path.is_file();
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| Error::io("open metrics", &path, e))?;
        let text = if new {
            format!("{METRICS_HEADER}\n{}\n", m.csv_row())
        } else {
            format!("{}\n", m.csv_row())
        };
        f.write_all(text.as_bytes()).map_err(|e| Error::io("write metrics", &path, e))
    }

    /// Drops metric rows past the checkpoint (an epoch that ran but was not saved).
    fn trim_metrics(&self, keep: &dyn Fn(Stage, usize) -> bool) -> Result<()> {
        let path = self.dir.join(METRICS_FILE);
        if !path.is_file() {
            return Ok(());
        }
        let text = std::fs::read_to_string(&path).map_err(|e| Error::io("read metrics", &path, e))?;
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
        std::fs::write(&path, kept.join("\n") + "\n").map_err(|e| Error::io("write metrics", &path, e))
    }
}

fn save_module<M: Module>(m: &M, path: &Path) -> Result<()> {
    m.clone()
        .into_record()
        .save(path)
        .map_err(|e| Error::format(path, Location::File, e.to_string()))
}

fn load_module<M: Module>(m: M, path: &Path) -> Result<M> {
    m.try_load_file(path)
        .map_err(|e| Error::format(path, Location::File, e.to_string()))
}

/// A shuffled epoch: batches of sample positions and, per sample, whether it is flipped.
fn epoch_plan(n: usize, config: &TrainConfig, stage: Stage, epoch: usize) -> (Vec<usize>, Vec<bool>) {
    let mut rng = SplitMix64::new(config.seed ^ stage.code().wrapping_mul(0x9E37_79B9) ^ (epoch as u64) << 32);
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        order.swap(i, j);
    }
    let flips = (0..n).map(|_| config.flip && rng.next_u64() & 1 == 1).collect();
    (order, flips)
}

fn scalar(t: Tensor<1>) -> f64 {
    t.into_data().convert::<f32>().try_to_vec::<f32>().ok().and_then(|v| v.first().copied()).map_or(f64::NAN, f64::from)
}

fn correct(logits: Tensor<2>, truth: &[usize]) -> usize {
    argmax_rows(logits).iter().zip(truth).filter(|(p, t)| p == t).count()
}

struct Context<'a> {
    data: &'a Dataset,
    train: &'a [usize],
    test: &'a [usize],
    config: &'a TrainConfig,
    run: &'a RunDir,
    device: Device,
    autodiff: Device,
}

impl Context<'_> {
    fn classes(&self) -> usize {
        self.data.classes.len()
    }

    fn truth(&self, idx: &[usize]) -> Vec<usize> {
        idx.iter().map(|&i| self.data.samples[i].class).collect()
    }

    fn stream_input(&self, stage: Stage, idx: &[usize], flips: &[bool], device: &Device) -> Tensor<4> {
        let inputs: Vec<_> = idx.iter().map(|&i| &self.data.samples[i].input).collect();
        let (rgb, depth) = stack(&inputs, flips, device);
        if stage == Stage::Rgb { rgb } else { depth }
    }

    fn finish_epoch(&self, metrics: &EpochMetrics, progress: &mut dyn Progress) -> Result<()> {
        self.run.append_metrics(metrics)?;
        self.run.write_checkpoint(Checkpoint {
            stage: metrics.stage,
            epochs_done: metrics.epoch,
        })?;
        progress.epoch_done(metrics);
        Ok(())
    }

    /// Loss and accuracy over the test samples, in inference mode; `forward` takes positions
    /// in the test list.
    fn test_metrics(&self, forward: &dyn Fn(&[usize]) -> Tensor<2>) -> (Option<f64>, Option<f64>) {
        if self.test.is_empty() {
            return (None, None);
        }
        let loss_fn = CrossEntropyLossConfig::new().init(&self.device);
        let (mut loss, mut hits) = (0.0, 0);
        let positions: Vec<usize> = (0..self.test.len()).collect();
        for chunk in positions.chunks(self.config.batch_size) {
            let logits = forward(chunk);
            let truth: Vec<usize> = chunk.iter().map(|&p| self.data.samples[self.test[p]].class).collect();
            loss += scalar(loss_fn.forward(logits.clone(), labels(&truth, &self.device))) * chunk.len() as f64;
            hits += correct(logits, &truth);
        }
        let n = self.test.len() as f64;
        (Some(loss / n), Some(hits as f64 / n))
    }

    fn train_stream(&self, stage: Stage, resume: Option<Checkpoint>, progress: &mut dyn Progress) -> Result<StreamClassifier> {
        let channels = if stage == Stage::Rgb { 3 } else { 1 };
        let weights = self.run.stage_weights(stage);
        let mut model = StreamClassifier::new(channels, self.classes(), &self.autodiff);
        let mut optim = self.config.optimizer();
        let mut first = 1;
        if let Some(c) = resume.filter(|c| c.stage == stage) {
            model = load_module(model, &weights)?;
            let path = self.run.stage_optimizer(stage);
            optim = optim.load(&path).map_err(|e| Error::format(&path, Location::File, e.to_string()))?;
            first = c.epochs_done + 1;
        }
        let batches = self.train.len().div_ceil(self.config.batch_size);
        progress.stage_started(stage, self.config.epochs, batches, first);
        let loss_fn = CrossEntropyLossConfig::new().init(&self.autodiff);
        for epoch in first..=self.config.epochs {
            let started = Instant::now();
            let lr = self.config.learning_rate_at(epoch);
            self.autodiff.seed(self.config.seed ^ stage.code() << 40 ^ epoch as u64);
            let (order, flips) = epoch_plan(self.train.len(), self.config, stage, epoch);
            let (mut loss_sum, mut hits) = (0.0, 0);
            for (b, chunk) in order.chunks(self.config.batch_size).enumerate() {
                let idx: Vec<usize> = chunk.iter().map(|&k| self.train[k]).collect();
                let flip: Vec<bool> = chunk.iter().map(|&k| flips[k]).collect();
                let truth = self.truth(&idx);
                let logits = model.forward(self.stream_input(stage, &idx, &flip, &self.autodiff));
                let loss = loss_fn.forward(logits.clone(), labels(&truth, &self.autodiff));
                let batch_loss = scalar(loss.clone());
                let batch_hits = correct(logits, &truth);
                let grads = GradientsParams::from_grads(loss.backward(), &model);
                model = optim.step(lr, model, grads);
                loss_sum += batch_loss * idx.len() as f64;
                hits += batch_hits;
                progress.batch_done(stage, epoch, b + 1, batch_loss, batch_hits as f64 / idx.len() as f64);
            }
            let valid = model.valid();
            let (test_loss, test_accuracy) =
                self.test_metrics(&|pos| {
                    let idx: Vec<usize> = pos.iter().map(|&p| self.test[p]).collect();
                    valid.forward(self.stream_input(stage, &idx, &[], &self.device))
                });
            save_module(&model, &weights)?;
            let path = self.run.stage_optimizer(stage);
            optim.save(&path).map_err(|e| Error::format(&path, Location::File, e.to_string()))?;
            let n = self.train.len() as f64;
            self.finish_epoch(
                &EpochMetrics {
                    stage,
                    epoch,
                    learning_rate: lr,
                    train_loss: loss_sum / n,
                    train_accuracy: hits as f64 / n,
                    test_loss,
                    test_accuracy,
                    seconds: started.elapsed().as_secs_f64(),
                },
                progress,
            )?;
        }
        Ok(model.valid())
    }

    /// Both frozen streams' features of `idx`, flipped or not, on the autodiff device.
    fn cached_features(&self, streams: &TwoStream, idx: &[usize], flipped: bool) -> Tensor<2> {
        let mut rows: Vec<f32> = Vec::with_capacity(idx.len() * 1024);
        for chunk in idx.chunks(self.config.batch_size) {
            let inputs: Vec<_> = chunk.iter().map(|&i| &self.data.samples[i].input).collect();
            let (rgb, depth) = stack(&inputs, &vec![flipped; chunk.len()], &self.device);
            let f = streams.features(rgb, depth);
            rows.extend(f.into_data().convert::<f32>().try_to_vec::<f32>().unwrap_or_default());
        }
        let width = rows.len() / idx.len().max(1);
        Tensor::from_data(TensorData::new(rows, [idx.len(), width]), &self.autodiff)
    }

    fn train_fusion(
        &self,
        streams: TwoStream,
        resume: Option<Checkpoint>,
        progress: &mut dyn Progress,
    ) -> Result<TwoStream> {
        let weights = self.run.stage_weights(Stage::Fusion);
        let mut fusion = Fusion::new(self.classes(), &self.autodiff);
        let mut optim = self.config.optimizer();
        let mut first = 1;
        if let Some(c) = resume.filter(|c| c.stage == Stage::Fusion) {
            fusion = load_module(fusion, &weights)?;
            let path = self.run.stage_optimizer(Stage::Fusion);
            optim = optim.load(&path).map_err(|e| Error::format(&path, Location::File, e.to_string()))?;
            first = c.epochs_done + 1;
        }
        let plain = self.cached_features(&streams, self.train, false);
        let mirrored = if self.config.flip {
            Some(self.cached_features(&streams, self.train, true))
        } else {
            None
        };
        let test_features = (!self.test.is_empty()).then(|| {
            self.cached_features(&streams, self.test, false).without_autodiff().to_device(&self.device)
        });
        let batches = self.train.len().div_ceil(self.config.batch_size);
        progress.stage_started(Stage::Fusion, self.config.epochs, batches, first);
        let loss_fn = CrossEntropyLossConfig::new().init(&self.autodiff);
        for epoch in first..=self.config.epochs {
            let started = Instant::now();
            let lr = self.config.learning_rate_at(epoch);
            self.autodiff.seed(self.config.seed ^ Stage::Fusion.code() << 40 ^ epoch as u64);
            let (order, flips) = epoch_plan(self.train.len(), self.config, Stage::Fusion, epoch);
            let (mut loss_sum, mut hits) = (0.0, 0);
            for (b, chunk) in order.chunks(self.config.batch_size).enumerate() {
                let pick = |rows: &[usize]| -> Tensor<1, Int> {
                    let v: Vec<i64> = rows.iter().map(|&k| k as i64).collect();
                    Tensor::from_data(TensorData::new(v, [rows.len()]), &self.autodiff)
                };
                let (flip_rows, plain_rows): (Vec<usize>, Vec<usize>) = chunk.iter().partition(|&&k| flips[k]);
                let mut parts = Vec::new();
                if !plain_rows.is_empty() {
                    parts.push(plain.clone().select(0, pick(&plain_rows)));
                }
                if let (Some(m), false) = (&mirrored, flip_rows.is_empty()) {
                    parts.push(m.clone().select(0, pick(&flip_rows)));
                }
                let truth: Vec<usize> = plain_rows
                    .iter()
                    .chain(flip_rows.iter().filter(|_| mirrored.is_some()))
                    .map(|&k| self.data.samples[self.train[k]].class)
                    .collect();
                let x = Tensor::cat(parts, 0);
                let logits = fusion.forward(x);
                let loss = loss_fn.forward(logits.clone(), labels(&truth, &self.autodiff));
                let batch_loss = scalar(loss.clone());
                let batch_hits = correct(logits, &truth);
                let grads = GradientsParams::from_grads(loss.backward(), &fusion);
                fusion = optim.step(lr, fusion, grads);
                loss_sum += batch_loss * truth.len() as f64;
                hits += batch_hits;
                progress.batch_done(Stage::Fusion, epoch, b + 1, batch_loss, batch_hits as f64 / truth.len().max(1) as f64);
            }
            let valid = fusion.valid();
            let (test_loss, test_accuracy) = match &test_features {
                Some(features) => self.test_metrics(&|pos: &[usize]| {
                    let rows: Vec<i64> = pos.iter().map(|&p| p as i64).collect();
                    let rows = Tensor::from_data(TensorData::new(rows, [pos.len()]), &self.device);
                    valid.forward(features.clone().select(0, rows))
                }),
                None => (None, None),
            };
            save_module(&fusion, &weights)?;
            let path = self.run.stage_optimizer(Stage::Fusion);
            optim.save(&path).map_err(|e| Error::format(&path, Location::File, e.to_string()))?;
            let n = self.train.len() as f64;
            self.finish_epoch(
                &EpochMetrics {
                    stage: Stage::Fusion,
                    epoch,
                    learning_rate: lr,
                    train_loss: loss_sum / n,
                    train_accuracy: hits as f64 / n,
                    test_loss,
                    test_accuracy,
                    seconds: started.elapsed().as_secs_f64(),
                },
                progress,
            )?;
        }
        Ok(TwoStream {
            rgb: streams.rgb,
            depth: streams.depth,
            fusion: fusion.valid(),
        })
    }
}

/// Trains all three stages on `train` (sample indices of `data`), reporting `test` accuracy
/// after each epoch, with checkpoints in `run`. With `resume`, continues from its checkpoint.
pub fn train(
    data: &Dataset,
    train: &[usize],
    test: &[usize],
    config: &TrainConfig,
    run: &RunDir,
    resume: bool,
    progress: &mut dyn Progress,
) -> Result<Trained> {
    config.validate()?;
    if train.is_empty() {
        return Err(Error::Mismatch {
            what: "training set",
            reason: "no samples to train on".into(),
        });
    }
    std::fs::create_dir_all(&run.dir).map_err(|e| Error::io("create run folder", &run.dir, e))?;
    let device = Device::flex();
    device.seed(config.seed);
    let ctx = Context {
        data,
        train,
        test,
        config,
        run,
        device: device.clone(),
        autodiff: device.clone().autodiff(),
    };
    let checkpoint = if resume { run.read_checkpoint()? } else { None };
    let order = |s: Stage| Stage::ALL.iter().position(|&x| x == s).unwrap_or(0);
    // A stage before the checkpoint's is finished; the checkpoint's own may be part-way.
    let finished = |s: Stage| checkpoint.is_some_and(|c| order(s) < order(c.stage) || (s == c.stage && c.epochs_done >= config.epochs));
    match checkpoint {
        Some(c) => run.trim_metrics(&|s, e| order(s) < order(c.stage) || (s == c.stage && e <= c.epochs_done))?,
        None => run.trim_metrics(&|_, _| false)?,
    }
    let mut streams = Vec::new();
    for stage in [Stage::Rgb, Stage::Depth] {
        let channels = if stage == Stage::Rgb { 3 } else { 1 };
        let m = if finished(stage) {
            load_module(StreamClassifier::new(channels, ctx.classes(), &device), &run.stage_weights(stage))?
        } else {
            ctx.train_stream(stage, checkpoint, progress)?
        };
        streams.push(m.valid());
    }
    let (depth, rgb) = (streams.pop(), streams.pop());
    let (Some(rgb), Some(depth)) = (rgb, depth) else {
        unreachable!("two streams were trained")
    };
    let frozen = TwoStream {
        rgb: rgb.stream.clone(),
        depth: depth.stream.clone(),
        fusion: Fusion::new(ctx.classes(), &device),
    }
    .valid();
    let model = if finished(Stage::Fusion) {
        let fusion = load_module(Fusion::new(ctx.classes(), &device), &run.stage_weights(Stage::Fusion))?;
        TwoStream { fusion, ..frozen }
    } else {
        ctx.train_fusion(frozen, checkpoint, progress)?
    };
    Ok(Trained {
        rgb,
        depth,
        model: model.valid(),
    })
}
