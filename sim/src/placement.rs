//! Turns a scene's placements (explicit, random and fed) into the list of objects to spawn,
//! each with its time, pose and model; random ones drawn from their block's seed.

use crate::convert::pose_from_iso;
use crate::error::{Result, bad_field};
use crate::objects::{Catalog, ObjectModel, Shape};
use crate::scene::Scene;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rapier3d::parry::bounding_volume::BoundingVolume;
use rapier3d::parry::query::intersection_test;
use twinpick_rng::SplitMix64;

#[derive(Debug, Clone)]
pub struct Spawn {
    pub at_s: f64,
    pub model: ObjectModel,
    pub xy_m: [f64; 2],
    pub yaw_rad: f64,
    /// Tipped from the vertical toward the yaw's heading, after a spin about its own axis.
    pub tilt_rad: f64,
    pub spin_rad: f64,
    pub drop_m: f64,
}

impl Spawn {
    /// A circle on the belt that holds the object's footprint as it appears, as (centre,
    /// radius). A tipped object's is its bounding sphere's shadow: centred over the middle of
    /// its axis, which leans out along the yaw's heading.
    pub(crate) fn footprint(&self) -> ([f64; 2], f64) {
        let shape = &self.model.spec.shape;
        let radius = shape.footprint_radius_m();
        if self.tilt_rad == 0.0 {
            return (self.xy_m, radius);
        }
        let half = shape.height_m() / 2.0;
        let out = half * self.tilt_rad.sin();
        let centre = [
            self.xy_m[0] + out * self.yaw_rad.cos(),
            self.xy_m[1] + out * self.yaw_rad.sin(),
        ];
        (centre, radius.hypot(half))
    }

    /// The pose the object appears in over a belt whose surface is at `belt_z`: yawed, then
    /// tipped toward the yaw's heading after a spin about its own axis. A standing object's
    /// base is its origin; a tipped one's rim dips below it, and its lowest point is what
    /// starts `drop_m` over the belt.
    pub fn pose(&self, belt_z: f64) -> Isometry3<f64> {
        let rotation = UnitQuaternion::from_euler_angles(0.0, 0.0, self.yaw_rad)
            * UnitQuaternion::from_euler_angles(0.0, self.tilt_rad, 0.0)
            * UnitQuaternion::from_euler_angles(0.0, 0.0, self.spin_rad);
        let lowest = if self.tilt_rad == 0.0 {
            0.0
        } else {
            let turned = pose_from_iso(&Isometry3::from_parts(Translation3::identity(), rotation));
            self.model
                .parts
                .iter()
                .map(|(part_pose, part)| part.compute_aabb(&(turned * *part_pose)).mins.z)
                .fold(0.0f32, f32::min)
        };
        let z = belt_z + self.drop_m - f64::from(lowest);
        Isometry3::from_parts(Translation3::new(self.xy_m[0], self.xy_m[1], z), rotation)
    }

    /// Whether this object's shapes and `other`'s meet where they appear. Footprint circles
    /// first; where those overlap, the parts themselves (a bottle leaning on a box starts a few
    /// millimetres clear of it, well inside both circles).
    fn meets(&self, other: &Spawn) -> bool {
        let ((a, ra), (b, rb)) = (self.footprint(), other.footprint());
        if keeps_clear([(a, ra)], b, rb, 0.0) {
            return false;
        }
        let (pa, pb) = (
            pose_from_iso(&self.pose(0.0)),
            pose_from_iso(&other.pose(0.0)),
        );
        self.model.parts.iter().any(|(qa, sa)| {
            other.model.parts.iter().any(|(qb, sb)| {
                let (wa, wb) = (pa * *qa, pb * *qb);
                match intersection_test(&wa, sa.as_ref(), &wb, sb.as_ref()) {
                    Ok(hit) => hit.intersecting,
                    // A pair parry cannot test exactly is judged by its boxes.
                    Err(_) => sa.compute_aabb(&wa).intersects(&sb.compute_aabb(&wb)),
                }
            })
        })
    }
}

impl Shape {
    /// Radius of a circle about the origin that holds the shape's footprint, metres.
    pub fn footprint_radius_m(&self) -> f64 {
        match *self {
            Shape::Cylinder { radius_m, .. } | Shape::Bottle { radius_m, .. } => radius_m,
            Shape::Mug {
                radius_m,
                handle_reach_m,
                ..
            } => radius_m + handle_reach_m + 0.008,
            Shape::Bowl { top_radius_m, .. } => top_radius_m,
            Shape::Sphere { radius_m } => radius_m,
            Shape::Ellipsoid { radii_m } => radii_m[0].max(radii_m[1]),
            Shape::Cuboid { size_m } => size_m[0].hypot(size_m[1]) / 2.0,
            Shape::Banana { length_m, .. } => length_m / 2.0,
        }
    }
}

