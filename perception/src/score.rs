//! Segmentation scored against labels: each labelled object's visible centroid, the clusters'
//! centroids matched one to one (nearest pairs first) within a radius, and recall (labelled
//! objects matched) and precision (clusters matched). The same scoring for real scans with a
//! label field (mOSD's) and for the twin's rendered frames with their instance ids.

use crate::cloud::PointCloud;
use serde::{Deserialize, Serialize};

/// The visible centroid of each object a mOSD label field names: labels 20-29 are the first
/// object's parts, 30-39 the second's, and so on; below 20 is the table or nothing.
pub fn mosd_objects(cloud: &PointCloud) -> Option<Vec<[f64; 3]>> {
    mosd_centroids(cloud, |label| label / 10)
}

/// The visible centroid of each segment a mOSD label field names: the parts of one object that
/// lie apart (a bowl's outer wall and, beyond its near rim, its inside) are separate, as the
/// data set labels them for methods that use no model of the objects.
pub fn mosd_segments(cloud: &PointCloud) -> Option<Vec<[f64; 3]>> {
    mosd_centroids(cloud, |label| label)
}

fn mosd_centroids(cloud: &PointCloud, key: impl Fn(u64) -> u64) -> Option<Vec<[f64; 3]>> {
    let label = cloud.field("label")?;
    let mut sums: std::collections::BTreeMap<u64, ([f64; 3], usize)> = Default::default();
    for (i, p) in cloud.points.iter().enumerate() {
        let l = label.value(i) as u64;
        if l >= 20 {
            let e = sums.entry(key(l)).or_insert(([0.0; 3], 0));
            for (sum, v) in e.0.iter_mut().zip(p) {
                *sum += f64::from(*v);
            }
            e.1 += 1;
        }
    }
    Some(
        sums.values()
            .map(|(s, n)| s.map(|v| v / *n as f64))
            .collect(),
    )
}

/// One labelled object and the cluster matched to it, if any.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pairing {
    pub object: usize,
    pub cluster: Option<usize>,
    /// Centroid to centroid, metres (for a matched object).
    pub distance_m: Option<f64>,
}

/// How one frame's clusters match its labelled objects.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Matching {
    pub objects: usize,
    pub clusters: usize,
    pub matched: usize,
    pub pairings: Vec<Pairing>,
}

/// Greedy one-to-one matching, nearest pairs first, within `radius_m`.
pub fn match_centroids(truth: &[[f64; 3]], found: &[[f64; 3]], radius_m: f64) -> Matching {
    let mut pairs = Vec::new();
    for (g, t) in truth.iter().enumerate() {
        for (c, f) in found.iter().enumerate() {
            let d = ((t[0] - f[0]).powi(2) + (t[1] - f[1]).powi(2) + (t[2] - f[2]).powi(2)).sqrt();
            if d <= radius_m {
                pairs.push((d, g, c));
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut pairings: Vec<Pairing> = (0..truth.len())
        .map(|object| Pairing {
            object,
            cluster: None,
            distance_m: None,
        })
        .collect();
    let mut used = vec![false; found.len()];
    let mut matched = 0;
    for (d, g, c) in pairs {
        if pairings[g].cluster.is_none() && !used[c] {
            pairings[g].cluster = Some(c);
            pairings[g].distance_m = Some(d);
            used[c] = true;
            matched += 1;
        }
    }
    Matching {
        objects: truth.len(),
        clusters: found.len(),
        matched,
        pairings,
    }
}

/// Recall and precision summed over frames.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Score {
    pub frames: usize,
    pub objects: usize,
    pub clusters: usize,
    pub matched: usize,
}

impl Score {
    pub fn add(&mut self, m: &Matching) {
        self.frames += 1;
        self.objects += m.objects;
        self.clusters += m.clusters;
        self.matched += m.matched;
    }

    /// Labelled objects matched, over labelled objects (1 when there were none).
    pub fn recall(&self) -> f64 {
        if self.objects == 0 {
            1.0
        } else {
            self.matched as f64 / self.objects as f64
        }
    }

    /// Clusters matched, over clusters (1 when there were none).
    pub fn precision(&self) -> f64 {
        if self.clusters == 0 {
            1.0
        } else {
            self.matched as f64 / self.clusters as f64
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_pairs_match_first_and_each_only_once() {
        let truth = [[0.0, 0.0, 1.0], [0.1, 0.0, 1.0]];
        let found = [[0.02, 0.0, 1.0], [0.005, 0.0, 1.0], [0.5, 0.0, 1.0]];
        let m = match_centroids(&truth, &found, 0.03);
        assert_eq!((m.objects, m.clusters, m.matched), (2, 3, 1));
        assert_eq!(m.pairings[0].cluster, Some(1));
        assert_eq!(m.pairings[1].cluster, None);
        let mut s = Score::default();
        s.add(&m);
        assert!((s.recall() - 0.5).abs() < 1e-12);
        assert!((s.precision() - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(Score::default().recall(), 1.0);
    }
}
