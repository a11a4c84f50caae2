//! The twin's world: the cell, the robot and the objects in one rapier simulation with one
//! clock. Stepping is deterministic: the same scene gives bit-identical trajectories.

use crate::convert::{iso_from_pose, pose_from_iso, vector, vector3};
use crate::error::{Error, Result};
use crate::fixtures::{self, Fixtures, Role};
use crate::objects::{Catalog, ObjectModel};
use crate::placement::{self, Spawn};
use crate::rig::{FingerDrive, Rig, RigParts};
use crate::robot_model::RobotModel;
use crate::scene::Scene;
use crate::truth::{EventKind, GroundTruth, ObjectState, ObjectTruth, PoseRecord, WorldEvent};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rapier3d::prelude::*;
use std::collections::VecDeque;
use twinpick_robot::motion::JointTrajectory;

/// A state must hold this long before it counts (a bounce is not a landing).
pub const SETTLE_S: f64 = 0.05;

/// Fingertip friction: silicone pads (1.5 to 2.5 on dry surfaces), taken over whatever they
/// touch. Two fingers of three meet a box's or a banana's side at 60 degrees, and slide along
/// it below tan 60° = 1.73.
const FINGER_FRICTION: f32 = 1.8;

/// What the arm's servos follow.
#[derive(Debug, Clone)]
pub enum ArmPath {
    Joint(Box<JointTrajectory>),
    /// `(t, q)` waypoints from the path's start, interpolated linearly.
    Samples(Vec<(f64, [f64; 6])>),
}

impl ArmPath {
    pub fn duration_s(&self) -> f64 {
        match self {
            ArmPath::Joint(t) => t.duration_secs,
            ArmPath::Samples(s) => s.last().map_or(0.0, |(t, _)| *t),
        }
    }

    /// Position and velocity at `t` seconds from the start (held at the ends).
    pub fn at(&self, t: f64) -> ([f64; 6], [f64; 6]) {
        match self {
            ArmPath::Joint(traj) => {
                let t = t.clamp(0.0, traj.duration_secs);
                (traj.position(t), traj.velocity(t))
            }
            ArmPath::Samples(s) => {
                let Some(first) = s.first() else {
                    return ([0.0; 6], [0.0; 6]);
                };
                let k = s.partition_point(|(ts, _)| *ts <= t);
                if k == 0 {
                    return (first.1, [0.0; 6]);
                }
                if k >= s.len() {
                    return (s[s.len() - 1].1, [0.0; 6]);
                }
                let ((t0, q0), (t1, q1)) = (s[k - 1], s[k]);
                let dt = (t1 - t0).max(1e-12);
                let a = (t - t0) / dt;
                let mut q = [0.0; 6];
                let mut qd = [0.0; 6];
                for j in 0..6 {
                    q[j] = q0[j] + (q1[j] - q0[j]) * a;
                    qd[j] = (q1[j] - q0[j]) / dt;
                }
                (q, qd)
            }
        }
    }

    pub fn end(&self) -> [f64; 6] {
        self.at(self.duration_s()).0
    }
}

#[derive(Debug, Clone)]
enum ArmCommand {
    Hold([f64; 6]),
    Follow { path: ArmPath, start_step: u64 },
}

/// The gripper's command, as its controller holds it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GripperCommand {
    Open,
    /// Close with at most this torque per finger, N m.
    Close {
        torque_nm: f64,
    },
}

#[derive(Debug, Clone)]
struct SimObject {
    model: ObjectModel,
    body: RigidBodyHandle,
    collider: ColliderHandle,
    state: ObjectState,
    candidate: ObjectState,
    candidate_since: u64,
}

