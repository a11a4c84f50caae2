//! The UR10 and its gripper in rapier: one multibody rooted at a fixed base, every URDF joint a
//! motorised revolute joint with the URDF's limits and effort. The controller is modelled as
//! a UR's is: gravity compensated (links feel no gravity; payloads do, through contact), each
//! joint servoed to the trajectory's position with its velocity fed forward.

use crate::convert::{iso_from_pose, pose_from_iso, vector, y_to_z};
use crate::error::{Result, bad_field};
use crate::robot_model::RobotModel;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rapier3d::math::Pose;
use rapier3d::prelude::*;
use std::path::Path;
use twinpick_robot::description::Geometry;
use twinpick_robot::description::Joint;

/// Joint servo gains, N m/rad and N m s/rad, shoulder to wrist: stiff enough that a kilogram
/// in the gripper moves the TCP by well under a millimetre (a UR's joints hold position to
/// ±0.1 mm at the tool), damped near critically for the links' inertia.
const ARM_STIFFNESS: [f32; 6] = [1.0e5, 1.0e5, 5.0e4, 5.0e3, 5.0e3, 5.0e3];
const ARM_DAMPING: [f32; 6] = [2.0e3, 2.0e3, 1.0e3, 50.0, 50.0, 50.0];
/// Fingers run a stiff velocity loop saturating at the torque limit, so a stalled finger
/// presses with its full set torque, as a servo does. In absolute units (N m s/rad, N m/rad):
/// a 50 g finger's inertia would scale acceleration-based gains down to nothing.
const FINGER_VELOCITY_GAIN: f32 = 20.0;
const FINGER_HOLD_STIFFNESS: f32 = 20.0;
const FINGER_HOLD_DAMPING: f32 = 0.5;
/// Viscous friction of a finger's hinge, N m s/rad.
const FINGER_JOINT_DAMPING: f32 = 2e-3;

/// One degree of freedom of the multibody.
#[derive(Debug, Clone)]
pub struct Dof {
    /// The body the joint moves.
    pub body: usize,
    pub handle: MultibodyJointHandle,
    /// Name and limits, as the description has them.
    pub joint: Joint,
}

/// A finger as grasp planning sees it: hinged `hinge_radius_m` from the tool axis, its tip
/// `length_m` further on (at the TCP's height when straight), its inner face
/// `half_thickness_m` in from its centre line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FingerGeometry {
    pub hinge_radius_m: f64,
    pub length_m: f64,
    pub half_thickness_m: f64,
}

impl FingerGeometry {
    /// How far above the TCP the fingertip is when the finger's inner face meets a surface
    /// `half_width_m` from the axis: closing swings the tip up on its arc.
    pub fn tip_rise_m(&self, half_width_m: f64) -> f64 {
        let s = ((self.hinge_radius_m - self.half_thickness_m - half_width_m) / self.length_m)
            .clamp(-1.0, 1.0);
        self.length_m * (1.0 - (1.0 - s * s).sqrt())
    }
}

/// What a finger's servo is asked to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FingerDrive {
    /// Hold an angle, with the full effort.
    Position(f64),
    /// Close (positive) or open at this speed with at most this torque, N m.
    Velocity { rad_per_s: f64, max_torque: f64 },
}

#[derive(Debug)]
pub struct Rig {
    pub model: RobotModel,
    pub bodies: Vec<RigidBodyHandle>,
    pub colliders: Vec<Vec<ColliderHandle>>,
    pub dofs: Vec<Dof>,
    /// Indices into `dofs` of the arm's six joints and the fingers.
    pub arm: [usize; 6],
    pub fingers: Vec<usize>,
    /// Body and pose in it of the TCP link.
    pub tcp: (usize, Isometry3<f64>),
    /// Where the robot's base frame (`base`) sits in the world: the identity, the world is the
    /// base frame.
    pub world_from_root: Isometry3<f64>,
}

