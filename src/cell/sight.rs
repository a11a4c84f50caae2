//! From a frame to what the cell decides on: segmentation, then the classifier on each
//! object's crops, then every object carried into the base frame with the calibration the
//! cell holds, as its grasp-relevant shape: where it stands, how tall it is, which way it is
//! long, which side it bulges to.

use super::config::{BaseBox, CellConfig};
use nalgebra::{Isometry3, Point3, Rotation3, UnitQuaternion, Vector3};
use std::time::Instant;
use twinpick_perception::classifier::Classifier;
use twinpick_perception::roi::RoiConfig;
use twinpick_perception::support::SupportMethod;
use twinpick_perception::{Perception, Pipeline, RgbdFrame, StageClouds};

/// One object as the cell sees it, base frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Sighting {
    pub class: Option<String>,
    pub confidence: f32,
    /// The point of the belt under the object's centre (perception's support centre).
    pub centre_m: Point3<f64>,
    /// Height of its top above the belt, metres.
    pub height_m: f64,
    /// Direction of its longest horizontal extent, radians about z.
    pub long_yaw_rad: f64,
    /// Half of its horizontal extents, along `long_yaw_rad` and across it, metres.
    pub half_long_m: f64,
    pub half_across_m: f64,
    /// Sphere radius, when perception fitted one.
    pub sphere_radius_m: Option<f64>,
    /// A flat top (a box's, a can's), from perception's support model.
    pub flat_top: bool,
    /// Which way (radians about z) a handle sticks out: the mass off an open rim's centre.
    pub handle_yaw_rad: Option<f64>,
    /// Which side (radians about z) a bent object's outer curve faces: a banana's.
    pub convex_yaw_rad: Option<f64>,
    /// Its points, base frame, for the clearance checks.
    pub points_m: Vec<Point3<f64>>,
    /// Its pixels reach the image's border: part of it may be out of view.
    pub at_image_edge: bool,
    /// The share of the pixels of its box in the image that read no depth: a projector's
    /// shadow beside it is a few percent; holes over it (a dark or shiny patch) far more.
    pub depth_missing: f64,
}

impl Sighting {
    pub fn top_z_m(&self) -> f64 {
        self.centre_m.z + self.height_m
    }

    /// The class as the cell's events name it; empty for an object with none. The cell
    /// chooses, skips and reports only wanted objects, which always have a class, so the
    /// empty name does not reach an event.
    pub fn class_name(&self) -> String {
        self.class.clone().unwrap_or_default()
    }
}

/// One frame's objects and how long perceiving it took.
#[derive(Debug, Clone)]
pub struct Sight {
    pub time_s: f64,
    pub sightings: Vec<Sighting>,
    pub segmentation_ms: f64,
    pub classification_ms: f64,
    /// Perception's own output, camera frame, for reports and recordings.
    pub perception: Perception,
    /// The cloud after each stage, camera frame, when asked for.
    pub stages: Option<StageClouds>,
}

/// The belt's box carried into the camera frame: the region of interest perception keeps.
pub fn roi_in_camera(roi: &BaseBox, base_from_camera: &Isometry3<f64>) -> RoiConfig {
    let camera_from_base = base_from_camera.inverse();
    let centre = camera_from_base * Point3::from(roi.centre_m);
    let rotation = camera_from_base.rotation
        * UnitQuaternion::from_euler_angles(0.0, 0.0, roi.yaw_deg.to_radians());
    let (r, p, y) = Rotation3::from(rotation).euler_angles();
    RoiConfig {
        center_m: [centre.x, centre.y, centre.z],
        rpy_deg: [r, p, y].map(f64::to_degrees),
        size_m: roi.size_m,
    }
}

/// Segmentation with the belt's region of interest, the classifier, and the calibration.
#[derive(Debug)]
pub struct Perceiver {
    pipeline: Pipeline,
    classifier: Classifier,
    base_from_camera: Isometry3<f64>,
}

