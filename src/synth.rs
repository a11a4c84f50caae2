//! `twinpick dataset synth OUT/`: a training set rendered in the twin, in the Washington RGB-D
//! layout. Each frame puts a few objects on the still belt at random places and yaws, under a
//! randomised camera pose, light and sensor noise; the perception pipeline segments the frame
//! and each cluster's box is cut out exactly as the cell cuts inference crops. The instance-id
//! image only names the object a cluster belongs to.

use crate::progress;
use anyhow::{Context, Result};
use clap::Args;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;
use twinpick_perception::dataset::washington::{self, CropImages};
use twinpick_perception::rng::SplitMix64;
use twinpick_perception::{DepthImage, Pipeline, PipelineConfig, RgbImage, RgbdFrame};
use twinpick_sim::backend::share;
use twinpick_sim::objects::Catalog;
use twinpick_sim::scene::ObjectPlacement;
use twinpick_sim::{Scene, World, XtionSim};

/// The first object id in the camera's id image (0 background, 1 cell, 2 robot).
const FIRST_OBJECT_ID: u32 = 100;

/// Domain randomisation: every range is sampled uniformly per frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SynthConfig {
    pub seed: u64,
    /// Crops to collect of every instance.
    pub crops_per_instance: usize,
    pub objects_per_frame: usize,
    /// Where objects go on the belt, base frame x and y, metres.
    pub region_min_m: [f64; 2],
    pub region_max_m: [f64; 2],
    /// Least gap between objects' footprints, metres.
    pub gap_m: f64,
    /// Camera height over the belt, metres, and how far its position and aim wander in x, y.
    pub camera_height_m: [f64; 2],
    pub camera_shift_m: f64,
    pub aim_shift_m: f64,
    pub light_intensity: [f64; 2],
    pub ambient: [f64; 2],
    /// Each colour channel of the light is scaled by 1 +- this.
    pub light_tint: f64,
    /// Axial noise strength, multiplied into the sensor model's.
    pub axial_scale: [f64; 2],
    /// A cluster counts as an object's when at least this share of its pixels are the object's.
    pub min_purity: f64,
    /// Clusters smaller than this many pixels are skipped.
    pub min_pixels: usize,
    pub settle_s: f64,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            seed: 1,
            crops_per_instance: 40,
            objects_per_frame: 5,
            region_min_m: [0.5, -0.4],
            region_max_m: [0.9, 0.4],
            gap_m: 0.03,
            camera_height_m: [1.0, 1.5],
            camera_shift_m: 0.08,
            aim_shift_m: 0.1,
            light_intensity: [0.5, 0.95],
            ambient: [0.2, 0.5],
            light_tint: 0.1,
            axial_scale: [0.8, 1.6],
            min_purity: 0.8,
            min_pixels: 150,
            settle_s: 0.3,
        }
    }
}

#[derive(Debug, Args)]
pub struct SynthArgs {
    /// Output folder (Washington layout: `<family>/<family>_<n>/..._crop.png`, `manifest.json`).
    pub out: PathBuf,
    /// Randomisation settings, TOML (fields of `SynthConfig`; absent fields keep defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Overrides the config's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Overrides the config's crops per instance.
    #[arg(long)]
    pub crops_per_instance: Option<usize>,
}

#[derive(Debug, Serialize)]
struct Manifest<'a> {
    generator: &'static str,
    /// Frames to keep when loading: every one (the Washington set's is 5).
    every: usize,
    settings: &'a SynthConfig,
    frames_rendered: usize,
    crops: usize,
    crops_per_class: BTreeMap<String, usize>,
    crops_per_instance: BTreeMap<String, usize>,
    clusters_skipped: usize,
    seconds: f64,
    trials_file: &'static str,
}

fn load_config(args: &SynthArgs) -> Result<SynthConfig> {
    let mut config = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            toml::from_str(&text)
                .with_context(|| format!("{}: bad synth config", path.display()))?
        }
        None => SynthConfig::default(),
    };
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(n) = args.crops_per_instance {
        config.crops_per_instance = n;
    }
    anyhow::ensure!(
        config.objects_per_frame > 0,
        "objects_per_frame: expected at least 1"
    );
    anyhow::ensure!(
        config.crops_per_instance > 0,
        "crops_per_instance: expected at least 1"
    );
    anyhow::ensure!(
        (0.5..=1.0).contains(&config.min_purity),
        "min_purity: expected a share in [0.5, 1], got {}",
        config.min_purity
    );
    Ok(config)
}

fn between(rng: &mut SplitMix64, range: [f64; 2]) -> f64 {
    rng.between(range[0], range[1])
}

/// An instance of the catalog, with its footprint radius for spacing placements.
#[derive(Debug, Clone)]
struct Candidate {
    family: String,
    instance: String,
    radius_m: f64,
}

