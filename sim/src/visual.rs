//! What the robot looks like, part by part: each URDF visual as a triangle mesh on the rigid
//! body that carries it. The synthetic camera draws these; a recording of a run shows them.

use crate::error::Result;
use crate::obj::read_obj;
use crate::objects::{Mesh, mesh as shapes};
use crate::world::World;
use nalgebra::Isometry3;
use twinpick_robot::description::Geometry;

/// One visual of one link.
#[derive(Debug, Clone)]
pub struct RobotVisual {
    /// The URDF link it belongs to (a link fixed to another shares that one's body).
    pub link: String,
    /// Which body of the robot model carries it.
    pub body: usize,
    /// Where its mesh sits in that body's frame.
    pub body_from_mesh: Isometry3<f64>,
    /// In the mesh's own frame, metres.
    pub mesh: Mesh,
    pub colour: [f32; 3],
}

impl RobotVisual {
    /// Where its mesh is now, world frame (the robot's base frame).
    pub fn pose(&self, world: &World) -> Isometry3<f64> {
        world
            .rig()
            .link_pose(world.bodies(), self.body, &self.body_from_mesh)
    }
}

/// The calibration marker's colour (links named `marker*`): a magenta no object family wears.
pub const MARKER_COLOUR: [f32; 3] = [0.95, 0.05, 0.9];

/// Every visual of the arm and the gripper, meshes read from their files and primitives
/// tessellated, coloured as the synthetic camera draws them.
pub fn robot_visuals(world: &World) -> Result<Vec<RobotVisual>> {
    let mut visuals = Vec::new();
    for (body, spec) in world.rig().model.bodies.iter().enumerate() {
        for (pose, shape, link) in &spec.visuals {
            // The primitives' meshes start at their base; URDF puts their origin at the centre.
            let (mesh, fix) = match shape {
                Geometry::Mesh { path, .. } => (read_obj(path)?, Isometry3::identity()),
                // A capsule's caps are left out of its picture.
                Geometry::Cylinder { radius_m, length_m }
                | Geometry::Capsule { radius_m, length_m } => (
                    shapes::cylinder(*radius_m, *length_m),
                    Isometry3::translation(0.0, 0.0, -length_m / 2.0),
                ),
                Geometry::Box { size_m } => (
                    shapes::cuboid(*size_m),
                    Isometry3::translation(0.0, 0.0, -size_m[2] / 2.0),
                ),
                Geometry::Sphere { radius_m } => (
                    shapes::sphere(*radius_m),
                    Isometry3::translation(0.0, 0.0, -radius_m),
                ),
            };
            let colour = if link.starts_with("marker") {
                MARKER_COLOUR
            } else if spec.link.starts_with("finger") || spec.link.starts_with("wrist_3") {
                [0.15, 0.15, 0.17]
            } else {
                [0.72, 0.74, 0.78]
            };
            visuals.push(RobotVisual {
                link: link.clone(),
                body,
                body_from_mesh: pose * fix,
                mesh,
                colour,
            });
        }
    }
    Ok(visuals)
}
