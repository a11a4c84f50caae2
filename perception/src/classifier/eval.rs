//! The leave-one-instance-out protocol and its scores. For each trial of the data set's
//! trials file, the model is retrained with a recipe on every other instance and the colour
//! stream, the depth stream and the fused network are scored on the held-out instances:
//! accuracy, per-class recall, confusion matrices (CSV and a heat map), and mean and spread over
//! the trials.

use super::batch::{argmax_rows, stack};
use super::train::{self, Progress, RunDir, TrainConfig, Trained};
use crate::dataset::Dataset;
use crate::error::{Error, IoError, Result};
use burn::tensor::Device;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Counts of (true class, predicted class).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Confusion {
    pub classes: usize,
    /// Row-major: `counts[truth * classes + predicted]`.
    pub counts: Vec<u64>,
}

impl Confusion {
    pub fn new(classes: usize) -> Self {
        Confusion {
            classes,
            counts: vec![0; classes * classes],
        }
    }

    pub fn from_predictions(classes: usize, truth: &[usize], predicted: &[usize]) -> Self {
        let mut c = Confusion::new(classes);
        for (&t, &p) in truth.iter().zip(predicted) {
            c.counts[t * classes + p] += 1;
        }
        c
    }

    pub fn add(&mut self, other: &Confusion) {
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += b;
        }
    }

    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    pub fn accuracy(&self) -> f64 {
        let hits: u64 = (0..self.classes)
            .map(|c| self.counts[c * self.classes + c])
            .sum();
        hits as f64 / self.total().max(1) as f64
    }

    /// Share of class `c`'s samples predicted as `c`; `None` without samples of `c`.
    pub fn recall(&self, c: usize) -> Option<f64> {
        let row = &self.counts[c * self.classes..(c + 1) * self.classes];
        let n: u64 = row.iter().sum();
        (n > 0).then(|| row[c] as f64 / n as f64)
    }

    /// `truth \ predicted` table with class names.
    pub fn to_csv(&self, names: &[String]) -> String {
        let mut out = format!("truth\\predicted,{}\n", names.join(","));
        for (t, name) in names.iter().enumerate() {
            let row: Vec<String> = self.counts[t * self.classes..(t + 1) * self.classes]
                .iter()
                .map(u64::to_string)
                .collect();
            out += &format!("{name},{}\n", row.join(","));
        }
        out
    }

    /// A heat map, one square per cell shaded by the share of its row (white 0, dark blue 1),
    /// with a grey frame around the diagonal; rows are true classes, columns predictions.
    pub fn write_heat_map(&self, path: &Path) -> Result<()> {
        const CELL: u32 = 24;
        let n = self.classes as u32;
        let side = n * CELL + 1;
        let mut img = image::RgbImage::from_pixel(side, side, image::Rgb([160, 160, 160]));
        for t in 0..self.classes {
            let row = &self.counts[t * self.classes..(t + 1) * self.classes];
            let sum = row.iter().sum::<u64>().max(1) as f64;
            for (p, &count) in row.iter().enumerate() {
                let share = count as f64 / sum;
                let shade = |white: f64, full: f64| (white + (full - white) * share).round() as u8;
                let colour =
                    image::Rgb([shade(255.0, 8.0), shade(255.0, 48.0), shade(255.0, 107.0)]);
                for dy in 1..CELL {
                    for dx in 1..CELL {
                        img.put_pixel(p as u32 * CELL + dx, t as u32 * CELL + dy, colour);
                    }
                }
            }
        }
        img.save(path)
            .map_err(|e| IoError::new("write heat map", path, std::io::Error::other(e)).into())
    }
}

/// Mean and sample standard deviation (0 for fewer than two values).
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = values.iter().sum::<f64>() / n;
    if values.len() < 2 {
        return (mean, 0.0);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

/// Each stream's and the fused network's predictions for the samples `idx`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Predictions {
    pub truth: Vec<usize>,
    pub rgb: Vec<usize>,
    pub depth: Vec<usize>,
    pub fused: Vec<usize>,
}