/// Up to `n` of the instances that still need crops, placed apart at random.
fn place(
    wanted: &[&Candidate],
    n: usize,
    config: &SynthConfig,
    rng: &mut SplitMix64,
) -> Vec<ObjectPlacement> {
    let mut placed: Vec<(ObjectPlacement, f64)> = Vec::new();
    let mut pool = wanted.to_vec();
    for _ in 0..200 {
        if placed.len() == n || pool.is_empty() {
            break;
        }
        let k = rng.below(pool.len());
        let Candidate {
            family,
            instance,
            radius_m: radius,
        } = pool[k].clone();
        let xy = [
            between(rng, [config.region_min_m[0], config.region_max_m[0]]),
            between(rng, [config.region_min_m[1], config.region_max_m[1]]),
        ];
        let clear = placed
            .iter()
            .all(|(p, r)| (p.xy_m[0] - xy[0]).hypot(p.xy_m[1] - xy[1]) > r + radius + config.gap_m);
        if clear {
            pool.swap_remove(k);
            placed.push((
                ObjectPlacement {
                    family,
                    instance,
                    xy_m: xy,
                    yaw_deg: rng.between(0.0, 360.0),
                    drop_m: 0.002,
                    at_s: 0.0,
                },
                radius,
            ));
        }
    }
    placed.into_iter().map(|(p, _)| p).collect()
}

fn randomise_camera(scene: &mut Scene, config: &SynthConfig, frame: u64, rng: &mut SplitMix64) {
    let c = &mut scene.camera;
    let centre = [
        (config.region_min_m[0] + config.region_max_m[0]) / 2.0,
        (config.region_min_m[1] + config.region_max_m[1]) / 2.0,
    ];
    let shift = config.camera_shift_m;
    let aim = config.aim_shift_m;
    c.position_m = [
        centre[0] + rng.between(-shift, shift),
        centre[1] + rng.between(-shift, shift),
        between(rng, config.camera_height_m),
    ];
    c.look_at_m = [
        centre[0] + rng.between(-aim, aim),
        centre[1] + rng.between(-aim, aim),
        0.0,
    ];
    let azimuth = rng.between(0.0, std::f64::consts::TAU);
    let elevation = rng.between(0.5, 1.4);
    c.light.direction = [
        azimuth.cos() * elevation.cos(),
        azimuth.sin() * elevation.cos(),
        elevation.sin(),
    ];
    c.light.intensity = between(rng, config.light_intensity);
    c.light.ambient = between(rng, config.ambient);
    let t = config.light_tint;
    c.light.colour = [0; 3].map(|_| 1.0 + rng.between(-t, t));
    c.noise.seed = frame;
    c.noise.axial_scale = between(rng, config.axial_scale);
}

/// The cut-out of one cluster's box: colour, depth and the cluster's mask.
fn cut(
    frame: &RgbdFrame,
    rgb: &RgbImage,
    region: &twinpick_perception::objects::ImageRegion,
) -> Option<CropImages> {
    let DepthImage::Millimetres(depth) = &frame.depth else {
        return None;
    };
    let w = rgb.width as usize;
    let mut pixels = Vec::new();
    let mut depth_mm = Vec::new();
    for y in region.y..region.y + region.height {
        for x in region.x..region.x + region.width {
            let i = y as usize * w + x as usize;
            pixels.push(rgb.pixels[i]);
            depth_mm.push(depth[i]);
        }
    }
    Some(CropImages {
        rgb: RgbImage {
            width: region.width,
            height: region.height,
            pixels,
        },
        depth_mm,
        mask: region.mask.clone(),
    })
}

/// The object a cluster is, when enough of its pixels say so.
fn label(
    ids: &[u32],
    width: u32,
    region: &twinpick_perception::objects::ImageRegion,
    config: &SynthConfig,
) -> Option<usize> {
    let mut votes: BTreeMap<u32, usize> = BTreeMap::new();
    for (k, _) in region.mask.iter().enumerate().filter(|(_, m)| **m) {
        let (x, y) = (
            region.x + k as u32 % region.width,
            region.y + k as u32 / region.width,
        );
        *votes.entry(ids[(y * width + x) as usize]).or_default() += 1;
    }
    let (&id, &count) = votes.iter().max_by_key(|(_, c)| **c)?;
    let pure = count as f64 >= config.min_purity * region.pixels.max(1) as f64;
    (pure && id >= FIRST_OBJECT_ID && region.pixels >= config.min_pixels)
        .then(|| (id - FIRST_OBJECT_ID) as usize)
}

