//! Voxel-grid downsampling: one point per occupied voxel, at the centroid of the points that
//! fell in it (not the voxel centre), with their mean colour. Each output point remembers its
//! member points, so a cluster of voxels maps back to every pixel it covers.

use crate::cloud::PointCloud;
use crate::error::{Error, Result};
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
    downsample_subset(cloud, None, config)
}

/// Downsamples the points `subset` of `cloud` (all points when `None`), without copying them
/// out first; members refer to indices of `cloud`.
pub fn downsample_subset(
    cloud: &PointCloud,
    subset: Option<&[u32]>,
    config: &VoxelConfig,
) -> Result<VoxelCloud> {
    config.validate()?;
    let all: Vec<u32>;
    let ids: &[u32] = match subset {
        Some(ids) => ids,
        None => {
            all = (0..cloud.len() as u32).collect();
            &all
        }
    };
    let n = ids.len();
    let empty = || VoxelCloud {
        cloud: PointCloud {
            image_size: cloud.image_size,
            colors: cloud.colors.as_ref().map(|_| Vec::new()),
            ..Default::default()
        },
        member_offsets: vec![0],
        members: Vec::new(),
    };
    if n == 0 {
        return Ok(empty());
    }
    let inv_leaf = (1.0 / config.leaf_m) as f32;
    let cell = |i: u32| cloud.points[i as usize].map(|v| floor_to_i64(v * inv_leaf));
    // Bounds on the coordinates, then one floor per axis: floor is monotonic, so the cell
    // bounds follow without flooring every point twice.
    let mut pmin = [f32::INFINITY; 3];
    let mut pmax = [f32::NEG_INFINITY; 3];
    for &i in ids {
        let p = cloud.points[i as usize];
        for k in 0..3 {
            pmin[k] = pmin[k].min(p[k]);
            pmax[k] = pmax[k].max(p[k]);
        }
    }
    let lo = pmin.map(|v| floor_to_i64(v * inv_leaf));
    let hi = pmax.map(|v| floor_to_i64(v * inv_leaf));
    let dims = [0, 1, 2].map(|k| (hi[k] - lo[k] + 1) as u128);
    let total = dims[0] * dims[1] * dims[2];
    // Key and position share one u64 (key above bit 32), so the sort moves plain integers.
    if total > 1 << 32 || n > u32::MAX as usize {
        return Err(Error::Stage {
            stage: "voxel",
            reason: format!(
                "the cloud spans {}x{}x{} voxels of {} m, too many to index; crop it first (roi)",
                dims[0], dims[1], dims[2], config.leaf_m
            ),
        });
    }
    let (dx, dy) = (dims[0] as u64, dims[1] as u64);
    let key_of = |pos: usize| {
        let c = cell(ids[pos]);
        let key = (c[0] - lo[0]) as u64 + dx * ((c[1] - lo[1]) as u64 + dy * (c[2] - lo[2]) as u64);
        (key << 32) | pos as u64
    };
    // Large clouds split the key pass in two halves, one per core when there are two.
    let mut keyed: Vec<u64> = vec![0; n];
    if n >= 65_536 && rayon::current_num_threads() > 1 {
        let (a, b) = keyed.split_at_mut(n / 2);
        rayon::join(
            || {
                a.iter_mut()
                    .enumerate()
                    .for_each(|(pos, k)| *k = key_of(pos))
            },
            || {
                b.iter_mut()
                    .enumerate()
                    .for_each(|(pos, k)| *k = key_of(pos + n / 2))
            },
        );
    } else {
        keyed
            .iter_mut()
            .enumerate()
            .for_each(|(pos, k)| *k = key_of(pos));
    }
    let key_bits = 64 - (total as u64 - 1).leading_zeros();
    radix_sort_high(&mut keyed, 32, key_bits);

    let mut points = Vec::new();
    let mut colors = cloud.colors.as_ref().map(|_| Vec::new());
    let mut member_offsets = vec![0u32];
    let mut members = Vec::with_capacity(n);
    let mut start = 0usize;
    while start < n {
        let key = keyed[start] >> 32;
        let mut end = start + 1;
        while end < n && keyed[end] >> 32 == key {
            end += 1;
        }
        if end - start >= config.min_points_per_voxel {
            let mut sum = [0.0f64; 3];
            let mut csum = [0u32; 3];
            for &kp in &keyed[start..end] {
                let i = ids[(kp & 0xffff_ffff) as usize];
                let p = cloud.points[i as usize];
                for k in 0..3 {
                    sum[k] += f64::from(p[k]);
                }
                if let Some(c) = &cloud.colors {
                    for k in 0..3 {
                        csum[k] += u32::from(c[i as usize][k]);
                    }
                }
                members.push(i);
            }
            let m = (end - start) as f64;
            points.push(sum.map(|s| (s / m) as f32));
            if let Some(out) = colors.as_mut() {
                let g = (end - start) as u32;
                out.push(csum.map(|s| ((s + g / 2) / g) as u8));
            }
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

/// `x.floor() as i64` without the libm call that baseline x86-64 (no SSE4.1 `roundss`) makes
/// for `floor`: that call was most of this stage's time.
#[inline]
fn floor_to_i64(x: f32) -> i64 {
    let t = x as i64;
    if (t as f32) > x { t - 1 } else { t }
}

/// Sorts ascending by bits `shift..shift + bits` (LSD radix, 11-bit digits); stable, so equal
/// keys keep the order of the bits below.
fn radix_sort_high(values: &mut Vec<u64>, shift: u32, bits: u32) {
    const DIGIT: u32 = 11;
    let mut scratch = vec![0u64; values.len()];
    let mut done = 0;
    while done < bits.max(1) {
        let s = shift + done;
        let mut counts = vec![0usize; 1 << DIGIT];
        for &v in values.iter() {
            counts[((v >> s) & ((1 << DIGIT) - 1)) as usize] += 1;
        }
        let mut sum = 0;
        for c in counts.iter_mut() {
            let here = *c;
            *c = sum;
            sum += here;
        }
        for &v in values.iter() {
            let d = ((v >> s) & ((1 << DIGIT) - 1)) as usize;
            scratch[counts[d]] = v;
            counts[d] += 1;
        }
        std::mem::swap(values, &mut scratch);
        done += DIGIT;
    }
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
    fn fast_floor_matches_floor() {
        for x in [
            -2.5f32, -2.0, -0.5, -0.0, 0.0, 0.3, 1.0, 1.999, 123456.7, -1e-8,
        ] {
            assert_eq!(floor_to_i64(x), x.floor() as i64, "{x}");
        }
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
        let keys = [5u64, 3, 5, 0, 4096, 3, 1 << 30];
        let mut packed: Vec<u64> = keys
            .iter()
            .enumerate()
            .map(|(i, k)| (k << 32) | i as u64)
            .collect();
        radix_sort_high(&mut packed, 32, 31);
        let order: Vec<u64> = packed.iter().map(|v| v & 0xffff_ffff).collect();
        assert_eq!(order, vec![3, 1, 5, 0, 2, 4, 6]);
    }

    #[test]
    fn subset_downsampling_refers_to_the_full_cloud() {
        let cloud = PointCloud::from_points(vec![[0.001; 3], [0.5; 3], [0.002; 3]]);
        let out = downsample_subset(&cloud, Some(&[0, 2]), &VoxelConfig::default()).expect("valid");
        assert_eq!(out.cloud.len(), 1);
        assert_eq!(out.members, vec![0, 2]);
    }
}
