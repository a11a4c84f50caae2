//! A classifier training set rendered in the twin, in the Washington RGB-D layout. Each frame
//! puts a few objects on the still belt at random places and yaws, standing, on their side or
//! leaning on a neighbour ([`pose`]), under a randomised camera pose, light and sensor noise;
//! the perception pipeline segments the frame and each cluster's box is cut out exactly as the
//! cell cuts inference crops ([`crops`]). The instance-id image only names the object a
//! cluster belongs to.

mod config;
pub mod crops;
mod placement;
pub mod pose;

pub use config::SynthConfig;
pub use pose::{PoseMix, RestingPose};

use placement::{Candidate, place};

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;
use twinpick_files::{FormatError, IoError};
use twinpick_perception::cluster::ClusteringMode;
use twinpick_perception::dataset::manifest::Manifest;
use twinpick_perception::dataset::washington;
use twinpick_perception::rng::SplitMix64;
use twinpick_perception::{Pipeline, PipelineConfig};
use twinpick_sim::camera::XtionSim;
use twinpick_sim::objects::Catalog;
use twinpick_sim::scene::Scene;
use twinpick_sim::world::{World, lock, share};

/// Why a training set could not be generated.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SynthError {
    #[error(transparent)]
    Io(#[from] IoError),
    /// A settings file that did not parse, or says something impossible.
    #[error(transparent)]
    Format(#[from] FormatError),
    /// The twin could not build a frame's scene or render it.
    #[error(transparent)]
    Sim(#[from] twinpick_sim::Error),
    /// Perception on a rendered frame, or a data set file, failed.
    #[error(transparent)]
    Perception(#[from] twinpick_perception::Error),
    /// A family or instance the catalog does not hold.
    #[error("{0}")]
    Reference(String),
    /// The settings cannot give a set (no instance can be placed, say).
    #[error("data set generation: {0}")]
    Generation(String),
}

pub type Result<T, E = SynthError> = std::result::Result<T, E>;

/// What the generator records of its run in the set's manifest, beside the counts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SynthRun {
    pub settings: SynthConfig,
    pub frames_rendered: usize,
    pub clusters_skipped: usize,
    /// Crops by the pose their object settled in, by [`RestingPose::name`].
    pub crops_per_pose: BTreeMap<String, usize>,
    pub seconds: f64,
}

/// The manifest `generate` writes.
pub type SynthManifest = Manifest<SynthRun>;

fn between(rng: &mut SplitMix64, range: [f64; 2]) -> f64 {
    rng.between(range[0], range[1])
}

/// The frame's camera: over the region's middle, shifted and aimed off it at random, with a
/// random light and noise strength.
fn randomise_camera(scene: &mut Scene, config: &SynthConfig, frame: u64, rng: &mut SplitMix64) {
    let c = &mut scene.camera;
    let centre = [0, 1].map(|k| (config.region_min_m[k] + config.region_max_m[k]) / 2.0);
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

/// One trial per instance number: trial k holds out the k-th instance of every family.
fn trials(catalog: &Catalog) -> Vec<Vec<String>> {
    let per_family = catalog
        .families
        .iter()
        .map(|f| f.spec.instances.len())
        .min()
        .unwrap_or(0);
    (0..per_family)
        .map(|k| {
            catalog
                .families
                .iter()
                .filter_map(|f| f.spec.instances.get(k).map(|i| i.name.clone()))
                .collect()
        })
        .collect()
}

/// Renders a training set of the shipped catalog into `out`: `config.crops_per_instance`
/// crops of every instance, the trials file and the manifest. `progress(done, total)` is told
/// of every crop written.
pub fn generate(
    config: &SynthConfig,
    out: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<SynthManifest> {
    let started = Instant::now();
    let catalog = Catalog::load(&Catalog::default_dir())?;
    let mut instances = Vec::new();
    for f in &catalog.families {
        for i in &f.spec.instances {
            if washington::instance_number(&i.name).is_none() {
                return Err(SynthError::Reference(format!(
                    "instance `{}` is not named <family>_<n>, as the data set layout needs",
                    i.name
                )));
            }
            instances.push(Candidate {
                family: f.name().to_string(),
                instance: i.name.clone(),
                radius_m: i.shape.footprint_radius_m(),
                height_m: i.shape.height_m(),
                has_upright: i.shape.has_upright(),
            });
        }
    }
    twinpick_files::create_dir(out, "create data set folder")?;
    let mut counts: BTreeMap<String, usize> =
        instances.iter().map(|c| (c.instance.clone(), 0)).collect();
    let target = config.crops_per_instance;
    let total = instances.len() * target;
    let mut done = 0;
    let mut rng = SplitMix64::new(config.seed);
    let pipeline = Pipeline::new(PipelineConfig::default())?;
    // An object leaning on another touches it, and the Euclidean clusters join the two: frames
    // with one in them are cut apart as the cell cuts touching objects, with the separating mode.
    let mut separating = PipelineConfig::default();
    separating.clustering.mode = ClusteringMode::Separate;
    let separating = Pipeline::new(separating)?;
    let shared = share(World::new(Scene::default())?);
    let mut camera = XtionSim::new(shared.clone())?;
    let (mut frames, mut skipped) = (0usize, 0usize);
    // Each instance's crops are numbered within their pose's video.
    let mut numbers: BTreeMap<(String, RestingPose), u32> = BTreeMap::new();
    let mut per_pose: BTreeMap<RestingPose, usize> = BTreeMap::new();
    let frame_limit = 20 * total / config.objects_per_frame + 100;
    loop {
        let wanted: Vec<&Candidate> = instances
            .iter()
            .filter(|c| counts[&c.instance] < target)
            .collect();
        if wanted.is_empty() {
            break;
        }
        if frames >= frame_limit {
            return Err(SynthError::Generation(format!(
                "{frames} frames rendered and {} instances still lack crops: the objects are not being segmented",
                wanted.len()
            )));
        }
        frames += 1;
        let mut scene = Scene {
            objects: place(&wanted, config.objects_per_frame, config, &mut rng),
            ..Scene::default()
        };
        randomise_camera(&mut scene, config, frames as u64, &mut rng);
        camera.config = scene.camera.clone();
        let names: Vec<String> = scene.objects.iter().map(|o| o.instance.clone()).collect();
        let poses: Vec<RestingPose> = {
            let mut world = lock(&shared);
            *world = World::new(scene)?;
            world.run_for(config.settle_s);
            let truth = world.truth();
            names
                .iter()
                .enumerate()
                .map(|(k, name)| {
                    let upright = instances
                        .iter()
                        .find(|c| &c.instance == name)
                        .is_some_and(|c| c.has_upright);
                    let tilt = truth.objects.get(k).map_or(0.0, |o| o.pose.tilt_deg());
                    RestingPose::of(upright, tilt)
                })
                .collect()
        };
        let (frame, ids) = camera
            .capture_with_ids()
            .map_err(twinpick_sim::Error::from)?;
        let Some(rgb) = &frame.rgb else {
            unreachable!("the synthetic Xtion renders colour");
        };
        let segmentation = if poses.contains(&RestingPose::Leaning) {
            &separating
        } else {
            &pipeline
        };
        let Ok(perception) = segmentation.run_frame(&frame) else {
            continue;
        };
        for object in &perception.objects {
            let Some(region) = &object.image_region else {
                continue;
            };
            let object = crops::label(&ids, rgb.width, region, config);
            let named = object.and_then(|k| names.get(k));
            let pose = object.and_then(|k| poses.get(k)).copied();
            let (Some(n), Some(pose)) = (named.and_then(|i| counts.get_mut(i)), pose) else {
                skipped += 1;
                continue;
            };
            if *n >= target {
                continue;
            }
            let Some(images) = crops::cut(&frame, rgb, region) else {
                continue;
            };
            *n += 1;
            let instance = named.map_or("", String::as_str);
            let number = numbers.entry((instance.to_string(), pose)).or_default();
            *number += 1;
            *per_pose.entry(pose).or_default() += 1;
            washington::write_frame(out, instance, pose.video(), *number, &images)?;
            done += 1;
            progress(done, total);
        }
    }
    twinpick_files::write(
        &out.join(washington::TRIALS_FILE),
        "write trials file",
        washington::format_trials(&trials(&catalog)),
    )?;
    let mut per_class: BTreeMap<String, usize> = BTreeMap::new();
    for c in &instances {
        *per_class.entry(c.family.clone()).or_default() += counts[&c.instance];
    }
    let manifest = Manifest {
        generator: "twinpick dataset synth".into(),
        every: 1,
        crops: counts.values().sum(),
        crops_per_class: per_class,
        crops_per_instance: counts,
        trials_file: washington::TRIALS_FILE.into(),
        videos: RestingPose::videos(),
        run: SynthRun {
            settings: config.clone(),
            frames_rendered: frames,
            clusters_skipped: skipped,
            crops_per_pose: per_pose
                .iter()
                .map(|(p, n)| (p.name().to_string(), *n))
                .collect(),
            seconds: started.elapsed().as_secs_f64(),
        },
    };
    manifest.write(out)?;
    Ok(manifest)
}
