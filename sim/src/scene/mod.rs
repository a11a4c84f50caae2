//! The scene file (TOML): the cell's geometry, the robot, and the objects placed on the belt
//! by pose or at random in a region, at once or over time. The format is documented in
//! `assets/scenes/README.md`; later scenario files embed the same tables.

pub mod camera;
pub mod faults;
pub mod feeder;

use crate::error::{Result, bad_field};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use twinpick_files::{parse_toml, read_text};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldConfig {
    /// Physics step, seconds (default 1/240).
    pub time_step_s: f64,
    /// Solver substeps per step (default 4): what keeps finger contacts stiff.
    pub substeps: usize,
    pub gravity_mps2: [f64; 3],
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            time_step_s: 1.0 / 240.0,
            substeps: 4,
            gravity_mps2: [0.0, 0.0, -9.81],
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConveyorConfig {
    /// Centre of the belt's top surface in the robot's base frame, metres.
    pub centre_m: [f64; 3],
    /// Along the running direction, metres.
    pub length_m: f64,
    pub width_m: f64,
    /// Thickness of the belt body under its surface, metres.
    pub thickness_m: f64,
    /// Running direction, degrees from the base frame's x axis about z (default 90: along +y).
    pub direction_deg: f64,
    /// Belt surface speed, m/s; 0 is the reference cell's still belt.
    pub speed_mps: f64,
    pub friction: f64,
    /// Side rails' height above the belt, metres; 0 leaves them out.
    pub rail_height_m: f64,
}

impl Default for ConveyorConfig {
    fn default() -> Self {
        ConveyorConfig {
            centre_m: [0.7, 0.0, 0.0],
            length_m: 2.4,
            width_m: 0.6,
            thickness_m: 0.05,
            direction_deg: 90.0,
            speed_mps: 0.0,
            friction: 0.8,
            rail_height_m: 0.05,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BinConfig {
    /// Centre of the bin's floor, base frame, metres.
    pub centre_m: [f64; 3],
    /// Inside size, metres.
    pub size_m: [f64; 3],
    pub wall_m: f64,
    /// The standard digital input (0 to 7) its fill-level sensor is wired to, if it has one:
    /// a beam across the bin along its rim, high while something sticks out over it.
    pub full_input: Option<u8>,
}

impl Default for BinConfig {
    /// Under the pick planner's default release point, across the robot from the belt.
    fn default() -> Self {
        BinConfig {
            centre_m: [-0.4, 0.6, -0.45],
            size_m: [0.6, 0.6, 0.35],
            wall_m: 0.01,
            full_input: None,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// Relative to the scene file; empty: the shipped UR10 (`assets/ur10/ur10.urdf`).
    pub urdf: PathBuf,
    /// Empty: the shipped three-finger gripper.
    pub gripper_urdf: PathBuf,
    /// The arm link the gripper's root is bolted to.
    pub mount_link: String,
    /// The link whose frame is the TCP.
    pub tcp_link: String,
    pub home_joints: [f64; 6],
    /// Contact force on the arm above which it stops itself, newtons (a UR's default
    /// protective-stop force limit is 150 N).
    pub protective_stop_force_n: f64,
    /// The safety scanner round the base, wired to the controller's safety inputs.
    pub scanner: ScannerConfig,
}

/// A safety laser scanner's two fields round the robot's base, as a cell with speed and
/// separation monitoring wires them to a UR's safety inputs (reduced mode, safeguard stop,
/// automatic reset): anyone nearer than `reduced_within_m` runs the arm at `reduced_speed`
/// of its planned speed, nearer than `stop_within_m` halts it on its path, and it goes on as
/// they step back out. Distances in the floor's plane, from the base's axis to the person's
/// nearest side.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScannerConfig {
    pub reduced_within_m: f64,
    /// The UR10's reach (1.3 m) and a margin for the stopping distance.
    pub stop_within_m: f64,
    pub reduced_speed: f64,
}

impl Default for ScannerConfig {
    fn default() -> Self {
        ScannerConfig {
            reduced_within_m: 2.5,
            stop_within_m: 1.6,
            reduced_speed: 0.3,
        }
    }
}

impl Default for RobotConfig {
    fn default() -> Self {
        RobotConfig {
            urdf: PathBuf::new(),
            gripper_urdf: PathBuf::new(),
            mount_link: "tool0".into(),
            tcp_link: "gripper_tcp".into(),
            home_joints: twinpick_robot::ur::HOME_JOINTS,
            protective_stop_force_n: 150.0,
            scanner: ScannerConfig::default(),
        }
    }
}

/// One object at a given place.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectPlacement {
    pub family: String,
    pub instance: String,
    /// Position on the belt surface, base frame, metres.
    pub xy_m: [f64; 2],
    #[serde(default)]
    pub yaw_deg: f64,
    /// The object's axis tipped this far from the vertical, toward the yaw's heading: 0 stands
    /// it on its base, 90 lays it on its side, between leans it (it then falls or rests
    /// against what it meets).
    #[serde(default)]
    pub tilt_deg: f64,
    /// Turned this far about its own axis before it is tipped (which side of a mug's handle
    /// or a box's faces meets the belt).
    #[serde(default)]
    pub spin_deg: f64,
    /// Height of the object's lowest point above the belt when it appears, metres.
    #[serde(default = "default_drop")]
    pub drop_m: f64,
    /// When it appears, seconds of sim time.
    #[serde(default)]
    pub at_s: f64,
}

fn default_drop() -> f64 {
    0.002
}

/// Objects placed at random in a region of the belt: `count` of them, each of a family from
/// `families` (all families when empty) and a random instance, at random yaw, at `start_s` and
/// then one every `interval_s` (0: all at once, kept apart from each other).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomPlacement {
    #[serde(default)]
    pub families: Vec<String>,
    pub count: usize,
    pub region_min_m: [f64; 2],
    pub region_max_m: [f64; 2],
    pub seed: u64,
    #[serde(default)]
    pub start_s: f64,
    #[serde(default)]
    pub interval_s: f64,
    /// Least gap between objects placed at once, metres.
    #[serde(default = "default_gap")]
    pub gap_m: f64,
}

fn default_gap() -> f64 {
    0.03
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    #[serde(default)]
    world: WorldConfig,
    #[serde(default)]
    conveyor: ConveyorConfig,
    #[serde(default)]
    bin: BinConfig,
    #[serde(default)]
    reject_bin: Option<BinConfig>,
    #[serde(default)]
    feeder: Option<feeder::FeederConfig>,
    #[serde(default)]
    robot: RobotConfig,
    /// Folder of object family files, relative to the scene; empty: `assets/objects/`.
    #[serde(default)]
    objects_dir: PathBuf,
    #[serde(default)]
    floor_z_m: Option<f64>,
    #[serde(default, rename = "object")]
    objects: Vec<ObjectPlacement>,
    #[serde(default, rename = "random")]
    random: Vec<RandomPlacement>,
    #[serde(default)]
    camera: camera::CameraConfig,
    #[serde(default, rename = "fault")]
    faults: Vec<faults::FaultConfig>,
}

/// A validated scene; paths are absolute or relative to the working directory.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub world: WorldConfig,
    pub conveyor: ConveyorConfig,
    pub bin: BinConfig,
    /// A bin under the belt's downstream end, catching what rides off it unpicked.
    pub reject_bin: Option<BinConfig>,
    /// Objects dropped onto the belt's upstream end over time.
    pub feeder: Option<feeder::FeederConfig>,
    pub robot: RobotConfig,
    pub objects_dir: PathBuf,
    /// The floor under everything, base frame z, metres (default 0.75 m below the belt).
    pub floor_z_m: f64,
    pub objects: Vec<ObjectPlacement>,
    pub random: Vec<RandomPlacement>,
    /// The synthetic Xtion's pose, intrinsics, light and noise.
    pub camera: camera::CameraConfig,
    /// Faults injected while the twin runs.
    pub faults: Vec<faults::FaultConfig>,
    /// Where the scene came from, for messages.
    pub source: PathBuf,
}

/// The environment variable that names the assets folder, before any other place.
pub const ASSETS_ENV: &str = "TWINPICK_ASSETS";

/// The shipped assets folder: `$TWINPICK_ASSETS` when set; else `assets/` beside the running
/// executable or in `../share/twinpick/` from it (an installed binary with its assets); else
/// the source tree's, where the binary was built.
pub fn assets_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os(ASSETS_ENV) {
        return PathBuf::from(dir);
    }
    let looks_like_assets = |dir: &Path| dir.join("ur10/ur10.urdf").is_file();
    if let Some(exe_dir) = std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(Path::to_path_buf))
    {
        for dir in [
            exe_dir.join("assets"),
            exe_dir.join("../share/twinpick/assets"),
        ] {
            if looks_like_assets(&dir) {
                return dir;
            }
        }
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets")
}

impl Default for Scene {
    fn default() -> Self {
        Scene::from_raw(RawScene::default(), Path::new("<default scene>"), None)
            .unwrap_or_else(|_| unreachable!("the default scene is valid"))
    }
}

fn finite(path: &Path, field: &str, values: &[f64]) -> Result<()> {
    match values.iter().find(|v| !v.is_finite()) {
        None => Ok(()),
        Some(v) => Err(bad_field(
            path,
            field,
            format!("expected a finite number, got {v}"),
        )),
    }
}

fn positive(path: &Path, field: &str, values: &[f64]) -> Result<()> {
    match values.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
        None => Ok(()),
        Some(v) => Err(bad_field(
            path,
            field,
            format!("expected a positive number, got {v}"),
        )),
    }
}

