//! A serial kinematic chain read from a URDF (through urdf-rs): forward kinematics of every
//! link and the geometric Jacobian, for any serial robot description, not only UR arms.
//!
//! The chain runs between two links of the tree. When the base link is not an ancestor of the
//! tip (the UR description's `base` hangs off `base_link` beside the arm), the path climbs
//! from the base to the common ancestor through fixed joints, then descends to the tip.

use crate::description::{Joint, JointKind, RobotDescription};
use crate::error::{Error, FormatError, Location, Result};
use nalgebra::{DMatrix, DVector, Isometry3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Debug, Clone, PartialEq)]
pub struct SerialChain {
    pub base: String,
    pub tip: String,
    /// Fixed transform from the base link to the start of `joints` (the climb, if any).
    base_offset: Isometry3<f64>,
    /// From the arm's root to the tip, fixed ones included.
    pub joints: Vec<Joint>,
}

impl SerialChain {
    pub fn from_urdf_file(path: &Path, base: &str, tip: &str) -> Result<Self> {
        Self::from_description(&RobotDescription::from_file(path)?, base, tip)
    }

    pub fn from_description(robot: &RobotDescription, base: &str, tip: &str) -> Result<Self> {
        let bad = |reason: String| -> Error {
            FormatError::new(
                &robot.source,
                Location::field(format!("chain {base} -> {tip}")),
                reason,
            )
            .into()
        };
        for name in [base, tip] {
            if robot.link(name).is_none() {
                return Err(bad(format!("no link named `{name}`")));
            }
        }
        // The description has no loops, so these walks end at a root.
        let ancestors = |from: &str| -> Vec<String> {
            let mut path = vec![from.to_string()];
            let mut at = from;
            while let Some(j) = robot.joint_to(at) {
                at = j.parent.as_str();
                path.push(at.to_string());
            }
            path
        };
        let up = ancestors(base);
        let down = ancestors(tip);
        let Some(common) = up.iter().find(|l| down.contains(l)).cloned() else {
            return Err(bad(format!("`{base}` and `{tip}` are not in one tree")));
        };
        let joint_to = |link: &str| {
            robot
                .joint_to(link)
                .unwrap_or_else(|| unreachable!("every link below the common ancestor has a joint"))
        };
        // Climb from the base to the common ancestor: only fixed joints can be inverted.
        let mut base_offset = Isometry3::identity();
        for link in up.iter().take_while(|l| **l != common) {
            let j = joint_to(link);
            if !j.kind.is_fixed() {
                return Err(bad(format!(
                    "joint `{}` between `{base}` and the arm's root is not fixed; choose a base on the arm's path",
                    j.name
                )));
            }
            base_offset *= j.origin.inverse();
        }
        // Then descend to the tip, root first.
        let mut joints = Vec::new();
        for link in down
            .iter()
            .take_while(|l| **l != common)
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
        {
            let j = joint_to(link);
            if matches!(j.kind, JointKind::Floating | JointKind::Planar) {
                return Err(bad(format!(
                    "joint `{}` is {:?}: a serial chain takes revolute, continuous, prismatic and fixed joints",
                    j.name, j.kind
                )));
            }
            joints.push(j.clone());
        }
        Ok(SerialChain {
            base: base.to_string(),
            tip: tip.to_string(),
            base_offset,
            joints,
        })
    }

    /// The moving joints, in chain order.
    pub fn movable(&self) -> impl Iterator<Item = &Joint> {
        self.joints.iter().filter(|j| !j.kind.is_fixed())
    }

    pub fn dof(&self) -> usize {
        self.movable().count()
    }

    fn check(&self, q: &[f64]) -> Result<()> {
        if q.len() != self.dof() {
            return Err(Error::LimitViolation(format!(
                "the chain `{}` -> `{}` has {} moving joints, got {} values",
                self.base,
                self.tip,
                self.dof(),
                q.len()
            )));
        }
        Ok(())
    }

    /// Pose of every link on the chain in the base frame, in chain order: `(link, base_from_link)`.
    pub fn forward_all(&self, q: &[f64]) -> Result<Vec<(String, Isometry3<f64>)>> {
        self.check(q)?;
        let mut t = self.base_offset;
        let mut values = q.iter();
        let mut out = Vec::with_capacity(self.joints.len());
        for j in &self.joints {
            t *= j.origin;
            match j.kind {
                JointKind::Revolute | JointKind::Continuous => {
                    let v = *values.next().unwrap_or(&0.0);
                    t *= UnitQuaternion::from_axis_angle(&j.axis, v);
                }
                JointKind::Prismatic => {
                    let v = *values.next().unwrap_or(&0.0);
                    t *= Translation3::from(j.axis.into_inner() * v);
                }
                JointKind::Fixed | JointKind::Floating | JointKind::Planar => {}
            }
            out.push((j.child.clone(), t));
        }
        Ok(out)
    }

