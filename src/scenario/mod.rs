//! Scenario files (`scenarios/*.toml`, format in `scenarios/README.md`): a scene (the tables
//! the twin's scene files have) plus what to run on it and how to judge it: the wanted
//! classes, the robot's speed, how the cell gets its calibration, trials or a time limit,
//! re-spawning per trial, the seed, the tolerances and the scenario's own pass thresholds.
//! Parsed strictly (unknown keys are errors with their line), then validated into
//! [`Scenario`], the type the runner uses.

mod split;

use crate::cell::CellConfig;
use crate::cell::calibrate::MarkerConfig;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use twinpick_files::{FormatError, Location, parse_toml, read_text};
use twinpick_sim::Scene;
use twinpick_sim::scene::RandomPlacement;

pub use split::line_of;

/// How the cell gets its camera-to-base transform.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationSource {
    /// `marker`: the cell calibrates itself before the trials, as on the real robot;
    /// `file`: it loads `file` (written by `twinpick calibrate` or `calibrate-twin`).
    pub method: CalibrationMethodName,
    #[serde(default)]
    pub file: Option<PathBuf>,
    #[serde(default)]
    pub marker: MarkerConfig,
}

impl Default for CalibrationSource {
    fn default() -> Self {
        CalibrationSource {
            method: CalibrationMethodName::Marker,
            file: None,
            marker: MarkerConfig::default(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CalibrationMethodName {
    Marker,
    File,
}

/// The paper's protocol: every trial a fresh belt with objects placed anew.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Respawn {
    /// Each trial takes the next family of this list in turn (all families when empty).
    #[serde(default)]
    pub families: Vec<String>,
    /// Objects per trial.
    #[serde(default = "one")]
    pub count: usize,
    pub region_min_m: [f64; 2],
    pub region_max_m: [f64; 2],
}

fn one() -> usize {
    1
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Tolerances {
    /// Positioning succeeds when the TCP is this close to the object's true footprint centre
    /// in the belt plane, at the pre-grasp pose (on a running belt: when the fingers close).
    pub position_m: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances { position_m: 0.01 }
    }
}

/// The scenario's own pass thresholds; a run below any of them fails.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Thresholds {
    /// Least fraction of wanted objects over which the TCP was positioned within tolerance.
    pub positioning: f64,
    /// Least fraction of wanted objects that ended in the bin.
    pub grasp: f64,
    /// Least fraction of the objects in view classified right.
    pub classification: f64,
    /// Most unwanted objects moved.
    pub max_wrong_picks: usize,
    /// Most pick attempts (0: the arm must never leave home).
    pub max_attempts: Option<usize>,
    /// With a feeder: least wanted objects binned a minute, and most wanted objects let ride
    /// off the belt's end.
    pub min_picks_per_min: Option<f64>,
    pub max_missed: Option<usize>,
    /// With injected faults: least share of those the cell met that it recovered from.
    pub min_fault_recovery: f64,
    /// Longest mean cycle, sim seconds.
    pub max_cycle_s: f64,
    /// Longest mean frame to decision (segmentation and classification), milliseconds;
    /// checked in release builds only, reported always.
    pub max_frame_ms: Option<f64>,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            positioning: 0.98,
            grasp: 0.9,
            classification: 0.9,
            max_wrong_picks: 0,
            max_attempts: None,
            min_picks_per_min: None,
            max_missed: None,
            min_fault_recovery: 1.0,
            max_cycle_s: 20.0,
            max_frame_ms: Some(30.0),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    description: String,
    #[serde(default)]
    seed: u64,
    #[serde(default)]
    wanted: Vec<String>,
    #[serde(default = "default_speed")]
    speed_scale: f64,
    #[serde(default = "one")]
    trials: usize,
    #[serde(default = "default_time_limit")]
    time_limit_s: f64,
    #[serde(default)]
    respawn: Option<Respawn>,
    /// Belt speed of each trial in turn, m/s (empty: the scene's).
    #[serde(default)]
    belt_speeds_mps: Vec<f64>,
    #[serde(default)]
    calibration: CalibrationSource,
    #[serde(default)]
    tolerances: Tolerances,
    #[serde(default)]
    pass: Thresholds,
}

fn default_speed() -> f64 {
    0.3
}

fn default_time_limit() -> f64 {
    300.0
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    scenario: RawScenario,
    #[serde(default)]
    cell: Option<CellConfig>,
}

/// A validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub name: String,
    pub description: String,
    pub source: PathBuf,
    /// The scene as written (seeds not yet offset).
    pub scene: Scene,
    pub cell: CellConfig,
    pub seed: u64,
    pub trials: usize,
    pub time_limit_s: f64,
    pub respawn: Option<Respawn>,
    pub belt_speeds_mps: Vec<f64>,
    pub calibration: CalibrationSource,
    pub tolerances: Tolerances,
    pub pass: Thresholds,
}

fn bad(path: &Path, text: &str, field: &str, reason: impl Into<String>) -> Error {
    let at = match line_of(text, field) {
        Some(line) => Location::FieldAt {
            line,
            field: field.to_string(),
        },
        None => Location::field(field),
    };
    Error::Format(FormatError::new(path, at, reason))
}

impl Scenario {
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = read_text(path, "read scenario")?;
        Scenario::from_toml(&text, path)
    }

