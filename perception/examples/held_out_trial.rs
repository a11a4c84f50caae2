//! One leave-one-instance-out trial of a Washington-layout data set, printing each epoch's
//! training and held-out accuracy: quicker than `twinpick eval` for trying a recipe.
//!
//! `cargo run --release -p twinpick-perception --example held_out_trial -- DATA RECIPE.toml
//! TRIAL OUT_DIR [--depth-from-farthest SPAN_M]`
//!
//! `--depth-from-farthest` is an experiment beside the spec's per-crop depth scaling: each
//! depth crop becomes `1 - (d_far - d) / SPAN_M` (clamped to [0, 1]), so an object's height
//! over the farthest pixel of its crop (the belt around it) stays in metres. It rescales the
//! loaded crops, taking the crop's range from its depth PNG.

use burn::tensor::Device;
use std::path::{Path, PathBuf};
use twinpick_perception::classifier::train::{
    self, EpochMetrics, Job, Progress, RunDir, Stage, TrainConfig,
};
use twinpick_perception::crop::CropConfig;
use twinpick_perception::dataset::Dataset;
use twinpick_perception::dataset::washington::{self, LoadConfig};
use twinpick_perception::io::rgbd::read_depth_png;

struct PrintEpochs;

impl Progress for PrintEpochs {
    fn stage_started(&mut self, _: Stage, _: usize, _: usize, _: usize) {}
    fn batch_done(&mut self, _: Stage, _: usize, _: usize, _: f64, _: f64) {}
    fn epoch_done(&mut self, m: &EpochMetrics) {
        println!(
            "{} epoch {}: train {:.1} %, held out {:.1} % ({:.1} s)",
            m.stage.name(),
            m.epoch,
            100.0 * m.train_accuracy,
            100.0 * m.test_accuracy.unwrap_or(f64::NAN),
            m.seconds
        );
    }
}

fn depth_from_farthest(data: &mut Dataset, crop: &CropConfig, span_m: f32) -> Result<(), String> {
    for sample in &mut data.samples {
        let path = PathBuf::from(
            sample
                .source
                .to_string_lossy()
                .replace("_crop.png", "_depthcrop.png"),
        );
        let (_, _, mm) = read_depth_png(&path).map_err(|e| e.to_string())?;
        let (near, far) = mm
            .iter()
            .filter(|&&v| v > 0)
            .fold((u16::MAX, 0), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        let range_m = f32::from(far.saturating_sub(near)) / 1000.0;
        for x in &mut sample.input.depth {
            let unit = *x * crop.std_depth + crop.mean_depth;
            let v = (1.0 - (1.0 - unit) * range_m / span_m).clamp(0.0, 1.0);
            *x = (v - crop.mean_depth) / crop.std_depth;
        }
    }
    Ok(())
}

fn main() -> Result<(), String> {
    twinpick_kernels::reuse_freed_buffers();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [data, recipe, trial, out, rest @ ..] = args.as_slice() else {
        return Err("usage: DATA RECIPE.toml TRIAL OUT_DIR [--depth-from-farthest SPAN_M]".into());
    };
    let text = std::fs::read_to_string(recipe).map_err(|e| format!("{recipe}: {e}"))?;
    let config: TrainConfig = toml::from_str(&text).map_err(|e| format!("{recipe}: {e}"))?;
    let trial: usize = trial
        .parse()
        .map_err(|_| format!("trial `{trial}`: not a number"))?;
    let crop = CropConfig::default();
    let load = LoadConfig { every: 1, crop };
    let mut data = washington::load(Path::new(data), &load).map_err(|e| e.to_string())?;
    if let [flag, span] = rest {
        if flag != "--depth-from-farthest" {
            return Err(format!("unknown option {flag}"));
        }
        let span: f32 = span
            .parse()
            .map_err(|_| format!("span `{span}`: not a number"))?;
        depth_from_farthest(&mut data, &crop, span)?;
    }
    let held = data
        .trials
        .get(trial.wrapping_sub(1))
        .ok_or(format!("trial {trial}: the set has {}", data.trials.len()))?
        .clone();
    let (train_idx, test_idx) = data.split(&held);
    let run = RunDir::in_folder(Path::new(out));
    let job = Job {
        data: &data,
        train: &train_idx,
        test: &test_idx,
        config: &config,
        run: &run,
        resume: false,
        device: &Device::flex(),
    };
    train::train(job, &mut PrintEpochs).map_err(|e| e.to_string())?;
    Ok(())
}
