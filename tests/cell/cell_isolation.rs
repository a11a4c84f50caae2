//! The cell never reads ground truth: its code names nothing of the twin, and it runs on parts
//! that expose only the `Camera`, `Arm` and `Gripper` traits (and a clock).

use nalgebra::Isometry3;
use std::path::Path;
use twinpick::cell::sight::Perceiver;
use twinpick::cell::{Cell, Clock, Cycle, EventLog};
use twinpick::scenario::Scenario;
use twinpick::twin::TwinParts;
use twinpick_perception::{Camera, CameraError, RgbdFrame};
use twinpick_robot::{Arm, ArmError, Gripper, GripperError, GripperState, MoveSpeed, PathMove};
use twinpick_sim::world::{lock, share};
use twinpick_sim::{ObjectState, World};

#[test]
fn the_cell_code_names_nothing_of_the_twin() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/cell");
    let mut files = 0;
    for entry in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{e}")) {
        let path = entry.map(|e| e.path()).unwrap_or_default();
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        for forbidden in ["twinpick_sim", "crate::twin", "crate::run", "GroundTruth"] {
            assert!(
                !text.contains(forbidden),
                "{} uses {forbidden}",
                path.display()
            );
        }
        files += 1;
    }
    assert!(files >= 8);
}

/// Each hides what it wraps behind one trait.
struct OnlyCamera(Box<dyn Camera>);
struct OnlyArm(Box<dyn Arm>);
struct OnlyGripper(Box<dyn Gripper>);
struct OnlyClock(Box<dyn Clock>);

impl Camera for OnlyCamera {
    fn capture(&mut self) -> Result<RgbdFrame, CameraError> {
        self.0.capture()
    }
}

impl Arm for OnlyArm {
    fn move_joints(&mut self, goal: [f64; 6], speed: MoveSpeed, t: f64) -> Result<(), ArmError> {
        self.0.move_joints(goal, speed, t)
    }
    fn move_linear(
        &mut self,
        pose: Isometry3<f64>,
        speed: MoveSpeed,
        t: f64,
    ) -> Result<(), ArmError> {
        self.0.move_linear(pose, speed, t)
    }
    fn move_path(&mut self, moves: &[PathMove], s: MoveSpeed, t: f64) -> Result<(), ArmError> {
        self.0.move_path(moves, s, t)
    }
    fn stop(&mut self) -> Result<(), ArmError> {
        self.0.stop()
    }
    fn unlock_protective_stop(&mut self) -> Result<(), ArmError> {
        self.0.unlock_protective_stop()
    }
    fn joint_positions(&self) -> Result<[f64; 6], ArmError> {
        self.0.joint_positions()
    }
    fn tcp_pose(&self) -> Result<Isometry3<f64>, ArmError> {
        self.0.tcp_pose()
    }
    fn digital_input(&mut self, index: u8) -> Result<bool, ArmError> {
        self.0.digital_input(index)
    }
    fn safety(&mut self) -> Result<twinpick_robot::SafetyReading, ArmError> {
        self.0.safety()
    }
}

impl Gripper for OnlyGripper {
    fn open(&mut self, t: f64) -> Result<GripperState, GripperError> {
        self.0.open(t)
    }
    fn start_open(&mut self) -> Result<(), GripperError> {
        self.0.start_open()
    }
    fn start_close(&mut self, force_n: f64) -> Result<(), GripperError> {
        self.0.start_close(force_n)
    }
    fn close(&mut self, force_n: f64, t: f64) -> Result<GripperState, GripperError> {
        self.0.close(force_n, t)
    }
    fn state(&self) -> Result<GripperState, GripperError> {
        self.0.state()
    }
}

impl Clock for OnlyClock {
    fn now_s(&self) -> f64 {
        self.0.now_s()
    }
    fn wait(&mut self, seconds: f64) {
        self.0.wait(seconds)
    }
}

#[test]
fn the_cell_picks_through_the_traits_alone() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/static_two_bottles.toml");
    let scenario = Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let world =
        share(World::new(scenario.trial_scene(scenario.seed, 0)).unwrap_or_else(|e| panic!("{e}")));
    let parts = TwinParts::new(&world).unwrap_or_else(|e| panic!("{e}"));
    // The camera's pose as the scene gives it stands in for a calibration here: the cell only
    // ever sees the transform it is handed.
    let base_from_camera = lock(&world).scene().camera.base_from_camera();
    let classifier = twinpick_perception::classifier::Classifier::load(
        &twinpick::assets::shipped_model_dir(),
        &Default::default(),
        &burn::tensor::Device::flex(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let perceiver = Perceiver::new(&scenario.cell, classifier, base_from_camera)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut cell = Cell::new(
        OnlyCamera(Box::new(parts.camera)),
        OnlyArm(Box::new(parts.arm)),
        OnlyGripper(Box::new(parts.gripper)),
        OnlyClock(Box::new(parts.clock)),
        &perceiver,
        scenario.cell.clone(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let mut log = EventLog::default();
    let cycles = cell
        .run(120.0, Some(2), Some(2), &mut log)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        cycles.iter().filter(|c| **c == Cycle::Picked).count(),
        2,
        "{cycles:?} {:?}",
        log.0
    );
    let w = lock(&world);
    let in_bin = (0..w.object_count())
        .filter(|&i| w.object_state(i) == Some(ObjectState::InBin))
        .count();
    assert_eq!(in_bin, 2);
}
