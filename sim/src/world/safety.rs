//! The cell's protective zone as its safety scanner watches it: a person who walks in is a
//! moving body on the floor, seen at their distance from the robot's base; within the
//! scanner's warning field the controller runs the arm at reduced speed, within its
//! protective field it halts the arm on its path (a safeguard stop), and the arm goes on as
//! they step back out, as a UR with speed and separation monitoring wired to its safety inputs
//! does (automatic reset). Nothing is asked of the program: a move under way is slowed or
//! paused, not ended.

use super::World;
use super::drive::SpeedFraction;
use crate::convert::vector;
use nalgebra::{Point2, Vector3};
use rapier3d::prelude::*;
use twinpick_robot::dashboard::SafetyMode;

/// A person as the scanner and the physics meet them: an upright capsule, metres.
const PERSON_RADIUS_M: f64 = 0.25;
const PERSON_HEIGHT_M: f64 = 1.75;
/// Where a person starts and ends, from the base's axis, metres: outside every field.
const OUTSIDE_M: f64 = 5.0;
/// Walking speed, m/s: the approach speed ISO 13855 sets for a body walking in.
const WALK_MPS: f64 = 1.6;

/// One person's walk: in from outside, a stay at the closest point, back out.
#[derive(Debug, Clone)]
struct Walk {
    body: RigidBodyHandle,
    from: Point2<f64>,
    closest: Point2<f64>,
    started_s: f64,
    walk_s: f64,
    stay_s: f64,
}

impl Walk {
    /// Where the person's axis is at `t`, and whether the walk is over.
    fn at(&self, t: f64) -> (Point2<f64>, bool) {
        let into = t - self.started_s;
        let along = |s: f64| self.from + (self.closest - self.from) * s.clamp(0.0, 1.0);
        if into < self.walk_s {
            (along(into / self.walk_s), false)
        } else if into < self.walk_s + self.stay_s {
            (self.closest, false)
        } else {
            let back = (into - self.walk_s - self.stay_s) / self.walk_s;
            (along(1.0 - back), back >= 1.0)
        }
    }
}

/// What the scanner sees and what it makes the controller do.
#[derive(Debug, Clone)]
pub(super) struct Zone {
    walks: Vec<Walk>,
    mode: SafetyMode,
    /// The fraction of their planned speed the safety inputs let paths run at.
    fraction: SpeedFraction,
    /// Path time the arm has not run for the scanner's sake: what slowing and stopping cost.
    slowed_s: f64,
}

impl Zone {
    pub fn new() -> Zone {
        Zone {
            walks: Vec::new(),
            mode: SafetyMode::Normal,
            fraction: SpeedFraction::FULL,
            slowed_s: 0.0,
        }
    }

    /// The safety inputs' share of the arm's speed now.
    pub fn fraction(&self) -> f64 {
        self.fraction.now
    }
}

impl World {
    /// Sends a person walking in from `direction_rad` (about the base's vertical, from its
    /// +x) to `closest_m` from the base's axis, to stay `stay_s` and walk back out; returns
    /// how long they are in the cell, seconds.
    pub(super) fn send_person(&mut self, direction_rad: f64, closest_m: f64, stay_s: f64) -> f64 {
        let heading = nalgebra::Vector2::new(direction_rad.cos(), direction_rad.sin());
        let from = Point2::origin() + heading * OUTSIDE_M;
        let closest = Point2::origin() + heading * (closest_m + PERSON_RADIUS_M);
        let z = self.scene.floor_z_m + PERSON_HEIGHT_M / 2.0;
        let body = self.physics.bodies.insert(
            RigidBodyBuilder::kinematic_position_based()
                .translation(vector(&Vector3::new(from.x, from.y, z))),
        );
        let half_cylinder = (PERSON_HEIGHT_M / 2.0 - PERSON_RADIUS_M) as f32;
        self.physics.colliders.insert_with_parent(
            ColliderBuilder::capsule_z(half_cylinder, PERSON_RADIUS_M as f32)
                .user_data(crate::fixtures::Role::Person.tag()),
            body,
            &mut self.physics.bodies,
        );
        let walk_s = (from - closest).norm() / WALK_MPS;
        self.safety.walks.push(Walk {
            body,
            from,
            closest,
            started_s: self.time_s(),
            walk_s,
            stay_s,
        });
        2.0 * walk_s + stay_s
    }