/// A cluster whose pixels come this close to the image's border may be cut off by it.
const EDGE_PX: u32 = 4;
/// Mass this far off a rim's centre is a handle, metres.
const HANDLE_M: f64 = 0.006;
/// A cluster whose middle stands this far off the line through its ends is bent, metres.
const BENT_M: f64 = 0.006;

impl Perceiver {
    pub fn new(
        config: &CellConfig,
        classifier: Classifier,
        base_from_camera: Isometry3<f64>,
    ) -> twinpick_perception::Result<Self> {
        let mut pipeline = config.perception;
        pipeline.roi = Some(roi_in_camera(&config.roi, &base_from_camera));
        Ok(Perceiver {
            pipeline: Pipeline::new(pipeline)?,
            classifier,
            base_from_camera,
        })
    }

    /// The same perception with the camera at `base_from_camera`: the belt's region carried
    /// into the camera frame again (once calibrated, after a look from the drawing's pose).
    pub fn repose(
        &mut self,
        config: &CellConfig,
        base_from_camera: Isometry3<f64>,
    ) -> twinpick_perception::Result<()> {
        let mut pipeline = config.perception;
        pipeline.roi = Some(roi_in_camera(&config.roi, &base_from_camera));
        self.pipeline = Pipeline::new(pipeline)?;
        self.base_from_camera = base_from_camera;
        Ok(())
    }

    pub fn base_from_camera(&self) -> &Isometry3<f64> {
        &self.base_from_camera
    }

