//! Shared by the integration tests: the real data's location, ground truth from mOSD labels,
//! centroid matching as the reference harness scores it, and a ray-cast tabletop scene.

#![allow(dead_code)]

pub mod raycast;

use std::path::PathBuf;
use twinpick_perception::PointCloud;

/// `../shared/data` beside the checkout (or `TWINPICK_DATA`).
pub fn data_dir() -> PathBuf {
    std::env::var_os("TWINPICK_DATA").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"),
        PathBuf::from,
    )
}

/// Visible centroid of each labelled object: labels 20-29 are the first object's parts, 30-39
/// the second's... (label / 10 is the object), below 20 table or invalid.
pub fn mosd_objects(cloud: &PointCloud) -> Vec<[f64; 3]> {
    let label = cloud
        .field("label")
        .expect("mOSD clouds carry a label field");
    let mut sums: std::collections::BTreeMap<u64, ([f64; 3], usize)> = Default::default();
    for (i, p) in cloud.points.iter().enumerate() {
        let l = label.value(i) as u64;
        if l >= 20 {
            let e = sums.entry(l / 10).or_insert(([0.0; 3], 0));
            for (sum, v) in e.0.iter_mut().zip(p) {
                *sum += f64::from(*v);
            }
            e.1 += 1;
        }
    }
    sums.values()
        .map(|(s, n)| s.map(|v| v / *n as f64))
        .collect()
}

/// Greedy one-to-one matching, nearest pairs first, within `radius_m`: (matched, unmatched clusters).
pub fn match_centroids(truth: &[[f64; 3]], found: &[[f64; 3]], radius_m: f64) -> (usize, usize) {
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
    let (mut used_g, mut used_c) = (vec![false; truth.len()], vec![false; found.len()]);
    let mut matched = 0;
    for (_, g, c) in pairs {
        if !used_g[g] && !used_c[c] {
            used_g[g] = true;
            used_c[c] = true;
            matched += 1;
        }
    }
    (matched, found.len() - matched)
}
