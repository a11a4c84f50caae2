//! The measures of unseen-object instance segmentation as that line of work reports them (the
//! OSD/OCID evaluation of Xie et al.'s UOIS and the methods compared with it), so that a
//! segmentation here stands on the same scale as learned segmenters: per frame, the predicted
//! and true instance masks are paired one to one by the Hungarian method on their overlap
//! F-measure, then
//! - overlap precision, recall and F: the paired masks' shared pixels over all predicted and
//!   over all true pixels;
//! - boundary precision, recall and F: the same with each mask's boundary pixels, a boundary
//!   pixel counting when the other mask's boundary passes within a tolerance of it;
//! - the share of true objects whose paired mask has an overlap F of at least 0.75.
//!
//! A data set's figures are the frames' means, as the published tables give them.

use crate::cloud::{ImageSize, PointCloud};
use crate::pipeline::Perception;
use serde::{Deserialize, Serialize};

/// UOIS's boundary tolerance: 0.3 % of the image's diagonal, rounded up (3 pixels at 640x480).
pub fn boundary_tolerance_px(size: ImageSize) -> u32 {
    let diagonal = f64::from(size.width).hypot(f64::from(size.height));
    (0.003 * diagonal).ceil() as u32
}

/// An instance label per pixel, row-major: 0 is no object.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LabelImage {
    pub width: u32,
    pub height: u32,
    pub labels: Vec<u32>,
}

impl LabelImage {
    pub fn empty(width: u32, height: u32) -> Self {
        LabelImage {
            width,
            height,
            labels: vec![0; (width * height) as usize],
        }
    }

    /// The labels in use, ascending, 0 left out.
    fn instances(&self) -> Vec<u32> {
        let mut ids: Vec<u32> = self.labels.iter().copied().filter(|&l| l != 0).collect();
        ids.sort_unstable();
        ids.dedup();
        ids
    }

    /// Each instance's pixels (indices), and its boundary pixels: those with a 4-neighbour
    /// outside the instance or outside the image.
    fn masks(&self) -> Vec<Mask> {
        let ids = self.instances();
        let slot = |l: u32| ids.binary_search(&l).ok();
        let mut masks: Vec<Mask> = ids.iter().map(|_| Mask::default()).collect();
        let (w, h) = (self.width as usize, self.height as usize);
        for (i, &l) in self.labels.iter().enumerate() {
            let Some(k) = (l != 0).then(|| slot(l)).flatten() else {
                continue;
            };
            masks[k].pixels.push(i as u32);
            let (x, y) = (i % w, i / w);
            let differs = |j: usize| self.labels[j] != l;
            let edge = x == 0
                || y == 0
                || x + 1 == w
                || y + 1 == h
                || differs(i - 1)
                || differs(i + 1)
                || differs(i - w)
                || differs(i + w);
            if edge {
                masks[k].boundary.push(i as u32);
            }
        }
        masks
    }
}

/// The objects `perception` found, as instance masks (object k is label k + 1); `None` when
/// its input was no image.
pub fn predicted_labels(perception: &Perception, size: ImageSize) -> Option<LabelImage> {
    let mut img = LabelImage::empty(size.width, size.height);
    for (k, object) in perception.objects.iter().enumerate() {
        let region = object.image_region.as_ref()?;
        for (m, _) in region
            .mask
            .iter()
            .enumerate()
            .filter(|(_, inside)| **inside)
        {
            let (x, y) = (
                region.x + m as u32 % region.width,
                region.y + m as u32 / region.width,
            );
            if x < size.width && y < size.height {
                img.labels[(y * size.width + x) as usize] = k as u32 + 1;
            }
        }
    }
    Some(img)
}

/// The objects of an organised cloud with a mOSD label field, as instance masks: labels 20-29
/// are the first object, 30-39 the second, and so on; `None` without the field or an image.
pub fn mosd_labels(cloud: &PointCloud) -> Option<LabelImage> {
    let label = cloud.field("label")?;
    let (pixels, size) = (cloud.pixels.as_ref()?, cloud.image_size?);
    let mut img = LabelImage::empty(size.width, size.height);
    for (i, &p) in pixels.iter().enumerate() {
        let l = label.value(i) as u64;
        if l >= 20 && (p as usize) < img.labels.len() {
            img.labels[p as usize] = (l / 10) as u32;
        }
    }
    Some(img)
}

