//! A robot description turned into the rigid bodies the physics simulates: links joined by
//! fixed joints become one body, every movable joint starts a new one. The arm and the tool are
//! two URDF files; the tool's root link is fixed to a link of the arm (`tool0`), as a flange
//! bolts it on.

use crate::error::{Error, Result};
use nalgebra::{Isometry3, Matrix3, Point3, Unit, Vector3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use twinpick_robot::chain::urdf_pose;

/// A collision primitive of a link, in its body's frame.
#[derive(Debug, Clone, PartialEq)]
pub enum CollisionShape {
    /// Along the frame's z axis, as URDF has it.
    Cylinder {
        radius: f64,
        length: f64,
    },
    Box {
        size: [f64; 3],
    },
    Sphere {
        radius: f64,
    },
    Capsule {
        radius: f64,
        length: f64,
    },
}

/// What a link looks like, in its body's frame.
#[derive(Debug, Clone, PartialEq)]
pub enum VisualShape {
    /// A mesh file (OBJ), resolved against the URDF's folder.
    Mesh(PathBuf),
    Cylinder {
        radius: f64,
        length: f64,
    },
    Box {
        size: [f64; 3],
    },
    Sphere {
        radius: f64,
    },
}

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
    pub name: String,
    pub parent: usize,
    /// The joint frame in the parent body's frame (the URDF origin, through any fixed joints).
    pub parent_from_joint: Isometry3<f64>,
    pub axis: Unit<Vector3<f64>>,
    pub lower: f64,
    pub upper: f64,
    pub max_velocity: f64,
    pub max_effort: f64,
}

/// One rigid body: the links it carries, their collision shapes and their summed inertia.
#[derive(Debug, Clone, PartialEq)]
pub struct BodySpec {
    /// The body's frame is this link's frame.
    pub link: String,
    pub joint: Option<BodyJoint>,
    pub inertia: Inertia,
    pub colliders: Vec<(Isometry3<f64>, CollisionShape)>,
    pub visuals: Vec<(Isometry3<f64>, VisualShape)>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    pub bodies: Vec<BodySpec>,
    /// Every link: its body and its pose in that body's frame.
    pub links: HashMap<String, (usize, Isometry3<f64>)>,
}

struct Source {
    robot: urdf_rs::Robot,
    path: PathBuf,
}