    pub fn from_toml(text: &str, path: &Path) -> Result<Self> {
        let (scene_text, scenario_text) = split::split(text);
        let scene = Scene::from_toml(&scene_text, path).map_err(|e| with_line(e, text))?;
        let raw: RawFile = parse_toml(path, &scenario_text)?;
        let mut cell = cell_for_scene(&scene);
        if raw.cell.is_some() {
            cell = merge_cell(path, &scenario_text, &cell)?;
        }
        let s = raw.scenario;
        let check = |ok: bool, field: &str, reason: String| -> Result<()> {
            if ok {
                Ok(())
            } else {
                Err(bad(path, text, field, reason))
            }
        };
        check(
            s.speed_scale > 0.0 && s.speed_scale <= 1.0,
            "scenario.speed_scale",
            format!(
                "expected a fraction of nominal speed in (0, 1], got {}",
                s.speed_scale
            ),
        )?;
        check(
            s.trials >= 1,
            "scenario.trials",
            "expected at least 1 trial, got 0".into(),
        )?;
        check(
            s.time_limit_s.is_finite() && s.time_limit_s > 0.0,
            "scenario.time_limit_s",
            format!(
                "expected a positive number of seconds, got {}",
                s.time_limit_s
            ),
        )?;
        check(
            cell.camera_retry_s > 0.0 && cell.camera_retry_s <= 60.0,
            "cell.camera_retry_s",
            format!(
                "expected a wait above 0 and at most 60 s, got {}",
                cell.camera_retry_s
            ),
        )?;
        check(
            cell.max_camera_outage_s.is_finite() && cell.max_camera_outage_s >= 0.0,
            "cell.max_camera_outage_s",
            format!("expected a time >= 0 s, got {}", cell.max_camera_outage_s),
        )?;
        for (k, v) in s.belt_speeds_mps.iter().enumerate() {
            check(
                v.is_finite() && v.abs() <= 2.0,
                "scenario.belt_speeds_mps",
                format!("entry {k}: expected a speed within ±2 m/s, got {v}"),
            )?;
        }
        let pass = &s.pass;
        for (field, v) in [
            ("scenario.pass.positioning", pass.positioning),
            ("scenario.pass.grasp", pass.grasp),
            ("scenario.pass.classification", pass.classification),
            ("scenario.pass.min_fault_recovery", pass.min_fault_recovery),
        ] {
            check(
                (0.0..=1.0).contains(&v),
                field,
                format!("expected a fraction in [0, 1], got {v}"),
            )?;
        }
        check(
            pass.max_cycle_s > 0.0,
            "scenario.pass.max_cycle_s",
            format!(
                "expected a positive number of seconds, got {}",
                pass.max_cycle_s
            ),
        )?;
        check(
            s.tolerances.position_m > 0.0,
            "scenario.tolerances.position_m",
            format!(
                "expected a positive distance, got {}",
                s.tolerances.position_m
            ),
        )?;
        let families = twinpick_sim::objects::Catalog::load(&scene.objects_dir)?;
        // Placements are checked now, with their lines, rather than when a trial starts.
        twinpick_sim::placement::expand(&scene, &families).map_err(|e| with_line(e, text))?;
        let known: Vec<String> = families
            .families
            .iter()
            .map(|f| f.name().to_string())
            .collect();
        for w in &s.wanted {
            check(
                known.contains(w),
                "scenario.wanted",
                format!("unknown class `{w}`: expected one of {}", known.join(", ")),
            )?;
        }
        if let Some(r) = &s.respawn {
            for f in &r.families {
                check(
                    known.contains(f),
                    "scenario.respawn.families",
                    format!("unknown family `{f}`: expected one of {}", known.join(", ")),
                )?;
            }
            check(
                r.count >= 1,
                "scenario.respawn.count",
                "expected at least 1 object per trial".into(),
            )?;
            check(
                (0..2).all(|k| r.region_min_m[k] < r.region_max_m[k]),
                "scenario.respawn.region_max_m",
                format!(
                    "expected a region with min < max, got {:?} to {:?}",
                    r.region_min_m, r.region_max_m
                ),
            )?;
        }
        let calibration = s.calibration;
        match calibration.method {
            CalibrationMethodName::File => {
                check(
                    calibration.file.is_some(),
                    "scenario.calibration.file",
                    "method = \"file\" needs file = \"PATH\"".into(),
                )?;
            }
            CalibrationMethodName::Marker => {
                let m = &calibration.marker;
                check(
                    m.points_m.len() >= 4,
                    "scenario.calibration.marker.points_m",
                    format!("expected at least 4 points, got {}", m.points_m.len()),
                )?;
                for (field, value) in [
                    ("raise_step_m", m.raise_step_m),
                    ("shift_step_m", m.shift_step_m),
                ] {
                    check(
                        value.is_finite() && value > 0.0,
                        &format!("scenario.calibration.marker.{field}"),
                        format!("expected a step above 0 metres, got {value}"),
                    )?;
                }
                check(
                    m.max_shift_m.is_finite() && m.max_shift_m >= 0.0,
                    "scenario.calibration.marker.max_shift_m",
                    format!("expected 0 metres or more, got {}", m.max_shift_m),
                )?;
                check(
                    m.max_tcp_z_m.is_finite(),
                    "scenario.calibration.marker.max_tcp_z_m",
                    format!("expected a height in metres, got {}", m.max_tcp_z_m),
                )?;
            }
        }
        for (field, value, least) in [
            ("cell.workspace.margin_m", cell.workspace.margin_m, 0.0),
            (
                "cell.camera_mount.tolerance_m",
                cell.camera_mount.tolerance_m,
                0.0,
            ),
            (
                "cell.workspace.joint_step_rad",
                cell.workspace.joint_step_rad,
                1e-4,
            ),
        ] {
            check(
                value.is_finite() && value >= least,
                field,
                format!("expected a finite value of at least {least}, got {value}"),
            )?;
        }
        let calibration = CalibrationSource {
            file: calibration
                .file
                .map(|f| path.parent().map_or(f.clone(), |dir| dir.join(&f))),
            ..calibration
        };
        cell.wanted = s.wanted;
        cell.motion.speed_scale = s.speed_scale;
        if !s.belt_speeds_mps.is_empty() || scene.conveyor.speed_mps != 0.0 {
            cell.tracking.enabled = true;
        }
        let name = s.name.unwrap_or_else(|| {
            path.file_stem()
                .map_or_else(|| "scenario".into(), |n| n.to_string_lossy().into_owned())
        });
        Ok(Scenario {
            name,
            description: s.description,
            source: path.to_path_buf(),
            scene,
            cell,
            seed: s.seed,
            trials: s.trials,
            time_limit_s: s.time_limit_s,
            respawn: s.respawn,
            belt_speeds_mps: s.belt_speeds_mps,
            calibration,
            tolerances: s.tolerances,
            pass: s.pass,
        })
    }

