//! Clustering of the points left after plane removal: the paper's Euclidean extraction, or a
//! mode that also separates objects that touch.

pub mod euclidean;
pub mod separate;

use crate::error::Result;
use crate::search::NeighbourIndex;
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

impl std::str::FromStr for ClusteringMode {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "euclidean" => Ok(ClusteringMode::Euclidean),
            "separate" => Ok(ClusteringMode::Separate),
            other => Err(format!(
                "unknown clustering mode `{other}`: expected euclidean or separate"
            )),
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