#[derive(Debug, Clone, Default)]
struct Mask {
    pixels: Vec<u32>,
    boundary: Vec<u32>,
}

/// Precision, recall and their F-measure.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Prf {
    pub precision: f64,
    pub recall: f64,
    pub f_measure: f64,
}

impl Prf {
    fn of(hits_p: f64, predicted: f64, hits_r: f64, truth: f64) -> Prf {
        let precision = if predicted > 0.0 {
            hits_p / predicted
        } else {
            0.0
        };
        let recall = if truth > 0.0 { hits_r / truth } else { 0.0 };
        Prf {
            precision,
            recall,
            f_measure: f_measure(precision, recall),
        }
    }
}

fn f_measure(p: f64, r: f64) -> f64 {
    if p + r > 0.0 {
        2.0 * p * r / (p + r)
    } else {
        0.0
    }
}

/// One frame's measures.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FrameMeasures {
    pub overlap: Prf,
    pub boundary: Prf,
    pub objects: usize,
    pub predicted: usize,
    /// True objects whose paired mask's overlap F is at least 0.75.
    pub objects_f75: usize,
}

/// The measures of `predicted` against `truth` (same size), boundaries matching within
/// `tolerance_px` pixels.
pub fn measure(truth: &LabelImage, predicted: &LabelImage, tolerance_px: u32) -> FrameMeasures {
    let (gt, pr) = (truth.masks(), predicted.masks());
    let mut out = FrameMeasures {
        objects: gt.len(),
        predicted: pr.len(),
        ..Default::default()
    };
    if gt.is_empty() || pr.is_empty() {
        return out;
    }
    let n = truth.labels.len();
    // Which predicted mask each pixel is in, for the overlaps.
    let mut owner = vec![u32::MAX; n];
    for (j, m) in pr.iter().enumerate() {
        for &p in &m.pixels {
            owner[p as usize] = j as u32;
        }
    }
    let mut shared = vec![vec![0usize; pr.len()]; gt.len()];
    for (i, m) in gt.iter().enumerate() {
        for &p in &m.pixels {
            let j = owner[p as usize];
            if j != u32::MAX {
                shared[i][j as usize] += 1;
            }
        }
    }
    let f = |i: usize, j: usize| {
        let s = shared[i][j] as f64;
        f_measure(s / pr[j].pixels.len() as f64, s / gt[i].pixels.len() as f64)
    };
    let scores: Vec<Vec<f64>> = (0..gt.len())
        .map(|i| (0..pr.len()).map(|j| f(i, j)).collect())
        .collect();
    let pairs = assign_max(&scores);

    let total_pr: usize = pr.iter().map(|m| m.pixels.len()).sum();
    let total_gt: usize = gt.iter().map(|m| m.pixels.len()).sum();
    let hits: usize = pairs.iter().map(|&(i, j)| shared[i][j]).sum();
    out.overlap = Prf::of(hits as f64, total_pr as f64, hits as f64, total_gt as f64);
    out.objects_f75 = pairs.iter().filter(|&&(i, j)| scores[i][j] >= 0.75).count();

    let (w, h) = (truth.width as i64, truth.height as i64);
    let near = |boundary: &[u32]| dilate(boundary, w, h, i64::from(tolerance_px));
    let (mut hit_p, mut hit_r) = (0usize, 0usize);
    for &(i, j) in &pairs {
        let gt_near = near(&gt[i].boundary);
        let pr_near = near(&pr[j].boundary);
        hit_p += pr[j]
            .boundary
            .iter()
            .filter(|&&p| gt_near.contains(&p))
            .count();
        hit_r += gt[i]
            .boundary
            .iter()
            .filter(|&&p| pr_near.contains(&p))
            .count();
    }
    let boundary_pr: usize = pr.iter().map(|m| m.boundary.len()).sum();
    let boundary_gt: usize = gt.iter().map(|m| m.boundary.len()).sum();
    out.boundary = Prf::of(
        hit_p as f64,
        boundary_pr as f64,
        hit_r as f64,
        boundary_gt as f64,
    );
    out
}