    /// The first trial's scene with nothing on the belt: calibration is done with it clear,
    /// as on the real cell, and before the production run whose faults the scene injects.
    pub fn clear_belt_scene(&self, seed: u64) -> Scene {
        let mut scene = self.trial_scene(seed, 0);
        scene.objects.clear();
        scene.random.clear();
        scene.faults.clear();
        scene
    }

    /// The scene of trial `trial` (from 0) with `seed` applied: every random placement's, the
    /// feeder's, each fault's and the sensor noise's seed offset by it, the trial's own objects
    /// where re-spawning, its belt speed where the scenario cycles them.
    pub fn trial_scene(&self, seed: u64, trial: usize) -> Scene {
        let mut scene = self.scene.clone();
        let offset = seed.wrapping_mul(1_000_003).wrapping_add(trial as u64);
        for r in &mut scene.random {
            r.seed = r.seed.wrapping_add(offset);
        }
        if let Some(feeder) = &mut scene.feeder {
            feeder.seed = feeder.seed.wrapping_add(offset);
        }
        for fault in &mut scene.faults {
            fault.seed = fault.seed.wrapping_add(offset);
        }
        scene.camera.noise.seed = scene.camera.noise.seed.wrapping_add(offset);
        if let Some(respawn) = &self.respawn {
            let families = if respawn.families.is_empty() {
                Vec::new()
            } else {
                vec![respawn.families[trial % respawn.families.len()].clone()]
            };
            scene.objects.clear();
            scene.random = vec![RandomPlacement {
                families,
                count: respawn.count,
                region_min_m: respawn.region_min_m,
                region_max_m: respawn.region_max_m,
                seed: offset,
                start_s: 0.0,
                interval_s: 0.0,
                gap_m: 0.03,
            }];
        }
        if !self.belt_speeds_mps.is_empty() {
            scene.conveyor.speed_mps = self.belt_speeds_mps[trial % self.belt_speeds_mps.len()];
        }
        scene
    }
}