/// The rapier shape of a collision primitive (the model refuses meshes).
fn shape_of(shape: &Geometry) -> (SharedShape, Pose) {
    match *shape {
        Geometry::Cylinder {
            radius_m: radius,
            length_m: length,
        } => (
            SharedShape::cylinder(length as f32 / 2.0, radius as f32),
            Pose::from_rotation(y_to_z()),
        ),
        Geometry::Capsule {
            radius_m: radius,
            length_m: length,
        } => (
            SharedShape::capsule_z(length as f32 / 2.0, radius as f32),
            Pose::IDENTITY,
        ),
        Geometry::Box { size_m: size } => (
            SharedShape::cuboid(
                size[0] as f32 / 2.0,
                size[1] as f32 / 2.0,
                size[2] as f32 / 2.0,
            ),
            Pose::IDENTITY,
        ),
        Geometry::Sphere { radius_m } => (SharedShape::ball(radius_m as f32), Pose::IDENTITY),
        Geometry::Mesh { .. } => unreachable!("the robot model refuses collision meshes"),
    }
}

/// Rotation taking the joint frame's x axis (rapier's revolute axis) onto `axis`.
fn x_onto(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), axis).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}

#[derive(Debug)]
pub struct RigParts<'a> {
    pub bodies: &'a mut RigidBodySet,
    pub colliders: &'a mut ColliderSet,
    pub multibody_joints: &'a mut MultibodyJointSet,
}

