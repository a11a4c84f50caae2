//! Which plane in view the objects stand on. RANSAC's largest plane is the support surface when
//! the region of interest holds only the belt or the table. With no region of interest, a camera
//! 1.3 m over a belt also sees the floor 2 m away on both sides of it, and which of the two holds
//! more voxels within the plane threshold is decided by the sensor's noise at each distance: the
//! twin's depth noise, refitted to the real Xtion's, made the floor's 5 mm voxels flat enough to
//! outnumber the belt's, and the belt with everything on it came out as one cluster. Here the
//! large planes in view are found one after the other, and the one chosen is the nearest to the
//! camera of those that face it and have object-sized clusters standing on them, leaving out
//! the tops of what stands on a larger plane; what lies beneath it (the floor under a belt or a
//! table) is no object and is set aside. Counting
//! objects alone is not enough: the floor has the bin and the robot's pedestal standing on it,
//! and from a slanted view they outnumbered what stood on the belt; nearness alone is not
//! either, as the belt's side face is nearer still, seen edge on.

use crate::cloud::PointCloud;
use crate::cluster::euclidean::{EuclideanConfig, euclidean_clusters};
use crate::error::{Error, Result};
use crate::geometry::Plane;
use crate::ransac::{PlaneConfig, PlaneFit, distance_to, fit_plane};
use crate::search::NeighbourIndex;
use serde::{Deserialize, Serialize};

/// How the support plane is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlaneChoice {
    /// The plane with the most inliers, as PCL's `SACSegmentation` returns it; every point off
    /// it, above or below, goes on to clustering.
    Largest,
    /// Of the large planes in view, the one objects stand on; points beneath it are set aside.
    #[default]
    Support,
}

/// The planes [`PlaneChoice::Support`] chooses among, and what counts as an object on one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CandidateConfig {
    /// Most planes considered, the largest first (default: `3`).
    pub max_planes: usize,
    /// A further plane is considered when it holds at least this share of the largest plane's
    /// inliers (default: `0.1`).
    pub min_share: f64,
    /// How far above a plane the objects standing on it are looked for, metres (default: `0.4`).
    pub object_max_height_m: f64,
    /// The largest extent along the plane of an object-sized cluster, metres (default: `0.5`).
    pub object_max_size_m: f64,
    /// A plane faces the camera when its normal is within this angle of the optical axis (the
    /// cloud's z), degrees (default: `45`).
    pub max_tilt_deg: f64,
}

impl Default for CandidateConfig {
    fn default() -> Self {
        CandidateConfig {
            max_planes: 3,
            min_share: 0.1,
            object_max_height_m: 0.4,
            object_max_size_m: 0.5,
            max_tilt_deg: 45.0,
        }
    }
}

impl CandidateConfig {
    pub fn validate(&self) -> Result<()> {
        if self.max_planes == 0 {
            return Err(Error::config(
                "plane.candidates.max_planes",
                "must be at least 1",
            ));
        }
        if !(self.min_share > 0.0 && self.min_share <= 1.0) {
            return Err(Error::config(
                "plane.candidates.min_share",
                format!("must be in (0, 1], got {}", self.min_share),
            ));
        }
        for (name, value) in [
            ("object_max_height_m", self.object_max_height_m),
            ("object_max_size_m", self.object_max_size_m),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::config(
                    format!("plane.candidates.{name}"),
                    format!("must be a positive distance in metres, got {value}"),
                ));
            }
        }
        if !(0.0..=90.0).contains(&self.max_tilt_deg) {
            return Err(Error::config(
                "plane.candidates.max_tilt_deg",
                format!(
                    "must be between 0 and 90 degrees, got {}",
                    self.max_tilt_deg
                ),
            ));
        }
        Ok(())
    }
}

/// A plane considered, with how many object-sized clusters stand on it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    pub plane: Plane,
    pub inliers: usize,
    pub objects: usize,
}

/// The support plane of `cloud` as `config.choice` says, with `clusters` the clustering that
/// counts the objects on each candidate.
pub fn fit_support_plane(
    cloud: &PointCloud,
    config: &PlaneConfig,
    clusters: &EuclideanConfig,
) -> Result<PlaneFit> {
    let largest = fit_plane(cloud, config)?;
    if config.choice == PlaneChoice::Largest {
        return Ok(largest);
    }
    let (candidates, iterations) = candidates(cloud, &largest, config);
    let chosen = if candidates.len() == 1 {
        largest.plane
    } else {
        let scored = score(cloud, &candidates, config, clusters);
        best(&scored, &config.candidates).map_or(largest.plane, |c| c.plane)
    };
    Ok(split_at(
        cloud,
        chosen,
        config.distance_threshold_m,
        iterations,
    ))
}

