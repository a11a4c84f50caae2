//! The objects the camera sees, as things the arm must not drive through. The pick is planned
//! among its neighbours by the grasp's own check; every other motion the cell makes (the
//! marker routine's, going home, the way back after a failed pick, the transfer to the bin)
//! is held here against the latest frame's objects before it is sent: the arm's links and the
//! open gripper, with a margin, at samples along the whole move.

use super::arm_body::{ArmBody, to_pose};
use super::config::GripperGeometry;
use super::sight::Sighting;
use nalgebra::{Isometry3, Point3, Vector3};
use parry3d::bounding_volume::{Aabb, BoundingVolume};
use parry3d::math::{Pose, Vec3};
use parry3d::shape::{Capsule, ConvexPolyhedron, Cylinder, Shape};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use twinpick_robot::ur::{UrParameters, forward};

/// How the cell's own motions are checked against what it sees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorkspaceConfig {
    /// The arm and the open gripper keep this far from every object seen, metres.
    pub margin_m: f64,
    /// Joint moves are checked at least this often, radians of the joint that moves most.
    pub joint_step_rad: f64,
}

impl Default for WorkspaceConfig {
    fn default() -> Self {
        WorkspaceConfig {
            margin_m: 0.02,
            joint_step_rad: 0.02,
        }
    }
}

/// One object seen, as the arm must avoid it: the hull of its points and of their shadow on
/// the belt (the camera sees only its top and one side).
#[derive(Debug, Clone)]
pub struct Obstacle {
    /// What it was seen as and where, for messages: `water_bottle at (0.62, -0.22) m`.
    pub label: String,
    pub centre_m: Point3<f64>,
    hull: ConvexPolyhedron,
    aabb: Aabb,
}

impl Obstacle {
    /// `None` for a sighting too flat or too small to make a hull of.
    pub fn of(s: &Sighting) -> Option<Obstacle> {
        let hull = super::grasp::neighbour_hull(s)?;
        let aabb = hull.compute_aabb(&Pose::IDENTITY);
        let class = s.class.as_deref().unwrap_or("unclassified object");
        Some(Obstacle {
            label: format!(
                "{class} at ({:.2}, {:.2}) m, {:.0} mm tall",
                s.centre_m.x,
                s.centre_m.y,
                s.height_m * 1e3
            ),
            centre_m: s.centre_m,
            hull,
            aabb,
        })
    }

    /// Every sighting that makes a hull.
    pub fn all<'s>(sightings: impl IntoIterator<Item = &'s Sighting>) -> Vec<Obstacle> {
        sightings.into_iter().filter_map(Obstacle::of).collect()
    }

    /// The highest point of the object, base frame, metres.
    pub fn top_z_m(&self) -> f64 {
        f64::from(self.aabb.maxs.z)
    }
}

/// A part of the gripper: its name, its pose and its shape.
type GripperPart = (String, Pose, Box<dyn Shape>);

/// A motion that would pass through something seen.
#[derive(Debug, Clone, PartialEq)]
pub struct Blocked {
    /// The arm's link or the gripper's part that would come too close.
    pub part: String,
    /// The object, as [`Obstacle::label`] gives it.
    pub object: String,
    /// Where along the move, from 0 (its start) to 1 (its end).
    pub along: f64,
    pub margin_m: f64,
}

impl std::fmt::Display for Blocked {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} would pass within {:.0} mm of the {} ({:.0} % of the way)",
            self.part,
            self.margin_m * 1e3,
            self.object,
            self.along * 100.0
        )
    }
}

/// The arm's collision model, the gripper's open shape and the margin: what a motion is checked
/// with.
#[derive(Clone)]
pub struct Workspace {
    body: Arc<ArmBody>,
    gripper: GripperGeometry,
    params: UrParameters,
    tool0_from_tcp: Isometry3<f64>,
    config: WorkspaceConfig,
}

impl std::fmt::Debug for Workspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Workspace")
            .field("config", &self.config)
            .finish_non_exhaustive()
    }
}

impl Workspace {
    pub fn new(
        body: Arc<ArmBody>,
        gripper: GripperGeometry,
        tool0_from_tcp: Isometry3<f64>,
        config: WorkspaceConfig,
    ) -> Self {
        Workspace {
            body,
            gripper,
            params: UrParameters::UR10,
            tool0_from_tcp,
            config,
        }
    }

