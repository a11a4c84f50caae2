//! Scores of a classifier on held-out samples: accuracy, per-class recall, the confusion
//! matrix (CSV and a heat map), and mean and spread over splits.

use super::batch::{argmax_rows, stack};
use super::train::Trained;
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use burn::tensor::Device;
use std::path::Path;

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
            .map_err(|e| Error::io("write heat map", path, std::io::Error::other(e)))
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

#[cfg(test)]
mod tests {
    use super::*;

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
    fn mean_and_sample_deviation() {
        let (m, s) = mean_std(&[0.8, 0.9, 1.0]);
        assert!((m - 0.9).abs() < 1e-12 && (s - 0.1).abs() < 1e-12);
    }
}