    /// What is in `frame`; with `keep_stages`, the cloud after each stage as well.
    pub fn look(&self, frame: &RgbdFrame, keep_stages: bool) -> twinpick_perception::Result<Sight> {
        let start = Instant::now();
        let run = if keep_stages {
            self.pipeline
                .run_frame_with_stages(frame)
                .map(|(p, stages)| (p, Some(stages)))
        } else {
            self.pipeline.run_frame(frame).map(|p| (p, None))
        };
        let (perception, stages) = match run {
            Ok(p) => p,
            // An empty view leaves too few points for a plane: nothing there. Any other
            // failure of a stage is perception's, and stops the cell.
            Err(twinpick_perception::Error::TooFewPoints { .. }) => {
                return Ok(Sight {
                    time_s: frame.timestamp_secs,
                    sightings: Vec::new(),
                    segmentation_ms: start.elapsed().as_secs_f64() * 1e3,
                    classification_ms: 0.0,
                    perception: nothing_perceived(),
                    stages: None,
                });
            }
            Err(e) => return Err(e),
        };
        let segmented = Instant::now();
        let labels = self.classifier.classify_objects(frame, &perception)?;
        let classified = Instant::now();
        let sightings = perception
            .objects
            .iter()
            .zip(&perception.object_points)
            .zip(&labels)
            .filter_map(|((object, points), label)| {
                let support = object.support.as_ref()?;
                let b = &self.base_from_camera;
                let centre = b * Point3::from(support.center_on_plane_m);
                let points_m: Vec<Point3<f64>> = points
                    .iter()
                    .map(|p| b * Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
                    .collect();
                let axes = object.shape.obb.axes.map(|a| b.rotation * Vector3::from(a));
                let (long_yaw_rad, half_long_m, half_across_m) =
                    horizontal_extents(&axes, &points_m);
                let centroid = b * Point3::from(object.shape.centroid_m);
                let off_rim = (centroid - centre).xy();
                let handle_yaw_rad = (support.method == SupportMethod::Rim
                    && off_rim.norm() > HANDLE_M)
                    .then(|| off_rim.y.atan2(off_rim.x));
                // Only what has no other model bends: a rim, a sphere or a flat top has its
                // centre from perception (a mug's handle would read as a bend of the mug).
                let bend = match support.method {
                    SupportMethod::CentroidProjection => convex_side(long_yaw_rad, &points_m),
                    _ => None,
                };
                let convex_yaw_rad = bend.map(|(yaw, _)| yaw);
                // A bent object is gripped at its middle, which lies off its mass centre
                // towards the outer curve.
                let centre = match bend {
                    Some((yaw, offset)) => {
                        centre + Vector3::new(yaw.cos(), yaw.sin(), 0.0) * offset
                    }
                    None => centre,
                };
                let size = frame.intrinsics.size();
                let depth_missing = object
                    .image_region
                    .as_ref()
                    .map_or(0.0, |r| missing_depth_share(frame, r, &perception.plane));
                let at_image_edge = object.image_region.as_ref().is_some_and(|r| {
                    r.x <= EDGE_PX
                        || r.y <= EDGE_PX
                        || r.x + r.width + EDGE_PX >= size.width
                        || r.y + r.height + EDGE_PX >= size.height
                });
                Some(Sighting {
                    at_image_edge,
                    depth_missing,
                    class: label.as_ref().map(|l| l.label.clone()),
                    confidence: label.as_ref().map_or(0.0, |l| l.confidence),
                    centre_m: centre,
                    height_m: support.height_m,
                    long_yaw_rad,
                    half_long_m,
                    half_across_m,
                    sphere_radius_m: support.radius_m,
                    flat_top: support.method == SupportMethod::TopFace,
                    handle_yaw_rad,
                    convex_yaw_rad,
                    points_m,
                })
            })
            .collect();
        let sightings = merge_stacked(sightings);
        Ok(Sight {
            time_s: frame.timestamp_secs,
            sightings,
            segmentation_ms: (segmented - start).as_secs_f64() * 1e3,
            classification_ms: (classified - segmented).as_secs_f64() * 1e3,
            perception,
            stages,
        })
    }
}

/// How far round an object's box the cell looks for holes over it, pixels: past the gaps
/// between the pieces a holed object falls into.
const HOLE_MARGIN_PX: usize = 24;
/// A pixel this near the support plane is the belt's, metres.
const BELT_BAND_M: f64 = 0.01;
/// A pixel without depth this far from the belt's colour (RGB distance) is over an object.
const NOT_BELT_RGB: f64 = 60.0;

/// The share of what the camera shows of an object that reads no depth: of its own pixels and
/// the pixels round it that read none and are not the belt's colour (the colour image is whole
/// where the depth has holes), those without depth. A projector's shadow falls on the belt
/// and counts for nothing; a hole over the object, or over the pieces of it that holes cut
/// apart, counts.
fn missing_depth_share(
    frame: &RgbdFrame,
    region: &twinpick_perception::objects::ImageRegion,
    plane: &twinpick_perception::geometry::Plane,
) -> f64 {
    let Some(rgb) = frame.rgb.as_ref() else {
        return 0.0;
    };
    let size = frame.intrinsics.size();
    let (width, height) = (size.width as usize, size.height as usize);
    let u0 = (region.x as usize).saturating_sub(HOLE_MARGIN_PX);
    let v0 = (region.y as usize).saturating_sub(HOLE_MARGIN_PX);
    let u1 = (region.x as usize + region.width as usize + HOLE_MARGIN_PX).min(width);
    let v1 = (region.y as usize + region.height as usize + HOLE_MARGIN_PX).min(height);
    let k = frame.intrinsics;
    let mut belt: [Vec<u8>; 3] = Default::default();
    let mut holes = Vec::new();
    for v in v0..v1 {
        for u in u0..u1 {
            let i = v * width + u;
            let Some(colour) = rgb.pixels.get(i) else {
                continue;
            };
            match frame.depth.metres_at(i) {
                Some(z) => {
                    let p = k.back_project(u as f64, v as f64, f64::from(z));
                    let on_belt = plane
                        .signed_distance([p[0] as f32, p[1] as f32, p[2] as f32])
                        .abs()
                        < BELT_BAND_M;
                    if on_belt {
                        for c in 0..3 {
                            belt[c].push(colour[c]);
                        }
                    }
                }
                None => holes.push(*colour),
            }
        }
    }
    if belt[0].is_empty() || region.pixels == 0 {
        return 0.0;
    }
    let belt_colour: Vec<f64> = belt
        .iter_mut()
        .map(|channel| {
            let mid = channel.len() / 2;
            f64::from(*channel.select_nth_unstable(mid).1)
        })
        .collect();
    let over_object = holes
        .iter()
        .filter(|c| {
            let d2: f64 = (0..3)
                .map(|ch| (f64::from(c[ch]) - belt_colour[ch]).powi(2))
                .sum();
            d2.sqrt() > NOT_BELT_RGB
        })
        .count();
    over_object as f64 / (over_object + region.pixels) as f64
}

/// Clusters standing over another's footprint are parts of it the segmentation cut off (a
/// bottle's cap over its narrow neck): their points join the larger cluster's.
fn merge_stacked(mut sightings: Vec<Sighting>) -> Vec<Sighting> {
    sightings.sort_by_key(|s| std::cmp::Reverse(s.points_m.len()));
    let mut kept: Vec<Sighting> = Vec::new();
    for s in sightings {
        let host = kept
            .iter_mut()
            .find(|k| (k.centre_m - s.centre_m).xy().norm() < k.half_across_m.min(k.half_long_m));
        match host {
            Some(k) => {
                k.height_m = k.height_m.max(s.height_m);
                k.points_m.extend(s.points_m);
            }
            None => kept.push(s),
        }
    }
    kept
}

/// The long horizontal direction among the cluster's principal axes (the most vertical one
/// left out), and the points' half extents along it and across it.
fn horizontal_extents(axes: &[Vector3<f64>; 3], points: &[Point3<f64>]) -> (f64, f64, f64) {
    let vertical = (0..3)
        .max_by(|&a, &b| axes[a].z.abs().total_cmp(&axes[b].z.abs()))
        .unwrap_or(2);
    // Principal axes come major first: the first horizontal one is the long one.
    let long = (0..3)
        .find(|&k| k != vertical)
        .map_or(Vector3::x(), |k| axes[k]);
    let yaw = long.y.atan2(long.x);
    let (s, c) = yaw.sin_cos();
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in points {
        let along = c * p.x + s * p.y;
        let across = -s * p.x + c * p.y;
        for (k, v) in [along, across].into_iter().enumerate() {
            lo[k] = lo[k].min(v);
            hi[k] = hi[k].max(v);
        }
    }
    if points.is_empty() {
        return (yaw, 0.0, 0.0);
    }
    let half = [0.5 * (hi[0] - lo[0]), 0.5 * (hi[1] - lo[1])];
    if half[1] > half[0] {
        // The 3D axes of a short object seen from above can put the wider side second.
        (yaw + std::f64::consts::FRAC_PI_2, half[1], half[0])
    } else {
        (yaw, half[0], half[1])
    }
}

/// The side a bent cluster's outer curve faces: a parabola across its long axis, whose sagitta
/// over the cluster's length says how bent it is and which way; and how far the middle of the
/// curve lies from the points' mean that way.
fn convex_side(long_yaw: f64, points: &[Point3<f64>]) -> Option<(f64, f64)> {
    if points.len() < 6 {
        return None;
    }
    let (s, c) = long_yaw.sin_cos();
    let uv: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (c * p.x + s * p.y, -s * p.x + c * p.y))
        .collect();
    let n = uv.len() as f64;
    let mean_u = uv.iter().map(|q| q.0).sum::<f64>() / n;
    // Least squares v = a + b u + k u² over centred u, by the normal equations.
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    let mut r = Vector3::<f64>::zeros();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &(u, v) in &uv {
        let u = u - mean_u;
        lo = lo.min(u);
        hi = hi.max(u);
        let basis = Vector3::new(1.0, u, u * u);
        m += basis * basis.transpose();
        r += basis * v;
    }
    let coefficients = m.lu().solve(&r)?;
    let k = coefficients[2];
    let half = 0.5 * (hi - lo);
    let sagitta = k * half * half;
    if sagitta.abs() <= BENT_M {
        return None;
    }
    // The parabola at the middle of the span against the points' mean across.
    let mid_u = 0.5 * (lo + hi);
    let mean_v = uv.iter().map(|q| q.1).sum::<f64>() / n;
    let mid_v = coefficients[0] + coefficients[1] * mid_u + k * mid_u * mid_u;
    let offset = (mid_v - mean_v).abs();
    // Tips bending towards -v put the outer curve on +v.
    let yaw = if sagitta < 0.0 {
        long_yaw + std::f64::consts::FRAC_PI_2
    } else {
        long_yaw - std::f64::consts::FRAC_PI_2
    };
    Some((yaw, offset))
}

