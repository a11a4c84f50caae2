//! The bin as a fill-level sensor sees it: a light beam across the bin along its rim, wired
//! to one of the controller's digital inputs where the scene fits one, broken by whatever
//! sticks out over the rim (the cell's own objects piled up, or the other parts of a line
//! that shares the bin). The `bin_full` fault heaps the bin to over its rim with such parts
//! until an operator empties it.

use super::World;
use crate::convert::pose_from_iso;
use crate::fixtures::Role;
use nalgebra::{Isometry3, Translation3};
use rapier3d::prelude::*;

/// How far over the rim a full bin's contents are heaped, metres: through the beam.
const HEAPED_OVER_RIM_M: f64 = 0.01;
/// How far the contents keep off the walls, metres.
const FILL_MARGIN_M: f64 = 0.005;

/// What fills the bin, and until when.
#[derive(Debug, Clone)]
pub(super) struct Fill {
    body: RigidBodyHandle,
    until_s: f64,
}

impl World {
    /// Fills the bin to just over its rim for `seconds`, on top of what is in it.
    pub(super) fn fill_bin(&mut self, seconds: f64) {
        let until_s = self.time_s() + seconds;
        if let Some(fill) = self.bin_fill.as_mut() {
            fill.until_s = fill.until_s.max(until_s);
            return;
        }
        let b = &self.scene.bin;
        let [sx, sy, sz] = b.size_m;
        let height = sz + HEAPED_OVER_RIM_M;
        let centre = Translation3::new(b.centre_m[0], b.centre_m[1], b.centre_m[2] + height / 2.0);
        let body = self
            .physics
            .bodies
            .insert(
                RigidBodyBuilder::fixed().pose(pose_from_iso(&Isometry3::from_parts(
                    centre,
                    nalgebra::UnitQuaternion::identity(),
                ))),
            );
        let half = |s: f64| ((s / 2.0 - FILL_MARGIN_M).max(0.005)) as f32;
        self.physics.colliders.insert_with_parent(
            ColliderBuilder::cuboid(half(sx), half(sy), (height / 2.0) as f32)
                .friction(0.6)
                .user_data(Role::Bin.tag()),
            body,
            &mut self.physics.bodies,
        );
        self.bin_fill = Some(Fill { body, until_s });
    }

    /// Empties the bin of what filled it, once its time has come, as an operator does.
    pub(super) fn empty_bin_due(&mut self) {
        let now = self.time_s() + 1e-9;
        if self.bin_fill.as_ref().is_some_and(|f| now >= f.until_s)
            && let Some(fill) = self.bin_fill.take()
        {
            self.physics.remove_body(fill.body);
        }
    }

    /// Whether the fill-level beam is broken: the bin filled, or an object in it sticking out
    /// over the rim.
    pub fn bin_full(&self) -> bool {
        let b = &self.scene.bin;
        let beam_z = b.centre_m[2] + b.size_m[2];
        let inside = |x: f64, y: f64| {
            (x - b.centre_m[0]).abs() <= b.size_m[0] / 2.0
                && (y - b.centre_m[1]).abs() <= b.size_m[1] / 2.0
        };
        self.bin_fill.is_some()
            || (0..self.objects.len()).any(|id| {
                let (Some(pose), Some((bottom, top))) =
                    (self.object_pose(id), self.object_z_range(id))
                else {
                    return false;
                };
                let p = pose.translation.vector;
                inside(p.x, p.y) && bottom < beam_z && top > beam_z
            })
    }

    /// The controller's standard digital inputs the world drives: the bin's fill-level
    /// sensor on the input the scene wires it to, if it fits one.
    pub fn digital_inputs(&self) -> u64 {
        match self.scene.bin.full_input {
            Some(input) if self.bin_full() => 1 << input,
            _ => 0,
        }
    }
}
