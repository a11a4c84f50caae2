//! Euclidean cluster extraction (PCL's EuclideanClusterExtraction): points closer than the
//! radius to any member join its cluster; flood fill over a KD-tree.

use crate::disjoint::DisjointSets;
use crate::error::{Error, Result};
use crate::search::NeighbourIndex;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EuclideanConfig {
    /// Largest gap between neighbouring points of one cluster, metres; must exceed the voxel
    /// leaf (default: `0.015`).
    pub radius_m: f64,
    /// Smaller clusters are dropped as artefacts (default: `50`).
    pub min_points: usize,
    /// Larger clusters are dropped, as PCL does (default: `100000`).
    pub max_points: usize,
}

impl Default for EuclideanConfig {
    fn default() -> Self {
        EuclideanConfig {
            radius_m: 0.015,
            min_points: 50,
            max_points: 100_000,
        }
    }
}

impl EuclideanConfig {
    pub fn validate(&self, leaf_m: f64) -> Result<()> {
        if !(self.radius_m.is_finite() && self.radius_m > leaf_m) {
            return Err(Error::config(
                "clustering.euclidean.radius_m",
                format!(
                    "must be larger than the voxel leaf ({leaf_m} m) or neighbouring voxels never join, got {}",
                    self.radius_m
                ),
            ));
        }
        if self.min_points == 0 || self.min_points > self.max_points {
            return Err(Error::config(
                "clustering.euclidean.min_points/max_points",
                format!(
                    "must satisfy 1 <= min <= max, got {} and {}",
                    self.min_points, self.max_points
                ),
            ));
        }
        Ok(())
    }
}

/// Connected components at `radius_m`, every one regardless of size, in order of first member.
/// The same components PCL's flood fill finds, built from the KD-tree's pairs with union-find.
pub fn connected_components(index: &NeighbourIndex<'_>, radius_m: f32) -> Vec<Vec<u32>> {
    let n = index.points().len();
    // Each thread joins the pairs of its share of the tree into its own sets; the shares'
    // sets are then merged. Components do not depend on how the work was split.
    let parts = rayon::current_num_threads().clamp(1, 8);
    let shares: Vec<DisjointSets> = (0..parts)
        .into_par_iter()
        .map(|part| {
            let mut sets = DisjointSets::new(n);
            index.for_each_pair_within_part(radius_m, part, parts, |i, j| {
                sets.union(i as usize, j as usize)
            });
            sets
        })
        .collect();
    let mut shares = shares.into_iter();
    let mut sets = shares.next().unwrap_or_else(|| DisjointSets::new(n));
    for mut share in shares {
        for i in 0..n {
            let root = share.find(i);
            if root != i {
                sets.union(i, root);
            }
        }
    }
    let mut slot = vec![u32::MAX; n];
    let mut components: Vec<Vec<u32>> = Vec::new();
    for i in 0..n {
        let root = sets.find(i);
        if slot[root] == u32::MAX {
            slot[root] = components.len() as u32;
            components.push(Vec::new());
        }
        components[slot[root] as usize].push(i as u32);
    }
    components
}

/// Keeps clusters within the size bounds, largest first, each sorted by index.
pub fn filter_and_order(
    mut clusters: Vec<Vec<u32>>,
    min_points: usize,
    max_points: usize,
) -> Vec<Vec<u32>> {
    clusters.retain(|c| (min_points..=max_points).contains(&c.len()));
    for c in &mut clusters {
        c.sort_unstable();
    }
    clusters.sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
    clusters
}

pub fn euclidean_clusters(index: &NeighbourIndex<'_>, config: &EuclideanConfig) -> Vec<Vec<u32>> {
    let components = connected_components(index, config.radius_m as f32);
    filter_and_order(components, config.min_points, config.max_points)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 5 mm grid block of `nx` x `ny` x `nz` points starting at `origin`.
    pub(crate) fn block(origin: [f32; 3], n: [usize; 3]) -> Vec<[f32; 3]> {
        let mut pts = Vec::new();
        for i in 0..n[0] {
            for j in 0..n[1] {
                for k in 0..n[2] {
                    pts.push([
                        origin[0] + 0.005 * i as f32,
                        origin[1] + 0.005 * j as f32,
                        origin[2] + 0.005 * k as f32,
                    ]);
                }
            }
        }
        pts
    }

    #[test]
    fn separates_objects_two_centimetres_apart_and_merges_touching_ones() {
        let a = block([0.0, 0.0, 1.0], [10, 10, 4]);
        // 2 cm gap after a's last column at x = 0.045.
        let b = block([0.065, 0.0, 1.0], [10, 10, 4]);
        // Touching: starts one grid step after a.
        let c = block([0.05, 0.0, 1.0], [10, 10, 4]);
        let apart: Vec<_> = a.iter().chain(&b).copied().collect();
        let index = NeighbourIndex::new(&apart);
        assert_eq!(
            euclidean_clusters(&index, &EuclideanConfig::default()).len(),
            2
        );
        let touching: Vec<_> = a.iter().chain(&c).copied().collect();
        let index = NeighbourIndex::new(&touching);
        let clusters = euclidean_clusters(&index, &EuclideanConfig::default());
        assert_eq!(clusters.len(), 1);
        assert_eq!(clusters[0].len(), 800);
    }

    #[test]
    fn size_bounds_drop_clusters() {
        let mut pts = block([0.0, 0.0, 1.0], [10, 10, 1]);
        pts.extend(block([0.5, 0.0, 1.0], [3, 3, 1]));
        let index = NeighbourIndex::new(&pts);
        let config = EuclideanConfig {
            min_points: 10,
            max_points: 99,
            ..Default::default()
        };
        assert!(euclidean_clusters(&index, &config).is_empty());
        let config = EuclideanConfig {
            min_points: 10,
            ..Default::default()
        };
        assert_eq!(euclidean_clusters(&index, &config).len(), 1);
    }

    #[test]
    fn radius_not_above_leaf_is_rejected() {
        let err = EuclideanConfig {
            radius_m: 0.005,
            ..Default::default()
        }
        .validate(0.005)
        .unwrap_err();
        assert!(
            err.to_string().contains("larger than the voxel leaf"),
            "{err}"
        );
    }
}
