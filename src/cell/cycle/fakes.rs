//! Hand-made parts for the cycle's unit tests: an arm that is where it was sent, a gripper,
//! a camera that must not be needed, a clock that ticks only when waited on.

use super::Cell;
use crate::cell::clock::Clock;
use crate::cell::config::CellConfig;
use crate::cell::plan::tool_down;
use crate::cell::sight::{Perceiver, can_at};
use crate::cell::workspace::Obstacle;
use nalgebra::{Isometry3, Point3};
use twinpick_perception::{Camera, CameraError};
use twinpick_robot::ur::{JointLimits, UrParameters, forward, inverse_on_branch};
use twinpick_robot::{
    Arm, ArmError, Gripper, GripperError, GripperState, MoveSpeed, PathMove, PathTarget,
};

/// An arm that is where it was last sent, and tells which moves it was sent.
pub(super) struct Puppet {
    pub(super) q: [f64; 6],
    pub(super) tool0_from_tcp: Isometry3<f64>,
    pub(super) sent: Vec<String>,
}

impl Arm for Puppet {
    fn move_joints(&mut self, goal: [f64; 6], _: MoveSpeed, _: f64) -> Result<(), ArmError> {
        self.sent.push(format!("joints {goal:.2?}"));
        self.q = goal;
        Ok(())
    }
    fn move_linear(&mut self, tcp: Isometry3<f64>, _: MoveSpeed, _: f64) -> Result<(), ArmError> {
        self.sent
            .push(format!("line to z {:.2}", tcp.translation.z));
        let tool0 = tcp * self.tool0_from_tcp.inverse();
        self.q = inverse_on_branch(&UrParameters::UR10, &JointLimits::UR10, &tool0, &self.q)
            .map_err(|e| ArmError::Unreachable(e.to_string()))?;
        Ok(())
    }
    fn move_path(&mut self, moves: &[PathMove], s: MoveSpeed, t: f64) -> Result<(), ArmError> {
        for m in moves {
            match m.target {
                PathTarget::Joints(goal) => self.move_joints(goal, s, t)?,
                PathTarget::Line { tcp, .. } => self.move_linear(tcp, s, t)?,
            }
        }
        Ok(())
    }
    fn stop(&mut self) -> Result<(), ArmError> {
        Ok(())
    }
    fn unlock_protective_stop(&mut self) -> Result<(), ArmError> {
        Ok(())
    }
    fn joint_positions(&self) -> Result<[f64; 6], ArmError> {
        Ok(self.q)
    }
    fn tcp_pose(&self) -> Result<Isometry3<f64>, ArmError> {
        Ok(forward(&UrParameters::UR10, &self.q) * self.tool0_from_tcp)
    }
    fn digital_input(&mut self, _: u8) -> Result<bool, ArmError> {
        Ok(false)
    }
    fn safety(&mut self) -> Result<twinpick_robot::SafetyReading, ArmError> {
        Ok(twinpick_robot::SafetyReading::steady(
            twinpick_robot::SafetyMode::Normal,
        ))
    }
}

pub(super) struct Hand;

impl Gripper for Hand {
    fn open(&mut self, _: f64) -> Result<GripperState, GripperError> {
        Ok(GripperState::Open)
    }
    fn start_open(&mut self) -> Result<(), GripperError> {
        Ok(())
    }
    fn start_close(&mut self, _: f64) -> Result<(), GripperError> {
        Ok(())
    }
    fn close(&mut self, _: f64, _: f64) -> Result<GripperState, GripperError> {
        Ok(GripperState::Closed)
    }
    fn state(&self) -> Result<GripperState, GripperError> {
        Ok(GripperState::Open)
    }
}

/// A camera that must not be needed: the cell is handed what it saw.
pub(super) struct Blind;

impl Camera for Blind {
    fn capture(&mut self) -> Result<twinpick_perception::RgbdFrame, CameraError> {
        Err(CameraError::Device("no frame in this test".into()))
    }
}

#[derive(Default)]
pub(super) struct Ticks(pub(super) f64);

impl Clock for Ticks {
    fn now_s(&self) -> f64 {
        self.0
    }
    fn wait(&mut self, seconds: f64) {
        self.0 += seconds;
    }
}

pub(super) fn perceiver() -> Perceiver {
    let classifier = twinpick_perception::classifier::Classifier::load(
        &crate::assets::shipped_model_dir(),
        &Default::default(),
        &burn::tensor::Device::flex(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let config = CellConfig::default();
    Perceiver::new(&config, classifier, config.camera_mount.base_from_camera())
        .unwrap_or_else(|e| panic!("{e}"))
}

/// A can-wide column whose top is `top_m` high, at `xy`.
pub(super) fn column(xy: [f64; 2], top_m: f64) -> Obstacle {
    let mut s = can_at(xy[0], xy[1]);
    for p in &mut s.points_m {
        p.z = top_m;
    }
    s.height_m = top_m;
    Obstacle::of(&s).expect("a hull")
}

/// A cell whose arm stands tool down over the belt, 0.3 m up.
pub(super) fn cell_over_the_belt(perceiver: &Perceiver) -> Cell<'_, Blind, Puppet, Hand, Ticks> {
    let config = CellConfig::default();
    let tool0_from_tcp = Isometry3::translation(0.0, 0.0, 0.16);
    let over = tool_down(Point3::new(0.7, 0.1, 0.3), 0.0) * tool0_from_tcp.inverse();
    let q = inverse_on_branch(
        &UrParameters::UR10,
        &JointLimits::UR10,
        &over,
        &config.home_joints,
    )
    .expect("reachable");
    let arm = Puppet {
        q,
        tool0_from_tcp,
        sent: Vec::new(),
    };
    Cell::new(Blind, arm, Hand, Ticks::default(), perceiver, config).expect("a cell")
}