pub fn predict(
    trained: &Trained,
    data: &Dataset,
    idx: &[usize],
    batch: usize,
    device: &Device,
) -> Predictions {
    let mut p = Predictions {
        truth: idx.iter().map(|&i| data.samples[i].class).collect(),
        rgb: Vec::new(),
        depth: Vec::new(),
        fused: Vec::new(),
    };
    for chunk in idx.chunks(batch.max(1)) {
        let inputs: Vec<_> = chunk.iter().map(|&i| &data.samples[i].input).collect();
        let (rgb, depth) = stack(&inputs, &[], &data.crop, device);
        p.rgb.extend(argmax_rows(trained.rgb.forward(rgb.clone())));
        p.depth
            .extend(argmax_rows(trained.depth.forward(depth.clone())));
        p.fused
            .extend(argmax_rows(trained.model.forward(rgb, depth)));
    }
    p
}

/// One trial's held-out scores.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialScore {
    pub trial: usize,
    pub held_out: Vec<String>,
    pub test_samples: usize,
    pub rgb: f64,
    pub depth: f64,
    pub fused: f64,
    pub seconds: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    pub mean: f64,
    pub std: f64,
}

impl Spread {
    fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let (mean, std) = mean_std(&values.into_iter().collect::<Vec<_>>());
        Spread { mean, std }
    }
}

/// Held-out accuracy over the crops of one video, pooled over the trials: in the twin's sets a
/// video is the pose the objects rest in, so a pose the training misses shows here.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VideoScore {
    pub video: u32,
    /// What the set's manifest says the video holds.
    pub name: Option<String>,
    pub samples: usize,
    pub rgb: f64,
    pub depth: f64,
    pub fused: f64,
}

/// Right answers per video: samples, then colour, depth and fused correct.
#[derive(Debug, Default)]
struct VideoTally(BTreeMap<u32, [usize; 4]>);

impl VideoTally {
    fn add(&mut self, data: &Dataset, idx: &[usize], p: &Predictions) {
        for (j, &i) in idx.iter().enumerate() {
            let t = self.0.entry(data.samples[i].video).or_default();
            t[0] += 1;
            for (slot, predicted) in [&p.rgb, &p.depth, &p.fused].into_iter().enumerate() {
                t[slot + 1] += usize::from(predicted[j] == p.truth[j]);
            }
        }
    }

    fn scores(&self, names: &BTreeMap<u32, String>) -> Vec<VideoScore> {
        self.0
            .iter()
            .map(|(&video, t)| {
                let share = |k: usize| t[k] as f64 / t[0].max(1) as f64;
                VideoScore {
                    video,
                    name: names.get(&video).cloned(),
                    samples: t[0],
                    rgb: share(1),
                    depth: share(2),
                    fused: share(3),
                }
            })
            .collect()
    }
}

/// What a whole evaluation found; `eval.json` is this.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    pub data: PathBuf,
    pub classes: Vec<String>,
    pub epochs: usize,
    pub trials: Vec<TrialScore>,
    pub rgb: Spread,
    pub depth: Spread,
    pub fused: Spread,
    /// Over all trials' held-out samples, per class, in `classes` order.
    pub recall_rgb: Vec<Option<f64>>,
    pub recall_depth: Vec<Option<f64>>,
    pub recall_fused: Vec<Option<f64>>,
    /// By video of the crops' names (the twin's sets: by resting pose).
    pub by_video: Vec<VideoScore>,
    /// Summed over the trials: colour, depth, fused.
    #[serde(skip)]
    pub confusion: [Confusion; 3],
}

/// Reports a trial starting and ending, beside the training progress of each.
pub trait EvalProgress: Progress {
    fn trial_started(&mut self, trial: usize, trials: usize);
    fn trial_done(&mut self, score: &TrialScore);
}

