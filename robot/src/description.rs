//! A robot description read from URDF (through urdf-rs) into checked, typed links and joints:
//! poses and axes as nalgebra values, mesh paths resolved against the file's folder, limits of
//! continuous joints made infinite. It is the project's one reading of URDF: the kinematic
//! chains here ([`crate::chain`]) and the twin's multibody are both built from it.
//!
//! Read checks what any use needs: every joint's links exist, no link is defined twice or
//! has two parents, the joints form no loop, moving joints have an axis and limits that make
//! sense. Each problem names the joint or link and the file.

use crate::error::{FormatError, Location, Result};
use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Turns about its axis within its limits.
    Revolute,
    /// Turns without limits.
    Continuous,
    /// Slides along its axis.
    Prismatic,
    Fixed,
    /// URDF's floating and planar joints, which nothing here builds.
    Floating,
    Planar,
}

impl JointKind {
    pub fn is_fixed(self) -> bool {
        self == JointKind::Fixed
    }

    /// Turns about its axis, with or without limits.
    pub fn is_rotary(self) -> bool {
        matches!(self, JointKind::Revolute | JointKind::Continuous)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub parent: String,
    /// The link this joint moves.
    pub child: String,
    /// Child frame in the parent frame at zero joint value.
    pub origin: Isometry3<f64>,
    /// Unit axis in the joint frame (`+z` for fixed joints without one).
    pub axis: Unit<Vector3<f64>>,
    /// Radians or metres; infinite for continuous joints.
    pub lower: f64,
    pub upper: f64,
    pub max_velocity: f64,
    pub max_effort: f64,
}

/// A primitive or a mesh, in the frame of the link it belongs to (`origin`).
#[derive(Debug, Clone, PartialEq)]
pub enum Geometry {
    Box {
        size_m: [f64; 3],
    },
    /// Along its frame's z axis, as URDF has it.
    Cylinder {
        radius_m: f64,
        length_m: f64,
    },
    Capsule {
        radius_m: f64,
        length_m: f64,
    },
    Sphere {
        radius_m: f64,
    },
    /// A mesh file, resolved against the URDF's folder.
    Mesh {
        path: PathBuf,
        scale: [f64; 3],
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Shape {
    pub origin: Isometry3<f64>,
    pub geometry: Geometry,
}

/// Mass and inertia tensor about the centre of mass, in the frame `origin` puts at it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertial {
    pub origin: Isometry3<f64>,
    pub mass_kg: f64,
    pub inertia: Matrix3<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    pub name: String,
    /// `None` for links without mass.
    pub inertial: Option<Inertial>,
    pub visuals: Vec<Shape>,
    pub collisions: Vec<Shape>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct RobotDescription {
    pub name: String,
    /// The file read, for messages (the first one, when a tool was mounted on the robot).
    pub source: PathBuf,
    /// In file order.
    pub links: Vec<Link>,
    /// In file order.
    pub joints: Vec<Joint>,
}

/// A URDF `<origin>` (xyz, then roll-pitch-yaw about fixed x, y, z) as a pose.
pub fn urdf_pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = *p.xyz;
    let [r, pi, ya] = *p.rpy;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, ya),
    )
}

fn bad(path: &Path, at: String, reason: impl Into<String>) -> crate::Error {
    FormatError::new(path, Location::Field(at), reason).into()
}

