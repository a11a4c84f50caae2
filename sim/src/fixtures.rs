//! The cell's fixed parts: the belt (which carries what lies on it through its contacts'
//! tangent velocity, as a moving belt's surface does), its side rails, the bin, the reject bin
//! under the belt's end where a scene has one, and the floor.

use crate::convert::{pose_from_iso, vector};
use crate::scene::{BinConfig, Scene};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rapier3d::math::Vector;
use rapier3d::prelude::*;

/// What a collider is, stored in its `user_data`: the role in the high bits, an index below.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Belt,
    Rail,
    Bin,
    /// The bin under the belt's downstream end.
    RejectBin,
    Floor,
    /// A robot body, by its index in the robot model.
    Robot(usize),
    /// An object, by id.
    Object(usize),
    /// A person walking in the cell.
    Person,
}

impl Role {
    pub fn tag(self) -> u128 {
        let (kind, index) = match self {
            Role::Belt => (1u128, 0),
            Role::Rail => (2, 0),
            Role::Bin => (3, 0),
            Role::Floor => (4, 0),
            Role::Robot(i) => (5, i),
            Role::Object(i) => (6, i),
            Role::RejectBin => (7, 0),
            Role::Person => (8, 0),
        };
        (kind << 64) | index as u128
    }

    pub fn from_tag(tag: u128) -> Option<Role> {
        let index = (tag & u128::from(u64::MAX)) as usize;
        Some(match tag >> 64 {
            1 => Role::Belt,
            2 => Role::Rail,
            3 => Role::Bin,
            4 => Role::Floor,
            5 => Role::Robot(index),
            6 => Role::Object(index),
            7 => Role::RejectBin,
            8 => Role::Person,
            _ => return None,
        })
    }

    pub fn is_fixture(self) -> bool {
        matches!(
            self,
            Role::Belt | Role::Rail | Role::Bin | Role::RejectBin | Role::Floor
        )
    }
}

/// Drives the belt's contacts at its speed.
#[derive(Debug, Clone, Copy)]
pub struct BeltHooks {
    pub belt: ColliderHandle,
    /// Surface velocity, world frame.
    pub velocity: Vector,
}

impl PhysicsHooks for BeltHooks {
    fn modify_solver_contacts(&self, context: &mut ContactModificationContext) {
        // The tangent velocity is that of the first collider's surface relative to the second.
        let sign = if context.collider1 == self.belt {
            1.0
        } else if context.collider2 == self.belt {
            -1.0
        } else {
            return;
        };
        if let Some(rigid) = context.rigid_mut() {
            for contact in rigid.solver_contacts.iter_mut() {
                contact.tangent_velocity = self.velocity * sign;
            }
        }
    }
}

#[derive(Debug, Clone)]
pub struct Fixtures {
    pub belt: ColliderHandle,
    pub hooks: BeltHooks,
    /// Current surface speed, m/s.
    pub speed_mps: f64,
    /// The bin's inside, world frame: min and max corners.
    pub bin_inside: ([f64; 3], [f64; 3]),
    /// The reject bin's, where the scene has one.
    pub reject_inside: Option<([f64; 3], [f64; 3])>,
    /// The belt's top surface: centre, running direction, half length and half width.
    pub belt_top: (Vector3<f64>, Vector3<f64>, f64, f64),
}

/// One fixed box of the cell, as the physics and the camera both take it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellBox {
    pub role: Role,
    pub centre: Vector3<f64>,
    /// About z, radians.
    pub yaw: f64,
    /// Full size along the box's own axes, metres.
    pub size: [f64; 3],
    pub friction: f64,
}

/// Side rails' thickness, the bin floor's and the floor's, metres.
const RAIL_M: f64 = 0.01;
const BIN_BASE_M: f64 = 0.03;
const FLOOR_M: f64 = 0.1;

/// The belt first, then its rails, the bin's floor and walls, the reject bin's, and the floor.
pub fn cell_boxes(scene: &Scene) -> Vec<CellBox> {
    let c = &scene.conveyor;
    let yaw = c.direction_deg.to_radians();
    let across = Vector3::new(-yaw.sin(), yaw.cos(), 0.0);
    let top = Vector3::from(c.centre_m);
    let mut boxes = vec![CellBox {
        role: Role::Belt,
        centre: top - Vector3::z() * (c.thickness_m / 2.0),
        yaw,
        size: [c.length_m, c.width_m, c.thickness_m],
        friction: c.friction,
    }];
    if c.rail_height_m > 0.0 {
        for side in [-1.0, 1.0] {
            boxes.push(CellBox {
                role: Role::Rail,
                centre: top
                    + across * (side * (c.width_m / 2.0 + RAIL_M / 2.0))
                    + Vector3::z() * (c.rail_height_m / 2.0 - c.thickness_m / 2.0),
                yaw,
                size: [c.length_m, RAIL_M, c.rail_height_m + c.thickness_m],
                friction: 0.3,
            });
        }
    }
    boxes.extend(bin_boxes(&scene.bin, Role::Bin));
    if let Some(reject) = &scene.reject_bin {
        boxes.extend(bin_boxes(reject, Role::RejectBin));
    }
    boxes.push(CellBox {
        role: Role::Floor,
        centre: Vector3::new(0.0, 0.0, scene.floor_z_m - FLOOR_M / 2.0),
        yaw: 0.0,
        size: [10.0, 10.0, FLOOR_M],
        friction: 0.7,
    });
    boxes
}

