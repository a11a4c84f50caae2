//! The twin's world: the cell, the robot and the objects in one rapier simulation with one
//! clock. Stepping is deterministic: the same scene gives bit-identical trajectories.
//!
//! This file builds the world and steps it; the rest is split by who uses it:
//! - `drive.rs`: what the backends command (arm paths, the gripper, the belt) and read back as a
//!   controller's encoders would;
//! - `observe.rs`: each step's contacts turned into protective stops, robot contacts and object
//!   states, by rules tested on their own;
//! - `faults.rs`: the scene's injected faults, fired as their times come;
//! - `safety.rs`: people in the cell and the safety scanner that slows or halts the arm;
//! - `bin_fill.rs`: the bin's fill-level sensor, and a bin filled to its rim;
//! - `query.rs`: ground truth for scoring, which the cell never reads;
//! - `shared.rs`: the handle through which the backends and the camera share one world.

mod bin_fill;
mod drive;
mod faults;
mod observe;
mod query;
mod safety;
mod shared;

pub use drive::{ArmPath, GripperCommand};
pub use observe::SETTLE_S;
pub use shared::{SharedWorld, lock, share};

use crate::convert::pose_from_iso;
use crate::convert::vector;
use crate::error::Result;
use crate::fixtures::{self, Fixtures, Role};
use crate::objects::{Catalog, ObjectModel};
use crate::placement::{self, Spawn};
use crate::rig::{Rig, RigParts};
use crate::robot_model::RobotModel;
use crate::scene::Scene;
use crate::truth::{EventKind, WorldEvent};
use drive::ArmCommand;
use nalgebra::Vector3;
use observe::Settling;
use rapier3d::prelude::*;
use std::collections::VecDeque;

/// Fingertip friction: silicone pads (1.5 to 2.5 on dry surfaces), taken over whatever they
/// touch. Two fingers of three meet a box's or a banana's side at 60 degrees, and slide along
/// it below tan 60° = 1.73.
const FINGER_FRICTION: f32 = 1.8;

#[derive(Debug, Clone)]
struct SimObject {
    model: ObjectModel,
    body: RigidBodyHandle,
    collider: ColliderHandle,
    settling: Settling,
}

pub struct World {
    scene: Scene,
    physics: PhysicsWorld,
    fixtures: Fixtures,
    rig: Rig,
    catalog: Catalog,
    objects: Vec<SimObject>,
    pending: VecDeque<Spawn>,
    steps: u64,
    arm: ArmCommand,
    speed_fraction: drive::SpeedFraction,
    gripper: GripperCommand,
    stop: Option<String>,
    events: Vec<WorldEvent>,
    /// Robot-contact pairs touching after the last step, to report starts only.
    robot_contacts: Vec<(ColliderHandle, ColliderHandle)>,
    /// Joint speeds over the last step, from the positions' change (what encoders give; the
    /// solver's velocities carry its position corrections).
    arm_velocity: [f64; 6],
    finger_velocity: Vec<f64>,
    listeners: Vec<Box<dyn StepListener>>,
    physics_wall_s: f64,
    faults: faults::Injector,
    safety: safety::Zone,
    bin_fill: Option<bin_fill::Fill>,
}

/// Told of every step once it is done: a recording of the run, a monitor. It runs while the
/// world is locked, and sees the world as the step left it.
pub trait StepListener: Send {
    fn stepped(&mut self, world: &World);
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("time_s", &self.time_s())
            .field("objects", &self.objects.len())
            .field("pending", &self.pending.len())
            .field("stop", &self.stop)
            .finish_non_exhaustive()
    }
}

impl World {
    pub fn from_file(path: &std::path::Path) -> Result<World> {
        World::new(Scene::from_file(path)?)
    }

