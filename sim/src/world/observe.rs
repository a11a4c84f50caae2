//! Reading each step's contacts: which robot contacts start, whether the arm stops itself, and
//! each object's state. The rules are plain functions of what touched what, so that they are
//! tested on their own; [`World::observe`] gathers the contacts and applies them.

use super::World;
use super::drive::{ArmCommand, GripperCommand};
use crate::fixtures::Role;
use crate::truth::{EventKind, ObjectState};
use rapier3d::prelude::ColliderHandle;

/// A state must hold this long before it counts (a bounce is not a landing).
pub const SETTLE_S: f64 = 0.05;

/// An object's centre this far below the floor has left the cell, metres.
const LOST_BELOW_FLOOR_M: f64 = 0.5;

/// What touched an object during the last step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(super) struct Touches {
    /// One bit per finger.
    pub fingers: u8,
    pub belt: bool,
    pub rail: bool,
    pub bin: bool,
    pub reject_bin: bool,
    pub floor: bool,
    pub object: bool,
}

/// Which bin's walls an object's centre of mass is inside, if either's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Inside {
    Bin,
    RejectBin,
}

/// The state an object's contacts put it in this step. Two fingers and no support is held; in
/// a bin counts once it touches that bin or what lies there, or has come to rest; a fixture
/// underneath names the state; resting on nothing known is elsewhere.
pub(super) fn state_from(t: &Touches, inside: Option<Inside>, sleeping: bool) -> ObjectState {
    let supported = t.belt || t.rail || t.bin || t.reject_bin || t.floor;
    let settled = t.object || sleeping;
    if t.fingers.count_ones() >= 2 && !supported {
        ObjectState::Held
    } else if inside == Some(Inside::Bin) && (t.bin || settled) {
        ObjectState::InBin
    } else if inside == Some(Inside::RejectBin) && (t.reject_bin || settled) {
        ObjectState::InRejectBin
    } else if t.floor {
        ObjectState::OnFloor
    } else if t.belt || t.rail {
        ObjectState::OnBelt
    } else if t.object || sleeping || t.bin || t.reject_bin {
        ObjectState::Elsewhere
    } else {
        ObjectState::Moving
    }
}

/// An object's state as it settles: what the contacts say becomes the state once they have
/// said it for [`SETTLE_S`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Settling {
    pub state: ObjectState,
    candidate: ObjectState,
    since_step: u64,
}

impl Settling {
    pub fn new(step: u64) -> Self {
        Settling {
            state: ObjectState::Moving,
            candidate: ObjectState::Moving,
            since_step: step,
        }
    }

    /// Takes this step's observation; returns the change `(from, to)` when one has settled.
    pub fn observe(
        &mut self,
        observed: ObjectState,
        step: u64,
        settle_steps: u64,
    ) -> Option<(ObjectState, ObjectState)> {
        if observed != self.candidate {
            self.candidate = observed;
            self.since_step = step;
        }
        let steady = step - self.since_step >= settle_steps;
        if !steady || self.candidate == self.state {
            return None;
        }
        let from = std::mem::replace(&mut self.state, self.candidate);
        Some((from, self.state))
    }
}

/// Leaving the fingers while they are still closed is a slip; set down onto something while
/// gripped is not one, nor is falling from an open gripper.
pub(super) fn is_slip(from: ObjectState, to: ObjectState, gripper_closed: bool) -> bool {
    from == ObjectState::Held && to == ObjectState::Moving && gripper_closed
}

/// Whether a contact on a robot link counts towards a protective stop. Fingers are meant to
/// press on objects; anything else pressing on the robot, and a finger pressing on a fixture,
/// is a collision.
pub(super) fn counts_for_stop(on_finger: bool, other: Role) -> bool {
    other.is_fixture() || other == Role::Person || !on_finger
}

impl World {
    pub(super) fn role(&self, h: ColliderHandle) -> Option<Role> {
        self.physics
            .colliders
            .get(h)
            .and_then(|c| Role::from_tag(c.user_data))
    }

    pub(super) fn describe(&self, role: Role) -> String {
        match role {
            Role::Belt => "belt".into(),
            Role::Rail => "belt rail".into(),
            Role::Bin => "bin".into(),
            Role::RejectBin => "reject bin".into(),
            Role::Floor => "floor".into(),
            Role::Person => "person".into(),
            Role::Robot(i) => self.rig.model.bodies[i].link.clone(),
            Role::Object(i) => format!("object {i} ({})", self.objects[i].model.instance),
        }
    }