    /// `base_from_tip`.
    pub fn forward(&self, q: &[f64]) -> Result<Isometry3<f64>> {
        Ok(self
            .forward_all(q)?
            .last()
            .map_or(self.base_offset, |(_, t)| *t))
    }

    /// Geometric Jacobian of the tip in the base frame: rows 0–2 linear velocity, 3–5 angular,
    /// one column per moving joint.
    pub fn jacobian(&self, q: &[f64]) -> Result<DMatrix<f64>> {
        let frames = self.forward_all(q)?;
        let tip = frames
            .last()
            .map_or(self.base_offset, |(_, t)| *t)
            .translation
            .vector;
        let mut jac = DMatrix::zeros(6, self.dof());
        let mut col = 0;
        for (j, (_, frame)) in self.joints.iter().zip(&frames) {
            // The joint's axis and position after it has moved: the child frame's.
            let axis = frame.rotation * j.axis.into_inner();
            let at = frame.translation.vector;
            match j.kind {
                JointKind::Revolute | JointKind::Continuous => {
                    let lin = axis.cross(&(tip - at));
                    for k in 0..3 {
                        jac[(k, col)] = lin[k];
                        jac[(k + 3, col)] = axis[k];
                    }
                    col += 1;
                }
                JointKind::Prismatic => {
                    for k in 0..3 {
                        jac[(k, col)] = axis[k];
                    }
                    col += 1;
                }
                JointKind::Fixed | JointKind::Floating | JointKind::Planar => {}
            }
        }
        Ok(jac)
    }
}

/// Settings of the damped least-squares IK.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DlsConfig {
    /// Damping λ of `Jᵀ (J Jᵀ + λ² I)⁻¹`: larger is steadier near singularities, slower
    /// (default: `0.01`).
    pub damping: f64,
    /// Most iterations (default: `200`).
    pub max_iterations: usize,
    /// Position tolerance, metres (default: `1e-9`).
    pub position_tolerance_m: f64,
    /// Orientation tolerance, radians (default: `1e-9`).
    pub rotation_tolerance_rad: f64,
    /// Largest joint step per iteration, radians or metres (default: `0.2`).
    pub max_step: f64,
    /// Smallest singular value of the Jacobian at the solution below which it counts as
    /// singular (default: `1e-6`).
    pub singular_value_threshold: f64,
}

impl Default for DlsConfig {
    fn default() -> Self {
        DlsConfig {
            damping: 0.01,
            max_iterations: 200,
            position_tolerance_m: 1e-9,
            rotation_tolerance_rad: 1e-9,
            max_step: 0.2,
            singular_value_threshold: 1e-6,
        }
    }
}

impl SerialChain {
    /// Joint values putting the tip at `base_from_tip`, from `start` by damped least squares:
    /// for chains without a closed form. Unreachable targets, singular solutions and solutions
    /// outside the joint limits are errors.
    pub fn inverse_dls(
        &self,
        base_from_tip: &Isometry3<f64>,
        start: &[f64],
        config: &DlsConfig,
    ) -> Result<Vec<f64>> {
        self.check(start)?;
        let n = self.dof();
        let mut q = DVector::from_column_slice(start);
        let mut best = f64::INFINITY;
        for _ in 0..config.max_iterations {
            let t = self.forward(q.as_slice())?;
            let dp = base_from_tip.translation.vector - t.translation.vector;
            let dr = (base_from_tip.rotation * t.rotation.inverse()).scaled_axis();
            best = best.min(dp.norm());
            if dp.norm() < config.position_tolerance_m && dr.norm() < config.rotation_tolerance_rad
            {
                let jac = self.jacobian(q.as_slice())?;
                let smallest = jac.clone().svd(false, false).singular_values.min();
                if n >= 6 && smallest < config.singular_value_threshold {
                    return Err(Error::Singular(format!(
                        "the solution is singular (smallest singular value of the Jacobian {smallest:.2e})"
                    )));
                }
                for (j, (joint, v)) in self.movable().zip(q.iter()).enumerate() {
                    if *v < joint.lower || *v > joint.upper {
                        return Err(Error::LimitViolation(format!(
                            "joint {} (`{}`) at {v:.4} is outside [{:.4}, {:.4}]",
                            j + 1,
                            joint.name,
                            joint.lower,
                            joint.upper
                        )));
                    }
                }
                return Ok(q.as_slice().to_vec());
            }
            let e = DVector::from_iterator(6, dp.iter().chain(dr.iter()).copied());
            let jac = self.jacobian(q.as_slice())?;
            let jjt = &jac * jac.transpose() + DMatrix::identity(6, 6) * config.damping.powi(2);
            let Some(y) = jjt.lu().solve(&e) else {
                return Err(Error::Singular(
                    "the damped system could not be solved".into(),
                ));
            };
            let mut dq = jac.transpose() * y;
            let largest = dq.amax();
            if largest > config.max_step {
                dq *= config.max_step / largest;
            }
            q += dq;
        }
        Err(Error::Unreachable(format!(
            "no convergence in {} iterations; the closest the tip came was {best:.4} m",
            config.max_iterations
        )))
    }
}
