//! Turns a scene's placements (explicit and random) into the list of objects to spawn, each
//! with its time, pose and model; random ones drawn from their block's seed.

use crate::error::{Result, bad_field};
use crate::objects::{Catalog, ObjectModel, Shape};
use crate::scene::Scene;
use twinpick_rng::SplitMix64;

#[derive(Debug, Clone)]
pub struct Spawn {
    pub at_s: f64,
    pub model: ObjectModel,
    pub xy_m: [f64; 2],
    pub yaw_rad: f64,
    pub drop_m: f64,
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
        .map(|s| (s.xy_m, s.model.spec.shape.footprint_radius_m()))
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
            drop_m: o.drop_m,
        };
        let radius = spawn.model.spec.shape.footprint_radius_m();
        if let Some(j) = spawns.iter().position(|s| {
            s.at_s == spawn.at_s
                && !keeps_clear(
                    [(s.xy_m, s.model.spec.shape.footprint_radius_m())],
                    spawn.xy_m,
                    radius,
                    0.0,
                )
        }) {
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
    // Stable: objects appearing together keep the file's order, which fixes their ids.
    spawns.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    Ok(spawns)
}
