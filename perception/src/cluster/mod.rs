//! Clustering of the points left after plane removal: the paper's Euclidean extraction, or a
//! mode that also separates objects that touch.

pub mod euclidean;
pub mod separate;

use crate::error::Result;
use crate::fragments::attach_floating;
use crate::geometry::Plane;
use crate::rims::join_rims;
use crate::search::NeighbourIndex;
use crate::waist::split_at_waists;
pub use euclidean::{EuclideanConfig, euclidean_clusters};
pub use separate::{SeparateConfig, separate_clusters};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClusteringMode {
    /// KD-tree Euclidean clustering, as in the paper (the default).
    #[default]
    Euclidean,
    /// Normal-based region growing with convexity merging: splits touching objects.
    Separate,
}

/// A clustering mode's name that is neither of the two.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown clustering mode `{0}`: expected euclidean or separate")]
pub struct UnknownMode(pub String);

impl std::str::FromStr for ClusteringMode {
    type Err = UnknownMode;
    fn from_str(s: &str) -> std::result::Result<Self, UnknownMode> {
        match s {
            "euclidean" => Ok(ClusteringMode::Euclidean),
            "separate" => Ok(ClusteringMode::Separate),
            other => Err(UnknownMode(other.to_string())),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClusteringConfig {
    /// Which algorithm runs (default: `euclidean`).
    pub mode: ClusteringMode,
    /// Radius and size bounds; the size bounds also apply to the separating mode's clusters.
    pub euclidean: EuclideanConfig,
    pub separate: SeparateConfig,
}

impl ClusteringConfig {
    pub fn validate(&self, leaf_m: f64) -> Result<()> {
        self.euclidean.validate(leaf_m)?;
        self.separate.validate(leaf_m)
    }
}

/// Clusters as indices into the index's points, largest first, size bounds applied.
pub fn cluster(index: &NeighbourIndex<'_>, config: &ClusteringConfig) -> Vec<Vec<u32>> {
    let bounds = (config.euclidean.min_points, config.euclidean.max_points);
    match config.mode {
        ClusteringMode::Euclidean => euclidean_clusters(index, &config.euclidean),
        ClusteringMode::Separate => euclidean::filter_and_order(
            separate_clusters(index, &config.separate),
            bounds.0,
            bounds.1,
        ),
    }
}

/// The clusters of the points above `plane` (the support's), as [`cluster`] gives them; in the
/// separating mode also cut at their outlines' waists, the pieces of one rim joined, and
/// floating fragments given to the cluster under them. `leaf_m` is the voxel grid's.
pub fn cluster_objects(
    index: &NeighbourIndex<'_>,
    plane: &Plane,
    leaf_m: f64,
    config: &ClusteringConfig,
) -> Vec<Vec<u32>> {
    let mut clusters = cluster(index, config);
    if config.mode != ClusteringMode::Separate {
        return clusters;
    }
    let separate = &config.separate;
    let (min_points, max_points) = (config.euclidean.min_points, config.euclidean.max_points);
    if separate.waist_min_depth_m > 0.0 {
        clusters = split_at_waists(
            clusters,
            index.points(),
            leaf_m,
            separate.waist_min_depth_m,
            min_points,
        );
    }
    if separate.join_rims {
        clusters = join_rims(
            clusters,
            index.points(),
            plane,
            separate.min_object_points,
            &separate.rim,
        );
    }
    if separate.attach_floating_fragments {
        clusters = attach_floating(clusters, index.points(), plane, separate.min_object_points);
    }
    euclidean::filter_and_order(clusters, min_points, max_points)
}
