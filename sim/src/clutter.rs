//! Labelled clutter for scoring segmentation: a still belt with objects placed touching each
//! other, some dropped onto a neighbour's edge so that they lean on it or lie across it, left
//! to settle, then one frame of the synthetic Xtion with its instance-id image. Each object's
//! label is the visible centroid of its pixels with depth, in the camera's frame, as a real
//! scan's labelled points give it.

use crate::camera::XtionSim;
use crate::objects::Catalog;
use crate::placement::{keeps_clear, uniform_point};
use crate::scene::Scene;
use crate::world::{World, lock, share};
use crate::{ObjectState, Result};
use serde::{Deserialize, Serialize};
use std::fmt::Write;
use std::path::Path;
use twinpick_frame::RgbdFrame;
use twinpick_rng::SplitMix64;

/// The id image's value of object `i` (0 background, 1 cell, 2 robot).
pub const OBJECT_ID_BASE: u32 = 100;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClutterConfig {
    /// Frame `k` is drawn from seed `seed + k`.
    pub seed: u64,
    pub min_objects: usize,
    pub max_objects: usize,
    /// Where footprints go, base frame x and y, metres (inside the camera's view of the belt).
    pub region_min_m: [f64; 2],
    pub region_max_m: [f64; 2],
    /// Gap between touching neighbours, drawn up to this, metres.
    pub max_gap_m: f64,
    /// Share of objects dropped onto a neighbour's edge instead of beside it.
    pub lean_fraction: f64,
    /// Sim seconds the objects settle after the last appears.
    pub settle_s: f64,
    /// A labelled object needs this many pixels with depth; fewer is too hidden to count.
    pub min_visible_pixels: usize,
}

impl Default for ClutterConfig {
    fn default() -> Self {
        ClutterConfig {
            seed: 0,
            min_objects: 5,
            max_objects: 10,
            region_min_m: [0.52, -0.4],
            region_max_m: [0.88, 0.4],
            max_gap_m: 0.004,
            lean_fraction: 0.2,
            settle_s: 1.5,
            min_visible_pixels: 150,
        }
    }
}

/// One labelled object of a frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LabelledObject {
    /// Its value in the id image.
    pub id: u32,
    pub family: String,
    pub instance: String,
    pub visible_pixels: usize,
    /// Centroid of its pixels with depth, camera frame, metres.
    pub centroid_m: [f64; 3],
    /// Whether it was dropped onto a neighbour.
    pub leaning: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub struct LabelledFrame {
    pub frame: RgbdFrame,
    pub ids: Vec<u32>,
    pub objects: Vec<LabelledObject>,
}

struct Placed {
    family: String,
    instance: String,
    xy: [f64; 2],
    radius: f64,
    /// Its own height plus what it was dropped onto: how high the next one on it starts.
    top: f64,
    /// How high above the belt it appears: over its neighbour's top when leaning.
    drop: f64,
    leaning: bool,
}

