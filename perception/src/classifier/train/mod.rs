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
//!
//! The settings and the schedule are `schedule.rs`, the run's folder `run_dir.rs`; this file is
//! the data loop over them.

mod run_dir;
mod schedule;

pub use run_dir::{EpochMetrics, METRICS_FILE, METRICS_HEADER, RunDir};
pub use schedule::{ColourJitter, Stage, TrainConfig};

use super::batch::{Augment, ColourShift, argmax_rows, labels, stack, values};
use super::model::{Fusion, StreamClassifier, TwoStream};
use crate::dataset::Dataset;
use crate::error::{Error, FormatError, IoError, Location, Result};
use crate::rng::SplitMix64;
use burn::module::Module;
use burn::nn::loss::{CrossEntropyLoss, CrossEntropyLossConfig};
use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Int, Tensor, TensorData};
use run_dir::{Checkpoint, load_module, save_module};
use schedule::epoch_plan;
use std::time::Instant;

/// What the caller shows while training runs.
pub trait Progress {
    fn stage_started(
        &mut self,
        stage: Stage,
        epochs: usize,
        batches_per_epoch: usize,
        first_epoch: usize,
    );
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

fn scalar(t: Tensor<1>) -> f64 {
    values(t).first().copied().map_or(f64::NAN, f64::from)
}

fn correct(logits: Tensor<2>, truth: &[usize]) -> usize {
    argmax_rows(logits)
        .iter()
        .zip(truth)
        .filter(|(p, t)| p == t)
        .count()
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

    fn stream_input(
        &self,
        stage: Stage,
        idx: &[usize],
        augments: &[Augment],
        device: &Device,
    ) -> Tensor<4> {
        let inputs: Vec<_> = idx.iter().map(|&i| &self.data.samples[i].input).collect();
        let (rgb, depth) = stack(&inputs, augments, &self.data.crop, device);
        if stage == Stage::Rgb { rgb } else { depth }
    }

    /// A stage's module and optimizer, fresh or from the checkpoint when resuming this stage,
    /// and the first epoch to run.
    fn start_stage<M: Module>(
        &self,
        stage: Stage,
        fresh: M,
        resume: Option<Checkpoint>,
    ) -> Result<(M, ModuleOptimizer, usize)> {
        let optim = self.config.optimizer();
        let Some(c) = resume.filter(|c| c.stage == stage) else {
            return Ok((fresh, optim, 1));
        };
        let module = load_module(fresh, &self.run.stage_weights(stage))?;
        let path = self.run.stage_optimizer(stage);
        let optim = optim
            .load(&path)
            .map_err(|e| FormatError::new(&path, Location::File, e.to_string()))?;
        Ok((module, optim, c.epochs_done + 1))
    }

    /// One SGD step on a batch: the cross-entropy of `logits` against `truth`, its gradients
    /// applied to `module` at rate `lr`; returns the module, the batch's mean loss and how many
    /// of its samples the logits got right.
    fn learn<M: Module>(
        &self,
        module: M,
        optim: &mut ModuleOptimizer,
        lr: f64,
        loss_fn: &CrossEntropyLoss,
        logits: Tensor<2>,
        truth: &[usize],
    ) -> (M, f64, usize) {
        let loss = loss_fn.forward(logits.clone(), labels(truth, &self.autodiff));
        let batch_loss = scalar(loss.clone());
        let batch_hits = correct(logits, truth);
        let grads = GradientsParams::from_grads(loss.backward(), &module);
        (optim.step(lr, module, grads), batch_loss, batch_hits)
    }

    /// Checkpoints the stage after an epoch, then records and reports its metrics.
    fn end_epoch<M: Module>(
        &self,
        module: &M,
        optim: &ModuleOptimizer,
        metrics: EpochMetrics,
        progress: &mut dyn Progress,
    ) -> Result<()> {
        save_module(module, &self.run.stage_weights(metrics.stage))?;
        let path = self.run.stage_optimizer(metrics.stage);
        optim
            .save(&path)
            .map_err(|e| FormatError::new(&path, Location::File, e.to_string()))?;
        self.run.append_metrics(&metrics)?;
        self.run.write_checkpoint(Checkpoint {
            stage: metrics.stage,
            epochs_done: metrics.epoch,
        })?;
        progress.epoch_done(&metrics);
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
            let truth: Vec<usize> = chunk
                .iter()
                .map(|&p| self.data.samples[self.test[p]].class)
                .collect();
            loss += scalar(loss_fn.forward(logits.clone(), labels(&truth, &self.device)))
                * chunk.len() as f64;
            hits += correct(logits, &truth);
        }
        let n = self.test.len() as f64;
        (Some(loss / n), Some(hits as f64 / n))
    }

