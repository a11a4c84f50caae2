//! The order of the segmentation stages, written once, with the time each one took.
//!
//! back-projection (frames only) → ROI → voxel grid → RANSAC plane → clustering → objects
//! (centroid, extents, image region, support centre).

use crate::cloud::PointCloud;
use crate::cluster::{ClusteringConfig, ClusteringMode, cluster_objects};
use crate::error::{Error, Result};
use crate::floor::recover_floors;
use crate::frame::{BackProjectConfig, RgbdFrame, back_project};
use crate::geometry::Plane;
use crate::objects::{ClusterShape, ImageRegion, describe};
use crate::plane_choice::fit_support_plane;
use crate::ransac::PlaneConfig;
use crate::roi::{RoiConfig, inside_indices};
use crate::search::NeighbourIndex;
use crate::support::{SupportConfig, SupportEstimate, estimate_support};
use crate::voxel::{VoxelConfig, downsample_subset};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Every stage's settings. The defaults work on any tabletop scan: no ROI, the largest plane,
/// no normal constraint, the paper's 5 mm leaf, 1 cm plane threshold and 1.5 cm cluster radius.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PipelineConfig {
    pub back_project: BackProjectConfig,
    /// The belt's box in the camera frame (default: none, every point is kept).
    pub roi: Option<RoiConfig>,
    pub voxel: VoxelConfig,
    pub plane: PlaneConfig,
    pub clustering: ClusteringConfig,
    pub support: SupportConfig,
}

impl PipelineConfig {
    /// A TOML file of these settings; missing keys keep their defaults.
    pub fn from_file(path: &std::path::Path) -> Result<Self> {
        twinpick_files::read_toml(path, "read perception config")
    }

    /// Checks every stage's values and the rules between them (cluster radius above the leaf).
    pub fn validate(&self) -> Result<()> {
        self.back_project.validate()?;
        if let Some(roi) = &self.roi {
            roi.validate()?;
        }
        self.voxel.validate()?;
        self.plane.validate()?;
        self.clustering.validate(self.voxel.leaf_m)?;
        self.support.validate()
    }
}

/// One located object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DetectedObject {
    pub shape: ClusterShape,
    /// Source pixels of the object's points, when the input came from an image.
    pub image_region: Option<ImageRegion>,
    /// The object's centre on the support plane (corrects the centroid's camera bias).
    pub support: Option<SupportEstimate>,
}

/// Milliseconds per stage, in pipeline order.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct StageTimes(pub Vec<(String, f64)>);

impl StageTimes {
    fn record(&mut self, stage: &str, since: Instant) -> Instant {
        let now = Instant::now();
        self.0
            .push((stage.to_string(), (now - since).as_secs_f64() * 1e3));
        now
    }

    pub fn total_ms(&self) -> f64 {
        self.0.iter().map(|(_, ms)| ms).sum()
    }

    /// Each stage's median over `runs` (stages in the first run's order); `None` when there
    /// are no runs or a run's stages differ from the first's.
    pub fn median_of(runs: &[StageTimes]) -> Option<StageTimes> {
        let first = runs.first()?;
        let mut out = Vec::with_capacity(first.0.len());
        for (k, (stage, _)) in first.0.iter().enumerate() {
            let mut v = Vec::with_capacity(runs.len());
            for run in runs {
                match run.0.get(k) {
                    Some((s, ms)) if s == stage => v.push(*ms),
                    _ => return None,
                }
            }
            v.sort_by(f64::total_cmp);
            let n = v.len();
            let median = if n % 2 == 1 {
                v[n / 2]
            } else {
                (v[n / 2 - 1] + v[n / 2]) / 2.0
            };
            out.push((stage.clone(), median));
        }
        Some(StageTimes(out))
    }
}

/// Point counts after each stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct StageCounts {
    pub input: usize,
    pub roi: usize,
    pub voxels: usize,
    pub plane_inliers: usize,
    pub remaining: usize,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Perception {
    pub objects: Vec<DetectedObject>,
    pub plane: Plane,
    pub counts: StageCounts,
    pub times: StageTimes,
    /// For each object, its (voxel) points, for visualisation and shape fitting downstream.
    pub object_points: Vec<Vec<[f32; 3]>>,
}

/// The cloud after each stage, in the input's frame (the camera's), for recordings and
/// debugging; kept only when asked for, as it copies every point.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StageClouds {
    /// The points inside the region of interest.
    pub roi: Vec<[f32; 3]>,
    /// One point per occupied voxel.
    pub voxels: Vec<[f32; 3]>,
    /// The voxel points on the support plane.
    pub plane_inliers: Vec<[f32; 3]>,
}