/// What touched an object during the last step.
#[derive(Debug, Clone, Copy, Default)]
struct Touches {
    fingers: u8,
    belt: bool,
    rail: bool,
    bin: bool,
    floor: bool,
    object: bool,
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
    gripper: GripperCommand,
    stop: Option<String>,
    events: Vec<WorldEvent>,
    /// Robot-contact pairs touching after the last step, to report starts only.
    robot_contacts: Vec<(ColliderHandle, ColliderHandle)>,
    /// Joint speeds over the last step, from the positions' change (what encoders give; the
    /// solver's velocities carry its position corrections).
    arm_velocity: [f64; 6],
    finger_velocity: Vec<f64>,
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
            gripper: GripperCommand::Open,
            stop: None,
            events: Vec::new(),
            robot_contacts: Vec::new(),
            arm_velocity: [0.0; 6],
            finger_velocity: Vec::new(),
        };
        world.finger_velocity = vec![0.0; world.rig.fingers.len()];
        world.command_gripper(GripperCommand::Open);
        world.spawn_due();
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
        let z = self.fixtures.belt_height() + spawn.drop_m;
        let pose = Isometry3::from_parts(
            Translation3::new(spawn.xy_m[0], spawn.xy_m[1], z),
            UnitQuaternion::from_euler_angles(0.0, 0.0, spawn.yaw_rad),
        );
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
            state: ObjectState::Moving,
            candidate: ObjectState::Moving,
            candidate_since: self.steps,
        });
        self.event(Some(id), EventKind::Spawned);
    }

    /// Advances the world by one step.
    pub fn step(&mut self) {
        let (q, qd) = match &self.arm {
            ArmCommand::Hold(q) => (*q, [0.0; 6]),
            // The solver applies one set point over its substeps; the joints pass through it
            // on average (s - 1) / 2s of the way into the step, so the plan is sampled there:
            // earlier the arm lags the plan, later it leads it.
            ArmCommand::Follow { path, start_step } => {
                let n = self.scene.world.substeps as f64;
                let into_step = (n - 1.0) / (2.0 * n);
                let t = ((self.steps - start_step) as f64 + into_step) * self.dt();
                path.at(t)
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
    }

    /// Steps until `seconds` more of sim time have passed.
    pub fn run_for(&mut self, seconds: f64) {
        let n = (seconds / self.dt()).round().max(0.0) as u64;
        for _ in 0..n {
            self.step();
        }
    }

    fn role(&self, h: ColliderHandle) -> Option<Role> {
        self.physics
            .colliders
            .get(h)
            .and_then(|c| Role::from_tag(c.user_data))
    }

    fn describe(&self, role: Role) -> String {
        match role {
            Role::Belt => "belt".into(),
            Role::Rail => "belt rail".into(),
            Role::Bin => "bin".into(),
            Role::Floor => "floor".into(),
            Role::Robot(i) => self.rig.model.bodies[i].link.clone(),
            Role::Object(i) => format!("object {i} ({})", self.objects[i].model.instance),
        }
    }

    fn is_finger(&self, body: usize) -> Option<usize> {
        self.rig
            .fingers
            .iter()
            .position(|&d| self.rig.dofs[d].body == body)
    }

    /// Reads the step's contacts: protective stops, robot contacts, and each object's state.
    fn observe(&mut self) {
        let dt = self.dt();
        let mut touches = vec![Touches::default(); self.objects.len()];
        let mut stop: Option<(Role, Role, f64)> = None;
        let mut robot_contacts = Vec::new();
        for pair in self.physics.narrow_phase.contact_pairs() {
            if !pair.has_any_active_contact() {
                continue;
            }
            let (Some(a), Some(b)) = (self.role(pair.collider1), self.role(pair.collider2)) else {
                continue;
            };
            for (me, other) in [(a, b), (b, a)] {
                match (me, other) {
                    (Role::Object(i), Role::Robot(body)) => {
                        if let Some(f) = self.is_finger(body) {
                            touches[i].fingers |= 1 << f;
                        }
                    }
                    (Role::Object(i), Role::Belt) => touches[i].belt = true,
                    (Role::Object(i), Role::Rail) => touches[i].rail = true,
                    (Role::Object(i), Role::Bin) => touches[i].bin = true,
                    (Role::Object(i), Role::Floor) => touches[i].floor = true,
                    (Role::Object(i), Role::Object(_)) => touches[i].object = true,
                    (Role::Robot(body), other) => {
                        let finger = self.is_finger(body).is_some();
                        // Fingers are meant to press on objects; anything else pressing on
                        // the robot this hard is a collision.
                        let counts = other.is_fixture() || !finger;
                        if counts {
                            let force = f64::from(pair.total_impulse_magnitude()) / dt;
                            if force > self.scene.robot.protective_stop_force_n
                                && stop.is_none_or(|(_, _, f)| force > f)
                            {
                                stop = Some((me, other, force));
                            }
                        }
                        if !(finger && matches!(other, Role::Object(_))) {
                            robot_contacts.push((pair.collider1, pair.collider2));
                        }
                    }
                    _ => {}
                }
            }
        }
        for &(c1, c2) in &robot_contacts {
            if !self.robot_contacts.contains(&(c1, c2)) {
                let (Some(a), Some(b)) = (self.role(c1), self.role(c2)) else {
                    continue;
                };
                let (link, other) = if matches!(a, Role::Robot(_)) {
                    (a, b)
                } else {
                    (b, a)
                };
                let kind = EventKind::RobotContact {
                    link: self.describe(link),
                    other: self.describe(other),
                };
                let object = match other {
                    Role::Object(i) => Some(i),
                    _ => None,
                };
                self.event(object, kind);
            }
        }
        robot_contacts.dedup();
        self.robot_contacts = robot_contacts;
        if let Some((link, other, force)) = stop
            && self.stop.is_none()
        {
            let (link, other) = (self.describe(link), self.describe(other));
            self.stop = Some(format!("{link} hit the {other} with {force:.0} N"));
            let q = self.rig.arm_positions(&self.physics.multibody_joints);
            self.arm = ArmCommand::Hold(q);
            self.event(
                None,
                EventKind::ProtectiveStop {
                    link,
                    other,
                    force_n: force,
                },
            );
        }
        let settle_steps = (SETTLE_S / dt).ceil() as u64;
        for (i, touch) in touches.iter().enumerate() {
            let observed = self.classify(i, touch);
            let obj = &mut self.objects[i];
            if observed != obj.candidate {
                obj.candidate = observed;
                obj.candidate_since = self.steps;
            }
            let steady = self.steps - obj.candidate_since >= settle_steps;
            let changed = steady && obj.candidate != obj.state;
            if changed {
                let from = obj.state;
                let to = obj.candidate;
                obj.state = to;
                let closed = matches!(self.gripper, GripperCommand::Close { .. });
                self.event(Some(i), EventKind::StateChanged { from, to });
                // Set down onto something while still gripped is not a slip; falling is.
                if from == ObjectState::Held && to == ObjectState::Moving && closed {
                    self.event(Some(i), EventKind::Slipped);
                }
            }
        }
    }

    fn classify(&self, i: usize, t: &Touches) -> ObjectState {
        let obj = &self.objects[i];
        let Some(body) = self.physics.bodies.get(obj.body) else {
            return ObjectState::Moving;
        };
        let centre = vector3(body.center_of_mass());
        let supported = t.belt || t.rail || t.bin || t.floor;
        if t.fingers.count_ones() >= 2 && !supported {
            ObjectState::Held
        } else if self.fixtures.in_bin(&centre) && (t.bin || t.object || body.is_sleeping()) {
            ObjectState::InBin
        } else if t.floor {
            ObjectState::OnFloor
        } else if t.belt || t.rail {
            ObjectState::OnBelt
        } else if t.object || body.is_sleeping() || t.bin {
            ObjectState::Elsewhere
        } else {
            ObjectState::Moving
        }
    }

    /// The belt's surface speed now, m/s.
    pub fn belt_speed(&self) -> f64 {
        self.fixtures.speed_mps
    }

    /// Runs the belt at `speed_mps` from the next step (0 stops it), as the cell's conveyor
    /// drive would; whatever lies on it is woken to ride along.
    pub fn set_belt_speed(&mut self, speed_mps: f64) {
        self.fixtures.set_speed(speed_mps);
        if speed_mps != 0.0 {
            let threshold = (0.2 * speed_mps.abs()) as f32;
            for obj in &self.objects {
                if let Some(b) = self.physics.bodies.get_mut(obj.body) {
                    let activation = b.activation_mut();
                    activation.normalized_linear_threshold =
                        activation.normalized_linear_threshold.min(threshold);
                    b.wake_up(true);
                }
            }
        }
    }

    // --- The arm and the gripper, as the backends drive them ---

    /// Starts following `path` from now; its start must be where the arm is.
    pub fn follow(&mut self, path: ArmPath) {
        self.arm = ArmCommand::Follow {
            path,
            start_step: self.steps,
        };
    }

    /// Holds the arm where it is now.
    pub fn hold(&mut self) {
        let q = self.joint_positions();
        self.arm = ArmCommand::Hold(q);
    }

    /// Seconds left of the current path (0 when holding).
    pub fn path_remaining_s(&self) -> f64 {
        match &self.arm {
            ArmCommand::Hold(_) => 0.0,
            ArmCommand::Follow { path, start_step } => {
                (path.duration_s() - (self.steps - start_step) as f64 * self.dt()).max(0.0)
            }
        }
    }

    /// Where the servos are heading: the path's end, or the held pose.
    pub fn arm_goal(&self) -> [f64; 6] {
        match &self.arm {
            ArmCommand::Hold(q) => *q,
            ArmCommand::Follow { path, .. } => path.end(),
        }
    }

    pub fn joint_positions(&self) -> [f64; 6] {
        self.rig.arm_positions(&self.physics.multibody_joints)
    }

    pub fn joint_velocities(&self) -> [f64; 6] {
        self.arm_velocity
    }

    pub fn tcp_pose(&self) -> Isometry3<f64> {
        self.rig.tcp_pose(&self.physics.bodies)
    }

    pub fn protective_stop(&self) -> Option<&str> {
        self.stop.as_deref()
    }

    /// Clears a protective stop, as the pendant's or dashboard's "unlock" does.
    pub fn unlock_protective_stop(&mut self) {
        self.stop = None;
        self.hold();
    }

    pub fn command_gripper(&mut self, command: GripperCommand) {
        self.gripper = command;
        for &f in &self.rig.fingers.clone() {
            let dof = &self.rig.dofs[f];
            let drive = match command {
                // At the servo's speed, not by a position step: snapping open flings a light
                // object instead of letting it drop.
                GripperCommand::Open => FingerDrive::Velocity {
                    rad_per_s: -dof.max_velocity.min(1.5),
                    max_torque: dof.max_effort,
                },
                GripperCommand::Close { torque_nm } => FingerDrive::Velocity {
                    rad_per_s: dof.max_velocity.min(1.5),
                    max_torque: torque_nm,
                },
            };
            self.rig
                .drive_finger(&mut self.physics.multibody_joints, f, drive);
        }
    }

    pub fn gripper_command(&self) -> GripperCommand {
        self.gripper
    }

    pub fn finger_positions(&self) -> Vec<f64> {
        self.rig
            .fingers
            .iter()
            .map(|&f| self.rig.position(&self.physics.multibody_joints, f))
            .collect()
    }

    pub fn finger_velocities(&self) -> Vec<f64> {
        self.finger_velocity.clone()
    }

    /// The fingers' limits `(open, closed)`, radians.
    pub fn finger_limits(&self) -> Vec<(f64, f64)> {
        self.rig
            .fingers
            .iter()
            .map(|&f| (self.rig.dofs[f].lower, self.rig.dofs[f].upper))
            .collect()
    }

    // --- Ground truth ---

    pub fn object_count(&self) -> usize {
        self.objects.len()
    }

    pub fn object_model(&self, id: usize) -> Option<&ObjectModel> {
        self.objects.get(id).map(|o| &o.model)
    }

    pub fn object_pose(&self, id: usize) -> Option<Isometry3<f64>> {
        let obj = self.objects.get(id)?;
        self.physics
            .bodies
            .get(obj.body)
            .map(|b| iso_from_pose(b.position()))
    }

    pub fn object_state(&self, id: usize) -> Option<ObjectState> {
        self.objects.get(id).map(|o| o.state)
    }

    /// Lowest and highest point of the object's collider, base-frame z, metres, part by part:
    /// a compound's own box is the union of its parts' boxes taken before rotation, and loose.
    pub fn object_z_range(&self, id: usize) -> Option<(f64, f64)> {
        let obj = self.objects.get(id)?;
        let collider = self.physics.colliders.get(obj.collider)?;
        let pose = collider.position();
        let (lo, hi) = match collider.shape().as_compound() {
            Some(compound) => compound.shapes().iter().fold(
                (f32::INFINITY, f32::NEG_INFINITY),
                |(lo, hi), (part_pose, part)| {
                    let aabb = part.compute_aabb(&(*pose * *part_pose));
                    (lo.min(aabb.mins.z), hi.max(aabb.maxs.z))
                },
            ),
            None => {
                let aabb = collider.compute_aabb();
                (aabb.mins.z, aabb.maxs.z)
            }
        };
        Some((f64::from(lo), f64::from(hi)))
    }

    /// Lowest point of the object's collider, base-frame z, metres.
    pub fn object_bottom_z(&self, id: usize) -> Option<f64> {
        self.object_z_range(id).map(|(lo, _)| lo)
    }

    /// Highest point of the object's collider, base-frame z, metres.
    pub fn object_top_z(&self, id: usize) -> Option<f64> {
        self.object_z_range(id).map(|(_, hi)| hi)
    }

    fn object_truth(&self, id: usize) -> Option<ObjectTruth> {
        let obj = self.objects.get(id)?;
        let body = self.physics.bodies.get(obj.body)?;
        let v = body.linvel();
        let w = body.angvel();
        Some(ObjectTruth {
            id,
            family: obj.model.family.clone(),
            instance: obj.model.instance.clone(),
            pose: PoseRecord::from(&iso_from_pose(body.position())),
            linvel_mps: [v.x, v.y, v.z].map(f64::from),
            angvel_radps: [w.x, w.y, w.z].map(f64::from),
            top_z_m: self.object_top_z(id)?,
            state: obj.state,
        })
    }

    /// What object `id` touches now, and the contact force of each pair, newtons.
    pub fn contacts_of(&self, id: usize) -> Vec<(String, f64)> {
        let Some(obj) = self.objects.get(id) else {
            return Vec::new();
        };
        self.physics
            .narrow_phase
            .contact_pairs_with(obj.collider)
            .filter(|pair| pair.has_any_active_contact())
            .filter_map(|pair| {
                let other = if pair.collider1 == obj.collider {
                    pair.collider2
                } else {
                    pair.collider1
                };
                let role = self.role(other)?;
                let force = f64::from(pair.total_impulse_magnitude()) / self.dt();
                Some((self.describe(role), force))
            })
            .collect()
    }

    pub fn truth(&self) -> GroundTruth {
        GroundTruth {
            time_s: self.time_s(),
            objects: (0..self.objects.len())
                .filter_map(|i| self.object_truth(i))
                .collect(),
            tcp: PoseRecord::from(&self.tcp_pose()),
            joints_rad: self.joint_positions(),
            fingers_rad: self.finger_positions(),
            protective_stop: self.stop.clone(),
        }
    }

    /// Every body's pose and velocity as raw bits, for determinism checks.
    pub fn state_bits(&self) -> Vec<u32> {
        let mut bits = Vec::new();
        for (_, body) in self.physics.bodies.iter() {
            let p = body.position();
            let (t, r) = (p.translation, p.rotation);
            let (v, w) = (body.linvel(), body.angvel());
            bits.extend(
                [
                    t.x, t.y, t.z, r.x, r.y, r.z, r.w, v.x, v.y, v.z, w.x, w.y, w.z,
                ]
                .map(f32::to_bits),
            );
        }
        bits
    }

    /// A physics-side consistency check: everything finite.
    pub fn check_finite(&self) -> Result<()> {
        for (_, body) in self.physics.bodies.iter() {
            let p = body.position();
            if !(p.translation.is_finite() && p.rotation.is_finite()) {
                return Err(Error::Physics(format!(
                    "a body left the finite world at t = {:.3} s",
                    self.time_s()
                )));
            }
        }
        Ok(())
    }
}