    fn train_stream(
        &self,
        stage: Stage,
        resume: Option<Checkpoint>,
        progress: &mut dyn Progress,
    ) -> Result<StreamClassifier> {
        let channels = if stage == Stage::Rgb { 3 } else { 1 };
        let fresh = StreamClassifier::new(channels, self.classes(), &self.autodiff);
        let (mut model, mut optim, first) = self.start_stage(stage, fresh, resume)?;
        let batches = self.train.len().div_ceil(self.config.batch_size);
        progress.stage_started(stage, self.config.epochs, batches, first);
        let loss_fn = CrossEntropyLossConfig::new().init(&self.autodiff);
        for epoch in first..=self.config.epochs {
            let started = Instant::now();
            let lr = self.config.learning_rate_at(epoch);
            self.autodiff
                .seed(self.config.seed ^ stage.code() << 40 ^ epoch as u64);
            let (order, augments) = epoch_plan(self.train.len(), self.config, stage, epoch);
            let (mut loss_sum, mut hits) = (0.0, 0);
            for (b, chunk) in order.chunks(self.config.batch_size).enumerate() {
                let idx: Vec<usize> = chunk.iter().map(|&k| self.train[k]).collect();
                let aug: Vec<Augment> = chunk.iter().map(|&k| augments[k]).collect();
                let truth = self.truth(&idx);
                let logits = model.forward(self.stream_input(stage, &idx, &aug, &self.autodiff));
                let (learnt, batch_loss, batch_hits) =
                    self.learn(model, &mut optim, lr, &loss_fn, logits, &truth);
                model = learnt;
                loss_sum += batch_loss * idx.len() as f64;
                hits += batch_hits;
                progress.batch_done(
                    stage,
                    epoch,
                    b + 1,
                    batch_loss,
                    batch_hits as f64 / idx.len() as f64,
                );
            }
            let valid = model.valid();
            let (test_loss, test_accuracy) = self.test_metrics(&|pos| {
                let idx: Vec<usize> = pos.iter().map(|&p| self.test[p]).collect();
                valid.forward(self.stream_input(stage, &idx, &[], &self.device))
            });
            self.end_epoch(
                &model,
                &optim,
                EpochMetrics {
                    stage,
                    epoch,
                    learning_rate: lr,
                    train_loss: loss_sum / self.train.len() as f64,
                    train_accuracy: hits as f64 / self.train.len() as f64,
                    test_loss,
                    test_accuracy,
                    seconds: started.elapsed().as_secs_f64(),
                },
                progress,
            )?;
        }
        Ok(model.valid())
    }

    /// Both frozen streams' features of `idx`, each sample augmented as `augment` gives, on
    /// the autodiff device.
    fn cached_features(
        &self,
        streams: &TwoStream,
        idx: &[usize],
        augment: &dyn Fn(usize) -> Augment,
    ) -> Tensor<2> {
        let mut rows: Vec<f32> = Vec::with_capacity(idx.len() * 1024);
        for (c, chunk) in idx.chunks(self.config.batch_size).enumerate() {
            let inputs: Vec<_> = chunk.iter().map(|&i| &self.data.samples[i].input).collect();
            let aug: Vec<Augment> = (0..chunk.len())
                .map(|k| augment(c * self.config.batch_size + k))
                .collect();
            let (rgb, depth) = stack(&inputs, &aug, &self.data.crop, &self.device);
            let f = streams.features(rgb, depth);
            rows.extend(values(f));
        }
        let width = rows.len() / idx.len().max(1);
        Tensor::from_data(TensorData::new(rows, [idx.len(), width]), &self.autodiff)
    }

    /// The training samples' features under each augmentation variant, stacked: variant
    /// `flip + 2 * colour` of sample k is row `variant * n + k`. A sample's colour variant uses
    /// one shift drawn for it, since features are computed once.
    fn feature_cache(&self, streams: &TwoStream) -> (Tensor<2>, usize) {
        let jitter = &self.config.colour_jitter;
        let shifts: Vec<ColourShift> = (0..self.train.len())
            .map(|k| {
                jitter.draw(&mut SplitMix64::new(
                    self.config.seed ^ (k as u64).wrapping_mul(0x2545_F491_4F6C_DD1D),
                ))
            })
            .collect();
        let variants = match (self.config.flip, jitter.probability > 0.0) {
            (_, true) => 4,
            (true, false) => 2,
            (false, false) => 1,
        };
        let parts: Vec<Tensor<2>> = (0..variants)
            .map(|v| {
                self.cached_features(streams, self.train, &|k| Augment {
                    flip: v & 1 == 1,
                    colour: (v & 2 == 2).then(|| shifts[k]),
                })
            })
            .collect();
        (Tensor::cat(parts, 0), variants)
    }

