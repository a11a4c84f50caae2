//! Scripted picks: every object picked top-down from its ground-truth pose with the robot
//! crate's primitives, through the `Arm` and `Gripper` traits, and scored from ground truth.
//! This measures the physics (reach, grasp, hold, release), before perception is involved.

use crate::objects::Shape;
use crate::truth::{EventKind, ObjectState};
use crate::world::{SharedWorld, World, lock};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_3, PI, TAU};
use twinpick_robot::ur::{JointLimits, UrParameters, forward, inverse_on_branch};
use twinpick_robot::{Arm, ArmError, Gripper, GripperError, GripperState, MoveSpeed};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScriptedPickConfig {
    /// Pre-grasp and lift height above the grasp point, metres.
    pub approach_height_m: f64,
    /// Fingertip force when closing, newtons.
    pub grip_force_n: f64,
    /// Joint moves: fraction of nominal speed (0.3 as in the reference cell).
    pub speed_scale: f64,
    /// Straight moves down to and up from the object, m/s.
    pub linear_speed_mps: f64,
    /// Where the TCP crosses over the bin before lowering the object into it, base frame,
    /// metres.
    pub place_m: [f64; 3],
    /// The object's underside is lowered to this height above the bin's rim (or the pile in
    /// it, where higher) before release, metres: dropped from the clearance height, tall
    /// objects topple out.
    pub release_above_rim_m: f64,
    /// Lowest TCP height for moves across the cell, base frame, metres: a held object must
    /// clear everything still standing on the belt.
    pub clearance_z_m: f64,
    /// Speed of the straight moves between the clearance height and the approach height.
    pub fast_linear_speed_mps: f64,
    /// How long an object gets to land in the bin before it is scored, seconds.
    pub settle_s: f64,
    /// Counts as reached when the TCP is this close (horizontally) to the grasp point, metres.
    pub reach_tolerance_m: f64,
    pub move_timeout_s: f64,
    pub gripper_timeout_s: f64,
}

impl ScriptedPickConfig {
    /// A TOML file of these settings; missing keys keep their defaults.
    pub fn from_file(path: &std::path::Path) -> crate::Result<Self> {
        twinpick_files::read_toml(path, "read pick config")
    }
}

impl Default for ScriptedPickConfig {
    fn default() -> Self {
        ScriptedPickConfig {
            approach_height_m: 0.15,
            grip_force_n: 6.0,
            speed_scale: 0.3,
            linear_speed_mps: 0.1,
            place_m: [-0.4, 0.6, 0.5],
            release_above_rim_m: 0.05,
            clearance_z_m: 0.5,
            fast_linear_speed_mps: 0.25,
            settle_s: 1.5,
            reach_tolerance_m: 0.005,
            move_timeout_s: 30.0,
            gripper_timeout_s: 3.0,
        }
    }
}

/// How one pick went, stage by stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PickOutcome {
    pub object: usize,
    pub family: String,
    pub instance: String,
    /// The TCP arrived over the grasp point within the tolerance.
    pub reached: bool,
    /// The gripper stopped on the object (not closed on nothing).
    pub grasped: bool,
    /// Still held after the lift, off the belt.
    pub lifted: bool,
    pub in_bin: bool,
    /// The object left the closed gripper at some point.
    pub slipped: bool,
    /// Horizontal TCP error at the grasp, metres.
    pub tcp_error_m: f64,
    /// Sim time the pick took, seconds.
    pub duration_s: f64,
    /// Why the pick stopped early, if it did.
    pub error: Option<String>,
}

/// Yaw steps at which the three fingers (120° apart) meet the shape the same way; `None` for
/// shapes round about z, which any yaw grasps alike.
fn yaw_step(shape: &Shape) -> Option<f64> {
    match shape {
        Shape::Cylinder { .. }
        | Shape::Bottle { .. }
        | Shape::Bowl { .. }
        | Shape::Sphere { .. } => None,
        // Boxes and lemons are symmetric by a half turn too.
        Shape::Cuboid { .. } | Shape::Ellipsoid { .. } => Some(FRAC_PI_3),
        // A banana is not: finger 0 goes on its convex side, so that the two fingers on the
        // concave side, pushed apart along it, run into its curve instead of off its ends.
        Shape::Mug { .. } | Shape::Banana { .. } => Some(2.0 * FRAC_PI_3),
    }
}

