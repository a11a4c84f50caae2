//! A robot description turned into the rigid bodies the physics simulates: links joined by
//! fixed joints become one body, every movable joint starts a new one. The arm and the tool are
//! two URDF files; the tool's root link is fixed to a link of the arm (`tool0`), as a flange
//! bolts it on.

use crate::error::{Result, bad_field};
use nalgebra::{Isometry3, Matrix3, Point3};
use std::collections::HashMap;
use std::path::Path;
use twinpick_robot::description::{Geometry, Joint, JointKind, Link, RobotDescription};

/// Mass, centre of mass and inertia tensor about it, in a body's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia {
    pub mass: f64,
    pub com: Point3<f64>,
    pub tensor: Matrix3<f64>,
}

impl Inertia {
    const ZERO: Inertia = Inertia {
        mass: 0.0,
        com: Point3::new(0.0, 0.0, 0.0),
        tensor: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// Sum of two inertias in one frame (parallel-axis theorem about the joint centre of mass).
    fn combine(self, other: Inertia) -> Inertia {
        let mass = self.mass + other.mass;
        if mass <= 0.0 {
            return Inertia::ZERO;
        }
        let com =
            Point3::from((self.com.coords * self.mass + other.com.coords * other.mass) / mass);
        let shifted = |i: &Inertia| {
            let d = i.com - com;
            i.tensor + i.mass * (Matrix3::identity() * d.norm_squared() - d * d.transpose())
        };
        Inertia {
            mass,
            com,
            tensor: shifted(&self) + shifted(&other),
        }
    }

    fn transformed(self, by: &Isometry3<f64>) -> Inertia {
        let r = by.rotation.to_rotation_matrix();
        Inertia {
            mass: self.mass,
            com: by * self.com,
            tensor: r.matrix() * self.tensor * r.matrix().transpose(),
        }
    }
}

/// The joint that moves a body relative to its parent.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyJoint {
    /// As the description has it: name, axis in the joint frame, limits.
    pub joint: Joint,
    pub parent: usize,
    /// The joint frame in the parent body's frame (the URDF origin, through any fixed joints).
    pub parent_from_joint: Isometry3<f64>,
}

/// One rigid body: the links it carries, their collision shapes and their summed inertia.
#[derive(Debug, Clone, PartialEq)]
pub struct BodySpec {
    /// The body's frame is this link's frame.
    pub link: String,
    pub joint: Option<BodyJoint>,
    pub inertia: Inertia,
    /// Primitives only: a collision mesh is refused when the model is built.
    pub colliders: Vec<(Isometry3<f64>, Geometry)>,
    /// Each with the link it belongs to (a fixed link's visuals join its parent's body).
    pub visuals: Vec<(Isometry3<f64>, Geometry, String)>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    pub bodies: Vec<BodySpec>,
    /// Every link: its body and its pose in that body's frame.
    pub links: HashMap<String, (usize, Isometry3<f64>)>,
}

impl RobotModel {
    /// The arm from `arm_urdf`, with `tool_urdf`'s root link fixed to `mount_link` if given.
    pub fn load(arm_urdf: &Path, tool: Option<(&Path, &str)>) -> Result<Self> {
        let mut robot = RobotDescription::from_file(arm_urdf)?;
        if let Some((tool_urdf, mount_link)) = tool {
            robot = robot.with_tool(RobotDescription::from_file(tool_urdf)?, mount_link)?;
        }
        Self::from_description(&robot)
    }

    /// Bodies from the description's root, depth first in file order, so body indices are
    /// stable.
    pub fn from_description(robot: &RobotDescription) -> Result<Self> {
        let path = robot.source.as_path();
        let mut model = RobotModel {
            bodies: Vec::new(),
            links: HashMap::new(),
        };
        let mut stack = vec![(
            robot.root()?.to_string(),
            None::<(usize, Isometry3<f64>)>,
            None::<BodyJoint>,
        )];
        while let Some((link_name, in_body, joint)) = stack.pop() {
            let Some(link) = robot.link(&link_name) else {
                unreachable!("the description defines every link its joints name");
            };
            let (body, body_from_link) = match in_body {
                Some(at) => at,
                None => {
                    model.bodies.push(BodySpec {
                        link: link_name.clone(),
                        joint,
                        inertia: Inertia::ZERO,
                        colliders: Vec::new(),
                        visuals: Vec::new(),
                    });
                    (model.bodies.len() - 1, Isometry3::identity())
                }
            };
            model
                .links
                .insert(link_name.clone(), (body, body_from_link));
            add_link(&mut model.bodies[body], link, &body_from_link, path)?;
            let children: Vec<_> = robot.joints_from(&link_name).collect();
            for j in children.into_iter().rev() {
                let origin = body_from_link * j.origin;
                match j.kind {
                    JointKind::Fixed => {
                        stack.push((j.child.clone(), Some((body, origin)), None));
                    }
                    JointKind::Revolute | JointKind::Continuous => {
                        stack.push((
                            j.child.clone(),
                            None,
                            Some(BodyJoint {
                                joint: j.clone(),
                                parent: body,
                                parent_from_joint: origin,
                            }),
                        ));
                    }
                    other => {
                        return Err(bad_field(
                            path,
                            format!("joint {}", j.name),
                            format!(
                                "{other:?} joints are not built (revolute, continuous or fixed)"
                            ),
                        ));
                    }
                }
            }
        }
        Ok(model)
    }