    pub fn margin_m(&self) -> f64 {
        self.config.margin_m
    }

    /// The open gripper in the base frame with its TCP at `base_from_tcp`: the palm, a
    /// cylinder along the tool axis, and each finger a capsule from its hinge to its swung-out
    /// tip as thick as the finger's widest side, so that it holds the finger whatever the
    /// tool's pose.
    fn gripper_parts(&self, base_from_tcp: &Isometry3<f64>) -> Vec<GripperPart> {
        let g = &self.gripper;
        // The TCP frame's z runs from the flange out through the fingertips.
        let tool0_z = -g.tcp_below_tool0_m;
        let at = |p: Point3<f64>| {
            let b = base_from_tcp * p;
            Vec3::new(b.x as f32, b.y as f32, b.z as f32)
        };
        // Parry's cylinders stand along y: turned onto the tool axis.
        let palm = base_from_tcp
            * Isometry3::translation(0.0, 0.0, tool0_z + g.palm_length_m / 2.0)
            * nalgebra::UnitQuaternion::from_euler_angles(std::f64::consts::FRAC_PI_2, 0.0, 0.0);
        let mut parts: Vec<GripperPart> = vec![(
            "the gripper's palm".to_string(),
            to_pose(&palm),
            Box::new(Cylinder::new(
                (g.palm_length_m / 2.0) as f32,
                g.palm_radius_m as f32,
            )),
        )];
        let hinge_z = tool0_z + g.hinge_below_tool0_m;
        let tilt = -g.open_rad;
        let thick = (g.finger_thickness_m.max(g.finger_width_m) / 2.0) as f32;
        for k in 0..g.fingers {
            // Finger k at base yaw + angle k is at -angle k about the TCP frame's z.
            let a = -g.finger_angle(k);
            let radial = Vector3::new(a.cos(), a.sin(), 0.0);
            let hinge = Point3::new(0.0, 0.0, hinge_z) + radial * g.hinge_radius_m;
            let tip = hinge
                + radial * (g.finger_length_m * tilt.sin())
                + Vector3::z() * (g.finger_length_m * tilt.cos());
            parts.push((
                format!("gripper finger {k}"),
                Pose::IDENTITY,
                Box::new(Capsule::new(at(hinge), at(tip), thick)),
            ));
        }
        parts
    }

    /// The first part of the arm or gripper within the margin of an object at joints `q`, with
    /// the object's index.
    pub fn contact(&self, q: &[f64; 6], obstacles: &[Obstacle]) -> Option<(String, usize)> {
        if obstacles.is_empty() {
            return None;
        }
        let margin = self.config.margin_m as f32;
        let near = |pose: &Pose, shape: &dyn Shape| -> Option<usize> {
            let reach = shape.compute_aabb(pose).loosened(margin);
            obstacles.iter().position(|o| {
                reach.intersects(&o.aabb)
                    && parry3d::query::distance(pose, shape, &Pose::IDENTITY, &o.hull)
                        .map_or(true, |d| d.distance < margin)
            })
        };
        for (link, pose, shape) in self.body.posed_shapes(q) {
            if let Some(i) = near(&pose, shape) {
                return Some((format!("the arm's {link}"), i));
            }
        }
        let tcp = forward(&self.params, q) * self.tool0_from_tcp;
        for (part, pose, shape) in self.gripper_parts(&tcp) {
            if let Some(i) = near(&pose, shape.as_ref()) {
                return Some((part, i));
            }
        }
        None
    }

    /// Checks joint positions along a move, in order, with the move's end last.
    pub fn check_path(&self, path: &[[f64; 6]], obstacles: &[Obstacle]) -> Result<(), Blocked> {
        let last = path.len().saturating_sub(1).max(1) as f64;
        for (k, q) in path.iter().enumerate() {
            if let Some((part, i)) = self.contact(q, obstacles) {
                return Err(Blocked {
                    part,
                    object: obstacles[i].label.clone(),
                    along: k as f64 / last,
                    margin_m: self.config.margin_m,
                });
            }
        }
        Ok(())
    }

    /// A joint move as the controller makes it (every joint along its own straight line, all
    /// arriving together), sampled every `joint_step_rad` of the joint that moves most.
    pub fn joint_path(&self, from: [f64; 6], to: [f64; 6]) -> Vec<[f64; 6]> {
        let widest = from
            .iter()
            .zip(&to)
            .map(|(a, b)| (b - a).abs())
            .fold(0.0, f64::max);
        let n = (widest / self.config.joint_step_rad.max(1e-4))
            .ceil()
            .max(1.0) as usize;
        (0..=n)
            .map(|k| {
                let s = k as f64 / n as f64;
                std::array::from_fn(|j| from[j] + (to[j] - from[j]) * s)
            })
            .collect()
    }