fn wrap(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w <= -PI { w + TAU } else { w }
}

/// Where the three fingers close from, as unit directions in the object's frame, for finger 0
/// at `yaw` from the object's x axis: 120 degrees apart (the tool's flip turns them the other
/// way round, which gives the same three).
fn finger_directions(yaw: f64) -> [[f64; 2]; 3] {
    [0.0, 2.0 * FRAC_PI_3, -2.0 * FRAC_PI_3].map(|k| [(yaw + k).cos(), (yaw + k).sin()])
}

/// The tool pose for the grasp: TCP at `p`, pointing down, finger 0 at `yaw`.
fn tool_down(p: Point3<f64>, yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(p.coords),
        UnitQuaternion::from_euler_angles(PI, 0.0, 0.0)
            * UnitQuaternion::from_euler_angles(0.0, 0.0, -yaw),
    )
}

/// Yaw of the tool's finger-0 direction (its x axis) in the base frame.
fn tool_yaw(pose: &Isometry3<f64>) -> f64 {
    let x = pose.rotation * Vector3::x();
    x.y.atan2(x.x)
}

/// The TCP poses of a top-down pick, from ground truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspPlan {
    /// Over the object at the clearance height.
    pub high: Isometry3<f64>,
    /// The approach height over the grasp.
    pub above: Isometry3<f64>,
    pub grasp: Isometry3<f64>,
}

/// Where to grasp object `id`, from ground truth (for a client the twin serves, too: a test
/// of a third-party pick takes its poses from here).
pub fn grasp_plan(
    world: &World,
    id: usize,
    config: &ScriptedPickConfig,
    current_tool: &Isometry3<f64>,
) -> Option<GraspPlan> {
    let model = world.object_model(id)?;
    let pose = world.object_pose(id)?;
    let top = world.object_top_z(id)?;
    let shape = &model.spec.shape;
    let h = shape.height_m();
    let depth = model.grasp_depth_m();
    let centre = pose * Point3::new(0.0, 0.0, (h - depth).max(0.0));
    // Lower the TCP by as much as the fingertips rise closing onto this width, so they meet
    // the object at the planned height.
    let rise = world
        .rig()
        .finger_geometry()
        .map_or(0.0, |g| g.tip_rise_m(shape.grasp_half_width_m(depth)));
    // Fingertips stay clear of the surface the object stands on.
    let floor = pose.translation.z + 0.006;
    let object_x = pose.rotation * Vector3::x();
    let object_yaw = object_x.y.atan2(object_x.x);
    let now = tool_yaw(current_tool);
    let yaw = match yaw_step(shape) {
        None => now,
        Some(step) => {
            let base = object_yaw + model.grasp_yaw_rad;
            (0..(TAU / step).round() as i32)
                .map(|k| base + step * f64::from(k))
                .min_by(|a, b| wrap(a - now).abs().total_cmp(&wrap(b - now).abs()))
                .unwrap_or(base)
        }
    };
    let [dx, dy] = shape.section_at(h - depth).map_or([0.0, 0.0], |s| {
        s.centre_for_fingers(&finger_directions(yaw - object_yaw))
    });
    let offset = pose.rotation * Vector3::new(dx, dy, 0.0);
    let grasp_point = Point3::new(
        centre.x + offset.x,
        centre.y + offset.y,
        (top - depth - rise).max(floor),
    );
    let grasp = tool_down(grasp_point, yaw);
    let above_point = grasp_point + Vector3::z() * config.approach_height_m;
    let above = tool_down(above_point, yaw);
    let high = tool_down(
        Point3::new(
            above_point.x,
            above_point.y,
            above_point.z.max(config.clearance_z_m),
        ),
        yaw,
    );
    Some(GraspPlan { high, above, grasp })
}

