//! Voxel-grid downsampling: one point per occupied voxel, at the centroid of the points that
//! fell in it (not the voxel centre), with their mean colour. Each output point remembers its
//! member points, so a cluster of voxels maps back to every pixel it covers.

use crate::cloud::PointCloud;
use crate::error::{Error, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VoxelConfig {
    /// Voxel edge length, metres (default: `0.005`, the paper's 5 mm leaf).
    pub leaf_m: f64,
    /// Voxels with fewer points than this yield no point (default: `1`).
    pub min_points_per_voxel: usize,
}

impl Default for VoxelConfig {
    fn default() -> Self {
        VoxelConfig {
            leaf_m: 0.005,
            min_points_per_voxel: 1,
        }
    }
}

impl VoxelConfig {
    pub fn validate(&self) -> Result<()> {
        if !(self.leaf_m.is_finite() && self.leaf_m > 1e-5) {
            return Err(Error::config(
                "voxel.leaf_m",
                format!(
                    "must be a positive length of at least 0.01 mm, got {}",
                    self.leaf_m
                ),
            ));
        }
        if self.min_points_per_voxel == 0 {
            return Err(Error::config(
                "voxel.min_points_per_voxel",
                "must be at least 1",
            ));
        }
        Ok(())
    }
}

/// The downsampled cloud and, for each of its points, the input points it averages.
#[derive(Debug, Clone, PartialEq)]
pub struct VoxelCloud {
    /// Centroids (and mean colours) of the occupied voxels, ordered by voxel index.
    pub cloud: PointCloud,
    /// `members[member_offsets[k]..member_offsets[k + 1]]` are the input indices of point k.
    pub member_offsets: Vec<u32>,
    pub members: Vec<u32>,
}

impl VoxelCloud {
    pub fn members_of(&self, k: usize) -> &[u32] {
        &self.members[self.member_offsets[k] as usize..self.member_offsets[k + 1] as usize]
    }
}

/// Downsamples `cloud` on a grid aligned with its frame's origin.
pub fn downsample(cloud: &PointCloud, config: &VoxelConfig) -> Result<VoxelCloud> {
    config.validate()?;
    let n = cloud.len();
    if n == 0 {
        return Ok(VoxelCloud {
            cloud: PointCloud::default(),
            member_offsets: vec![0],
            members: Vec::new(),
        });
    }
    let inv_leaf = (1.0 / config.leaf_m) as f32;
    let cells: Vec<[i64; 3]> = cloud
        .points
        .par_iter()
        .map(|p| p.map(|v| (v * inv_leaf).floor() as i64))
        .collect();
    let mut lo = [i64::MAX; 3];
    let mut hi = [i64::MIN; 3];
    for c in &cells {
        for k in 0..3 {
            lo[k] = lo[k].min(c[k]);
            hi[k] = hi[k].max(c[k]);
        }
    }
    let dims = [0, 1, 2].map(|k| (hi[k] - lo[k] + 1) as u128);
    let total = dims[0] * dims[1] * dims[2];
    if total > u128::from(u64::MAX) {
        return Err(Error::Stage {
            stage: "voxel",
            reason: format!(
                "the cloud spans {}x{}x{} voxels of {} m, too many to index; crop it first",
                dims[0], dims[1], dims[2], config.leaf_m
            ),
        });
    }
    let (dx, dy) = (dims[0] as u64, dims[1] as u64);
    let keys: Vec<u64> = cells
        .par_iter()
        .map(|c| (c[0] - lo[0]) as u64 + dx * ((c[1] - lo[1]) as u64 + dy * (c[2] - lo[2]) as u64))
        .collect();
    let key_bits = 64 - (total as u64 - 1).leading_zeros();
    let order = radix_sort_indices(&keys, key_bits);

    let mut points = Vec::new();
    let mut colors = cloud.colors.as_ref().map(|_| Vec::new());
    let mut member_offsets = vec![0u32];
    let mut members = Vec::with_capacity(n);
    let mut start = 0usize;
    while start < n {
        let key = keys[order[start] as usize];
        let mut end = start + 1;
        while end < n && keys[order[end] as usize] == key {
            end += 1;
        }
        let group = &order[start..end];
        if group.len() >= config.min_points_per_voxel {
            let mut sum = [0.0f64; 3];
            let mut csum = [0u32; 3];
            for &i in group {
                let p = cloud.points[i as usize];
                for k in 0..3 {
                    sum[k] += f64::from(p[k]);
                }
                if let Some(c) = &cloud.colors {
                    for k in 0..3 {
                        csum[k] += u32::from(c[i as usize][k]);
                    }
                }
            }
            let m = group.len() as f64;
            points.push(sum.map(|s| (s / m) as f32));
            if let Some(out) = colors.as_mut() {
                let g = group.len() as u32;
                out.push(csum.map(|s| ((s + g / 2) / g) as u8));
            }
            members.extend_from_slice(group);
            member_offsets.push(members.len() as u32);
        }
        start = end;
    }
    Ok(VoxelCloud {
        cloud: PointCloud {
            points,
            colors,
            pixels: None,
            image_size: cloud.image_size,
            fields: Vec::new(),
        },
        member_offsets,
        members,
    })
}

/// Indices that order `keys` ascending, stable; only the low `key_bits` bits are looked at.
fn radix_sort_indices(keys: &[u64], key_bits: u32) -> Vec<u32> {
    const DIGIT: u32 = 11;
    let mut order: Vec<u32> = (0..keys.len() as u32).collect();
    let mut scratch = vec![0u32; keys.len()];
    let mut shift = 0;
    while shift < key_bits.max(1) {
        let mut counts = vec![0usize; 1 << DIGIT];
        let digit = |i: u32| ((keys[i as usize] >> shift) & ((1 << DIGIT) - 1)) as usize;
        for &i in &order {
            counts[digit(i)] += 1;
        }
        let mut sum = 0;
        for c in counts.iter_mut() {
            let here = *c;
            *c = sum;
            sum += here;
        }
        for &i in &order {
            let d = digit(i);
            scratch[counts[d]] = i;
            counts[d] += 1;
        }
        std::mem::swap(&mut order, &mut scratch);
        shift += DIGIT;
    }
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centroids_and_colours_are_exact() {
        let cloud = PointCloud {
            points: vec![
                [0.001, 0.001, 0.001],
                [0.003, 0.004, 0.002],
                [0.011, 0.001, 0.001],
                [-0.001, 0.002, 0.004],
            ],
            colors: Some(vec![[10, 0, 0], [20, 0, 0], [0, 50, 0], [0, 0, 7]]),
            ..Default::default()
        };
        let out = downsample(&cloud, &VoxelConfig::default()).expect("valid config");
        assert_eq!(out.cloud.len(), 3);
        // Voxel order is by index: x = -1, then x = 0, then x = 2 (all with y = z = 0).
        assert_eq!(out.cloud.points[0], [-0.001, 0.002, 0.004]);
        let p = out.cloud.points[1];
        assert!(
            (p[0] - 0.002).abs() < 1e-7
                && (p[1] - 0.0025).abs() < 1e-7
                && (p[2] - 0.0015).abs() < 1e-7
        );
        assert_eq!(out.cloud.colors.as_ref().expect("colour")[1], [15, 0, 0]);
        assert_eq!(out.members_of(1), &[0, 1]);
        assert_eq!(out.members_of(2), &[2]);
    }

    #[test]
    fn min_points_drops_sparse_voxels() {
        let cloud = PointCloud::from_points(vec![[0.001; 3], [0.002; 3], [0.5; 3]]);
        let config = VoxelConfig {
            min_points_per_voxel: 2,
            ..Default::default()
        };
        let out = downsample(&cloud, &config).expect("valid");
        assert_eq!(out.cloud.len(), 1);
        assert_eq!(out.members, vec![0, 1]);
    }

    #[test]
    fn radix_sort_is_stable_and_ordered() {
        let keys = [5u64, 3, 5, 0, 4096, 3, 1 << 40];
        assert_eq!(radix_sort_indices(&keys, 41), vec![3, 1, 5, 0, 2, 4, 6]);
    }
}