/// The large planes of `cloud`, the largest first, and the hypotheses drawn to find them: each
/// further plane is RANSAC's on what the planes before it left.
fn candidates(cloud: &PointCloud, largest: &PlaneFit, config: &PlaneConfig) -> (Vec<Plane>, usize) {
    let c = &config.candidates;
    let enough = c.min_share * largest.inliers.len() as f64;
    let mut planes = vec![largest.plane];
    let mut iterations = largest.iterations;
    let mut rest = largest.outliers.clone();
    // A slab of the same surface (a noisy floor's points beyond the threshold) is found again
    // as a plane beside it; it is skipped, and the fits are bounded all the same.
    let mut fits = 1;
    while planes.len() < c.max_planes && fits < 2 * c.max_planes && rest.len() as f64 >= enough {
        let sub = PointCloud::from_points(rest.iter().map(|&i| cloud.points[i as usize]).collect());
        let Ok(fit) = fit_plane(&sub, config) else {
            break;
        };
        fits += 1;
        iterations += fit.iterations;

        if (fit.inliers.len() as f64) < enough {
            break;
        }
        let slab = 3.0 * config.distance_threshold_m;
        if !planes.iter().any(|p| same_surface(p, &fit.plane, slab)) {
            planes.push(fit.plane);
        }
        rest = fit.outliers.iter().map(|&k| rest[k as usize]).collect();
    }
    (planes, iterations)
}

/// Whether two planes facing the camera are parallel within 10 degrees and `slab_m` apart.
fn same_surface(a: &Plane, b: &Plane, slab_m: f64) -> bool {
    parallel(a, b) && (a.offset - b.offset).abs() <= slab_m
}

/// Each candidate with the object-sized clusters standing on it: the points between the plane
/// threshold and `object_max_height_m` above it, on none of the candidates, clustered.
fn score(
    cloud: &PointCloud,
    planes: &[Plane],
    config: &PlaneConfig,
    clusters: &EuclideanConfig,
) -> Vec<Candidate> {
    let threshold = config.distance_threshold_m as f32;
    let c = &config.candidates;
    let max_height = c.object_max_height_m as f32;
    let distances: Vec<_> = planes.iter().map(distance_to).collect();
    let on_a_plane = |p: &[f32; 3]| distances.iter().any(|d| d(p).abs() <= threshold);
    planes
        .iter()
        .zip(&distances)
        .map(|(plane, distance)| {
            let mut inliers = 0;
            let mut above = Vec::new();
            for p in &cloud.points {
                let h = distance(p);
                if h.abs() <= threshold {
                    inliers += 1;
                } else if h > threshold && h <= max_height && !on_a_plane(p) {
                    above.push(*p);
                }
            }
            let index = NeighbourIndex::new(&above);
            let in_plane = plane.in_plane();
            let objects = euclidean_clusters(&index, clusters)
                .iter()
                .filter(|members| {
                    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
                    for &m in members.iter() {
                        let q = in_plane(above[m as usize].map(f64::from));
                        for k in 0..2 {
                            lo[k] = lo[k].min(q[k]);
                            hi[k] = hi[k].max(q[k]);
                        }
                    }
                    (hi[0] - lo[0]).max(hi[1] - lo[1]) <= c.object_max_size_m
                })
                .count();
            Candidate {
                plane: *plane,
                inliers,
                objects,
            }
        })
        .collect()
}

/// Of the candidates facing the camera (normal within `max_tilt_deg` of the optical axis) that
/// are not the tops of what stands on another, the nearest with objects on it, else the
/// nearest; `None` when none faces the camera. A plane a little above a larger parallel one is
/// made of what stands on that one (a belt's side rails and a box lying flat are one plane 5 cm
/// over the belt, and the bottles lying beside them stick out above it), not a support.
pub fn best<'a>(scored: &'a [Candidate], config: &CandidateConfig) -> Option<&'a Candidate> {
    let min_cos = config.max_tilt_deg.to_radians().cos();
    // Every candidate's normal is turned toward the camera at the origin, so one facing it
    // points back along the axis: -z.
    let faces = |c: &Candidate| -c.plane.normal[2] >= min_cos;
    let is_tops = |c: &Candidate| {
        scored.iter().any(|under| {
            let drop = under.plane.offset - c.plane.offset;
            faces(under)
                && under.inliers > c.inliers
                && drop > 0.0
                && drop <= config.object_max_height_m
                && parallel(&under.plane, &c.plane)
        })
    };
    let facing = || scored.iter().filter(|c| faces(c) && !is_tops(c));
    let nearest = |a: &&Candidate, b: &&Candidate| a.plane.offset.total_cmp(&b.plane.offset);
    facing()
        .filter(|c| c.objects > 0)
        .min_by(nearest)
        .or_else(|| facing().min_by(nearest))
}