/// The scenario's `[cell]` table over the cell derived from the scene: only the keys it gives
/// change. (Its keys were checked, with their lines, when the file was parsed.)
fn merge_cell(path: &Path, scenario_text: &str, base: &CellConfig) -> Result<CellConfig> {
    fn merge(into: &mut toml::Value, from: toml::Value) {
        match (into, from) {
            (toml::Value::Table(a), toml::Value::Table(b)) => {
                for (k, v) in b {
                    match a.get_mut(&k) {
                        Some(slot) => merge(slot, v),
                        None => {
                            a.insert(k, v);
                        }
                    }
                }
            }
            (slot, v) => *slot = v,
        }
    }
    let whole: toml::Table = parse_toml(path, scenario_text)?;
    let mut value = toml::Value::try_from(base).map_err(|e| {
        Error::Format(FormatError::new(
            path,
            Location::field("cell"),
            e.to_string(),
        ))
    })?;
    if let Some(given) = whole.get("cell") {
        merge(&mut value, given.clone());
    }
    value.try_into().map_err(|e: toml::de::Error| {
        Error::Format(FormatError::new(
            path,
            Location::field("cell"),
            e.message().to_string(),
        ))
    })
}

/// A scene's message at a field gets the field's line in the scenario file.
fn with_line(e: twinpick_sim::Error, text: &str) -> Error {
    match e {
        twinpick_sim::Error::Format(f) => match &f.at {
            Location::Field(field) => match line_of(text, field) {
                Some(line) => Error::Format(FormatError::new(
                    f.path.clone(),
                    Location::FieldAt {
                        line,
                        field: field.clone(),
                    },
                    f.reason.clone(),
                )),
                None => Error::Format(f),
            },
            _ => Error::Format(f),
        },
        other => Error::Sim(other),
    }
}

/// The cell's layout from the scene: its belt as the region of interest, the belt, rails and
/// bin walls as fixtures, the bin's rim, home. (The real cell writes these in its `[cell]`
/// table from its drawings.)
pub fn cell_for_scene(scene: &Scene) -> CellConfig {
    use crate::cell::config::BaseBox;
    let c = &scene.conveyor;
    let mut cell = CellConfig::default();
    let yaw = c.direction_deg;
    cell.roi = BaseBox {
        centre_m: [c.centre_m[0], c.centre_m[1], c.centre_m[2] + 0.14],
        // Along the belt, then across it between the rails; 0.3 m above it to 2 cm below.
        size_m: [c.length_m, c.width_m - 0.04, 0.32],
        yaw_deg: yaw,
    };
    cell.fixtures = twinpick_sim::fixtures::cell_boxes(scene)
        .iter()
        .map(|b| BaseBox {
            centre_m: [b.centre.x, b.centre.y, b.centre.z],
            size_m: b.size,
            yaw_deg: b.yaw.to_degrees(),
        })
        .collect();
    let bin = &scene.bin;
    cell.bin.over_m = [bin.centre_m[0], bin.centre_m[1], cell.motion.clearance_z_m];
    cell.bin.rim_z_m = bin.centre_m[2] + bin.size_m[2];
    cell.bin.full_input = bin.full_input;
    cell.envelope.min_tcp_height_m = cell.bin.rim_z_m.min(0.0);
    cell.home_joints = scene.robot.home_joints;
    cell.arm_urdf = scene.robot.urdf.clone();
    let camera = &scene.camera;
    cell.camera_mount = crate::cell::config::CameraMount {
        position_m: camera.position_m,
        look_at_m: camera.look_at_m,
        right_m: camera.right_m,
        ..cell.camera_mount
    };
    cell
}
