//! A clustering mode that separates touching objects, which Euclidean clustering merges.
//!
//! 1. Region growing on surface normals: a region spreads to a neighbour whose normal is within
//!    `smoothness_deg` of the current point's; points of high curvature (creases, where the
//!    normal estimate straddles two surfaces) join a region but do not spread it. This cuts
//!    every surface at its creases: box faces, a can's side from its lid, and two objects where
//!    they touch. Regions below `min_region_points` are crease bands, not surfaces.
//! 2. Convexity merging, after LCCP (Stein et al., 2014): two adjacent surfaces join when most
//!    point pairs across their border meet convexly, `(n_i - n_j) · (p_i - p_j) > 0`, or nearly
//!    flat. Faces of one object meet at convex edges; two objects pressed together meet in a
//!    concave groove, so they stay apart. Crease bands do not vote (their blended normals
//!    would glue neighbours together); two surfaces that only a band connects vote across it
//!    with the longer `bridge_radius_m`.
//! 3. Groups too small to be objects are absorbed by the neighbour they share most border with.
//!
//! The pipeline then cuts clusters whose outline in the image has a waist
//! ([`crate::waist`]: two cans side by side, whose lids are one smooth surface) and gives
//! floating fragments to the cluster they stand over ([`crate::fragments`]: a bottle's cap).

use crate::disjoint::DisjointSets;
use crate::error::{Error, Result};
use crate::normals::{SurfaceNormal, estimate_normals, estimate_normals_by_distance};
use crate::rims::RimConfig;
use crate::search::NeighbourIndex;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SeparateConfig {
    /// Neighbourhood radius for the surface normals, metres (default: `0.012`).
    pub normal_radius_m: f64,
    /// Beyond this distance from the camera the normals' radius grows (default: `0.8`)...
    pub normal_reference_m: f64,
    /// ... as the distance's ratio to it to this power (default: `2`, as the sensor's depth
    /// steps grow: at 1.3 m the radius is 32 mm, where the steps are 5 mm; 0 keeps it fixed).
    pub normal_radius_exponent: f64,
    /// Neighbourhood radius for growing and for region adjacency, metres; just over the voxel
    /// diagonal (default: `0.009`).
    pub adjacency_radius_m: f64,
    /// Reach of the convexity test between two surfaces that a band of crease points separates,
    /// metres (default: `0.02`).
    pub bridge_radius_m: f64,
    /// Largest angle between neighbouring normals inside one region, degrees (default: `10`).
    pub smoothness_deg: f64,
    /// Points with curvature above this join a region without spreading it (default: `0.05`:
    /// a banana's top at the belt's distance, under the normals' 30 mm there, is 0.04-0.05).
    pub max_spread_curvature: f64,
    /// Normals closer than this count as a flat, hence convex, connection, degrees (default: `15`).
    pub flat_tolerance_deg: f64,
    /// Share of convex border pairs needed to merge two regions (default: `0.6`).
    pub min_convex_fraction: f64,
    /// Regions below this many points have too few reliable normals to vote on convexity
    /// (default: `30`).
    pub min_region_points: usize,
    /// Groups below this many points after merging are fragments: they join the neighbour they
    /// share most border with. At the 5 mm leaf, 200 points are 50 cm², less than a face of
    /// anything the cell picks; a small object on its own has no neighbour and stays
    /// (default: `200`).
    pub min_object_points: usize,
    /// Plane inliers at least this high above the plane inside a cluster's footprint are the
    /// floor of a hollow object (a mug's, a bowl's) and count in its shape; 0 turns it off
    /// (default: `0.004`, above the table's noise, under a mug's floor).
    pub recover_floor_above_m: f64,
    /// A group under `min_object_points` that touches nothing but floats over another
    /// cluster's footprint (a bottle's cap over its shoulders) joins that cluster (default: on).
    pub attach_floating_fragments: bool,
    /// A cluster whose footprint's distance to its edge dips by at least this much between two
    /// peaks (two cans side by side) is cut along the dip; 0 turns it off (default: `0.012`).
    pub waist_min_depth_m: f64,
    /// Two clusters whose top edges lie on one circle, a bowl's outer wall and its inside seen
    /// from the side, are joined (default: on).
    pub join_rims: bool,
    pub rim: RimConfig,
}

impl Default for SeparateConfig {
    fn default() -> Self {
        SeparateConfig {
            normal_radius_m: 0.012,
            normal_reference_m: 0.8,
            normal_radius_exponent: 2.0,
            adjacency_radius_m: 0.009,
            bridge_radius_m: 0.02,
            smoothness_deg: 10.0,
            max_spread_curvature: 0.05,
            flat_tolerance_deg: 15.0,
            min_convex_fraction: 0.6,
            min_region_points: 30,
            min_object_points: 200,
            recover_floor_above_m: 0.004,
            attach_floating_fragments: true,
            waist_min_depth_m: 0.012,
            join_rims: true,
            rim: RimConfig::default(),
        }
    }
}