/// Picks object `id` into the bin and scores it. Leaves the arm at `home`, gripper open.
pub fn pick_object(
    world: &SharedWorld,
    arm: &mut dyn Arm,
    gripper: &mut dyn Gripper,
    id: usize,
    home: [f64; 6],
    config: &ScriptedPickConfig,
) -> PickOutcome {
    let (family, instance, started, events_before) = {
        let w = lock(world);
        let model = w.object_model(id);
        // An id with no object gets empty names; its pick fails at once with `NoObject`.
        (
            model.map(|m| m.family.clone()).unwrap_or_default(),
            model.map(|m| m.instance.clone()).unwrap_or_default(),
            w.time_s(),
            w.events().len(),
        )
    };
    let mut outcome = PickOutcome {
        object: id,
        family,
        instance,
        reached: false,
        grasped: false,
        lifted: false,
        in_bin: false,
        slipped: false,
        tcp_error_m: f64::NAN,
        duration_s: 0.0,
        error: None,
    };
    let result = run_pick(world, arm, gripper, id, config, &mut outcome);
    if let Err(failure) = result {
        outcome.error = Some(failure.to_string());
    }
    // Whatever happened, back to a known state for the next pick.
    {
        let mut w = lock(world);
        if w.protective_stop().is_some() {
            w.unlock_protective_stop();
        }
    }
    let _ = gripper.open(config.gripper_timeout_s);
    if let Ok(tcp) = arm.tcp_pose() {
        let up = Isometry3::from_parts(
            Translation3::new(
                tcp.translation.x,
                tcp.translation.y,
                tcp.translation.z.max(config.place_m[2]),
            ),
            tcp.rotation,
        );
        let _ = arm.move_linear(up, speed(config), config.move_timeout_s);
    }
    let _ = arm.move_joints(home, speed(config), config.move_timeout_s);
    let w = lock(world);
    outcome.in_bin = w.object_state(id) == Some(ObjectState::InBin);
    outcome.slipped = w.events()[events_before..]
        .iter()
        .any(|e| e.object == Some(id) && e.kind == EventKind::Slipped);
    outcome.duration_s = w.time_s() - started;
    outcome
}

fn speed(config: &ScriptedPickConfig) -> MoveSpeed {
    MoveSpeed {
        scale: config.speed_scale,
        max_tool_speed_mps: config.linear_speed_mps,
        ..MoveSpeed::default()
    }
}