    pub fn new(scene: Scene) -> Result<World> {
        let catalog = Catalog::load(&scene.objects_dir)?;
        let spawns = placement::expand(&scene, &catalog)?;
        let mut physics = PhysicsWorld::new();
        let [gx, gy, gz] = scene.world.gravity_mps2;
        physics.gravity = vector(&Vector3::new(gx, gy, gz));
        physics.integration_parameters.dt = scene.world.time_step_s as f32;
        physics.integration_parameters.num_solver_iterations = scene.world.substeps;
        let fixtures = fixtures::build(&scene, &mut physics.bodies, &mut physics.colliders);
        let model = RobotModel::load(
            &scene.robot.urdf,
            Some((&scene.robot.gripper_urdf, &scene.robot.mount_link)),
        )?;
        let rig = Rig::build(
            model,
            &scene.robot.urdf,
            &scene.robot.tcp_link,
            scene.robot.home_joints,
            RigParts {
                bodies: &mut physics.bodies,
                colliders: &mut physics.colliders,
                multibody_joints: &mut physics.multibody_joints,
            },
            |i| Role::Robot(i).tag(),
            FINGER_FRICTION,
        )?;
        let home = scene.robot.home_joints;
        let faults = faults::Injector::new(&scene.faults);
        let mut world = World {
            scene,
            physics,
            fixtures,
            rig,
            catalog,
            objects: Vec::new(),
            pending: spawns.into(),
            steps: 0,
            arm: ArmCommand::Hold(home),
            speed_fraction: drive::SpeedFraction::FULL,
            gripper: GripperCommand::Open,
            stop: None,
            events: Vec::new(),
            robot_contacts: Vec::new(),
            arm_velocity: [0.0; 6],
            finger_velocity: Vec::new(),
            listeners: Vec::new(),
            physics_wall_s: 0.0,
            faults,
            safety: safety::Zone::new(),
            bin_fill: None,
        };
        world.finger_velocity = vec![0.0; world.rig.fingers.len()];
        world.command_gripper(GripperCommand::Open);
        world.spawn_due();
        world.fire_due_faults();
        Ok(world)
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    pub fn catalog(&self) -> &Catalog {
        &self.catalog
    }

    pub fn dt(&self) -> f64 {
        self.scene.world.time_step_s
    }

    /// Sim time, seconds: steps times the step, so it never drifts.
    pub fn time_s(&self) -> f64 {
        self.steps as f64 * self.dt()
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    pub fn events(&self) -> &[WorldEvent] {
        &self.events
    }

    pub fn rig(&self) -> &Rig {
        &self.rig
    }

    /// The rigid bodies, for reading poses (the renderer draws the robot's links from them).
    pub fn bodies(&self) -> &RigidBodySet {
        &self.physics.bodies
    }

    /// Objects still to appear.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }

    fn event(&mut self, object: Option<usize>, kind: EventKind) {
        self.events.push(WorldEvent {
            time_s: self.time_s(),
            object,
            kind,
        });
    }

    fn spawn_due(&mut self) {
        let now = self.time_s() + 1e-9;
        while self.pending.front().is_some_and(|s| s.at_s <= now) {
            let Some(spawn) = self.pending.pop_front() else {
                break;
            };
            self.spawn(spawn);
        }
    }

    fn spawn(&mut self, spawn: Spawn) {
        let id = self.objects.len();
        let pose = spawn.pose(self.fixtures.belt_height());
        let model = spawn.model;
        let body = self.physics.bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(pose_from_iso(&pose))
                .angular_damping(model.rolling_damping as f32)
                .ccd_enabled(true),
        );
        // A body slower than rapier's sleep threshold (5 cm/s) falls asleep, and a sleeping
        // body rides no belt: on a slow belt, sleep only well below its speed.
        let belt_speed = self.fixtures.speed_mps.abs();
        if belt_speed > 0.0
            && let Some(b) = self.physics.bodies.get_mut(body)
        {
            let activation = b.activation_mut();
            activation.normalized_linear_threshold = activation
                .normalized_linear_threshold
                .min((0.2 * belt_speed) as f32);
        }
        let collider = ColliderBuilder::compound(model.parts.clone())
            .mass(model.spec.mass_kg as f32)
            .friction(model.friction as f32)
            .restitution(model.restitution as f32)
            .user_data(Role::Object(id).tag());
        let collider =
            self.physics
                .colliders
                .insert_with_parent(collider, body, &mut self.physics.bodies);
        self.objects.push(SimObject {
            model,
            body,
            collider,
            settling: Settling::new(self.steps),
        });
        self.event(Some(id), EventKind::Spawned);
    }

    /// Advances the world by one step.
    pub fn step(&mut self) {
        let started = std::time::Instant::now();
        self.walk_people();
        let rate = self.speed_fraction.now * self.safety.fraction();
        let (q, qd) = match &self.arm {
            ArmCommand::Hold(q) => (*q, [0.0; 6]),
            // The solver applies one set point over its substeps; the joints pass through it
            // on average (s - 1) / 2s of the way into the step, so the plan is sampled there:
            // earlier the arm lags the plan, later it leads it.
            ArmCommand::Follow {
                path,
                elapsed_steps,
            } => {
                let n = self.scene.world.substeps as f64;
                let into_step = (n - 1.0) / (2.0 * n) * rate;
                let (q, qd) = path.at((*elapsed_steps + into_step) * self.dt());
                (q, qd.map(|v| v * rate))
            }
        };
        for k in 0..6 {
            self.rig
                .servo(&mut self.physics.multibody_joints, k, q[k], qd[k]);
        }
        let hooks = self.fixtures.hooks;
        let arm_before = self.joint_positions();
        let fingers_before = self.finger_positions();
        self.physics.step_with_events(&hooks, &());
        self.steps += 1;
        let dt = self.dt();
        if let ArmCommand::Follow { elapsed_steps, .. } = &mut self.arm {
            *elapsed_steps += rate;
        }
        self.speed_fraction.ramp(dt);
        self.watch_zone();
        let arm_after = self.joint_positions();
        for k in 0..6 {
            self.arm_velocity[k] = (arm_after[k] - arm_before[k]) / dt;
        }
        let fingers_after = self.finger_positions();
        for (v, (after, before)) in self
            .finger_velocity
            .iter_mut()
            .zip(fingers_after.iter().zip(&fingers_before))
        {
            *v = (after - before) / dt;
        }
        self.observe();
        self.spawn_due();
        self.fire_due_faults();
        self.empty_bin_due();
        self.trip_waiting_stop();
        self.slip_waiting_grip();
        self.push_waiting_object();
        self.physics_wall_s += started.elapsed().as_secs_f64();
        if !self.listeners.is_empty() {
            let mut listeners = std::mem::take(&mut self.listeners);
            for listener in &mut listeners {
                listener.stepped(self);
            }
            self.listeners = listeners;
        }
    }

    /// Wall seconds spent stepping so far (listeners left out).
    pub fn physics_wall_s(&self) -> f64 {
        self.physics_wall_s
    }

    /// Adds a listener told of every step from now on.
    pub fn listen(&mut self, listener: Box<dyn StepListener>) {
        self.listeners.push(listener);
    }

    /// Steps until `seconds` more of sim time have passed.
    pub fn run_for(&mut self, seconds: f64) {
        let n = (seconds / self.dt()).round().max(0.0) as u64;
        for _ in 0..n {
            self.step();
        }
    }
}