fn read(path: &Path) -> Result<Source> {
    let robot = urdf_rs::read_file(path).map_err(|e| Error::Robot {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    Ok(Source {
        robot,
        path: path.to_path_buf(),
    })
}

impl RobotModel {
    /// The arm from `arm_urdf`, with `tool_urdf`'s root link fixed to `mount_link` if given.
    pub fn load(arm_urdf: &Path, tool: Option<(&Path, &str)>) -> Result<Self> {
        let mut sources = vec![read(arm_urdf)?];
        if let Some((tool_urdf, _)) = tool {
            sources.push(read(tool_urdf)?);
        }
        // Which file each link and joint came from, for messages.
        let mut links: HashMap<String, (&urdf_rs::Link, &Path)> = HashMap::new();
        let mut joints: Vec<(urdf_rs::Joint, &Path)> = Vec::new();
        for source in &sources {
            for link in &source.robot.links {
                if links
                    .insert(link.name.clone(), (link, &source.path))
                    .is_some()
                {
                    return Err(Error::Robot {
                        path: source.path.clone(),
                        reason: format!("link {} is defined twice", link.name),
                    });
                }
            }
            joints.extend(
                source
                    .robot
                    .joints
                    .iter()
                    .map(|j| (j.clone(), source.path.as_path())),
            );
        }
        let roots_of = |source: &Source| -> Vec<String> {
            source
                .robot
                .links
                .iter()
                .filter(|l| !source.robot.joints.iter().any(|j| j.child.link == l.name))
                .map(|l| l.name.clone())
                .collect()
        };
        let arm_roots = roots_of(&sources[0]);
        let [root] = arm_roots.as_slice() else {
            return Err(Error::Robot {
                path: arm_urdf.to_path_buf(),
                reason: format!("expected one root link, found {arm_roots:?}"),
            });
        };
        if let Some((tool_urdf, mount)) = tool {
            let tool_roots = roots_of(&sources[1]);
            let [tool_root] = tool_roots.as_slice() else {
                return Err(Error::Robot {
                    path: tool_urdf.to_path_buf(),
                    reason: format!("expected one root link, found {tool_roots:?}"),
                });
            };
            if !sources[0].robot.links.iter().any(|l| l.name == mount) {
                return Err(Error::Robot {
                    path: arm_urdf.to_path_buf(),
                    reason: format!("no link {mount} to mount the tool on"),
                });
            }
            joints.push((
                urdf_rs::Joint {
                    name: format!("{mount}-{tool_root}"),
                    joint_type: urdf_rs::JointType::Fixed,
                    origin: urdf_rs::Pose::default(),
                    parent: urdf_rs::LinkName {
                        link: mount.to_string(),
                    },
                    child: urdf_rs::LinkName {
                        link: tool_root.clone(),
                    },
                    axis: urdf_rs::Axis::default(),
                    limit: urdf_rs::JointLimit {
                        lower: 0.0,
                        upper: 0.0,
                        effort: 0.0,
                        velocity: 0.0,
                        acceleration: f64::INFINITY,
                        deceleration: f64::INFINITY,
                        jerk: f64::INFINITY,
                    },
                    calibration: None,
                    dynamics: None,
                    mimic: None,
                    safety_controller: None,
                },
                tool_urdf,
            ));
        }

        let mut model = RobotModel {
            bodies: Vec::new(),
            links: HashMap::new(),
        };
        // Depth-first from the root, in file order, so body indices are stable.
        let mut stack = vec![(
            root.clone(),
            None::<(usize, Isometry3<f64>)>,
            None::<BodyJoint>,
        )];
        while let Some((link_name, in_body, joint)) = stack.pop() {
            let Some(&(link, path)) = links.get(&link_name) else {
                let from = joints
                    .iter()
                    .find(|(j, _)| j.child.link == link_name)
                    .map_or(arm_urdf, |(_, p)| *p);
                return Err(Error::Robot {
                    path: from.to_path_buf(),
                    reason: format!("a joint names link {link_name}, which is not defined"),
                });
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
            if model
                .links
                .insert(link_name.clone(), (body, body_from_link))
                .is_some()
            {
                return Err(Error::Robot {
                    path: path.to_path_buf(),
                    reason: format!("link {link_name} is reached twice: the joints form a loop"),
                });
            }
            add_link(&mut model.bodies[body], link, &body_from_link, path)?;
            let children: Vec<&(urdf_rs::Joint, &Path)> = joints
                .iter()
                .filter(|(j, _)| j.parent.link == link_name)
                .collect();
            for (j, jpath) in children.into_iter().rev() {
                let origin = body_from_link * urdf_pose(&j.origin);
                match j.joint_type {
                    urdf_rs::JointType::Fixed => {
                        stack.push((j.child.link.clone(), Some((body, origin)), None));
                    }
                    urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                        let axis = Vector3::from(*j.axis.xyz);
                        let axis = Unit::try_new(axis, 1e-9).ok_or_else(|| Error::Robot {
                            path: jpath.to_path_buf(),
                            reason: format!("joint {}: axis has zero length", j.name),
                        })?;
                        let (lower, upper) = if j.joint_type == urdf_rs::JointType::Continuous {
                            (f64::NEG_INFINITY, f64::INFINITY)
                        } else {
                            (j.limit.lower, j.limit.upper)
                        };
                        let valid =
                            lower <= upper && j.limit.effort > 0.0 && j.limit.velocity > 0.0;
                        if !valid {
                            return Err(Error::Robot {
                                path: jpath.to_path_buf(),
                                reason: format!(
                                    "joint {}: expected lower <= upper and positive effort and velocity limits",
                                    j.name
                                ),
                            });
                        }
                        stack.push((
                            j.child.link.clone(),
                            None,
                            Some(BodyJoint {
                                name: j.name.clone(),
                                parent: body,
                                parent_from_joint: origin,
                                axis,
                                lower,
                                upper,
                                max_velocity: j.limit.velocity,
                                max_effort: j.limit.effort,
                            }),
                        ));
                    }
                    ref other => {
                        return Err(Error::Robot {
                            path: jpath.to_path_buf(),
                            reason: format!(
                                "joint {}: type {other:?} is not supported (revolute, continuous or fixed)",
                                j.name
                            ),
                        });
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
    link: &urdf_rs::Link,
    body_from_link: &Isometry3<f64>,
    path: &Path,
) -> Result<()> {
    let i = &link.inertial;
    if i.mass.value > 0.0 {
        let tensor = Matrix3::new(
            i.inertia.ixx,
            i.inertia.ixy,
            i.inertia.ixz,
            i.inertia.ixy,
            i.inertia.iyy,
            i.inertia.iyz,
            i.inertia.ixz,
            i.inertia.iyz,
            i.inertia.izz,
        );
        let local = Inertia {
            mass: i.mass.value,
            com: Point3::origin(),
            tensor,
        }
        .transformed(&urdf_pose(&i.origin));
        body.inertia = body.inertia.combine(local.transformed(body_from_link));
    }
    for v in &link.visual {
        let shape = match &v.geometry {
            urdf_rs::Geometry::Cylinder { radius, length } => VisualShape::Cylinder {
                radius: *radius,
                length: *length,
            },
            urdf_rs::Geometry::Box { size } => VisualShape::Box { size: **size },
            urdf_rs::Geometry::Sphere { radius } => VisualShape::Sphere { radius: *radius },
            urdf_rs::Geometry::Capsule { radius, length } => VisualShape::Cylinder {
                radius: *radius,
                length: *length,
            },
            urdf_rs::Geometry::Mesh { filename, .. } => {
                let file = filename.strip_prefix("file://").unwrap_or(filename);
                VisualShape::Mesh(path.parent().unwrap_or(Path::new(".")).join(file))
            }
        };
        body.visuals
            .push((body_from_link * urdf_pose(&v.origin), shape));
    }
    for c in &link.collision {
        let shape = match &c.geometry {
            urdf_rs::Geometry::Cylinder { radius, length } => CollisionShape::Cylinder {
                radius: *radius,
                length: *length,
            },
            urdf_rs::Geometry::Box { size } => CollisionShape::Box { size: **size },
            urdf_rs::Geometry::Sphere { radius } => CollisionShape::Sphere { radius: *radius },
            urdf_rs::Geometry::Capsule { radius, length } => CollisionShape::Capsule {
                radius: *radius,
                length: *length,
            },
            urdf_rs::Geometry::Mesh { filename, .. } => {
                return Err(Error::Robot {
                    path: path.to_path_buf(),
                    reason: format!(
                        "link {}: collision mesh {filename} is not supported; describe collisions with primitives",
                        link.name
                    ),
                });
            }
        };
        body.colliders
            .push((body_from_link * urdf_pose(&c.origin), shape));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let names: Vec<&str> = model.joints().map(|(_, j)| j.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "shoulder_pan_joint",
                "shoulder_lift_joint",
                "elbow_joint",
                "wrist_1_joint",
                "wrist_2_joint",
                "wrist_3_joint",
                "finger_0_joint",
                "finger_1_joint",
                "finger_2_joint"
            ]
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
        assert!(err.to_string().contains("no link tool9"), "{err}");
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