/// Why a scripted pick stopped.
#[derive(Debug, thiserror::Error)]
pub enum PickFailure {
    #[error("object {0} does not exist")]
    NoObject(usize),
    /// The arm or the gripper failed before the first move.
    #[error(transparent)]
    Arm(#[from] ArmError),
    #[error(transparent)]
    Gripper(#[from] GripperError),
    /// A step of the pick failed: the step as the scripted pick names it, and why.
    #[error("{step}: {cause}")]
    At {
        step: &'static str,
        cause: StepFailure,
    },
    #[error("not lifted")]
    NotLifted,
}

/// Why one step failed: the arm or gripper refused, or no joint solution reaches its pose.
#[derive(Debug, thiserror::Error)]
pub enum StepFailure {
    #[error(transparent)]
    Arm(#[from] ArmError),
    #[error(transparent)]
    Gripper(#[from] GripperError),
    #[error(transparent)]
    Kinematics(#[from] twinpick_robot::Error),
}

fn at<E: Into<StepFailure>>(step: &'static str) -> impl Fn(E) -> PickFailure {
    move |e| PickFailure::At {
        step,
        cause: e.into(),
    }
}

fn run_pick(
    world: &SharedWorld,
    arm: &mut dyn Arm,
    gripper: &mut dyn Gripper,
    id: usize,
    config: &ScriptedPickConfig,
    outcome: &mut PickOutcome,
) -> Result<(), PickFailure> {
    let params = UrParameters::UR10;
    let limits = JointLimits::UR10;
    let speed = speed(config);
    let timeout = config.move_timeout_s;
    gripper.open(config.gripper_timeout_s)?;
    let tcp_now = arm.tcp_pose()?;
    let q_now = arm.joint_positions()?;
    let tool0_from_tcp = forward(&params, &q_now).inverse() * tcp_now;
    let plan = grasp_plan(&lock(world), id, config, &tcp_now).ok_or(PickFailure::NoObject(id))?;
    let q_high = inverse_on_branch(
        &params,
        &limits,
        &(plan.high * tool0_from_tcp.inverse()),
        &q_now,
    )
    .map_err(at("pre-grasp"))?;
    let fast = MoveSpeed {
        max_tool_speed_mps: config.fast_linear_speed_mps,
        ..speed
    };
    arm.move_joints(q_high, speed, timeout)
        .map_err(at("pre-grasp"))?;
    arm.move_linear(plan.above, fast, timeout)
        .map_err(at("approach"))?;
    arm.move_linear(plan.grasp, speed, timeout)
        .map_err(at("descend"))?;
    let tcp = lock(world).tcp_pose();
    let error = (tcp.translation.vector - plan.grasp.translation.vector)
        .xy()
        .norm();
    outcome.tcp_error_m = error;
    outcome.reached = error <= config.reach_tolerance_m;
    let state = gripper
        .close(config.grip_force_n, config.gripper_timeout_s)
        .map_err(at("close"))?;
    outcome.grasped = state == GripperState::Holding;
    let z_before = lock(world).object_pose(id).map_or(0.0, |p| p.translation.z);
    arm.move_linear(plan.above, speed, timeout)
        .map_err(at("lift"))?;
    {
        let mut w = lock(world);
        // The state needs a moment off the belt to count as held.
        w.run_for(crate::world::SETTLE_S * 2.0);
        let z_after = w.object_pose(id).map_or(0.0, |p| p.translation.z);
        outcome.lifted = w.object_state(id) == Some(ObjectState::Held)
            && z_after - z_before > config.approach_height_m / 2.0;
    }
    if !outcome.lifted {
        return Err(PickFailure::NotLifted);
    }
    arm.move_linear(plan.high, fast, timeout)
        .map_err(at("clear"))?;
    let over_bin = tool_down(Point3::from(config.place_m), tool_yaw(&plan.above));
    let q_now = arm.joint_positions()?;
    let q_bin = inverse_on_branch(
        &params,
        &limits,
        &(over_bin * tool0_from_tcp.inverse()),
        &q_now,
    )
    .map_err(at("transfer"))?;
    arm.move_joints(q_bin, speed, timeout)
        .map_err(at("transfer"))?;
    let release = {
        let w = lock(world);
        let bin = &w.scene().bin;
        let rim = bin.centre_m[2] + bin.size_m[2];
        // Above the rim, or above the pile where objects already stand taller.
        let pile = (0..w.object_count())
            .filter(|&i| i != id && w.object_state(i) == Some(ObjectState::InBin))
            .filter_map(|i| w.object_top_z(i))
            .fold(rim, f64::max);
        let below_tcp = w.tcp_pose().translation.z - w.object_bottom_z(id).unwrap_or(rim);
        let z = (pile + config.release_above_rim_m + below_tcp).min(config.place_m[2]);
        tool_down(
            Point3::new(config.place_m[0], config.place_m[1], z),
            tool_yaw(&over_bin),
        )
    };
    arm.move_linear(release, fast, timeout)
        .map_err(at("lower into the bin"))?;
    gripper
        .open(config.gripper_timeout_s)
        .map_err(at("release"))?;
    lock(world).run_for(config.settle_s);
    Ok(())
}

/// Picks every object in the world, one after the other, in id order. Picks plan from where
/// an object is, so a moving belt is stopped first (the reference cell's belt stands still
/// while it picks); objects still to appear are left alone.
pub fn pick_all(world: &SharedWorld, config: &ScriptedPickConfig) -> Vec<PickOutcome> {
    {
        let mut w = lock(world);
        if w.belt_speed() != 0.0 {
            w.set_belt_speed(0.0);
            w.run_for(1.0);
        }
    }
    let mut arm = crate::backend::SimArm::new(world.clone());
    let mut gripper = crate::backend::SimGripper::new(world.clone());
    let home = lock(world).scene().robot.home_joints;
    let count = lock(world).object_count();
    (0..count)
        .map(|id| pick_object(world, &mut arm, &mut gripper, id, home, config))
        .collect()
}