    /// Index of the body that carries `link`, and the link's pose in it.
    pub fn link(&self, name: &str) -> Option<(usize, Isometry3<f64>)> {
        self.links.get(name).copied()
    }

    /// The movable joints in body order (the order of the multibody's degrees of freedom).
    pub fn joints(&self) -> impl Iterator<Item = (usize, &BodyJoint)> {
        self.bodies
            .iter()
            .enumerate()
            .filter_map(|(i, b)| b.joint.as_ref().map(|j| (i, j)))
    }
}

fn add_link(
    body: &mut BodySpec,
    link: &Link,
    body_from_link: &Isometry3<f64>,
    path: &Path,
) -> Result<()> {
    if let Some(i) = &link.inertial {
        let local = Inertia {
            mass: i.mass_kg,
            com: Point3::origin(),
            tensor: i.inertia,
        }
        .transformed(&i.origin);
        body.inertia = body.inertia.combine(local.transformed(body_from_link));
    }
    for v in &link.visuals {
        body.visuals.push((
            body_from_link * v.origin,
            v.geometry.clone(),
            link.name.clone(),
        ));
    }
    for c in &link.collisions {
        if let Geometry::Mesh { path: mesh, .. } = &c.geometry {
            return Err(bad_field(
                path,
                format!("link {}", link.name),
                format!(
                    "collision mesh {} is not supported; describe collisions with primitives",
                    mesh.display()
                ),
            ));
        }
        body.colliders
            .push((body_from_link * c.origin, c.geometry.clone()));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn assets() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets")
    }

    #[test]
    fn the_ur10_with_its_gripper_is_ten_bodies_and_nine_joints() {
        let model = RobotModel::load(
            &assets().join("ur10/ur10.urdf"),
            Some((&assets().join("gripper/three_finger.urdf"), "tool0")),
        )
        .expect("loads");
        let names: Vec<&str> = model.joints().map(|(_, j)| j.joint.name.as_str()).collect();
        assert_eq!(names[..6], twinpick_robot::ur::JOINT_NAMES);
        assert_eq!(
            names[6..],
            ["finger_0_joint", "finger_1_joint", "finger_2_joint"]
        );
        assert_eq!(model.bodies.len(), 10);
        // The palm rides on wrist 3, with its mass.
        let (palm_body, _) = model.link("gripper_base").expect("mounted");
        let (wrist_body, _) = model.link("wrist_3_link").expect("arm");
        assert_eq!(palm_body, wrist_body);
        assert!((model.bodies[wrist_body].inertia.mass - (0.365 + 0.6)).abs() < 1e-12);
        let total: f64 = model.bodies.iter().map(|b| b.inertia.mass).sum();
        assert!((total - (4.0 + 7.1 + 12.7 + 4.27 + 2.0 + 2.0 + 0.365 + 0.6 + 0.15)).abs() < 1e-9);
    }

    #[test]
    fn a_missing_mount_link_is_named() {
        let err = RobotModel::load(
            &assets().join("ur10/ur10.urdf"),
            Some((&assets().join("gripper/three_finger.urdf"), "tool9")),
        )
        .unwrap_err();
        assert!(
            err.to_string().starts_with("link tool9: not defined"),
            "{err}"
        );
    }

    #[test]
    fn parallel_axes_add_up() {
        let point = |x: f64| Inertia {
            mass: 1.0,
            com: Point3::new(x, 0.0, 0.0),
            tensor: Matrix3::zeros(),
        };
        let pair = point(1.0).combine(point(-1.0));
        assert_eq!(pair.com, Point3::origin());
        assert!((pair.tensor[(1, 1)] - 2.0).abs() < 1e-12 && pair.tensor[(0, 0)].abs() < 1e-12);
    }
}