    pub fn check_joint_move(
        &self,
        from: [f64; 6],
        to: [f64; 6],
        obstacles: &[Obstacle],
    ) -> Result<(), Blocked> {
        self.check_path(&self.joint_path(from, to), obstacles)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::sight::can_at;

    const HOME: [f64; 6] = twinpick_robot::ur::HOME_JOINTS;

    fn workspace() -> Workspace {
        let urdf = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/ur10/ur10.urdf");
        let body = ArmBody::from_urdf(&urdf).unwrap_or_else(|e| panic!("{e}"));
        let tool0_from_tcp = Isometry3::translation(0.0, 0.0, 0.16);
        Workspace::new(
            Arc::new(body),
            GripperGeometry::default(),
            tool0_from_tcp,
            WorkspaceConfig::default(),
        )
    }

    fn tcp_at(w: &Workspace, q: &[f64; 6]) -> Point3<f64> {
        Point3::from(
            (forward(&w.params, q) * w.tool0_from_tcp)
                .translation
                .vector,
        )
    }

    /// A can standing with its top `top_above_tcp_m` over the TCP's height, `off_m` from the
    /// tool axis along base x.
    fn can_near_tcp(tcp: Point3<f64>, off_m: f64, top_above_tcp_m: f64) -> Sighting {
        let mut can = can_at(tcp.x + off_m, tcp.y);
        let lift = tcp.z + top_above_tcp_m - can.height_m;
        can.centre_m.z += lift;
        for p in &mut can.points_m {
            p.z += lift;
        }
        can
    }

    #[test]
    fn the_open_gripper_clears_a_can_between_its_fingers_not_one_under_a_finger() {
        let w = workspace();
        let tcp = tcp_at(&w, &HOME);
        // Between the open fingers, its top level with the TCP: the fingers go round it.
        let between = Obstacle::all([&can_near_tcp(tcp, 0.0, 0.0)]);
        assert_eq!(w.contact(&HOME, &between), None);
        // Its top up at the palm: the palm would land on it.
        let at_palm = Obstacle::all([&can_near_tcp(tcp, 0.0, 0.09)]);
        let hit = w.contact(&HOME, &at_palm);
        assert!(
            hit.as_ref().is_some_and(|(p, _)| p.contains("palm")),
            "{hit:?}"
        );
        // Out where the fingers' swung-out tips are (at 0, 120 and 240 degrees about the tool
        // axis: one of them points along base x or against it, whatever home's yaw).
        let hits = [0.12, -0.12]
            .map(|off| w.contact(&HOME, &Obstacle::all([&can_near_tcp(tcp, off, 0.03)])));
        assert!(
            hits.iter().flatten().any(|(p, _)| p.contains("finger")),
            "{hits:?}"
        );
        let far = Obstacle::all([&can_at(tcp.x + 1.0, tcp.y)]);
        assert_eq!(w.contact(&HOME, &far), None);
    }

    #[test]
    fn a_joint_move_is_blocked_where_it_sweeps_through_an_object() {
        let w = workspace();
        let mut to = HOME;
        to[0] -= 1.2;
        // Halfway along the base's turn, under the TCP, up to the palm.
        let mut mid = HOME;
        mid[0] -= 0.6;
        let tcp = tcp_at(&w, &mid);
        let obstacles = Obstacle::all([&can_near_tcp(tcp, 0.0, 0.09)]);
        assert!(w.contact(&HOME, &obstacles).is_none());
        assert!(w.contact(&to, &obstacles).is_none());
        let blocked = w
            .check_joint_move(HOME, to, &obstacles)
            .expect_err("the sweep passes through it");
        assert!(
            blocked.along > 0.2 && blocked.along < 0.8,
            "{blocked} at {}",
            blocked.along
        );
        assert!(blocked.to_string().contains("soda_can"), "{blocked}");
        // Lower, out of the way, it is cleared.
        let low = Obstacle::all([&can_near_tcp(tcp, 0.0, -0.3)]);
        assert_eq!(w.check_joint_move(HOME, to, &low), Ok(()));
    }
}