/// An evaluation to run: `trials` trials from the first, each trained with `config` from the
/// checkpoints in `out/trial_k` (resumed from them with `resume`).
#[derive(Debug)]
pub struct EvalJob<'a> {
    pub data: &'a Dataset,
    /// Where the data came from, for the report.
    pub data_path: &'a Path,
    pub config: &'a TrainConfig,
    pub trials: usize,
    pub out: &'a Path,
    pub resume: bool,
    pub device: &'a Device,
}

fn write_text(path: &Path, action: &'static str, text: String) -> Result<()> {
    if let Some(dir) = path.parent() {
        twinpick_files::create_dir(dir, "create evaluation folder")?;
    }
    Ok(twinpick_files::write(path, action, text)?)
}

/// Leave-one-instance-out over the job's trials. Writes each trial's checkpoints, metrics and
/// confusion matrices under `out/trial_k/`; the whole report is [`Evaluation::write`]'s.
pub fn leave_one_instance_out(
    job: &EvalJob<'_>,
    progress: &mut dyn EvalProgress,
) -> Result<Evaluation> {
    let data = job.data;
    if data.trials.is_empty() {
        return Err(Error::Mismatch {
            what: "data set",
            reason: format!(
                "no trials file ({}) in {}, so no leave-one-instance-out trials",
                crate::dataset::washington::TRIALS_FILE,
                job.data_path.display()
            ),
        });
    }
    let count = job.trials.min(data.trials.len());
    let n = data.classes.len();
    let mut total = [Confusion::new(n), Confusion::new(n), Confusion::new(n)];
    let mut scores = Vec::new();
    let mut by_video = VideoTally::default();
    for k in 1..=count {
        progress.trial_started(k, count);
        let started = Instant::now();
        let (train_idx, test_idx) = data.split_trial(Some(k))?;
        if test_idx.is_empty() {
            return Err(Error::Mismatch {
                what: "trial",
                reason: format!("trial {k}: its instances have no crops"),
            });
        }
        let folder = job.out.join(format!("trial_{k}"));
        let trained = train::train(
            train::Job {
                data,
                train: &train_idx,
                test: &test_idx,
                config: job.config,
                run: &RunDir::in_folder(&folder),
                resume: job.resume,
                device: job.device,
            },
            progress,
        )?;
        let p = predict(&trained, data, &test_idx, job.config.batch_size, job.device);
        by_video.add(data, &test_idx, &p);
        let trial = [&p.rgb, &p.depth, &p.fused]
            .map(|predicted| Confusion::from_predictions(n, &p.truth, predicted));
        for (name, c) in ["rgb", "depth", "fused"].iter().zip(&trial) {
            write_text(
                &folder.join(format!("confusion_{name}.csv")),
                "write confusion matrix",
                c.to_csv(&data.classes),
            )?;
        }
        let score = TrialScore {
            trial: k,
            held_out: data.trials[k - 1].clone(),
            test_samples: test_idx.len(),
            rgb: trial[0].accuracy(),
            depth: trial[1].accuracy(),
            fused: trial[2].accuracy(),
            seconds: started.elapsed().as_secs_f64(),
        };
        progress.trial_done(&score);
        for (sum, c) in total.iter_mut().zip(&trial) {
            sum.add(c);
        }
        scores.push(score);
    }
    let recall = |c: &Confusion| (0..n).map(|i| c.recall(i)).collect::<Vec<_>>();
    Ok(Evaluation {
        data: job.data_path.to_path_buf(),
        classes: data.classes.clone(),
        epochs: job.config.epochs,
        rgb: Spread::of(scores.iter().map(|s| s.rgb)),
        depth: Spread::of(scores.iter().map(|s| s.depth)),
        fused: Spread::of(scores.iter().map(|s| s.fused)),
        recall_rgb: recall(&total[0]),
        recall_depth: recall(&total[1]),
        recall_fused: recall(&total[2]),
        by_video: by_video.scores(&data.videos),
        trials: scores,
        confusion: total,
    })
}