impl Rig {
    /// Builds the robot of `model` into the sets; `user_data(body index)` tags each collider,
    /// `finger_friction` is the fingertip pads' friction coefficient.
    pub fn build(
        model: RobotModel,
        urdf: &Path,
        tcp_link: &str,
        home: [f64; 6],
        parts: RigParts<'_>,
        user_data: impl Fn(usize) -> u128,
        finger_friction: f32,
    ) -> Result<Rig> {
        let RigParts {
            bodies,
            colliders,
            multibody_joints,
        } = parts;
        let robot_err = |reason: String| bad_field(urdf, "robot", reason);
        let (base_body, root_from_base) = model
            .link("base")
            .ok_or_else(|| robot_err("no link named base (the controller's base frame)".into()))?;
        if base_body != 0 {
            return Err(robot_err("link base is not fixed to the root link".into()));
        }
        let world_from_root = root_from_base.inverse();
        let tcp = model
            .link(tcp_link)
            .ok_or_else(|| robot_err(format!("no TCP link {tcp_link}")))?;

        // Bodies, placed at the zero configuration; the multibody re-places them below.
        let mut handles = Vec::with_capacity(model.bodies.len());
        let mut collider_handles = Vec::with_capacity(model.bodies.len());
        let mut world_from_body: Vec<Isometry3<f64>> = Vec::with_capacity(model.bodies.len());
        for (i, spec) in model.bodies.iter().enumerate() {
            let pose = match &spec.joint {
                None => world_from_root,
                Some(j) => world_from_body[j.parent] * j.parent_from_joint,
            };
            world_from_body.push(pose);
            let inertia = &spec.inertia;
            let builder = if spec.joint.is_none() {
                RigidBodyBuilder::fixed()
            } else {
                let eigen = inertia.tensor.symmetric_eigen();
                let mut frame = eigen.eigenvectors;
                if frame.determinant() < 0.0 {
                    frame.column_mut(2).neg_mut();
                }
                let frame = UnitQuaternion::from_matrix(&frame);
                let principal = eigen.eigenvalues.map(|v| v.max(1e-7));
                let mprops = MassProperties::with_principal_inertia_frame(
                    vector(&inertia.com.coords),
                    inertia.mass.max(1e-3) as f32,
                    vector(&principal),
                    pose_from_iso(&Isometry3::from_parts(Default::default(), frame)).rotation,
                );
                RigidBodyBuilder::dynamic()
                    .additional_mass_properties(mprops)
                    .gravity_scale(0.0)
                    .can_sleep(false)
            };
            let handle = bodies.insert(builder.pose(pose_from_iso(&pose)));
            let is_finger = spec
                .joint
                .as_ref()
                .is_some_and(|j| !twinpick_robot::ur::JOINT_NAMES.contains(&j.joint.name.as_str()));
            let mut these = Vec::new();
            for (at, shape) in &spec.colliders {
                let (shape, fix) = shape_of(shape);
                let collider = ColliderBuilder::new(shape)
                    .position(pose_from_iso(at) * fix)
                    .density(0.0)
                    .friction(if is_finger { finger_friction } else { 0.5 })
                    // Silicone pads grip by their own friction whatever they press on.
                    .friction_combine_rule(if is_finger {
                        CoefficientCombineRule::Max
                    } else {
                        CoefficientCombineRule::Average
                    })
                    .user_data(user_data(i));
                these.push(colliders.insert_with_parent(collider, handle, bodies));
            }
            handles.push(handle);
            collider_handles.push(these);
        }

        let mut dofs = Vec::new();
        for (i, spec) in model.bodies.iter().enumerate() {
            let Some(body_joint) = &spec.joint else {
                continue;
            };
            let j = &body_joint.joint;
            let turn = x_onto(&j.axis);
            let frame1 =
                body_joint.parent_from_joint * Isometry3::from_parts(Default::default(), turn);
            let frame2 = Isometry3::from_parts(Default::default(), turn);
            let mut joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                .local_frame1(pose_from_iso(&frame1))
                .local_frame2(pose_from_iso(&frame2))
                .motor_max_force(JointAxis::AngX, j.max_effort as f32)
                .build();
            if j.lower.is_finite() && j.upper.is_finite() {
                joint.set_limits(JointAxis::AngX, [j.lower as f32, j.upper as f32]);
            }
            let handle = multibody_joints
                .insert(handles[body_joint.parent], handles[i], joint, true)
                .ok_or_else(|| robot_err(format!("joint {} closes a loop", j.name)))?;
            dofs.push(Dof {
                body: i,
                handle,
                joint: j.clone(),
            });
        }
        // Neighbouring links' collision cylinders overlap at the joints, as the real covers
        // nearly do; the arm is kept from folding into itself by its plans, not by contacts.
        if let Some((mb, _)) = dofs
            .first()
            .and_then(|d| multibody_joints.get_mut(d.handle))
        {
            mb.set_self_contacts_enabled(false);
        }
        let find = |name: &str| {
            dofs.iter()
                .position(|d| d.joint.name == name)
                .ok_or_else(|| robot_err(format!("no joint {name}")))
        };
        let mut arm = [0; 6];
        for (slot, name) in arm.iter_mut().zip(twinpick_robot::ur::JOINT_NAMES) {
            *slot = find(name)?;
        }
        let fingers: Vec<usize> = (0..dofs.len()).filter(|d| !arm.contains(d)).collect();
        let rig = Rig {
            model,
            bodies: handles,
            colliders: collider_handles,
            dofs,
            arm,
            fingers,
            tcp,
            world_from_root,
        };
        let mut start = vec![0.0; rig.dofs.len()];
        for (k, &d) in rig.arm.iter().enumerate() {
            start[d] = home[k];
        }
        for &f in &rig.fingers {
            start[f] = 0.0f64.clamp(rig.dofs[f].joint.lower, rig.dofs[f].joint.upper);
        }
        rig.set_configuration(bodies, multibody_joints, &start);
        // Rapier damps every angular dof by 0.1 N m s/rad for stability: nothing for the arm,
        // but thirty times what a 50 g finger's servo can push against. Set after the
        // configuration, which fixes the root and with it the dof indices.
        for &f in &rig.fingers {
            if let Some((mb, link)) = multibody_joints.get_mut(rig.dofs[f].handle) {
                let index = mb.link(link).map(|l| l.assembly_id());
                if let Some(v) = index.and_then(|i| mb.damping_mut().get_mut(i)) {
                    *v = FINGER_JOINT_DAMPING;
                }
            }
        }
        for (k, &q) in home.iter().enumerate() {
            rig.servo(multibody_joints, k, q, 0.0);
        }
        for &f in &rig.fingers.clone() {
            rig.drive_finger(multibody_joints, f, FingerDrive::Position(start[f]));
        }
        Ok(rig)
    }

    /// Puts every joint at `q` (one value per dof) at rest, moving the bodies there.
    pub fn set_configuration(
        &self,
        bodies: &mut RigidBodySet,
        multibody_joints: &mut MultibodyJointSet,
        q: &[f64],
    ) {
        for (dof, &target) in self.dofs.iter().zip(q) {
            if let Some((mb, link)) = multibody_joints.get_mut(dof.handle)
                && let Some(link) = mb.link_mut(link)
            {
                let now = link.joint.coords()[3];
                link.joint.apply_displacement(&[target as f32 - now]);
            }
        }
        if let Some((mb, _)) = self
            .dofs
            .first()
            .and_then(|d| multibody_joints.get_mut(d.handle))
        {
            mb.generalized_velocity_mut().fill(0.0);
            mb.forward_kinematics(bodies, true);
            mb.update_rigid_bodies(bodies, true);
        }
    }