    fn finger_of(&self, body: usize) -> Option<usize> {
        self.rig
            .fingers
            .iter()
            .position(|&d| self.rig.dofs[d].body == body)
    }

    /// The roles of a contact pair's colliders, when both are the world's.
    pub(super) fn roles(&self, a: ColliderHandle, b: ColliderHandle) -> Option<(Role, Role)> {
        Some((self.role(a)?, self.role(b)?))
    }

    /// Reads the step's contacts: protective stops, robot contacts, and each object's state.
    pub(super) fn observe(&mut self) {
        let dt = self.dt();
        let mut touches = vec![Touches::default(); self.objects.len()];
        let mut stop: Option<(Role, Role, f64)> = None;
        let mut robot_contacts = Vec::new();
        for pair in self.physics.narrow_phase.contact_pairs() {
            if !pair.has_any_active_contact() {
                continue;
            }
            let Some((a, b)) = self.roles(pair.collider1, pair.collider2) else {
                continue;
            };
            for (me, other) in [(a, b), (b, a)] {
                match (me, other) {
                    (Role::Object(i), Role::Robot(body)) => {
                        if let Some(f) = self.finger_of(body) {
                            touches[i].fingers |= 1 << f;
                        }
                    }
                    (Role::Object(i), Role::Belt) => touches[i].belt = true,
                    (Role::Object(i), Role::Rail) => touches[i].rail = true,
                    (Role::Object(i), Role::Bin) => touches[i].bin = true,
                    (Role::Object(i), Role::RejectBin) => touches[i].reject_bin = true,
                    (Role::Object(i), Role::Floor) => touches[i].floor = true,
                    (Role::Object(i), Role::Object(_)) => touches[i].object = true,
                    (Role::Robot(body), other) => {
                        let finger = self.finger_of(body).is_some();
                        if counts_for_stop(finger, other) {
                            let force = f64::from(pair.total_impulse_magnitude()) / dt;
                            if force > self.scene.robot.protective_stop_force_n
                                && stop.is_none_or(|(_, _, f)| force > f)
                            {
                                stop = Some((me, other, force));
                            }
                        }
                        if !(finger && matches!(other, Role::Object(_))) {
                            robot_contacts.push((pair.collider1, pair.collider2));
                        }
                    }
                    _ => {}
                }
            }
        }
        self.report_new_robot_contacts(robot_contacts);
        if let Some((link, other, force)) = stop
            && self.stop.is_none()
        {
            let (link, other) = (self.describe(link), self.describe(other));
            self.stop = Some(format!("{link} hit the {other} with {force:.0} N"));
            let q = self.rig.arm_positions(&self.physics.multibody_joints);
            self.arm = ArmCommand::Hold(q);
            self.event(
                None,
                EventKind::ProtectiveStop {
                    link,
                    other,
                    force_n: force,
                },
            );
        }
        let settle_steps = (SETTLE_S / dt).ceil() as u64;
        let closed = matches!(self.gripper, GripperCommand::Close { .. });
        for (i, touch) in touches.iter().enumerate() {
            let observed = self.state_of(i, touch);
            let step = self.steps;
            let Some((from, to)) = self.objects[i]
                .settling
                .observe(observed, step, settle_steps)
            else {
                continue;
            };
            self.event(Some(i), EventKind::StateChanged { from, to });
            if to == ObjectState::Lost {
                // Nothing brings it back: stepping it on through an empty world only costs.
                if let Some(body) = self.physics.bodies.get_mut(self.objects[i].body) {
                    body.set_enabled(false);
                }
            }
            if is_slip(from, to, closed) {
                self.event(Some(i), EventKind::Slipped);
            }
        }
    }

    /// Events for the robot contacts that began this step; `contacts` becomes the set to
    /// compare the next step with.
    fn report_new_robot_contacts(&mut self, mut contacts: Vec<(ColliderHandle, ColliderHandle)>) {
        for &(c1, c2) in &contacts {
            if self.robot_contacts.contains(&(c1, c2)) {
                continue;
            }
            let Some((a, b)) = self.roles(c1, c2) else {
                continue;
            };
            let (link, other) = if matches!(a, Role::Robot(_)) {
                (a, b)
            } else {
                (b, a)
            };
            let kind = EventKind::RobotContact {
                link: self.describe(link),
                other: self.describe(other),
            };
            let object = match other {
                Role::Object(i) => Some(i),
                _ => None,
            };
            self.event(object, kind);
        }
        contacts.dedup();
        self.robot_contacts = contacts;
    }