    fn train_fusion(
        &self,
        streams: TwoStream,
        resume: Option<Checkpoint>,
        progress: &mut dyn Progress,
    ) -> Result<TwoStream> {
        let fresh = Fusion::new(self.classes(), &self.autodiff);
        let (mut fusion, mut optim, first) = self.start_stage(Stage::Fusion, fresh, resume)?;
        let (cache, _) = self.feature_cache(&streams);
        let n = self.train.len();
        let test_features = (!self.test.is_empty()).then(|| {
            self.cached_features(&streams, self.test, &|_| Augment::default())
                .without_autodiff()
                .to_device(&self.device)
        });
        let batches = self.train.len().div_ceil(self.config.batch_size);
        progress.stage_started(Stage::Fusion, self.config.epochs, batches, first);
        let loss_fn = CrossEntropyLossConfig::new().init(&self.autodiff);
        for epoch in first..=self.config.epochs {
            let started = Instant::now();
            let lr = self.config.learning_rate_at(epoch);
            self.autodiff
                .seed(self.config.seed ^ Stage::Fusion.code() << 40 ^ epoch as u64);
            let (order, augments) = epoch_plan(n, self.config, Stage::Fusion, epoch);
            let (mut loss_sum, mut hits) = (0.0, 0);
            for (b, chunk) in order.chunks(self.config.batch_size).enumerate() {
                let rows: Vec<i64> = chunk
                    .iter()
                    .map(|&k| {
                        let a = augments[k];
                        let variant = usize::from(a.flip) + 2 * usize::from(a.colour.is_some());
                        (variant * n + k) as i64
                    })
                    .collect();
                let rows = Tensor::<1, Int>::from_data(
                    TensorData::new(rows, [chunk.len()]),
                    &self.autodiff,
                );
                let truth: Vec<usize> = chunk
                    .iter()
                    .map(|&k| self.data.samples[self.train[k]].class)
                    .collect();
                let x = cache.clone().select(0, rows);
                let logits = fusion.forward(x);
                let (learnt, batch_loss, batch_hits) =
                    self.learn(fusion, &mut optim, lr, &loss_fn, logits, &truth);
                fusion = learnt;
                loss_sum += batch_loss * truth.len() as f64;
                hits += batch_hits;
                progress.batch_done(
                    Stage::Fusion,
                    epoch,
                    b + 1,
                    batch_loss,
                    batch_hits as f64 / truth.len().max(1) as f64,
                );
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
            self.end_epoch(
                &fusion,
                &optim,
                EpochMetrics {
                    stage: Stage::Fusion,
                    epoch,
                    learning_rate: lr,
                    train_loss: loss_sum / n as f64,
                    train_accuracy: hits as f64 / n as f64,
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

/// What to train on, and where.
#[derive(Debug, Clone, Copy)]
pub struct Job<'a> {
    pub data: &'a Dataset,
    /// Sample indices of `data` to train on, and to report accuracy on after each epoch.
    pub train: &'a [usize],
    pub test: &'a [usize],
    pub config: &'a TrainConfig,
    pub run: &'a RunDir,
    /// Continue from the run's checkpoint.
    pub resume: bool,
    /// A plain device (no autodiff): flex, or a GPU with the `gpu` feature.
    pub device: &'a Device,
}

/// Trains all three stages, with checkpoints in the job's run folder.
pub fn train(job: Job<'_>, progress: &mut dyn Progress) -> Result<Trained> {
    let Job {
        data,
        train,
        test,
        config,
        run,
        resume,
        device,
    } = job;
    config.validate()?;
    // Held to the end: the run's initial weights and every dropout draw come from the
    // process's one generator, in the order its seed gives.
    let _draws = super::draws::in_order();
    if train.is_empty() {
        return Err(Error::Mismatch {
            what: "training set",
            reason: "no samples to train on".into(),
        });
    }
    std::fs::create_dir_all(&run.dir)
        .map_err(|e| IoError::new("create run folder", &run.dir, e))?;
    let device = device.clone();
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
    let finished = |s: Stage| {
        checkpoint.is_some_and(|c| {
            order(s) < order(c.stage) || (s == c.stage && c.epochs_done >= config.epochs)
        })
    };
    match checkpoint {
        Some(c) => run.trim_metrics(&|s, e| {
            order(s) < order(c.stage) || (s == c.stage && e <= c.epochs_done)
        })?,
        None => run.trim_metrics(&|_, _| false)?,
    }
    let mut streams = Vec::new();
    for stage in [Stage::Rgb, Stage::Depth] {
        let channels = if stage == Stage::Rgb { 3 } else { 1 };
        let m = if finished(stage) {
            load_module(
                StreamClassifier::new(channels, ctx.classes(), &device),
                &run.stage_weights(stage),
            )?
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
        let fusion = load_module(
            Fusion::new(ctx.classes(), &device),
            &run.stage_weights(Stage::Fusion),
        )?;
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