/// A point drawn uniformly in the rectangle from `min` to `max` (x first, then y).
pub fn uniform_point(rng: &mut SplitMix64, min: [f64; 2], max: [f64; 2]) -> [f64; 2] {
    [0, 1].map(|k| min[k] + (max[k] - min[k]) * rng.unit())
}

/// Whether a footprint of `radius_m` at `xy` keeps at least `gap_m` from each of `placed`
/// (centre, radius).
pub fn keeps_clear(
    placed: impl IntoIterator<Item = ([f64; 2], f64)>,
    xy: [f64; 2],
    radius_m: f64,
    gap_m: f64,
) -> bool {
    placed
        .into_iter()
        .all(|(c, r)| (c[0] - xy[0]).hypot(c[1] - xy[1]) >= r + radius_m + gap_m)
}

/// The footprints of the spawns appearing at `at_s`.
fn footprints_at(spawns: &[Spawn], at_s: f64) -> impl Iterator<Item = ([f64; 2], f64)> + '_ {
    spawns
        .iter()
        .filter(move |s| s.at_s == at_s)
        .map(Spawn::footprint)
}

pub fn expand(scene: &Scene, catalog: &Catalog) -> Result<Vec<Spawn>> {
    let path = &scene.source;
    let mut spawns: Vec<Spawn> = Vec::new();
    for (i, o) in scene.objects.iter().enumerate() {
        let model = catalog
            .model(&o.family, &o.instance)
            .map_err(|e| bad_field(path, format!("object[{i}]"), e.to_string()))?;
        let spawn = Spawn {
            at_s: o.at_s,
            model,
            xy_m: o.xy_m,
            yaw_rad: o.yaw_deg.to_radians(),
            tilt_rad: o.tilt_deg.to_radians(),
            spin_rad: o.spin_deg.to_radians(),
            drop_m: o.drop_m,
        };
        if let Some(j) = spawns
            .iter()
            .position(|s| s.at_s == spawn.at_s && spawn.meets(s))
        {
            return Err(bad_field(
                path,
                format!("object[{i}].xy_m"),
                format!("overlaps object[{j}] appearing at the same time"),
            ));
        }
        spawns.push(spawn);
    }
    for (i, r) in scene.random.iter().enumerate() {
        let at = |f: &str| format!("random[{i}].{f}");
        let families: Vec<&str> = if r.families.is_empty() {
            catalog.families.iter().map(|f| f.name()).collect()
        } else {
            r.families.iter().map(String::as_str).collect()
        };
        for name in &families {
            catalog
                .family(name)
                .map_err(|e| bad_field(path, at("families"), e.to_string()))?;
        }
        let mut rng = SplitMix64::new(r.seed);
        for k in 0..r.count {
            let family = catalog.family(families[rng.below(families.len())])?;
            let instances = &family.spec.instances;
            let instance = &instances[rng.below(instances.len())].name;
            let model = catalog.model(family.name(), instance)?;
            let at_s = r.start_s + r.interval_s * k as f64;
            let yaw_rad = std::f64::consts::TAU * rng.unit();
            let radius = model.spec.shape.footprint_radius_m();
            let spot = (0..1000)
                .map(|_| uniform_point(&mut rng, r.region_min_m, r.region_max_m))
                .find(|&xy| keeps_clear(footprints_at(&spawns, at_s), xy, radius, r.gap_m));
            let spawn = spot.map(|xy_m| Spawn {
                at_s,
                model,
                xy_m,
                yaw_rad,
                tilt_rad: 0.0,
                spin_rad: 0.0,
                drop_m: 0.002,
            });
            let spawn = spawn.ok_or_else(|| {
                bad_field(
                    path,
                    at("count"),
                    format!(
                        "no room for object {} of {} in the region after 1000 tries",
                        k + 1,
                        r.count
                    ),
                )
            })?;
            spawns.push(spawn);
        }
    }
    spawns.extend(crate::feeding::feed(scene, catalog)?);
    // Stable: objects appearing together keep the file's order, which fixes their ids.
    spawns.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    Ok(spawns)
}