    fn state_of(&self, i: usize, touches: &Touches) -> ObjectState {
        let Some(body) = self.physics.bodies.get(self.objects[i].body) else {
            return ObjectState::Moving;
        };
        let centre = crate::convert::vector3(body.center_of_mass());
        if !body.is_enabled() || centre.z < self.scene.floor_z_m - LOST_BELOW_FLOOR_M {
            return ObjectState::Lost;
        }
        let inside = if self.fixtures.in_bin(&centre) {
            Some(Inside::Bin)
        } else if self.fixtures.in_reject_bin(&centre) {
            Some(Inside::RejectBin)
        } else {
            None
        };
        state_from(touches, inside, body.is_sleeping())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ObjectState::*;

    fn touching(f: impl FnOnce(&mut Touches)) -> Touches {
        let mut t = Touches::default();
        f(&mut t);
        t
    }

    #[test]
    fn contacts_name_the_state() {
        let two_fingers = touching(|t| t.fingers = 0b101);
        assert_eq!(state_from(&two_fingers, None, false), Held);
        let one_finger = touching(|t| t.fingers = 0b001);
        assert_eq!(
            state_from(&one_finger, None, false),
            Moving,
            "one finger holds nothing"
        );
        let pinched_on_belt = touching(|t| {
            t.fingers = 0b011;
            t.belt = true;
        });
        assert_eq!(
            state_from(&pinched_on_belt, None, false),
            OnBelt,
            "still supported"
        );
        let rail = touching(|t| t.rail = true);
        assert_eq!(state_from(&rail, None, false), OnBelt);
        let floor = touching(|t| {
            t.floor = true;
            t.belt = true;
        });
        assert_eq!(
            state_from(&floor, None, false),
            OnFloor,
            "the floor wins over the belt"
        );
        let on_another = touching(|t| t.object = true);
        assert_eq!(state_from(&on_another, None, false), Elsewhere);
        assert_eq!(
            state_from(&on_another, Some(Inside::Bin), false),
            InBin,
            "on the pile in the bin"
        );
        assert_eq!(
            state_from(&Touches::default(), Some(Inside::Bin), false),
            Moving,
            "falling into the bin"
        );
        assert_eq!(
            state_from(&Touches::default(), Some(Inside::Bin), true),
            InBin,
            "at rest in the bin"
        );
        let on_rim = touching(|t| t.bin = true);
        assert_eq!(
            state_from(&on_rim, None, false),
            Elsewhere,
            "on the bin's rim, outside"
        );
        assert_eq!(state_from(&Touches::default(), None, false), Moving);
        let reject_floor = touching(|t| t.reject_bin = true);
        assert_eq!(
            state_from(&reject_floor, Some(Inside::RejectBin), false),
            InRejectBin,
            "carried off the belt's end into the reject bin"
        );
        assert_eq!(
            state_from(&reject_floor, None, false),
            Elsewhere,
            "on the reject bin's rim"
        );
        assert_eq!(
            state_from(&reject_floor, Some(Inside::Bin), false),
            Elsewhere,
            "touching the reject bin does not count for the other"
        );
    }

    #[test]
    fn a_state_counts_once_it_has_held() {
        let mut s = Settling::new(0);
        // A bounce: on the belt for two steps, then in the air again.
        assert_eq!(s.observe(OnBelt, 1, 3), None);
        assert_eq!(s.observe(OnBelt, 2, 3), None);
        assert_eq!(s.observe(Moving, 3, 3), None);
        assert_eq!(s.state, Moving);
        // A landing.
        for step in 4..7 {
            assert_eq!(s.observe(OnBelt, step, 3), None);
        }
        assert_eq!(s.observe(OnBelt, 7, 3), Some((Moving, OnBelt)));
        assert_eq!(s.observe(OnBelt, 8, 3), None, "reported once");
    }

    #[test]
    fn only_falling_from_closed_fingers_is_a_slip() {
        assert!(is_slip(Held, Moving, true));
        assert!(!is_slip(Held, Moving, false), "released");
        assert!(!is_slip(Held, OnBelt, true), "set down");
        assert!(!is_slip(OnBelt, Moving, true));
    }

    #[test]
    fn fingers_may_press_on_objects_but_nothing_may_press_on_the_arm() {
        assert!(!counts_for_stop(true, Role::Object(0)));
        assert!(counts_for_stop(true, Role::Belt));
        assert!(counts_for_stop(false, Role::Object(0)));
        assert!(counts_for_stop(false, Role::Bin));
    }
}