/// Whether two planes' normals are within 10 degrees.
fn parallel(a: &Plane, b: &Plane) -> bool {
    let cos = a.normal[0] * b.normal[0] + a.normal[1] * b.normal[1] + a.normal[2] * b.normal[2];
    cos > 10f64.to_radians().cos()
}

/// `cloud` split at `plane` (facing the camera): its inliers (as RANSAC counts them), the
/// points above it and the points beneath it.
fn split_at(cloud: &PointCloud, plane: Plane, threshold_m: f64, iterations: usize) -> PlaneFit {
    let (mut inliers, mut outliers, mut beneath) = (Vec::new(), Vec::new(), Vec::new());
    let distance = distance_to(&plane);
    let threshold = threshold_m as f32;
    for (i, p) in cloud.points.iter().enumerate() {
        let h = distance(p);
        let i = i as u32;
        if h.abs() <= threshold {
            inliers.push(i);
        } else if h > 0.0 {
            outliers.push(i);
        } else {
            beneath.push(i);
        }
    }
    PlaneFit {
        plane,
        inliers,
        outliers,
        beneath,
        iterations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grid at depth `z` over `x` and `y` (camera frame, z forward), 1 cm apart, without the
    /// points `skip` says the belt hides.
    fn sheet(x: [f32; 2], y: [f32; 2], z: f32, skip: impl Fn(f32, f32) -> bool) -> Vec<[f32; 3]> {
        let mut pts = Vec::new();
        let (nx, ny) = (((x[1] - x[0]) / 0.01) as i32, ((y[1] - y[0]) / 0.01) as i32);
        for i in 0..=nx {
            for j in 0..=ny {
                let (px, py) = (x[0] + 0.01 * i as f32, y[0] + 0.01 * j as f32);
                if !skip(px, py) {
                    pts.push([px, py, z]);
                }
            }
        }
        pts
    }

    /// A 6 cm box's visible top, 8 cm above the belt at depth 1.3 m.
    fn box_top(x: f32, y: f32) -> Vec<[f32; 3]> {
        sheet([x, x + 0.06], [y, y + 0.06], 1.22, |_, _| false)
    }

    /// A camera 1.3 m over a 0.6 m belt and 2.05 m over the floor around it, which has more
    /// points than the belt, with `boxes` on the belt.
    fn belt_over_floor(boxes: &[[f32; 2]]) -> PointCloud {
        let mut pts = sheet([-1.2, 1.2], [-0.9, 0.9], 2.05, |_, y| y.abs() < 0.45);
        pts.extend(sheet([-0.7, 0.7], [-0.3, 0.3], 1.3, |_, _| false));
        for b in boxes {
            pts.extend(box_top(b[0], b[1]));
        }
        PointCloud::from_points(pts)
    }

    fn choose(cloud: &PointCloud, choice: PlaneChoice) -> PlaneFit {
        let config = PlaneConfig {
            choice,
            ..Default::default()
        };
        let clusters = EuclideanConfig {
            min_points: 10,
            ..Default::default()
        };
        fit_support_plane(cloud, &config, &clusters).expect("a plane")
    }

    #[test]
    fn the_plane_the_boxes_stand_on_wins_over_the_larger_floor() {
        let boxes = [[-0.4, -0.1], [0.0, 0.1], [0.3, -0.2]];
        let box_points: usize = boxes.iter().map(|b| box_top(b[0], b[1]).len()).sum();
        let cloud = belt_over_floor(&boxes);
        let largest = choose(&cloud, PlaneChoice::Largest);
        assert!(
            (largest.plane.offset - 2.05).abs() < 1e-3,
            "{:?}",
            largest.plane
        );
        assert!(largest.beneath.is_empty());

        let support = choose(&cloud, PlaneChoice::Support);
        assert!(
            (support.plane.offset - 1.3).abs() < 1e-3,
            "{:?}",
            support.plane
        );
        // What is left to cluster is the boxes alone; the floor is set aside beneath the belt.
        assert_eq!(support.outliers.len(), box_points);
        assert_eq!(support.beneath.len(), largest.inliers.len());
        let n = support.inliers.len() + support.outliers.len() + support.beneath.len();
        assert_eq!(n, cloud.len());
    }

    #[test]
    fn with_nothing_on_either_plane_the_nearer_one_wins() {
        let cloud = belt_over_floor(&[]);
        let support = choose(&cloud, PlaneChoice::Support);
        assert!(
            (support.plane.offset - 1.3).abs() < 1e-3,
            "{:?}",
            support.plane
        );
        assert!(support.outliers.is_empty());
    }

    #[test]
    fn a_single_plane_is_the_largest_as_pcl_finds_it() {
        let mut pts = sheet([-0.7, 0.7], [-0.3, 0.3], 1.3, |_, _| false);
        pts.extend(box_top(0.0, 0.0));
        let cloud = PointCloud::from_points(pts);
        let largest = choose(&cloud, PlaneChoice::Largest);
        let support = choose(&cloud, PlaneChoice::Support);
        assert_eq!(support.plane, largest.plane);
        assert_eq!(support.inliers, largest.inliers);
        assert_eq!(support.outliers, largest.outliers);
        assert_eq!(support.iterations, largest.iterations);
    }

    fn candidate(normal: [f64; 3], offset: f64, objects: usize) -> Candidate {
        Candidate {
            plane: Plane { normal, offset },
            inliers: 1000,
            objects,
        }
    }

    fn tilt(max_tilt_deg: f64) -> CandidateConfig {
        CandidateConfig {
            max_tilt_deg,
            ..Default::default()
        }
    }

    #[test]
    fn the_tops_of_what_stands_on_the_belt_are_no_support() {
        let down = [0.0, 0.0, -1.0];
        let belt = Candidate {
            inliers: 20_000,
            ..candidate(down, 1.25, 3)
        };
        // Rails and a box lying flat, 5 cm up, with the tops of lying bottles above them.
        let tops = Candidate {
            inliers: 6_000,
            ..candidate(down, 1.2, 2)
        };
        let floor = Candidate {
            inliers: 30_000,
            ..candidate(down, 2.0, 5)
        };
        let all = [belt, tops, floor];
        assert_eq!(best(&all, &tilt(45.0)).map(|c| c.plane.offset), Some(1.25));
        // Without the belt under it, the same plane is a table, and the nearest.
        let alone = [tops, floor];
        assert_eq!(best(&alone, &tilt(45.0)).map(|c| c.plane.offset), Some(1.2));
    }

    #[test]
    fn the_nearest_facing_plane_with_objects_wins_over_busier_floor_and_edge_on_faces() {
        let down = [0.0, 0.0, -1.0];
        let slanted = [0.0, -0.34f64.sin(), -0.34f64.cos()];
        let floor = candidate(slanted, 2.15, 6);
        let belt = candidate(slanted, 1.40, 4);
        // The belt's side face, seen edge on, nearer still.
        let side = candidate([0.0, -0.93, -0.37], 1.29, 1);
        let all = [floor, belt, side];
        let chosen = best(&all, &tilt(45.0)).expect("one faces the camera");
        assert_eq!(chosen.plane.offset, 1.40);
        // Nothing stands anywhere: the nearest facing plane.
        let empty = [candidate(down, 2.05, 0), candidate(down, 1.3, 0)];
        assert_eq!(best(&empty, &tilt(45.0)).map(|c| c.plane.offset), Some(1.3));
        // Nothing faces the camera: no choice, the caller keeps the largest.
        let edge_on = [side];
        assert!(best(&edge_on, &tilt(45.0)).is_none());
    }

    #[test]
    fn a_thick_noisy_surface_is_one_candidate() {
        let a = Plane {
            normal: [0.0, 0.0, -1.0],
            offset: 2.05,
        };
        let slab = Plane { offset: 2.065, ..a };
        let tilted = Plane {
            normal: [0.0, 0.5f64.sin(), -0.5f64.cos()],
            offset: 2.05,
        };
        assert!(same_surface(&a, &slab, 0.03));
        assert!(!same_surface(&a, &Plane { offset: 1.3, ..a }, 0.03));
        assert!(!same_surface(&a, &tilted, 0.03));
    }

    #[test]
    fn bad_candidate_settings_name_their_field() {
        for (bad, field) in [
            (
                CandidateConfig {
                    max_planes: 0,
                    ..Default::default()
                },
                "max_planes",
            ),
            (
                CandidateConfig {
                    min_share: 1.5,
                    ..Default::default()
                },
                "min_share",
            ),
            (
                CandidateConfig {
                    object_max_size_m: f64::NAN,
                    ..Default::default()
                },
                "object_max_size_m",
            ),
            (
                CandidateConfig {
                    max_tilt_deg: 120.0,
                    ..Default::default()
                },
                "max_tilt_deg",
            ),
        ] {
            let err = bad.validate().unwrap_err().to_string();
            assert!(err.contains(&format!("plane.candidates.{field}")), "{err}");
        }
    }
}