/// A validated configuration, ready to run on frames or clouds.
#[derive(Debug, Clone)]
pub struct Pipeline {
    config: PipelineConfig,
}

impl Pipeline {
    pub fn new(config: PipelineConfig) -> Result<Self> {
        config.validate()?;
        Ok(Pipeline { config })
    }

    pub fn config(&self) -> &PipelineConfig {
        &self.config
    }

    pub fn run_frame(&self, frame: &RgbdFrame) -> Result<Perception> {
        let start = Instant::now();
        let cloud = back_project(frame, &self.config.back_project);
        let mut times = StageTimes::default();
        times.record("back_project", start);
        self.run_timed(&cloud, times, None)
    }

    /// As [`Pipeline::run_frame`], keeping the cloud after each stage as well.
    pub fn run_frame_with_stages(&self, frame: &RgbdFrame) -> Result<(Perception, StageClouds)> {
        let start = Instant::now();
        let cloud = back_project(frame, &self.config.back_project);
        let mut times = StageTimes::default();
        times.record("back_project", start);
        let mut stages = StageClouds::default();
        let perception = self.run_timed(&cloud, times, Some(&mut stages))?;
        Ok((perception, stages))
    }

    pub fn run_cloud(&self, cloud: &PointCloud) -> Result<Perception> {
        self.run_timed(cloud, StageTimes::default(), None)
    }