/// The pixels within `radius` (a disc) of any of `pixels`.
fn dilate(pixels: &[u32], w: i64, h: i64, radius: i64) -> std::collections::HashSet<u32> {
    let mut out = std::collections::HashSet::with_capacity(pixels.len() * 4);
    for &p in pixels {
        let (x, y) = (i64::from(p) % w, i64::from(p) / w);
        for dy in -radius..=radius {
            for dx in -radius..=radius {
                let (u, v) = (x + dx, y + dy);
                if dx * dx + dy * dy <= radius * radius
                    && (0..w).contains(&u)
                    && (0..h).contains(&v)
                {
                    out.insert((v * w + u) as u32);
                }
            }
        }
    }
    out
}

/// The one-to-one pairing of rows and columns with the largest sum of `score` (rows: true
/// objects, columns: predicted masks), by the Hungarian method; pairs that share nothing are
/// left out.
pub fn assign_max(score: &[Vec<f64>]) -> Vec<(usize, usize)> {
    let rows = score.len();
    let cols = score.first().map_or(0, Vec::len);
    let n = rows.max(cols);
    if n == 0 {
        return Vec::new();
    }
    // Minimise 1 - score over a square matrix padded with zeros' cost 1.
    let cost = |i: usize, j: usize| {
        if i < rows && j < cols {
            1.0 - score[i][j]
        } else {
            1.0
        }
    };
    // Potentials and the column each row is matched to, 1-based with 0 as the free start.
    let (mut u, mut v) = (vec![0.0; n + 1], vec![0.0; n + 1]);
    let mut matched_row = vec![0usize; n + 1];
    let mut way = vec![0usize; n + 1];
    for i in 1..=n {
        matched_row[0] = i;
        let mut j0 = 0;
        let mut min_to = vec![f64::INFINITY; n + 1];
        let mut used = vec![false; n + 1];
        loop {
            used[j0] = true;
            let i0 = matched_row[j0];
            let (mut delta, mut j1) = (f64::INFINITY, 0);
            for j in 1..=n {
                if !used[j] {
                    let c = cost(i0 - 1, j - 1) - u[i0] - v[j];
                    if c < min_to[j] {
                        min_to[j] = c;
                        way[j] = j0;
                    }
                    if min_to[j] < delta {
                        delta = min_to[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=n {
                if used[j] {
                    u[matched_row[j]] += delta;
                    v[j] -= delta;
                } else {
                    min_to[j] -= delta;
                }
            }
            j0 = j1;
            if matched_row[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            matched_row[j0] = matched_row[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut pairs: Vec<(usize, usize)> = (1..=n)
        .filter_map(|j| {
            let i = matched_row[j];
            (i >= 1 && i <= rows && j <= cols && score[i - 1][j - 1] > 0.0).then(|| (i - 1, j - 1))
        })
        .collect();
    pairs.sort_unstable();
    pairs
}

/// A data set's measures: the frames' means.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MeanMeasures {
    pub frames: usize,
    pub overlap: Prf,
    pub boundary: Prf,
    /// The mean share of true objects with an overlap F of at least 0.75.
    pub objects_f75: f64,
}

impl MeanMeasures {
    /// Adds a frame; frames with no true object are left out, as the published tables do.
    pub fn add(&mut self, frame: &FrameMeasures) {
        if frame.objects == 0 {
            return;
        }
        let n = self.frames as f64;
        let mean = |old: f64, new: f64| (old * n + new) / (n + 1.0);
        let prf = |old: Prf, new: Prf| Prf {
            precision: mean(old.precision, new.precision),
            recall: mean(old.recall, new.recall),
            f_measure: mean(old.f_measure, new.f_measure),
        };
        self.overlap = prf(self.overlap, frame.overlap);
        self.boundary = prf(self.boundary, frame.boundary);
        self.objects_f75 = mean(
            self.objects_f75,
            frame.objects_f75 as f64 / frame.objects as f64,
        );
        self.frames += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 20x20 image with rectangles `[x0, y0, x1, y1)` labelled 1, 2, ...
    fn image(rects: &[[u32; 4]]) -> LabelImage {
        let mut img = LabelImage::empty(20, 20);
        for (k, r) in rects.iter().enumerate() {
            for y in r[1]..r[3] {
                for x in r[0]..r[2] {
                    img.labels[(y * 20 + x) as usize] = k as u32 + 1;
                }
            }
        }
        img
    }

    #[test]
    fn a_perfect_segmentation_scores_one_everywhere() {
        let truth = image(&[[1, 1, 6, 6], [10, 10, 18, 15]]);
        // The same masks under other label numbers, in the other order.
        let mut predicted = truth.clone();
        for l in &mut predicted.labels {
            *l = match *l {
                1 => 7,
                2 => 3,
                x => x,
            };
        }
        let m = measure(&truth, &predicted, 2);
        for prf in [m.overlap, m.boundary] {
            assert_eq!(prf.precision, 1.0);
            assert_eq!(prf.recall, 1.0);
            assert_eq!(prf.f_measure, 1.0);
        }
        assert_eq!(m.objects_f75, 2);
    }

    #[test]
    fn two_objects_merged_into_one_cost_recall_but_not_precision() {
        let truth = image(&[[1, 1, 6, 6], [6, 1, 11, 6]]);
        let merged = image(&[[1, 1, 11, 6]]);
        let m = measure(&truth, &merged, 1);
        // One of the two objects is paired; its 25 pixels of the 50 predicted and 50 true.
        assert!((m.overlap.precision - 0.5).abs() < 1e-12, "{m:?}");
        assert!((m.overlap.recall - 0.5).abs() < 1e-12, "{m:?}");
        assert_eq!(m.objects_f75, 0);
        let missed = measure(&truth, &LabelImage::empty(20, 20), 1);
        assert_eq!(missed.overlap, Prf::default());
    }

    #[test]
    fn a_boundary_off_by_a_pixel_counts_within_the_tolerance_only() {
        let truth = image(&[[2, 2, 12, 12]]);
        let shifted = image(&[[3, 2, 13, 12]]);
        let loose = measure(&truth, &shifted, 1);
        assert_eq!(loose.boundary.f_measure, 1.0, "{loose:?}");
        let strict = measure(&truth, &shifted, 0);
        assert!(strict.boundary.f_measure < 0.9, "{strict:?}");
        assert!(loose.overlap.f_measure < 1.0 && loose.overlap.f_measure > 0.85);
    }

    #[test]
    fn the_hungarian_pairing_beats_greedy() {
        // Greedy would pair row 0 with column 0 (0.9) and leave row 1 with 0.1.
        let score = vec![vec![0.9, 0.8], vec![0.85, 0.1]];
        assert_eq!(assign_max(&score), vec![(0, 1), (1, 0)]);
        let wide = vec![vec![0.0, 0.3, 0.6]];
        assert_eq!(assign_max(&wide), vec![(0, 2)]);
        assert!(assign_max(&[]).is_empty());
    }

    #[test]
    fn a_data_set_is_the_mean_of_its_frames() {
        let mut mean = MeanMeasures::default();
        let frame = |f: f64, objects_f75| FrameMeasures {
            overlap: Prf {
                precision: f,
                recall: f,
                f_measure: f,
            },
            objects: 2,
            objects_f75,
            ..Default::default()
        };
        mean.add(&frame(1.0, 2));
        mean.add(&frame(0.5, 1));
        mean.add(&FrameMeasures::default());
        assert_eq!(mean.frames, 2);
        assert!((mean.overlap.f_measure - 0.75).abs() < 1e-12);
        assert!((mean.objects_f75 - 0.75).abs() < 1e-12);
    }
}
