//! The arm's own links along a planned path, checked against the cell's fixtures: the UR10's
//! collision shapes from its URDF, posed by forward kinematics at samples of every move.

use super::config::BaseBox;
use super::refusal::LinkContact;
use nalgebra::{Isometry3, UnitQuaternion};
use parry3d::math::{Pose, Rot3, Vec3};
use parry3d::shape::{Ball, Capsule, Cuboid, Cylinder, Shape};
use std::path::Path;
use twinpick_robot::chain::SerialChain;
use twinpick_robot::description::{Geometry, RobotDescription};

/// A link's collision shapes, each with its pose in the link's frame.
struct LinkBody {
    name: String,
    shapes: Vec<(Isometry3<f64>, Box<dyn Shape>)>,
}

/// The arm's collision model in the controller's base frame.
pub struct ArmBody {
    chain: SerialChain,
    /// The controller's `base` from the URDF's root `base_link`.
    base_from_root: Isometry3<f64>,
    links: Vec<LinkBody>,
}

impl std::fmt::Debug for ArmBody {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArmBody")
            .field(
                "links",
                &self.links.iter().map(|l| &l.name).collect::<Vec<_>>(),
            )
            .finish_non_exhaustive()
    }
}

pub fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.coords;
    Pose::from_parts(
        Vec3::new(t.x as f32, t.y as f32, t.z as f32),
        Rot3::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32),
    )
}

fn parry_shape(g: &Geometry) -> Option<(Isometry3<f64>, Box<dyn Shape>)> {
    // Parry's cylinders and capsules stand along y; URDF's along z.
    let y_to_z = Isometry3::from_parts(
        nalgebra::Translation3::identity(),
        UnitQuaternion::from_euler_angles(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
    );
    match *g {
        Geometry::Box { size_m } => Some((
            Isometry3::identity(),
            Box::new(Cuboid::new(Vec3::new(
                (size_m[0] / 2.0) as f32,
                (size_m[1] / 2.0) as f32,
                (size_m[2] / 2.0) as f32,
            ))),
        )),
        Geometry::Cylinder { radius_m, length_m } => Some((
            y_to_z,
            Box::new(Cylinder::new((length_m / 2.0) as f32, radius_m as f32)),
        )),
        Geometry::Capsule { radius_m, length_m } => Some((
            y_to_z,
            Box::new(Capsule::new_y((length_m / 2.0) as f32, radius_m as f32)),
        )),
        Geometry::Sphere { radius_m } => {
            Some((Isometry3::identity(), Box::new(Ball::new(radius_m as f32))))
        }
        Geometry::Mesh { .. } => None,
    }
}

impl ArmBody {
    /// The chain `base_link` → `tool0` of the arm's URDF, with every link's collision shapes.
    pub fn from_urdf(path: &Path) -> twinpick_robot::Result<Self> {
        let robot = RobotDescription::from_file(path)?;
        let chain = SerialChain::from_description(&robot, "base_link", "tool0")?;
        let base_from_root = robot
            .joints
            .iter()
            .find(|j| j.parent == "base_link" && j.child == "base")
            .map_or(Isometry3::identity(), |j| j.origin.inverse());
        let links = robot
            .links
            .iter()
            .map(|l| LinkBody {
                name: l.name.clone(),
                shapes: l
                    .collisions
                    .iter()
                    .filter_map(|c| parry_shape(&c.geometry).map(|(fix, s)| (c.origin * fix, s)))
                    .collect(),
            })
            .filter(|l| !l.shapes.is_empty())
            .collect();
        Ok(ArmBody {
            chain,
            base_from_root,
            links,
        })
    }

    /// The arm `config` names (the shipped UR10's when it names none).
    pub fn for_cell(config: &super::CellConfig) -> Result<Self, super::CellError> {
        let urdf = if config.arm_urdf.as_os_str().is_empty() {
            crate::assets::dir().join("ur10/ur10.urdf")
        } else {
            config.arm_urdf.clone()
        };
        ArmBody::from_urdf(&urdf).map_err(|e| super::CellError::Setup(e.to_string()))
    }

    /// Every collision shape of the arm at joints `q`, with its link's name and its pose in the
    /// base frame. The links of the base and shoulder, which stand beside the belt by
    /// construction, are left out.
    pub fn posed_shapes(&self, q: &[f64; 6]) -> Vec<(&str, Pose, &dyn Shape)> {
        let Ok(poses) = self.chain.forward_all(q) else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for (link, root_from_link) in &poses {
            if link.starts_with("base") || link.starts_with("shoulder") {
                continue;
            }
            let Some(body) = self.links.iter().find(|l| &l.name == link) else {
                continue;
            };
            let base_from_link = self.base_from_root * root_from_link;
            for (link_from_shape, shape) in &body.shapes {
                let pose = to_pose(&(base_from_link * link_from_shape));
                out.push((body.name.as_str(), pose, shape.as_ref()));
            }
        }
        out
    }

    /// The first link within `margin_m` of a fixture at joints `q`, if any.
    pub fn contact(
        &self,
        q: &[f64; 6],
        fixtures: &[(Pose, Cuboid)],
        margin_m: f64,
    ) -> Option<LinkContact> {
        for (link, pose, shape) in self.posed_shapes(q) {
            for (k, (fixture_pose, cuboid)) in fixtures.iter().enumerate() {
                let near = parry3d::query::distance(&pose, shape, fixture_pose, cuboid)
                    .map_or(true, |d| f64::from(d.distance) < margin_m);
                if near {
                    return Some(LinkContact {
                        link: link.to_string(),
                        fixture: k,
                        margin_m,
                    });
                }
            }
        }
        None
    }
}

/// A fixture box as a parry shape and its pose.
pub fn fixture_shape(b: &BaseBox) -> (Pose, Cuboid) {
    let c = b.centre_m.map(|v| v as f32);
    (
        Pose::from_parts(
            Vec3::new(c[0], c[1], c[2]),
            Rot3::from_rotation_z(b.yaw_deg.to_radians() as f32),
        ),
        Cuboid::new(Vec3::new(
            (b.size_m[0] / 2.0) as f32,
            (b.size_m[1] / 2.0) as f32,
            (b.size_m[2] / 2.0) as f32,
        )),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use twinpick_robot::ur::{UrParameters, forward};

    fn ur10() -> ArmBody {
        let urdf = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/ur10/ur10.urdf");
        ArmBody::from_urdf(&urdf).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn a_box_at_the_wrist_is_found_and_one_beside_the_belt_is_not() {
        let body = ur10();
        let home = [
            std::f64::consts::FRAC_PI_2,
            -std::f64::consts::FRAC_PI_2,
            std::f64::consts::FRAC_PI_2,
            -std::f64::consts::FRAC_PI_2,
            -std::f64::consts::FRAC_PI_2,
            0.0,
        ];
        let flange = forward(&UrParameters::UR10, &home).translation.vector;
        let at_wrist = BaseBox {
            centre_m: [flange.x, flange.y, flange.z + 0.05],
            size_m: [0.05, 0.05, 0.05],
            yaw_deg: 0.0,
        };
        let far = BaseBox {
            centre_m: [0.7, 0.0, -0.025],
            size_m: [0.6, 2.4, 0.05],
            yaw_deg: 0.0,
        };
        let hit = body.contact(&home, &[fixture_shape(&at_wrist)], 0.01);
        assert!(
            hit.is_some_and(|r| r.link.contains("wrist") && r.fixture == 0),
            "the wrist is there"
        );
        assert_eq!(body.contact(&home, &[fixture_shape(&far)], 0.01), None);
    }
}