impl Scene {
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = read_text(path, "read scene")?;
        Scene::from_toml(&text, path)
    }

    /// Parses scene text; relative paths in it are taken from `path`'s folder.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self> {
        let raw: RawScene = parse_toml(path, text)?;
        Scene::from_raw(raw, path, path.parent())
    }

    fn from_raw(raw: RawScene, path: &Path, base: Option<&Path>) -> Result<Self> {
        let w = &raw.world;
        positive(path, "world.time_step_s", &[w.time_step_s])?;
        if w.time_step_s > 0.02 {
            return Err(bad_field(
                path,
                "world.time_step_s",
                format!(
                    "{} s is too coarse for grasps; expected at most 0.02",
                    w.time_step_s
                ),
            ));
        }
        if !(1..=32).contains(&w.substeps) {
            return Err(bad_field(path, "world.substeps", "expected 1 to 32"));
        }
        finite(path, "world.gravity_mps2", &w.gravity_mps2)?;
        let c = &raw.conveyor;
        finite(path, "conveyor.centre_m", &c.centre_m)?;
        positive(path, "conveyor.length_m", &[c.length_m])?;
        positive(path, "conveyor.width_m", &[c.width_m])?;
        positive(path, "conveyor.thickness_m", &[c.thickness_m])?;
        finite(path, "conveyor.direction_deg", &[c.direction_deg])?;
        finite(path, "conveyor.speed_mps", &[c.speed_mps])?;
        if c.speed_mps.abs() > 2.0 {
            return Err(bad_field(
                path,
                "conveyor.speed_mps",
                "expected at most 2 m/s",
            ));
        }
        if !(c.friction.is_finite() && c.friction >= 0.0) {
            return Err(bad_field(
                path,
                "conveyor.friction",
                "expected a coefficient >= 0",
            ));
        }
        if !(c.rail_height_m.is_finite() && c.rail_height_m >= 0.0) {
            return Err(bad_field(
                path,
                "conveyor.rail_height_m",
                "expected a height >= 0",
            ));
        }
        finite(path, "bin.centre_m", &raw.bin.centre_m)?;
        positive(path, "bin.size_m", &raw.bin.size_m)?;
        positive(path, "bin.wall_m", &[raw.bin.wall_m])?;
        if let Some(input) = raw.bin.full_input
            && input > 7
        {
            return Err(bad_field(
                path,
                "bin.full_input",
                format!("expected a standard digital input, 0 to 7, got {input}"),
            ));
        }
        if let Some(reject) = &raw.reject_bin {
            finite(path, "reject_bin.centre_m", &reject.centre_m)?;
            positive(path, "reject_bin.size_m", &reject.size_m)?;
            positive(path, "reject_bin.wall_m", &[reject.wall_m])?;
        }
        if let Some(feeder) = &raw.feeder {
            feeder.validate(path, c.length_m, c.width_m)?;
        }
        let r = &raw.robot;
        finite(path, "robot.home_joints", &r.home_joints)?;
        positive(
            path,
            "robot.protective_stop_force_n",
            &[r.protective_stop_force_n],
        )?;
        let sc = &r.scanner;
        if !(sc.stop_within_m.is_finite()
            && sc.reduced_within_m.is_finite()
            && 0.0 < sc.stop_within_m
            && sc.stop_within_m <= sc.reduced_within_m
            && sc.reduced_within_m <= 10.0)
        {
            return Err(bad_field(
                path,
                "robot.scanner",
                format!(
                    "expected 0 < stop_within_m <= reduced_within_m <= 10 m, got {} and {}",
                    sc.stop_within_m, sc.reduced_within_m
                ),
            ));
        }
        if !(sc.reduced_speed > 0.0 && sc.reduced_speed <= 1.0) {
            return Err(bad_field(
                path,
                "robot.scanner.reduced_speed",
                format!(
                    "expected a fraction above 0 and at most 1, got {}",
                    sc.reduced_speed
                ),
            ));
        }
        let cam = &raw.camera;
        finite(path, "camera.position_m", &cam.position_m)?;
        finite(path, "camera.look_at_m", &cam.look_at_m)?;
        finite(path, "camera.right_m", &cam.right_m)?;
        cam.intrinsics
            .validate()
            .map_err(|e| bad_field(path, "camera.intrinsics", e.to_string()))?;
        if !(cam.near_m > 0.0 && cam.far_m > cam.near_m) {
            return Err(bad_field(
                path,
                "camera.far_m",
                "expected 0 < near_m < far_m",
            ));
        }
        let n = &cam.noise;
        if !(n.min_range_m >= 0.0 && n.max_range_m > n.min_range_m) {
            return Err(bad_field(
                path,
                "camera.noise.max_range_m",
                "expected 0 <= min_range_m < max_range_m",
            ));
        }
        if n.disparity_step_px.is_nan() || n.disparity_step_px <= 0.0 {
            return Err(bad_field(
                path,
                "camera.noise.disparity_step_px",
                "expected a step > 0",
            ));
        }
        let floor_z_m = raw.floor_z_m.unwrap_or(c.centre_m[2] - 0.75);
        finite(path, "floor_z_m", &[floor_z_m])?;
        let lowest = (c.centre_m[2] - c.thickness_m)
            .min(raw.bin.centre_m[2])
            .min(
                raw.reject_bin
                    .as_ref()
                    .map_or(f64::INFINITY, |b| b.centre_m[2]),
            );
        if floor_z_m >= lowest {
            return Err(bad_field(
                path,
                "floor_z_m",
                format!("expected below the belt and the bins ({lowest} m)"),
            ));
        }
        for (i, o) in raw.objects.iter().enumerate() {
            let at = |f: &str| format!("object[{i}].{f}");
            finite(path, &at("xy_m"), &o.xy_m)?;
            finite(path, &at("yaw_deg"), &[o.yaw_deg])?;
            finite(path, &at("spin_deg"), &[o.spin_deg])?;
            if !(0.0..=180.0).contains(&o.tilt_deg) {
                return Err(bad_field(
                    path,
                    at("tilt_deg"),
                    format!("expected an angle in [0, 180] degrees, got {}", o.tilt_deg),
                ));
            }
            if !(o.drop_m.is_finite() && o.drop_m >= 0.0) {
                return Err(bad_field(path, at("drop_m"), "expected a height >= 0"));
            }
            if !(o.at_s.is_finite() && o.at_s >= 0.0) {
                return Err(bad_field(path, at("at_s"), "expected a time >= 0"));
            }
        }
        for (i, rnd) in raw.random.iter().enumerate() {
            let at = |f: &str| format!("random[{i}].{f}");
            finite(path, &at("region_min_m"), &rnd.region_min_m)?;
            finite(path, &at("region_max_m"), &rnd.region_max_m)?;
            if rnd.region_min_m[0] > rnd.region_max_m[0]
                || rnd.region_min_m[1] > rnd.region_max_m[1]
            {
                return Err(bad_field(
                    path,
                    at("region_max_m"),
                    "expected region_min_m <= region_max_m",
                ));
            }
            if !(rnd.start_s.is_finite() && rnd.start_s >= 0.0) {
                return Err(bad_field(path, at("start_s"), "expected a time >= 0"));
            }
            if !(rnd.interval_s.is_finite() && rnd.interval_s >= 0.0) {
                return Err(bad_field(path, at("interval_s"), "expected a time >= 0"));
            }
            if !(rnd.gap_m.is_finite() && rnd.gap_m >= 0.0) {
                return Err(bad_field(path, at("gap_m"), "expected a distance >= 0"));
            }
            if rnd.count > 1000 {
                return Err(bad_field(
                    path,
                    at("count"),
                    "expected at most 1000 objects",
                ));
            }
        }
        for (i, fault) in raw.faults.iter().enumerate() {
            fault.validate(path, i)?;
        }
        let resolve = |p: &Path, default: PathBuf| -> PathBuf {
            if p.as_os_str().is_empty() {
                default
            } else if p.is_absolute() {
                p.to_path_buf()
            } else {
                base.map_or_else(|| p.to_path_buf(), |b| b.join(p))
            }
        };
        let assets = assets_dir();
        let robot = RobotConfig {
            urdf: resolve(&r.urdf, assets.join("ur10/ur10.urdf")),
            gripper_urdf: resolve(&r.gripper_urdf, assets.join("gripper/three_finger.urdf")),
            ..r.clone()
        };
        Ok(Scene {
            objects_dir: resolve(&raw.objects_dir, assets.join("objects")),
            world: raw.world,
            conveyor: raw.conveyor,
            bin: raw.bin,
            reject_bin: raw.reject_bin,
            feeder: raw.feeder,
            robot,
            floor_z_m,
            objects: raw.objects,
            random: raw.random,
            camera: raw.camera,
            faults: raw.faults,
            source: path.to_path_buf(),
        })
    }

    /// The belt's running direction in the base frame (unit, horizontal).
    pub fn belt_direction(&self) -> [f64; 2] {
        let a = self.conveyor.direction_deg.to_radians();
        [a.cos(), a.sin()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_file_is_the_default_cell() {
        let scene = Scene::from_toml("", Path::new("empty.toml")).expect("valid");
        assert_eq!(scene.conveyor, ConveyorConfig::default());
        assert!(scene.robot.urdf.ends_with("ur10/ur10.urdf"));
        assert!((scene.floor_z_m + 0.75).abs() < 1e-12);
    }

    #[test]
    fn a_bad_value_names_its_field() {
        let err = Scene::from_toml("[conveyor]\nwidth_m = -1\n", Path::new("s.toml")).unwrap_err();
        assert!(err.to_string().contains("conveyor.width_m"), "{err}");
        let err = Scene::from_toml("[conveyor]\nwidht_m = 1\n", Path::new("s.toml")).unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains("s.toml") && text.contains("widht_m") && text.contains("line 2"),
            "{text}"
        );
        let err = Scene::from_toml(
            "[[object]]\nfamily = \"ball\"\ninstance = \"ball_1\"\nxy_m = [0.7, nan]\n",
            Path::new("s.toml"),
        )
        .unwrap_err();
        assert!(err.to_string().contains("object[0].xy_m"), "{err}");
    }
}