/// Perception's output for a frame with nothing on the belt: no objects, the plane facing
/// the camera at its origin.
pub(crate) fn nothing_perceived() -> Perception {
    Perception {
        objects: Vec::new(),
        plane: twinpick_perception::geometry::Plane {
            normal: [0.0, 0.0, -1.0],
            offset: 0.0,
        },
        counts: Default::default(),
        times: Default::default(),
        object_points: Vec::new(),
    }
}

/// A standing soda can seen at `(x, y)` on the belt, its top rim's points in hand: the
/// sighting the cell's unit tests start from.
#[cfg(test)]
pub(crate) fn can_at(x: f64, y: f64) -> Sighting {
    let points = (0..24)
        .map(|i| {
            let a = std::f64::consts::TAU * f64::from(i) / 24.0;
            Point3::new(x + 0.033 * a.cos(), y + 0.033 * a.sin(), 0.12)
        })
        .collect();
    Sighting {
        class: Some("soda_can".into()),
        confidence: 0.9,
        centre_m: Point3::new(x, y, 0.0),
        height_m: 0.12,
        long_yaw_rad: 0.0,
        half_long_m: 0.033,
        half_across_m: 0.033,
        sphere_radius_m: None,
        flat_top: true,
        handle_yaw_rad: None,
        convex_yaw_rad: None,
        at_image_edge: false,
        depth_missing: 0.0,
        points_m: points,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_belt_box_lands_where_the_camera_sees_the_belt() {
        // The camera 1.3 m over the belt's middle looking down: the box 1.16 m ahead of it.
        let base_from_camera = Isometry3::from_parts(
            nalgebra::Translation3::new(0.7, 0.0, 1.3),
            UnitQuaternion::from_euler_angles(
                std::f64::consts::PI,
                0.0,
                -std::f64::consts::FRAC_PI_2,
            ),
        );
        let roi = BaseBox {
            centre_m: [0.7, 0.0, 0.14],
            size_m: [0.56, 2.4, 0.32],
            yaw_deg: 0.0,
        };
        let in_camera = roi_in_camera(&roi, &base_from_camera);
        assert!((in_camera.center_m[2] - 1.16).abs() < 1e-9, "{in_camera:?}");
        // A point on the belt under the camera is inside; one beyond the rails is not.
        let inside = |p_base: [f64; 3]| {
            let p = base_from_camera.inverse() * Point3::from(p_base);
            let r = twinpick_perception::geometry::rotation_from_rpy_deg(in_camera.rpy_deg);
            let local = r.inverse() * (p - Point3::from(in_camera.center_m));
            (0..3).all(|k| local[k].abs() <= in_camera.size_m[k] / 2.0)
        };
        assert!(inside([0.7, 0.5, 0.05]));
        assert!(!inside([1.05, 0.0, 0.05]));
        assert!(!inside([0.7, 0.0, 0.35]));
    }

    #[test]
    fn a_long_cluster_is_long_along_its_axis() {
        let points: Vec<Point3<f64>> = (0..40)
            .map(|i| {
                let t = f64::from(i) / 39.0 - 0.5;
                Point3::new(0.6 + 0.1 * t, 0.2 + 0.1 * t, 0.02 + 0.01 * (t * 7.0).sin())
            })
            .chain([Point3::new(0.6 - 0.01, 0.2 + 0.01, 0.02)])
            .collect();
        let d = std::f64::consts::FRAC_1_SQRT_2;
        let axes = [
            Vector3::new(d, d, 0.0),
            Vector3::new(-d, d, 0.0),
            Vector3::z(),
        ];
        let (yaw, long, across) = horizontal_extents(&axes, &points);
        assert!((yaw - std::f64::consts::FRAC_PI_4).abs() < 1e-9);
        assert!(long > 0.06 && across < 0.02, "{long} {across}");
    }

    #[test]
    fn a_banana_bends_away_from_its_outer_curve() {
        // An arc along y whose tips curve towards -x: the outer curve faces +x.
        let points: Vec<Point3<f64>> = (0..30)
            .map(|i| {
                let a = (f64::from(i) / 29.0 - 0.5) * 0.9;
                Point3::new(0.7 + 0.2 * a.cos(), 0.2 * a.sin(), 0.02)
            })
            .collect();
        let (convex, offset) = convex_side(std::f64::consts::FRAC_PI_2, &points).expect("bent");
        assert!(convex.cos() > 0.99, "{convex}");
        // The arc's middle is at x = 0.9; the points' mean at 0.7 + 0.2 sin(a)/a on average.
        let mean_x = points.iter().map(|p| p.x).sum::<f64>() / points.len() as f64;
        assert!((mean_x + offset - 0.9).abs() < 0.002, "{mean_x} + {offset}");
        let straight: Vec<Point3<f64>> =
            points.iter().map(|p| Point3::new(0.9, p.y, p.z)).collect();
        assert_eq!(convex_side(std::f64::consts::FRAC_PI_2, &straight), None);
    }
}

#[cfg(test)]
mod depth_holes {
    use super::*;
    use twinpick_perception::geometry::Plane;
    use twinpick_perception::objects::ImageRegion;
    use twinpick_perception::{CameraIntrinsics, DepthImage, RgbImage};

    const BELT: [u8; 3] = [40, 40, 40];
    const OBJECT: [u8; 3] = [200, 30, 30];

    /// A 64x64 view down on a grey belt 1 m away with a red 20x20 block on it, 10 cm tall;
    /// `no_depth` says which pixels read nothing.
    fn view(no_depth: impl Fn(usize, usize) -> bool) -> (RgbdFrame, ImageRegion) {
        let intrinsics = CameraIntrinsics {
            fx: 60.0,
            fy: 60.0,
            cx: 31.5,
            cy: 31.5,
            width: 64,
            height: 64,
        };
        let on_block = |u: usize, v: usize| (22..42).contains(&u) && (22..42).contains(&v);
        let (mut depth, mut rgb) = (Vec::new(), Vec::new());
        for v in 0..64 {
            for u in 0..64 {
                let block = on_block(u, v);
                rgb.push(if block { OBJECT } else { BELT });
                let z_mm = if block { 900 } else { 1000 };
                depth.push(if no_depth(u, v) { 0 } else { z_mm });
            }
        }
        let mask: Vec<bool> = (22..42)
            .flat_map(|v| (22..42).map(move |u| (u, v)))
            .map(|(u, v)| !no_depth(u, v))
            .collect();
        let region = ImageRegion {
            x: 22,
            y: 22,
            width: 20,
            height: 20,
            pixels: mask.iter().filter(|m| **m).count(),
            mask,
        };
        let frame = RgbdFrame::new(
            intrinsics,
            DepthImage::Millimetres(depth),
            Some(RgbImage {
                width: 64,
                height: 64,
                pixels: rgb,
            }),
            0.0,
        )
        .expect("frame");
        (frame, region)
    }

    fn belt_plane() -> Plane {
        Plane {
            normal: [0.0, 0.0, -1.0],
            offset: 1.0,
        }
    }

    #[test]
    fn a_shadow_on_the_belt_beside_an_object_counts_for_nothing() {
        // The projector's shadow: a strip of the belt beside the block reads nothing.
        let (frame, region) = view(|u, v| (42..47).contains(&u) && (22..42).contains(&v));
        let share = missing_depth_share(&frame, &region, &belt_plane());
        assert_eq!(share, 0.0);
    }

    #[test]
    fn holes_over_an_object_are_its_share_of_missing_depth() {
        // The block's left half reads nothing: half of what is the object's.
        let (frame, region) = view(|u, v| (22..32).contains(&u) && (22..42).contains(&v));
        let share = missing_depth_share(&frame, &region, &belt_plane());
        assert!((share - 0.5).abs() < 1e-9, "{share}");
    }
}