    /// The angle of dof `d`, radians.
    pub fn position(&self, multibody_joints: &MultibodyJointSet, d: usize) -> f64 {
        multibody_joints
            .get(self.dofs[d].handle)
            .and_then(|(mb, link)| mb.link(link))
            .map_or(f64::NAN, |l| f64::from(l.joint.coords()[3]))
    }

    pub fn arm_positions(&self, multibody_joints: &MultibodyJointSet) -> [f64; 6] {
        self.arm.map(|d| self.position(multibody_joints, d))
    }

    /// Servo arm joint `k` (0 = shoulder pan) towards `q` moving at `qd` (the trajectory's
    /// velocity, fed forward).
    pub fn servo(&self, multibody_joints: &mut MultibodyJointSet, k: usize, q: f64, qd: f64) {
        if let Some((mb, link)) = multibody_joints.get_mut(self.dofs[self.arm[k]].handle)
            && let Some(link) = mb.link_mut(link)
        {
            let data = &mut link.joint.data;
            data.set_motor_model(JointAxis::AngX, MotorModel::ForceBased);
            data.set_motor(
                JointAxis::AngX,
                q as f32,
                qd as f32,
                ARM_STIFFNESS[k],
                ARM_DAMPING[k],
            );
        }
    }

    pub fn drive_finger(
        &self,
        multibody_joints: &mut MultibodyJointSet,
        d: usize,
        drive: FingerDrive,
    ) {
        let dof = &self.dofs[d];
        if let Some((mb, link)) = multibody_joints.get_mut(dof.handle)
            && let Some(link) = mb.link_mut(link)
        {
            let data = &mut link.joint.data;
            data.set_motor_model(JointAxis::AngX, MotorModel::ForceBased);
            match drive {
                FingerDrive::Position(q) => {
                    data.set_motor(
                        JointAxis::AngX,
                        q as f32,
                        0.0,
                        FINGER_HOLD_STIFFNESS,
                        FINGER_HOLD_DAMPING,
                    );
                    data.set_motor_max_force(JointAxis::AngX, dof.joint.max_effort as f32);
                }
                FingerDrive::Velocity {
                    rad_per_s,
                    max_torque,
                } => {
                    data.set_motor_velocity(
                        JointAxis::AngX,
                        rad_per_s as f32,
                        FINGER_VELOCITY_GAIN,
                    );
                    data.set_motor_max_force(
                        JointAxis::AngX,
                        max_torque.min(dof.joint.max_effort) as f32,
                    );
                }
            }
        }
    }

    /// World pose of a model link.
    pub fn link_pose(
        &self,
        bodies: &RigidBodySet,
        body: usize,
        body_from_link: &Isometry3<f64>,
    ) -> Isometry3<f64> {
        let pose = bodies
            .get(self.bodies[body])
            .map(|b| *b.position())
            .unwrap_or(Pose::IDENTITY);
        iso_from_pose(&pose) * body_from_link
    }

    /// The first finger's geometry in the tool frame, for grasp planning.
    pub fn finger_geometry(&self) -> Option<FingerGeometry> {
        let finger = self.fingers.first().map(|&f| &self.dofs[f])?;
        let joint = self.model.bodies[finger.body].joint.as_ref()?;
        let (tool_body, body_from_tool0) = self.model.link("tool0")?;
        if tool_body != joint.parent {
            return None;
        }
        let hinge = body_from_tool0.inverse() * joint.parent_from_joint.translation.vector;
        let tip = self
            .model
            .links
            .iter()
            .find(|(name, (body, _))| *body == finger.body && name.ends_with("_tip"))
            .map(|(_, (_, pose))| pose.translation.vector.norm())?;
        let half_thickness = self.model.bodies[finger.body]
            .colliders
            .iter()
            .find_map(|(_, shape)| match shape {
                Geometry::Box { size_m } => Some(size_m[0] / 2.0),
                _ => None,
            })
            .unwrap_or(0.0);
        Some(FingerGeometry {
            hinge_radius_m: hinge.xy().norm(),
            length_m: tip,
            half_thickness_m: half_thickness,
        })
    }

    /// TCP pose in the robot's base frame, which is the world's.
    pub fn tcp_pose(&self, bodies: &RigidBodySet) -> Isometry3<f64> {
        self.link_pose(bodies, self.tcp.0, &self.tcp.1)
    }
}