impl RobotDescription {
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = twinpick_files::read_text(path, "read robot description")?;
        Self::from_urdf(&text, path)
    }

    /// Parses URDF text; mesh paths in it are taken from `path`'s folder.
    pub fn from_urdf(text: &str, path: &Path) -> Result<Self> {
        let robot = urdf_rs::read_from_string(text)
            .map_err(|e| FormatError::new(path, Location::File, format!("invalid URDF: {e}")))?;
        let folder = path.parent().unwrap_or(Path::new("."));
        let links = robot
            .links
            .iter()
            .map(|l| Link {
                name: l.name.clone(),
                inertial: (l.inertial.mass.value > 0.0).then(|| {
                    let i = &l.inertial.inertia;
                    Inertial {
                        origin: urdf_pose(&l.inertial.origin),
                        mass_kg: l.inertial.mass.value,
                        inertia: Matrix3::new(
                            i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
                        ),
                    }
                }),
                visuals: l
                    .visual
                    .iter()
                    .map(|v| shape(&v.origin, &v.geometry, folder))
                    .collect(),
                collisions: l
                    .collision
                    .iter()
                    .map(|c| shape(&c.origin, &c.geometry, folder))
                    .collect(),
            })
            .collect();
        let joints = robot
            .joints
            .iter()
            .map(|j| joint(j, path))
            .collect::<Result<Vec<_>>>()?;
        let description = RobotDescription {
            name: robot.name.clone(),
            source: path.to_path_buf(),
            links,
            joints,
        };
        description.check()?;
        Ok(description)
    }

    /// Every link and joint name once, every joint's links defined, one parent per link, no
    /// loop.
    fn check(&self) -> Result<()> {
        let path = &self.source;
        let mut names = HashSet::new();
        for link in &self.links {
            if !names.insert(link.name.as_str()) {
                return Err(bad(path, format!("link {}", link.name), "defined twice"));
            }
        }
        let mut children = HashSet::new();
        for j in &self.joints {
            for (role, link) in [("parent", &j.parent), ("child", &j.child)] {
                if !names.contains(link.as_str()) {
                    return Err(bad(
                        path,
                        format!("joint {}", j.name),
                        format!("its {role} link {link} is not defined"),
                    ));
                }
            }
            if !children.insert(j.child.as_str()) {
                return Err(bad(
                    path,
                    format!("link {}", j.child),
                    "is the child of two joints",
                ));
            }
        }
        for j in &self.joints {
            let mut at = j.parent.as_str();
            let mut steps = 0;
            while let Some(up) = self.joint_to(at) {
                at = up.parent.as_str();
                steps += 1;
                if at == j.child || steps > self.joints.len() {
                    return Err(bad(
                        path,
                        format!("joint {}", j.name),
                        format!("the joints form a loop through link {at}"),
                    ));
                }
            }
        }
        Ok(())
    }

    pub fn link(&self, name: &str) -> Option<&Link> {
        self.links.iter().find(|l| l.name == name)
    }

    /// The joint whose child is `link`; `None` for a root.
    pub fn joint_to(&self, link: &str) -> Option<&Joint> {
        self.joints.iter().find(|j| j.child == link)
    }

    /// The joints hanging off `link`, in file order.
    pub fn joints_from<'a>(&'a self, link: &'a str) -> impl Iterator<Item = &'a Joint> + 'a {
        self.joints.iter().filter(move |j| j.parent == link)
    }

    /// The links no joint moves.
    pub fn roots(&self) -> Vec<&str> {
        self.links
            .iter()
            .filter(|l| self.joint_to(&l.name).is_none())
            .map(|l| l.name.as_str())
            .collect()
    }

    /// The one root link; an error naming the roots when there are several.
    pub fn root(&self) -> Result<&str> {
        match self.roots().as_slice() {
            [root] => Ok(root),
            roots => Err(bad(
                &self.source,
                "links".into(),
                format!("expected one root link, found {roots:?}"),
            )),
        }
    }

    /// `tool`'s root link bolted to `mount_link` by a fixed joint, as a flange mounts a gripper:
    /// one description of both.
    pub fn with_tool(mut self, tool: RobotDescription, mount_link: &str) -> Result<Self> {
        if self.link(mount_link).is_none() {
            return Err(bad(
                &self.source,
                format!("link {mount_link}"),
                "not defined, so the tool cannot be mounted on it",
            ));
        }
        let tool_root = tool.root()?.to_string();
        for link in &tool.links {
            if self.link(&link.name).is_some() {
                return Err(bad(
                    &tool.source,
                    format!("link {}", link.name),
                    format!("also defined in {}", self.source.display()),
                ));
            }
        }
        self.joints.push(Joint {
            name: format!("{mount_link}-{tool_root}"),
            kind: JointKind::Fixed,
            parent: mount_link.to_string(),
            child: tool_root,
            origin: Isometry3::identity(),
            axis: Vector3::z_axis(),
            lower: 0.0,
            upper: 0.0,
            max_velocity: 0.0,
            max_effort: 0.0,
        });
        self.links.extend(tool.links);
        self.joints.extend(tool.joints);
        self.check()?;
        Ok(self)
    }
}

fn shape(origin: &urdf_rs::Pose, geometry: &urdf_rs::Geometry, folder: &Path) -> Shape {
    let geometry = match geometry {
        urdf_rs::Geometry::Box { size } => Geometry::Box { size_m: **size },
        urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
            radius_m: *radius,
            length_m: *length,
        },
        urdf_rs::Geometry::Capsule { radius, length } => Geometry::Capsule {
            radius_m: *radius,
            length_m: *length,
        },
        urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere { radius_m: *radius },
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let file = filename.strip_prefix("file://").unwrap_or(filename);
            Geometry::Mesh {
                path: folder.join(file),
                scale: scale.map_or([1.0; 3], |s| *s),
            }
        }
    };
    Shape {
        origin: urdf_pose(origin),
        geometry,
    }
}