    fn run_timed(
        &self,
        input: &PointCloud,
        mut times: StageTimes,
        keep: Option<&mut StageClouds>,
    ) -> Result<Perception> {
        let c = &self.config;
        let mut t = Instant::now();
        let inside = c.roi.as_ref().map(|roi| inside_indices(input, roi));
        let roi_count = inside.as_ref().map_or(input.len(), Vec::len);
        t = times.record("roi", t);
        if roi_count < 3 {
            let reason = if c.roi.is_some() {
                format!(
                    "{roi_count} of the {} input points lie inside the region of interest; check roi.center_m and roi.size_m",
                    input.len()
                )
            } else {
                format!("the cloud has {roi_count} points; a plane needs at least 3")
            };
            return Err(Error::TooFewPoints {
                stage: "roi",
                reason,
            });
        }
        let voxels = downsample_subset(input, inside.as_deref(), &c.voxel)?;
        t = times.record("voxel", t);
        let fit = fit_support_plane(&voxels.cloud, &c.plane, &c.clustering.euclidean)?;
        t = times.record("plane", t);
        if let Some(stages) = keep {
            stages.roi = match &inside {
                Some(indices) => indices.iter().map(|&i| input.points[i as usize]).collect(),
                None => input.points.clone(),
            };
            stages.voxels = voxels.cloud.points.clone();
            stages.plane_inliers = fit
                .inliers
                .iter()
                .map(|&i| voxels.cloud.points[i as usize])
                .collect();
        }
        let rest = fit.outlier_points(&voxels.cloud);
        let index = NeighbourIndex::new(&rest);
        let clusters = cluster_objects(&index, &fit.plane, c.voxel.leaf_m, &c.clustering);
        t = times.record("clustering", t);

        let pixel_source = input.pixels.as_deref().zip(input.image_size);
        let cluster_points: Vec<Vec<[f32; 3]>> = clusters
            .iter()
            .map(|members| members.iter().map(|&i| rest[i as usize]).collect())
            .collect();
        // The separating mode is the one that means to find every object whole: it takes back
        // the floors of hollow objects that the plane removal took for table.
        let floor_above = c.clustering.separate.recover_floor_above_m;
        let floors = if c.clustering.mode == ClusteringMode::Separate && floor_above > 0.0 {
            let inliers: Vec<[f32; 3]> = fit
                .inliers
                .iter()
                .map(|&i| voxels.cloud.points[i as usize])
                .collect();
            recover_floors(&cluster_points, &inliers, &fit.plane, floor_above)
        } else {
            vec![Vec::new(); clusters.len()]
        };
        let objects: Vec<(DetectedObject, Vec<[f32; 3]>)> = clusters
            .par_iter()
            .zip(cluster_points.into_par_iter().zip(floors.par_iter()))
            .filter_map(|(members, (pts, floor))| {
                let shape = if floor.is_empty() {
                    describe(&pts)?
                } else {
                    let whole: Vec<[f32; 3]> = pts.iter().chain(floor).copied().collect();
                    describe(&whole)?
                };
                let image_region = pixel_source.and_then(|(pixels, size)| {
                    let source = members.iter().flat_map(|&i| {
                        let voxel = fit.outliers[i as usize] as usize;
                        voxels.members_of(voxel).iter().map(|&m| pixels[m as usize])
                    });
                    ImageRegion::from_pixels(source, size)
                });
                let support = estimate_support(&pts, &fit.plane, &c.support);
                Some((
                    DetectedObject {
                        shape,
                        image_region,
                        support,
                    },
                    pts,
                ))
            })
            .collect();
        times.record("objects", t);
        let counts = StageCounts {
            input: input.len(),
            roi: roi_count,
            voxels: voxels.cloud.len(),
            plane_inliers: fit.inliers.len(),
            remaining: rest.len(),
        };
        let (objects, object_points) = objects.into_iter().unzip();
        Ok(Perception {
            objects,
            plane: fit.plane,
            counts,
            times,
            object_points,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stage_medians_are_taken_stage_by_stage() {
        let run = |a: f64, b: f64| StageTimes(vec![("roi".into(), a), ("voxel".into(), b)]);
        let m = StageTimes::median_of(&[run(1.0, 9.0), run(3.0, 5.0), run(2.0, 7.0)]).unwrap();
        assert_eq!(m, run(2.0, 7.0));
        let even = StageTimes::median_of(&[run(1.0, 1.0), run(3.0, 2.0)]).unwrap();
        assert_eq!(even, run(2.0, 1.5));
        assert_eq!(StageTimes::median_of(&[]), None);
        let other = StageTimes(vec![("plane".into(), 1.0)]);
        assert_eq!(StageTimes::median_of(&[run(1.0, 1.0), other]), None);
    }

    #[test]
    fn defaults_are_the_spec_values_and_validate() {
        let c = PipelineConfig::default();
        assert_eq!(c.voxel.leaf_m, 0.005);
        assert_eq!(c.plane.distance_threshold_m, 0.01);
        assert_eq!(c.clustering.euclidean.radius_m, 0.015);
        assert!(c.roi.is_none() && c.plane.expected_normal.is_none());
        c.validate().expect("defaults are valid");
    }

    #[test]
    fn cluster_radius_not_above_leaf_is_rejected_by_the_pipeline() {
        let mut c = PipelineConfig::default();
        c.voxel.leaf_m = 0.02;
        let err = Pipeline::new(c).unwrap_err().to_string();
        assert!(err.contains("clustering.euclidean.radius_m"), "{err}");
    }

    #[test]
    fn an_roi_that_misses_the_cloud_says_so() {
        let cloud = PointCloud::from_points(vec![[0.0, 0.0, 1.0]; 10]);
        let config = PipelineConfig {
            roi: Some(RoiConfig::from_corners([1.0, 1.0, 1.0], [2.0, 2.0, 2.0])),
            ..Default::default()
        };
        let err = Pipeline::new(config)
            .expect("valid")
            .run_cloud(&cloud)
            .unwrap_err();
        assert!(
            err.to_string().contains("0 of the 10 input points"),
            "{err}"
        );
        assert!(
            matches!(err, Error::TooFewPoints { stage: "roi", .. }),
            "{err:?}"
        );
    }

    #[test]
    fn a_cloud_with_points_but_no_plane_at_the_expected_normal_is_a_stage_failure() {
        // A wall, seen edge on by a camera that expects a floor facing it.
        let wall: Vec<[f32; 3]> = (0..400)
            .map(|i| [(i % 20) as f32 * 0.01, 0.0, 1.0 + (i / 20) as f32 * 0.01])
            .collect();
        let mut config = PipelineConfig::default();
        config.plane.expected_normal = Some([0.0, 0.0, -1.0]);
        let err = Pipeline::new(config)
            .expect("valid")
            .run_cloud(&PointCloud::from_points(wall))
            .unwrap_err();
        assert!(
            matches!(err, Error::Stage { stage: "plane", .. }),
            "{err:?}"
        );
    }

    #[test]
    fn config_file_round_trips_and_rejects_unknown_fields() {
        let text = toml::to_string(&PipelineConfig::default()).expect("serialises");
        let back: PipelineConfig = toml::from_str(&text).expect("parses");
        assert_eq!(back, PipelineConfig::default());
        let err = toml::from_str::<PipelineConfig>("[voxel]\nleaf = 0.01\n").unwrap_err();
        assert!(err.to_string().contains("leaf"), "{err}");
    }
}