impl SeparateConfig {
    pub fn validate(&self, leaf_m: f64) -> Result<()> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::config(
                    format!("clustering.separate.{name}"),
                    format!("must be positive, got {v}"),
                ))
            }
        };
        positive("normal_radius_m", self.normal_radius_m)?;
        positive("normal_reference_m", self.normal_reference_m)?;
        if !(self.recover_floor_above_m.is_finite() && self.recover_floor_above_m >= 0.0) {
            return Err(Error::config(
                "clustering.separate.recover_floor_above_m",
                format!(
                    "must be 0 (off) or a height in metres, got {}",
                    self.recover_floor_above_m
                ),
            ));
        }
        if !(self.waist_min_depth_m.is_finite() && self.waist_min_depth_m >= 0.0) {
            return Err(Error::config(
                "clustering.separate.waist_min_depth_m",
                format!(
                    "must be 0 (off) or a depth in metres, got {}",
                    self.waist_min_depth_m
                ),
            ));
        }
        self.rim.validate()?;
        if !(self.normal_radius_exponent.is_finite()
            && (0.0..=3.0).contains(&self.normal_radius_exponent))
        {
            return Err(Error::config(
                "clustering.separate.normal_radius_exponent",
                format!("must be in [0, 3], got {}", self.normal_radius_exponent),
            ));
        }
        positive("smoothness_deg", self.smoothness_deg)?;
        positive("max_spread_curvature", self.max_spread_curvature)?;
        positive("bridge_radius_m", self.bridge_radius_m)?;
        if !(self.adjacency_radius_m.is_finite() && self.adjacency_radius_m > leaf_m) {
            return Err(Error::config(
                "clustering.separate.adjacency_radius_m",
                format!(
                    "must be larger than the voxel leaf ({leaf_m} m), got {}",
                    self.adjacency_radius_m
                ),
            ));
        }
        if !(0.0..=1.0).contains(&self.min_convex_fraction) {
            return Err(Error::config(
                "clustering.separate.min_convex_fraction",
                format!("must be in [0, 1], got {}", self.min_convex_fraction),
            ));
        }
        Ok(())
    }
}

/// Segments the points of `index` into objects; clusters are unfiltered by size.
pub fn separate_clusters(index: &NeighbourIndex<'_>, config: &SeparateConfig) -> Vec<Vec<u32>> {
    let points = index.points();
    let n = points.len();
    if n == 0 {
        return Vec::new();
    }
    let normals = if config.normal_radius_exponent == 0.0 {
        estimate_normals(index, config.normal_radius_m as f32, [0.0; 3])
    } else {
        estimate_normals_by_distance(
            index,
            config.normal_radius_m as f32,
            config.normal_reference_m as f32,
            config.normal_radius_exponent as f32,
            [0.0; 3],
        )
    };
    let radius = config.adjacency_radius_m as f32;
    let labels = grow_regions(index, &normals, radius, config);
    let region_count = labels.iter().max().map_or(0, |&m| m as usize + 1);
    let mut region_size = vec![0usize; region_count];
    for &l in &labels {
        region_size[l as usize] += 1;
    }
    let adjacency = border_votes(index, &normals, &labels, radius, config, &|_| true);
    // Only regions large enough to have trustworthy normals vote on convexity: crease points
    // form small regions touching both sides, and would glue neighbours together.
    let big = |r: u32| region_size[r as usize] >= config.min_region_points;
    // Votes between two surfaces are the adjacency's own for that pair: the points of both lie
    // in big regions, whatever the other points do.
    let direct: HashMap<(u32, u32), Border> = adjacency
        .iter()
        .filter(|((a, b), _)| big(*a) && big(*b))
        .map(|(k, v)| (*k, *v))
        .collect();
    // Two faces of one object meeting at a crisp edge are kept apart by a band of crease points
    // wider than the adjacency radius. Where such a band links two surfaces that do not touch
    // directly, they vote across it, with a reach that spans it.
    let mut bands = DisjointSets::new(region_count);
    for &(a, b) in adjacency.keys() {
        if !big(a) && !big(b) {
            bands.union(a as usize, b as usize);
        }
    }
    let mut band_surfaces: HashMap<usize, Vec<u32>> = HashMap::new();
    for &(a, b) in adjacency.keys() {
        match (big(a), big(b)) {
            (true, false) => band_surfaces
                .entry(bands.find(b as usize))
                .or_default()
                .push(a),
            (false, true) => band_surfaces
                .entry(bands.find(a as usize))
                .or_default()
                .push(b),
            _ => {}
        }
    }
    let mut linked: std::collections::HashSet<(u32, u32)> = Default::default();
    for surfaces in band_surfaces.values() {
        for &a in surfaces {
            for &b in surfaces {
                if a < b && !direct.contains_key(&(a, b)) {
                    linked.insert((a, b));
                }
            }
        }
    }
    let mut convexity = direct;
    if !linked.is_empty() {
        let across = border_votes(
            index,
            &normals,
            &labels,
            config.bridge_radius_m as f32,
            config,
            &big,
        );
        convexity.extend(across.into_iter().filter(|(k, _)| linked.contains(k)));
    }
    let mut votes: Vec<(&(u32, u32), &Border)> = convexity.iter().collect();
    votes.sort_by_key(|(k, _)| **k);
    let mut sets = DisjointSets::new(region_count);
    for &(&(a, b), border) in &votes {
        if border.total > 0
            && f64::from(border.convex) >= config.min_convex_fraction * f64::from(border.total)
        {
            sets.union(a as usize, b as usize);
        }
    }

    let mut group_size = vec![0usize; region_count];
    for &l in &labels {
        group_size[sets.find(l as usize)] += 1;
    }
    let borders: Vec<(usize, usize, u32)> = adjacency
        .iter()
        .map(|(&(a, b), border)| (a as usize, b as usize, border.total))
        .collect();
    sets.absorb_small(&mut group_size, &borders, config.min_object_points);

    let mut by_group: HashMap<usize, Vec<u32>> = HashMap::new();
    for (i, &l) in labels.iter().enumerate() {
        by_group
            .entry(sets.find(l as usize))
            .or_default()
            .push(i as u32);
    }
    let mut clusters: Vec<Vec<u32>> = by_group.into_values().collect();
    clusters.sort_by_key(|c| c[0]);
    clusters
}