pub fn run(args: &SynthArgs) -> Result<()> {
    let config = load_config(args)?;
    let started = Instant::now();
    let catalog = Catalog::load(&Catalog::default_dir())?;
    let mut instances = Vec::new();
    for f in &catalog.families {
        for i in &f.spec.instances {
            instances.push(Candidate {
                family: f.name().to_string(),
                instance: i.name.clone(),
                radius_m: i.shape.footprint_radius_m(),
            });
        }
    }
    for Candidate { instance: id, .. } in &instances {
        anyhow::ensure!(
            washington::instance_number(id).is_some(),
            "instance `{id}` is not named <family>_<n>, as the data set layout needs"
        );
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut counts: BTreeMap<String, usize> =
        instances.iter().map(|c| (c.instance.clone(), 0)).collect();
    let target = config.crops_per_instance;
    let bar = progress::bar((instances.len() * target) as u64, "crops");
    let mut rng = SplitMix64::new(config.seed);
    let pipeline = Pipeline::new(PipelineConfig::default())?;
    let shared = share(World::new(Scene::default())?);
    let mut camera = XtionSim::new(shared.clone())?;
    let (mut frames, mut skipped) = (0usize, 0usize);
    let frame_limit = 20 * instances.len() * target / config.objects_per_frame + 100;
    loop {
        let wanted: Vec<&Candidate> = instances
            .iter()
            .filter(|c| counts[&c.instance] < target)
            .collect();
        if wanted.is_empty() {
            break;
        }
        anyhow::ensure!(
            frames < frame_limit,
            "{frames} frames rendered and {} instances still lack crops: the objects are not being segmented",
            wanted.len()
        );
        frames += 1;
        let mut scene = Scene {
            objects: place(&wanted, config.objects_per_frame, &config, &mut rng),
            ..Scene::default()
        };
        randomise_camera(&mut scene, &config, frames as u64, &mut rng);
        camera.config = scene.camera.clone();
        let names: Vec<String> = scene.objects.iter().map(|o| o.instance.clone()).collect();
        {
            let mut world = shared
                .lock()
                .map_err(|_| anyhow::anyhow!("world lock poisoned"))?;
            *world = World::new(scene)?;
            world.run_for(config.settle_s);
        }
        let (frame, ids) = camera.capture_with_ids()?;
        let Some(rgb) = &frame.rgb else {
            anyhow::bail!("the synthetic Xtion gave no colour image");
        };
        let Ok(perception) = pipeline.run_frame(&frame) else {
            continue;
        };
        for object in &perception.objects {
            let Some(region) = &object.image_region else {
                continue;
            };
            let Some(instance) = label(&ids, rgb.width, region, &config).and_then(|k| names.get(k))
            else {
                skipped += 1;
                continue;
            };
            let n = counts
                .get_mut(instance)
                .context("labelled an unknown instance")?;
            if *n >= target {
                continue;
            }
            let Some(images) = cut(&frame, rgb, region) else {
                continue;
            };
            *n += 1;
            washington::write_frame(&args.out, instance, 1, *n as u32, &images)?;
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    let trials: Vec<Vec<String>> = (1..=catalog
        .families
        .iter()
        .map(|f| f.spec.instances.len())
        .min()
        .unwrap_or(0))
        .map(|k| {
            catalog
                .families
                .iter()
                .filter_map(|f| f.spec.instances.get(k - 1).map(|i| i.name.clone()))
                .collect()
        })
        .collect();
    let trials_path = args.out.join(washington::TRIALS_FILE);
    std::fs::write(&trials_path, washington::format_trials(&trials))
        .with_context(|| format!("cannot write {}", trials_path.display()))?;
    let mut per_class: BTreeMap<String, usize> = BTreeMap::new();
    for c in &instances {
        *per_class.entry(c.family.clone()).or_default() += counts[&c.instance];
    }
    let manifest = Manifest {
        generator: "twinpick dataset synth",
        every: 1,
        settings: &config,
        frames_rendered: frames,
        crops: counts.values().sum(),
        crops_per_class: per_class,
        crops_per_instance: counts,
        clusters_skipped: skipped,
        seconds: started.elapsed().as_secs_f64(),
        trials_file: washington::TRIALS_FILE,
    };
    write_manifest(&args.out, &manifest)?;
    println!(
        "{}: {} crops of {} instances in {} classes from {} frames ({} clusters skipped) in {:.0} s",
        args.out.display(),
        manifest.crops,
        instances.len(),
        catalog.families.len(),
        frames,
        skipped,
        manifest.seconds
    );
    Ok(())
}

fn write_manifest(out: &Path, manifest: &Manifest<'_>) -> Result<()> {
    let path = out.join(MANIFEST_FILE);
    std::fs::write(&path, serde_json::to_string_pretty(manifest)?)
        .with_context(|| format!("cannot write {}", path.display()))
}

pub const MANIFEST_FILE: &str = "manifest.json";