    /// Moves the people to where their walks put them by the end of this step, and removes
    /// those whose walks are over.
    pub(super) fn walk_people(&mut self) {
        let t = self.time_s() + self.dt();
        let z = self.scene.floor_z_m + PERSON_HEIGHT_M / 2.0;
        let mut gone = Vec::new();
        for (k, walk) in self.safety.walks.iter().enumerate() {
            let (p, over) = walk.at(t);
            if over {
                gone.push(k);
            } else if let Some(body) = self.physics.bodies.get_mut(walk.body) {
                body.set_next_kinematic_translation(vector(&Vector3::new(p.x, p.y, z)));
            }
        }
        for k in gone.into_iter().rev() {
            let walk = self.safety.walks.remove(k);
            self.physics.remove_body(walk.body);
        }
    }

    fn following(&self) -> bool {
        self.path_remaining_s() > 0.0
    }

    /// The nearest person's distance from the base's axis to their nearest side, metres.
    pub fn nearest_person_m(&self) -> Option<f64> {
        self.safety
            .walks
            .iter()
            .filter_map(|w| self.physics.bodies.get(w.body))
            .map(|b| {
                let p = b.translation();
                (f64::from(p.x).hypot(f64::from(p.y)) - PERSON_RADIUS_M).max(0.0)
            })
            .min_by(f64::total_cmp)
    }

    /// The scanner's reading after a step: the safety mode its fields put the controller in,
    /// the speed the arm may run at, and an event where the mode changes.
    pub(super) fn watch_zone(&mut self) {
        let dt = self.dt();
        if self.following() {
            self.safety.slowed_s += dt * (1.0 - self.safety.fraction.now);
        }
        let scanner = self.scene.robot.scanner;
        let nearest = self.nearest_person_m();
        let (mode, fraction) = match nearest {
            Some(d) if d < scanner.stop_within_m => (SafetyMode::SafeguardStop, 0.0),
            Some(d) if d < scanner.reduced_within_m => (SafetyMode::Reduced, scanner.reduced_speed),
            _ => (SafetyMode::Normal, 1.0),
        };
        self.safety.fraction.target = fraction;
        self.safety.fraction.ramp(dt);
        if mode != self.safety.mode {
            self.safety.mode = mode;
            let separation_m = nearest.unwrap_or(f64::INFINITY);
            self.event(
                None,
                crate::truth::EventKind::SafetyMode {
                    mode: mode.name().to_string(),
                    separation_m: if separation_m.is_finite() {
                        Some(separation_m)
                    } else {
                        None
                    },
                    slowed_s: self.safety.slowed_s,
                },
            );
        }
    }

    /// The safety mode the scanner's fields hold the controller in: normal, reduced, or a
    /// safeguard stop.
    pub fn scanner_mode(&self) -> SafetyMode {
        self.safety.mode
    }

    /// The share of their planned speed the scanner lets paths run at now: 1, the reduced
    /// speed, or 0 in a safeguard stop, ramped between.
    pub fn scanner_speed(&self) -> f64 {
        self.safety.fraction()
    }

    /// Path time the arm has lost to the scanner so far, seconds.
    pub fn slowed_s(&self) -> f64 {
        self.safety.slowed_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_walk_goes_in_stays_and_comes_back_out() {
        let walk = Walk {
            body: RigidBodyHandle::invalid(),
            from: Point2::new(-5.0, 0.0),
            closest: Point2::new(-1.0, 0.0),
            started_s: 10.0,
            walk_s: 2.5,
            stay_s: 4.0,
        };
        let x = |t: f64| walk.at(t).0.x;
        assert_eq!(x(10.0), -5.0);
        assert!((x(11.25) + 3.0).abs() < 1e-12);
        assert_eq!(x(13.0), -1.0);
        assert_eq!(x(16.4), -1.0);
        assert!((x(17.75) + 3.0).abs() < 1e-12);
        assert!(!walk.at(18.9).1 && walk.at(19.0).1);
    }
}