fn angle_cos(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn grow_regions(
    index: &NeighbourIndex<'_>,
    normals: &[SurfaceNormal],
    radius: f32,
    config: &SeparateConfig,
) -> Vec<u32> {
    let points = index.points();
    let n = points.len();
    let min_cos = config.smoothness_deg.to_radians().cos() as f32;
    let max_curv = config.max_spread_curvature as f32;
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.sort_by(|&a, &b| {
        normals[a as usize]
            .curvature
            .total_cmp(&normals[b as usize].curvature)
            .then(a.cmp(&b))
    });
    let mut labels = vec![u32::MAX; n];
    let mut next = 0u32;
    let mut queue = Vec::new();
    let mut neighbours = Vec::new();
    for &seed in &order {
        if labels[seed as usize] != u32::MAX {
            continue;
        }
        labels[seed as usize] = next;
        queue.clear();
        queue.push(seed);
        let mut head = 0;
        while head < queue.len() {
            let i = queue[head] as usize;
            head += 1;
            if normals[i].curvature > max_curv && i != seed as usize {
                continue;
            }
            index.within(&points[i], radius, &mut neighbours);
            for &j in &neighbours {
                let j = j as usize;
                if labels[j] == u32::MAX
                    && angle_cos(normals[i].normal, normals[j].normal) >= min_cos
                {
                    labels[j] = next;
                    queue.push(j as u32);
                }
            }
        }
        next += 1;
    }
    labels
}

#[derive(Debug, Default, Clone, Copy)]
struct Border {
    convex: u32,
    total: u32,
}

fn border_votes(
    index: &NeighbourIndex<'_>,
    normals: &[SurfaceNormal],
    labels: &[u32],
    radius: f32,
    config: &SeparateConfig,
    include: &dyn Fn(u32) -> bool,
) -> HashMap<(u32, u32), Border> {
    let points = index.points();
    let flat_cos = config.flat_tolerance_deg.to_radians().cos() as f32;
    let mut borders: HashMap<(u32, u32), Border> = HashMap::new();
    let mut neighbours = Vec::new();
    for i in 0..points.len() {
        if !include(labels[i]) {
            continue;
        }
        index.within(&points[i], radius, &mut neighbours);
        for &j in &neighbours {
            let j = j as usize;
            // Each unordered pair once.
            if j <= i || labels[i] == labels[j] || !include(labels[i]) || !include(labels[j]) {
                continue;
            }
            let (ni, nj) = (normals[i].normal, normals[j].normal);
            let convex = if angle_cos(ni, nj) >= flat_cos {
                true
            } else {
                let d = [0, 1, 2].map(|k| points[i][k] - points[j][k]);
                let dn = [0, 1, 2].map(|k| ni[k] - nj[k]);
                angle_cos(dn, d) > 0.0
            };
            let key = (labels[i].min(labels[j]), labels[i].max(labels[j]));
            let b = borders.entry(key).or_default();
            b.total += 1;
            b.convex += u32::from(convex);
        }
    }
    borders
}