fn joint(j: &urdf_rs::Joint, path: &Path) -> Result<Joint> {
    let kind = match j.joint_type {
        urdf_rs::JointType::Revolute => JointKind::Revolute,
        urdf_rs::JointType::Continuous => JointKind::Continuous,
        urdf_rs::JointType::Prismatic => JointKind::Prismatic,
        urdf_rs::JointType::Fixed => JointKind::Fixed,
        urdf_rs::JointType::Floating => JointKind::Floating,
        urdf_rs::JointType::Planar => JointKind::Planar,
        urdf_rs::JointType::Spherical => JointKind::Floating,
    };
    let at = || format!("joint {}", j.name);
    let moving = matches!(
        kind,
        JointKind::Revolute | JointKind::Continuous | JointKind::Prismatic
    );
    let axis = match Unit::try_new(Vector3::from(*j.axis.xyz), 1e-9) {
        Some(axis) => axis,
        None if moving => return Err(bad(path, at(), "expected a non-zero axis")),
        None => Vector3::z_axis(),
    };
    let (lower, upper) = if kind == JointKind::Continuous {
        (f64::NEG_INFINITY, f64::INFINITY)
    } else {
        (j.limit.lower, j.limit.upper)
    };
    if moving && !(lower <= upper && j.limit.effort > 0.0 && j.limit.velocity > 0.0) {
        return Err(bad(
            path,
            at(),
            "expected lower <= upper and positive effort and velocity limits",
        ));
    }
    Ok(Joint {
        name: j.name.clone(),
        kind,
        parent: j.parent.link.clone(),
        child: j.child.link.clone(),
        origin: urdf_pose(&j.origin),
        axis,
        lower,
        upper,
        max_velocity: j.limit.velocity,
        max_effort: j.limit.effort,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assets() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets")
    }

    const TWO_LINKS: &str = r#"<robot name="pair">
      <link name="a"/>
      <link name="b"><visual><geometry><mesh filename="meshes/b.obj"/></geometry></visual></link>
      <joint name="hinge" type="continuous">
        <parent link="a"/><child link="b"/><axis xyz="0 0 2"/>
        <limit effort="1" velocity="1"/>
      </joint>
    </robot>"#;

    #[test]
    fn a_description_has_typed_joints_and_resolved_meshes() {
        let d =
            RobotDescription::from_urdf(TWO_LINKS, Path::new("robots/pair.urdf")).expect("reads");
        let hinge = d.joint_to("b").expect("joint");
        assert_eq!(hinge.kind, JointKind::Continuous);
        assert_eq!(
            (hinge.lower, hinge.upper),
            (f64::NEG_INFINITY, f64::INFINITY)
        );
        assert_eq!(hinge.axis, Vector3::z_axis());
        assert_eq!(d.root().expect("one root"), "a");
        let Geometry::Mesh { path, .. } = &d.link("b").expect("b").visuals[0].geometry else {
            panic!("a mesh");
        };
        assert_eq!(path, Path::new("robots/meshes/b.obj"));
    }

    #[test]
    fn problems_name_the_joint_and_the_file() {
        let undefined = TWO_LINKS.replace(r#"<child link="b"/>"#, r#"<child link="c"/>"#);
        let e = RobotDescription::from_urdf(&undefined, Path::new("pair.urdf")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "joint hinge: its child link c is not defined: pair.urdf"
        );
        let flat = TWO_LINKS.replace(r#"xyz="0 0 2""#, r#"xyz="0 0 0""#);
        let e = RobotDescription::from_urdf(&flat, Path::new("pair.urdf")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "joint hinge: expected a non-zero axis: pair.urdf"
        );
        let e = RobotDescription::from_urdf("<robot", Path::new("pair.urdf")).unwrap_err();
        assert!(e.to_string().starts_with("invalid URDF"), "{e}");
    }

    #[test]
    fn the_gripper_mounts_on_the_ur10s_flange() {
        let arm = RobotDescription::from_file(&assets().join("ur10/ur10.urdf")).expect("arm");
        let tool =
            RobotDescription::from_file(&assets().join("gripper/three_finger.urdf")).expect("tool");
        let both = arm
            .clone()
            .with_tool(tool.clone(), "tool0")
            .expect("mounts");
        assert_eq!(both.links.len(), arm.links.len() + tool.links.len());
        assert_eq!(
            both.joint_to("gripper_base").map(|j| j.parent.as_str()),
            Some("tool0")
        );
        let e = arm.with_tool(tool, "tool9").unwrap_err();
        assert!(e.to_string().starts_with("link tool9: not defined"), "{e}");
    }
}