/// The scene of frame `index`: the default cell, its belt still, with this frame's objects.
fn scene_text(config: &ClutterConfig, catalog: &Catalog, index: u64) -> (String, Vec<Placed>) {
    let mut rng =
        SplitMix64::new(config.seed.wrapping_add(index).wrapping_mul(0x9e37_79b9) ^ 0xc1u64);
    let span = config.max_objects.saturating_sub(config.min_objects) + 1;
    let n = config.min_objects + (rng.next_u64() as usize % span);
    let models: Vec<(String, String, f64, f64)> = catalog
        .families
        .iter()
        .flat_map(|f| {
            f.spec.instances.iter().map(move |i| {
                (
                    f.spec.family.clone(),
                    i.name.clone(),
                    i.shape.footprint_radius_m(),
                    i.shape.height_m(),
                )
            })
        })
        .collect();
    let mut placed: Vec<Placed> = Vec::new();
    for _ in 0..n {
        let (family, instance, radius, height) =
            models[rng.next_u64() as usize % models.len()].clone();
        let lean = !placed.is_empty() && rng.unit() < config.lean_fraction;
        let mut spot = None;
        for _ in 0..40 {
            let xy = match placed.get(rng.next_u64() as usize % placed.len().max(1)) {
                Some(next_to) => {
                    let a = std::f64::consts::TAU * rng.unit();
                    // Beside a neighbour, just touching; or, leaning, over its edge.
                    let d = if lean {
                        next_to.radius + 0.4 * radius
                    } else {
                        next_to.radius + radius + config.max_gap_m * rng.unit()
                    };
                    [next_to.xy[0] + d * a.cos(), next_to.xy[1] + d * a.sin()]
                }
                None => uniform_point(&mut rng, config.region_min_m, config.region_max_m),
            };
            let inside = (0..2).all(|k| {
                xy[k] - radius >= config.region_min_m[k] && xy[k] + radius <= config.region_max_m[k]
            });
            let others = placed
                .iter()
                .filter(|p| !lean || (p.xy[0] - xy[0]).hypot(p.xy[1] - xy[1]) > p.radius + radius)
                .map(|p| (p.xy, p.radius));
            if inside && keeps_clear(others, xy, radius, 0.0) {
                spot = Some(xy);
                break;
            }
        }
        let Some(xy) = spot else { continue };
        let below = if lean {
            placed
                .iter()
                .filter(|p| (p.xy[0] - xy[0]).hypot(p.xy[1] - xy[1]) < p.radius + radius)
                .map(|p| p.top)
                .fold(0.0, f64::max)
        } else {
            0.0
        };
        placed.push(Placed {
            family,
            instance,
            xy,
            radius,
            top: height + below,
            drop: if lean { below + 0.005 } else { 0.002 },
            leaning: lean,
        });
    }
    let mut text = String::new();
    for (i, p) in placed.iter().enumerate() {
        let yaw = 360.0 * rng.unit();
        let drop = p.drop;
        let _ = writeln!(
            text,
            "[[object]]\nfamily = \"{}\"\ninstance = \"{}\"\nxy_m = [{}, {}]\nyaw_deg = {yaw}\ndrop_m = {drop}\nat_s = {}\n",
            p.family,
            p.instance,
            p.xy[0],
            p.xy[1],
            0.3 * i as f64
        );
    }
    (text, placed)
}

/// Renders frame `index` of the set and labels its objects.
pub fn render_frame(config: &ClutterConfig, index: u64) -> Result<LabelledFrame> {
    let catalog = Catalog::load(&Catalog::default_dir())?;
    let (text, placed) = scene_text(config, &catalog, index);
    let scene = Scene::from_toml(&text, Path::new("clutter.toml"))?;
    let world = share(World::new(scene)?);
    let last = 0.3 * placed.len().saturating_sub(1) as f64;
    lock(&world).run_for(last + config.settle_s);
    let mut camera = XtionSim::new(world.clone())?;
    let (frame, ids) = camera.capture_with_ids()?;
    let states: Vec<Option<ObjectState>> = {
        let w = lock(&world);
        (0..placed.len()).map(|i| w.object_state(i)).collect()
    };
    let k = frame.intrinsics;
    let width = k.width as usize;
    let mut sums = vec![([0.0f64; 3], 0usize); placed.len()];
    for (pixel, &id) in ids.iter().enumerate() {
        let Some(i) = id.checked_sub(OBJECT_ID_BASE).map(|i| i as usize) else {
            continue;
        };
        let (Some(slot), Some(z)) = (sums.get_mut(i), frame.depth.metres_at(pixel)) else {
            continue;
        };
        let (u, v) = ((pixel % width) as f64, (pixel / width) as f64);
        let p = k.back_project(u, v, f64::from(z));
        for (s, c) in slot.0.iter_mut().zip(p) {
            *s += c;
        }
        slot.1 += 1;
    }
    let objects = placed
        .iter()
        .enumerate()
        .filter(|(i, _)| {
            // Anything the camera sees that has not fallen off the belt: resting on it or on
            // another object, or still rolling along it.
            sums[*i].1 >= config.min_visible_pixels
                && matches!(
                    states[*i],
                    Some(ObjectState::OnBelt | ObjectState::Elsewhere | ObjectState::Moving)
                )
        })
        .map(|(i, p)| LabelledObject {
            id: OBJECT_ID_BASE + i as u32,
            family: p.family.clone(),
            instance: p.instance.clone(),
            visible_pixels: sums[i].1,
            centroid_m: sums[i].0.map(|s| s / sums[i].1 as f64),
            leaning: p.leaning,
        })
        .collect();
    Ok(LabelledFrame {
        frame,
        ids,
        objects,
    })
}