impl Evaluation {
    /// `eval.json`, `confusion_{rgb,depth,fused}.csv`, `confusion_fused.png`, `recall.csv` and
    /// `by_video.csv` in `out`.
    pub fn write(&self, out: &Path) -> Result<()> {
        let json = serde_json::to_string_pretty(self)
            .unwrap_or_else(|e| unreachable!("an evaluation of plain values serialises: {e}"));
        write_text(&out.join("eval.json"), "write evaluation", json)?;
        for (name, c) in ["rgb", "depth", "fused"].iter().zip(&self.confusion) {
            write_text(
                &out.join(format!("confusion_{name}.csv")),
                "write confusion matrix",
                c.to_csv(&self.classes),
            )?;
        }
        self.confusion[2].write_heat_map(&out.join("confusion_fused.png"))?;
        let cell = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.4}"));
        let mut recall = String::from("class,rgb,depth,fused\n");
        for (i, name) in self.classes.iter().enumerate() {
            recall += &format!(
                "{name},{},{},{}\n",
                cell(self.recall_rgb[i]),
                cell(self.recall_depth[i]),
                cell(self.recall_fused[i])
            );
        }
        write_text(&out.join("recall.csv"), "write recall table", recall)?;
        let mut videos = String::from("video,holds,samples,rgb,depth,fused\n");
        for v in &self.by_video {
            videos += &format!(
                "{},{},{},{:.4},{:.4},{:.4}\n",
                v.video,
                v.name.as_deref().unwrap_or(""),
                v.samples,
                v.rgb,
                v.depth,
                v.fused
            );
        }
        write_text(&out.join("by_video.csv"), "write accuracy by video", videos)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::Sample;

    #[test]
    fn accuracy_recall_and_the_table_from_counts() {
        let c = Confusion::from_predictions(3, &[0, 0, 1, 1, 2, 2], &[0, 1, 1, 1, 0, 2]);
        assert!((c.accuracy() - 4.0 / 6.0).abs() < 1e-12);
        assert_eq!(c.recall(0), Some(0.5));
        assert_eq!(c.recall(1), Some(1.0));
        let names: Vec<String> = ["a", "b", "c"].map(String::from).to_vec();
        assert_eq!(
            c.to_csv(&names),
            "truth\\predicted,a,b,c\na,1,1,0\nb,0,2,0\nc,1,0,1\n"
        );
        assert_eq!(Confusion::new(2).recall(1), None);
    }

    #[test]
    fn accuracy_by_video_pools_the_trials_and_names_what_each_video_holds() {
        let sample = |video| Sample {
            class: 0,
            instance: "a_1".into(),
            video,
            input: crate::crop::ClassifierInput {
                size: 0,
                rgb: Vec::new(),
                depth: Vec::new(),
            },
            source: PathBuf::new(),
        };
        let data = Dataset {
            samples: vec![sample(1), sample(3), sample(3), sample(1)],
            videos: BTreeMap::from([(3, "lying".to_string())]),
            ..Dataset::default()
        };
        let mut tally = VideoTally::default();
        let first = Predictions {
            truth: vec![0, 0],
            rgb: vec![0, 1],
            depth: vec![1, 1],
            fused: vec![0, 0],
        };
        tally.add(&data, &[0, 1], &first);
        let second = Predictions {
            truth: vec![0, 0],
            rgb: vec![1, 0],
            depth: vec![0, 1],
            fused: vec![1, 0],
        };
        tally.add(&data, &[2, 3], &second);
        let scores = tally.scores(&data.videos);
        assert_eq!(scores.len(), 2);
        let lying = &scores[1];
        assert_eq!(
            (lying.video, lying.name.as_deref(), lying.samples),
            (3, Some("lying"), 2)
        );
        assert_eq!((lying.rgb, lying.depth, lying.fused), (0.0, 0.5, 0.5));
        let one = &scores[0];
        assert_eq!(
            (one.name.as_deref(), one.rgb, one.depth, one.fused),
            (None, 1.0, 0.0, 1.0)
        );
    }

    #[test]
    fn mean_and_sample_deviation() {
        let (m, s) = mean_std(&[0.8, 0.9, 1.0]);
        assert!((m - 0.9).abs() < 1e-12 && (s - 0.1).abs() < 1e-12);
    }
}