/// A bin's floor and its four walls.
fn bin_boxes(b: &BinConfig, role: Role) -> Vec<CellBox> {
    let floor_top = Vector3::from(b.centre_m);
    let [sx, sy, sz] = b.size_m;
    let w = b.wall_m;
    let bin = |centre, size| CellBox {
        role,
        centre,
        yaw: 0.0,
        size,
        friction: 0.6,
    };
    let mut boxes = vec![bin(
        floor_top - Vector3::z() * (BIN_BASE_M / 2.0),
        [sx + 2.0 * w, sy + 2.0 * w, BIN_BASE_M],
    )];
    for (dx, dy, size) in [
        (1.0, 0.0, [w, sy + 2.0 * w, sz]),
        (-1.0, 0.0, [w, sy + 2.0 * w, sz]),
        (0.0, 1.0, [sx, w, sz]),
        (0.0, -1.0, [sx, w, sz]),
    ] {
        let offset = Vector3::new(dx * (sx + w) / 2.0, dy * (sy + w) / 2.0, sz / 2.0);
        boxes.push(bin(floor_top + offset, size));
    }
    boxes
}

/// A bin's inside, world frame: min and max corners.
fn inside(b: &BinConfig) -> ([f64; 3], [f64; 3]) {
    let floor_top = Vector3::from(b.centre_m);
    let [sx, sy, sz] = b.size_m;
    (
        [floor_top.x - sx / 2.0, floor_top.y - sy / 2.0, floor_top.z],
        [
            floor_top.x + sx / 2.0,
            floor_top.y + sy / 2.0,
            floor_top.z + sz,
        ],
    )
}

/// Whether `p` is inside the walls of the bin whose inside is `(lo, hi)`; up to 0.15 m over
/// the rim still counts, for objects standing on a pile.
fn within((lo, hi): ([f64; 3], [f64; 3]), p: &Vector3<f64>) -> bool {
    (0..2).all(|k| p[k] >= lo[k] && p[k] <= hi[k]) && p.z >= lo[2] && p.z <= hi[2] + 0.15
}

fn insert(bodies: &mut RigidBodySet, colliders: &mut ColliderSet, b: &CellBox) -> ColliderHandle {
    let pose = Isometry3::from_parts(
        Translation3::from(b.centre),
        UnitQuaternion::from_euler_angles(0.0, 0.0, b.yaw),
    );
    let body = bodies.insert(RigidBodyBuilder::fixed().pose(pose_from_iso(&pose)));
    let [hx, hy, hz] = b.size.map(|s| (s / 2.0) as f32);
    let collider = ColliderBuilder::cuboid(hx, hy, hz)
        .friction(b.friction as f32)
        .user_data(b.role.tag());
    let collider = if b.role == Role::Belt {
        collider.active_hooks(ActiveHooks::MODIFY_SOLVER_CONTACTS)
    } else {
        collider
    };
    colliders.insert_with_parent(collider, body, bodies)
}

pub fn build(scene: &Scene, bodies: &mut RigidBodySet, colliders: &mut ColliderSet) -> Fixtures {
    let boxes = cell_boxes(scene);
    let handles: Vec<ColliderHandle> = boxes.iter().map(|b| insert(bodies, colliders, b)).collect();
    let belt = handles[0];
    let c = &scene.conveyor;
    let yaw = c.direction_deg.to_radians();
    let along = Vector3::new(yaw.cos(), yaw.sin(), 0.0);
    let top = Vector3::from(c.centre_m);
    let (hl, hw) = (c.length_m / 2.0, c.width_m / 2.0);
    Fixtures {
        belt,
        hooks: BeltHooks {
            belt,
            velocity: vector(&(along * c.speed_mps)),
        },
        speed_mps: c.speed_mps,
        bin_inside: inside(&scene.bin),
        reject_inside: scene.reject_bin.as_ref().map(inside),
        belt_top: (top, along, hl, hw),
    }
}

impl Fixtures {
    pub fn set_speed(&mut self, speed_mps: f64) {
        self.speed_mps = speed_mps;
        self.hooks.velocity = vector(&(self.belt_top.1 * speed_mps));
    }

    /// Whether an object's centre of mass is inside the bin's walls; up to 0.15 m over the rim
    /// still counts, for objects standing on a pile.
    pub fn in_bin(&self, p: &Vector3<f64>) -> bool {
        within(self.bin_inside, p)
    }

    /// As [`Fixtures::in_bin`], for the reject bin (never, where the scene has none).
    pub fn in_reject_bin(&self, p: &Vector3<f64>) -> bool {
        self.reject_inside.is_some_and(|b| within(b, p))
    }

    /// Whether `p` is over the belt's surface (within its length and width).
    pub fn over_belt(&self, p: &Vector3<f64>) -> bool {
        let (top, along, hl, hw) = self.belt_top;
        let d = p - top;
        let across = Vector3::new(-along.y, along.x, 0.0);
        d.dot(&along).abs() <= hl && d.dot(&across).abs() <= hw
    }

    pub fn belt_height(&self) -> f64 {
        self.belt_top.0.z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roles_survive_their_tags() {
        for role in [
            Role::Belt,
            Role::Rail,
            Role::Bin,
            Role::RejectBin,
            Role::Floor,
            Role::Robot(7),
            Role::Object(123),
        ] {
            assert_eq!(Role::from_tag(role.tag()), Some(role));
        }
        assert_eq!(Role::from_tag(0), None);
    }
}
