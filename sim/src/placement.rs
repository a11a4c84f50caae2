//! Turns a scene's placements (explicit and random) into the list of objects to spawn, each
//! with its time, pose and model; random ones drawn from their block's seed.

use crate::error::{Error, Result};
use crate::objects::{Catalog, ObjectModel, Shape};
use crate::scene::Scene;
use twinpick_perception::rng::SplitMix64;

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

fn overlaps(a: &Spawn, b: &Spawn, gap: f64) -> bool {
    let d = (a.xy_m[0] - b.xy_m[0]).hypot(a.xy_m[1] - b.xy_m[1]);
    d < a.model.spec.shape.footprint_radius_m() + b.model.spec.shape.footprint_radius_m() + gap
}

pub fn expand(scene: &Scene, catalog: &Catalog) -> Result<Vec<Spawn>> {
    let path = &scene.source;
    let mut spawns: Vec<Spawn> = Vec::new();
    for (i, o) in scene.objects.iter().enumerate() {
        let model = catalog
            .model(&o.family, &o.instance)
            .map_err(|e| Error::format(path, format!("object[{i}]"), e.to_string()))?;
        let spawn = Spawn {
            at_s: o.at_s,
            model,
            xy_m: o.xy_m,
            yaw_rad: o.yaw_deg.to_radians(),
            drop_m: o.drop_m,
        };
        if let Some(j) = spawns
            .iter()
            .position(|s| s.at_s == spawn.at_s && overlaps(s, &spawn, 0.0))
        {
            return Err(Error::format(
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
                .map_err(|e| Error::format(path, at("families"), e.to_string()))?;
        }
        let mut rng = SplitMix64::new(r.seed);
        for k in 0..r.count {
            let family = catalog.family(families[rng.below(families.len())])?;
            let instances = &family.spec.instances;
            let instance = &instances[rng.below(instances.len())].name;
            let model = catalog.model(family.name(), instance)?;
            let at_s = r.start_s + r.interval_s * k as f64;
            let yaw_rad = std::f64::consts::TAU * rng.unit();
            let mut placed = None;
            for _ in 0..1000 {
                let xy = [
                    r.region_min_m[0] + (r.region_max_m[0] - r.region_min_m[0]) * rng.unit(),
                    r.region_min_m[1] + (r.region_max_m[1] - r.region_min_m[1]) * rng.unit(),
                ];
                let candidate = Spawn {
                    at_s,
                    model: model.clone(),
                    xy_m: xy,
                    yaw_rad,
                    drop_m: 0.002,
                };
                if !spawns
                    .iter()
                    .any(|s| s.at_s == at_s && overlaps(s, &candidate, r.gap_m))
                {
                    placed = Some(candidate);
                    break;
                }
            }
            let spawn = placed.ok_or_else(|| {
                Error::format(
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
