//! Ground truth, for scoring and labelling: every object's model, pose, state, extent and
//! contacts, the whole world's state at once, and its raw bits for determinism checks. The
//! cell never reads these to decide.

use super::World;
use crate::convert::iso_from_pose;
use crate::error::{Error, Result};
use crate::objects::ObjectModel;
use crate::truth::{GroundTruth, ObjectState, ObjectTruth, PoseRecord};
use nalgebra::Isometry3;
use rapier3d::prelude::ColliderHandle;

impl World {
    pub fn object_count(&self) -> usize {
        self.objects.len()
    }

    pub fn object_model(&self, id: usize) -> Option<&ObjectModel> {
        self.objects.get(id).map(|o| &o.model)
    }

    /// The object's name in reports, unique in the world: its instance, and for a second or
    /// later object of the same instance (two random blocks can draw the same bottle) `#2`,
    /// `#3` ... in the order they appeared.
    pub fn object_name(&self, id: usize) -> Option<String> {
        let instance = &self.objects.get(id)?.model.instance;
        let earlier = self.objects[..id]
            .iter()
            .filter(|o| &o.model.instance == instance)
            .count();
        Some(match earlier {
            0 => instance.clone(),
            k => format!("{instance}#{}", k + 1),
        })
    }

    pub fn object_pose(&self, id: usize) -> Option<Isometry3<f64>> {
        let obj = self.objects.get(id)?;
        self.physics
            .bodies
            .get(obj.body)
            .map(|b| iso_from_pose(b.position()))
    }

    pub fn object_state(&self, id: usize) -> Option<ObjectState> {
        self.objects.get(id).map(|o| o.settling.state)
    }

    /// Lowest and highest point of the object's collider, base-frame z, metres, part by part:
    /// a compound's own box is the union of its parts' boxes taken before rotation, and loose.
    pub fn object_z_range(&self, id: usize) -> Option<(f64, f64)> {
        let obj = self.objects.get(id)?;
        let collider = self.physics.colliders.get(obj.collider)?;
        let pose = collider.position();
        let (lo, hi) = match collider.shape().as_compound() {
            Some(compound) => compound.shapes().iter().fold(
                (f32::INFINITY, f32::NEG_INFINITY),
                |(lo, hi), (part_pose, part)| {
                    let aabb = part.compute_aabb(&(*pose * *part_pose));
                    (lo.min(aabb.mins.z), hi.max(aabb.maxs.z))
                },
            ),
            None => {
                let aabb = collider.compute_aabb();
                (aabb.mins.z, aabb.maxs.z)
            }
        };
        Some((f64::from(lo), f64::from(hi)))
    }

    /// Lowest point of the object's collider, base-frame z, metres.
    pub fn object_bottom_z(&self, id: usize) -> Option<f64> {
        self.object_z_range(id).map(|(lo, _)| lo)
    }

    /// Highest point of the object's collider, base-frame z, metres.
    pub fn object_top_z(&self, id: usize) -> Option<f64> {
        self.object_z_range(id).map(|(_, hi)| hi)
    }

    fn object_truth(&self, id: usize) -> Option<ObjectTruth> {
        let obj = self.objects.get(id)?;
        let body = self.physics.bodies.get(obj.body)?;
        let v = body.linvel();
        let w = body.angvel();
        Some(ObjectTruth {
            id,
            family: obj.model.family.clone(),
            instance: obj.model.instance.clone(),
            pose: PoseRecord::from(&iso_from_pose(body.position())),
            linvel_mps: [v.x, v.y, v.z].map(f64::from),
            angvel_radps: [w.x, w.y, w.z].map(f64::from),
            top_z_m: self.object_top_z(id)?,
            state: obj.settling.state,
        })
    }

    /// What object `id` touches now, and the contact force of each pair, newtons.
    pub fn contacts_of(&self, id: usize) -> Vec<(String, f64)> {
        self.touching(id)
            .into_iter()
            .filter_map(|(other, impulse)| {
                let role = self.role(other)?;
                Some((self.describe(role), impulse / self.dt()))
            })
            .collect()
    }

    /// What object `id` is in contact with now: each other collider, with the pair's impulse
    /// over the last step.
    pub(super) fn touching(&self, id: usize) -> Vec<(ColliderHandle, f64)> {
        let Some(obj) = self.objects.get(id) else {
            return Vec::new();
        };
        self.physics
            .narrow_phase
            .contact_pairs_with(obj.collider)
            .filter(|pair| pair.has_any_active_contact())
            .map(|pair| {
                let other = if pair.collider1 == obj.collider {
                    pair.collider2
                } else {
                    pair.collider1
                };
                (other, f64::from(pair.total_impulse_magnitude()))
            })
            .collect()
    }

    pub fn truth(&self) -> GroundTruth {
        GroundTruth {
            time_s: self.time_s(),
            objects: (0..self.objects.len())
                .filter_map(|i| self.object_truth(i))
                .collect(),
            tcp: PoseRecord::from(&self.tcp_pose()),
            joints_rad: self.joint_positions(),
            fingers_rad: self.finger_positions(),
            protective_stop: self.stop.clone(),
        }
    }

    /// Every body's pose and velocity as raw bits, for determinism checks.
    pub fn state_bits(&self) -> Vec<u32> {
        let mut bits = Vec::new();
        for (_, body) in self.physics.bodies.iter() {
            let p = body.position();
            let (t, r) = (p.translation, p.rotation);
            let (v, w) = (body.linvel(), body.angvel());
            bits.extend(
                [
                    t.x, t.y, t.z, r.x, r.y, r.z, r.w, v.x, v.y, v.z, w.x, w.y, w.z,
                ]
                .map(f32::to_bits),
            );
        }
        bits
    }

    /// A physics-side consistency check: everything finite.
    pub fn check_finite(&self) -> Result<()> {
        for (_, body) in self.physics.bodies.iter() {
            let p = body.position();
            if !(p.translation.is_finite() && p.rotation.is_finite()) {
                return Err(Error::Physics(format!(
                    "a body left the finite world at t = {:.3} s",
                    self.time_s()
                )));
            }
        }
        Ok(())
    }
}
