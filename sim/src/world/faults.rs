//! The scene's faults as the world meets them: each comes due at its time and takes effect on
//! what it breaks (the camera's stream or its depth, the gripper's next close or its grip on
//! what it holds, an object the tool is over, the belt's drive, the arm's next motion), with an
//! event at the moment it does, which is what a score measures detection and recovery from.

use super::World;
use super::drive::GripperCommand;
use crate::convert::vector;
use crate::rig::FingerDrive;
use crate::scene::faults::{FaultConfig, FaultKind};
use crate::truth::{EventKind, ObjectState};
use nalgebra::Vector3;

/// A grip slips once the object has been held this long with the arm under way, seconds: past
/// the lift, into the transfer.
const SLIP_AFTER_HELD_S: f64 = 2.5;
/// How long the fingers' grip gives, seconds: until what they held has fallen clear of the
/// robot, and at least the first of these, at most the second. Closing on it again while it
/// still falls between the fingers would fling it.
const SLIP_GIVE_S: f64 = 0.4;
const SLIP_GIVE_MAX_S: f64 = 2.0;
/// The tool is over an object when its centre is this near the object's in the belt plane,
/// metres, and at most `PUSH_ABOVE_M` above the object's top, with the arm all but still.
const PUSH_UNDER_M: f64 = 0.04;
const PUSH_ABOVE_M: f64 = 0.25;
const PUSH_STILL_RAD_PER_S: f64 = 0.05;
/// A pushed object lands at least this far from every other object's centre, metres.
const PUSH_CLEAR_M: f64 = 0.12;
/// How far round a pushed object's centre the belt must reach under it, metres.
const PUSH_FOOTPRINT_M: f64 = 0.06;

/// A fault still to come.
#[derive(Debug, Clone, PartialEq)]
struct Due {
    at_s: f64,
    config: FaultConfig,
}

/// The faults of one world: those to come, and what the ones that came left broken.
#[derive(Debug, Clone, Default)]
pub(super) struct Injector {
    /// Latest last, so the next due is popped from the end.
    due: Vec<Due>,
    /// Until when the camera sends nothing, sim seconds.
    camera_dark_until_s: Option<f64>,
    /// How many of the next close commands are lost (each gripper fault that came loses one).
    closes_to_lose: usize,
    /// Protective stops that came and wait for the arm to move.
    stops_to_trip: usize,
    /// Until when the depth has holes over the objects, and over what share of their pixels.
    depth_holes: Option<(f64, f64)>,
    /// Slips that came and wait for an object in hand; the object held now and since when;
    /// when the grip that gave comes back.
    slips_to_make: usize,
    held_since: Option<(usize, f64)>,
    /// The object that slipped, and the earliest and latest the grip comes back.
    slipping: Option<(usize, f64, f64)>,
    /// Pushes that came and wait for the tool to come over an object: distance and direction.
    pushes: Vec<(f64, f64)>,
}

impl Injector {
    pub(super) fn new(faults: &[FaultConfig]) -> Self {
        let mut due: Vec<Due> = faults
            .iter()
            .map(|config| Due {
                at_s: config.time_s(),
                config: config.clone(),
            })
            .collect();
        due.sort_by(|a, b| b.at_s.total_cmp(&a.at_s));
        Injector {
            due,
            ..Injector::default()
        }
    }
}

impl World {
    /// Fires every fault whose time has come.
    pub(super) fn fire_due_faults(&mut self) {
        let now = self.time_s() + 1e-9;
        while self.faults.due.last().is_some_and(|d| d.at_s <= now) {
            let Some(Due { config, .. }) = self.faults.due.pop() else {
                break;
            };
            match config.kind {
                FaultKind::CameraDropout => {
                    let seconds = config.duration_s.unwrap_or(0.0);
                    let until = self.time_s() + seconds;
                    let dark = self
                        .faults
                        .camera_dark_until_s
                        .map_or(until, |u| u.max(until));
                    self.faults.camera_dark_until_s = Some(dark);
                    self.lasting_fault_event(
                        config.kind,
                        format!("no frames for {seconds:.1} s"),
                        seconds,
                    );
                }
                // Its event comes when a close is lost, which may be long after.
                FaultKind::GripperNoClose => self.faults.closes_to_lose += 1,
                // It trips once the arm is under way.
                FaultKind::ProtectiveStop => self.faults.stops_to_trip += 1,
                FaultKind::DepthHoles => {
                    let seconds = config.duration_s.unwrap_or(0.0);
                    let share = config.share.unwrap_or(1.0);
                    self.faults.depth_holes = Some((self.time_s() + seconds, share));
                    self.lasting_fault_event(
                        config.kind,
                        format!(
                            "{:.0} % of each object's depth missing for {seconds:.1} s",
                            100.0 * share
                        ),
                        seconds,
                    );
                }
                FaultKind::GraspSlip => self.faults.slips_to_make += 1,
                FaultKind::BinFull => {
                    let seconds = config.duration_s.unwrap_or(0.0);
                    self.fill_bin(seconds);
                    self.lasting_fault_event(
                        config.kind,
                        format!("the bin heaped over its rim for {seconds:.1} s"),
                        seconds,
                    );
                }
                FaultKind::PersonEnters => {
                    let closest = config.closest_m.unwrap_or(1.0);
                    let stay = config.duration_s.unwrap_or(0.0);
                    let direction = config.approach_direction_rad();
                    let in_cell_s = self.send_person(direction, closest, stay);
                    self.lasting_fault_event(
                        config.kind,
                        format!(
                            "a person walks in from {:.0} deg to {closest:.2} m from the base, \
                             stays {stay:.1} s",
                            direction.to_degrees()
                        ),
                        in_cell_s,
                    );
                }
                FaultKind::ObjectPushed => self.faults.pushes.push((
                    config.distance_m.unwrap_or(0.0),
                    config.push_direction_rad(),
                )),
                FaultKind::BeltSpeed => {
                    let from = self.belt_speed();
                    let to = config.speed_mps.unwrap_or(0.0);
                    self.set_belt_speed(to);
                    self.fault_event(config.kind, format!("belt from {from:.3} to {to:.3} m/s"));
                }
            }
        }
    }

    /// Trips a protective stop that came while the arm was still, now that it moves.
    pub(super) fn trip_waiting_stop(&mut self) {
        if self.faults.stops_to_trip == 0
            || self.path_remaining_s() <= 0.0
            || self.protective_stop().is_some()
        {
            return;
        }
        self.faults.stops_to_trip -= 1;
        self.trip_protective_stop("an injected fault");
        self.fault_event(
            FaultKind::ProtectiveStop,
            "the safety input stopped the arm mid-move".into(),
        );
    }

    /// A held object slips once it has been held a while with the arm moving: the fingers'
    /// torque falls away, and comes back once the object has fallen clear, so the fingers
    /// close on nothing as a real gripper's do after a slip.
    pub(super) fn slip_waiting_grip(&mut self) {
        let now = self.time_s();
        if let Some((id, earliest, latest)) = self.faults.slipping {
            if now >= latest || (now >= earliest && !self.touches_robot(id)) {
                self.faults.slipping = None;
                self.drive_fingers(self.gripper);
            }
            return;
        }
        if self.faults.slips_to_make == 0 {
            return;
        }
        let held =
            (0..self.objects.len()).find(|&id| self.object_state(id) == Some(ObjectState::Held));
        let Some(id) = held else {
            self.faults.held_since = None;
            return;
        };
        let since = match self.faults.held_since {
            Some((h, since)) if h == id => since,
            _ => {
                self.faults.held_since = Some((id, now));
                now
            }
        };
        if now - since < SLIP_AFTER_HELD_S || self.path_remaining_s() <= 0.0 {
            return;
        }
        self.faults.slips_to_make -= 1;
        self.faults.held_since = None;
        self.faults.slipping = Some((id, now + SLIP_GIVE_S, now + SLIP_GIVE_MAX_S));
        for &f in &self.rig.fingers.clone() {
            let free = FingerDrive::Velocity {
                rad_per_s: 0.0,
                max_torque: 0.0,
            };
            self.rig
                .drive_finger(&mut self.physics.multibody_joints, f, free);
        }
        self.event(
            Some(id),
            EventKind::Fault {
                fault: FaultKind::GraspSlip,
                note: "the grip gave with the arm moving".into(),
                lasts_s: None,
            },
        );
    }

    /// Whether object `id` touches a link of the robot (the fingers, say).
    fn touches_robot(&self, id: usize) -> bool {
        self.touching(id)
            .into_iter()
            .any(|(other, _)| matches!(self.role(other), Some(crate::fixtures::Role::Robot(_))))
    }

    /// Pushes the object the open tool has come to a stop over, the way its fault drew, or the
    /// first way round from there that lands it on the belt clear of the others.
    pub(super) fn push_waiting_object(&mut self) {
        if self.faults.pushes.is_empty() || self.gripper != GripperCommand::Open {
            return;
        }
        let still = self
            .arm_velocity
            .iter()
            .all(|v| v.abs() < PUSH_STILL_RAD_PER_S);
        if !still {
            return;
        }
        let tcp = self.tcp_pose().translation.vector;
        let under = (0..self.objects.len()).find(|&id| {
            let (Some(pose), Some(top)) = (self.object_pose(id), self.object_top_z(id)) else {
                return false;
            };
            let p = pose.translation.vector;
            self.object_state(id) == Some(ObjectState::OnBelt)
                && (tcp.xy() - p.xy()).norm() < PUSH_UNDER_M
                && tcp.z > top
                && tcp.z - top < PUSH_ABOVE_M
        });
        let Some(id) = under else {
            return;
        };
        let (distance, drawn) = self.faults.pushes.remove(0);
        let Some(from) = self.object_pose(id).map(|p| p.translation.vector) else {
            return;
        };
        let others: Vec<Vector3<f64>> = (0..self.objects.len())
            .filter(|&o| o != id)
            .filter_map(|o| self.object_pose(o).map(|p| p.translation.vector))
            .collect();
        let landing = (0..12).find_map(|k| {
            let yaw = drawn + f64::from(k) * std::f64::consts::TAU / 12.0;
            let to = from + Vector3::new(yaw.cos(), yaw.sin(), 0.0) * distance;
            let clear = others
                .iter()
                .all(|o| (o.xy() - to.xy()).norm() >= PUSH_CLEAR_M);
            // Its whole footprint on the belt, not its centre on the edge.
            let on_belt = [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]
                .iter()
                .all(|[x, y]| {
                    let edge = to + Vector3::new(*x, *y, 0.0) * PUSH_FOOTPRINT_M;
                    self.fixtures.over_belt(&edge)
                });
            (clear && on_belt).then_some((to, yaw))
        });
        let note = match landing {
            Some((to, yaw)) => {
                if let Some(body) = self
                    .objects
                    .get(id)
                    .and_then(|o| self.physics.bodies.get_mut(o.body))
                {
                    // Lifted a millimetre so it does not start inside the belt.
                    let lifted = to + Vector3::z() * 0.001;
                    body.set_translation(vector(&lifted), true);
                    body.set_linvel(vector(&Vector3::zeros()), true);
                }
                format!(
                    "pushed {distance:.3} m toward {:.0} deg, from ({:.3}, {:.3}) to ({:.3}, {:.3})",
                    yaw.to_degrees(),
                    from.x,
                    from.y,
                    to.x,
                    to.y
                )
            }
            None => "no room on the belt to push it into: left where it was".to_string(),
        };
        self.event(
            Some(id),
            EventKind::Fault {
                fault: FaultKind::ObjectPushed,
                note,
                lasts_s: None,
            },
        );
    }

    /// Whether the depth has holes over the objects now, and over what share of their pixels.
    pub fn depth_holes_share(&self) -> Option<f64> {
        self.faults
            .depth_holes
            .filter(|(until, _)| self.time_s() < *until)
            .map(|(_, share)| share)
    }

    fn fault_event(&mut self, fault: FaultKind, note: String) {
        self.event(
            None,
            EventKind::Fault {
                fault,
                note,
                lasts_s: None,
            },
        );
    }

    /// The event of a fault that ends by itself, `seconds` after it took effect.
    fn lasting_fault_event(&mut self, fault: FaultKind, note: String, seconds: f64) {
        self.event(
            None,
            EventKind::Fault {
                fault,
                note,
                lasts_s: Some(seconds),
            },
        );
    }

    /// Whether the camera's stream is down now (an injected dropout), and until when.
    pub fn camera_dark_until(&self) -> Option<f64> {
        self.faults
            .camera_dark_until_s
            .filter(|until| self.time_s() < *until)
    }

    /// Whether `command` is a close that a due gripper fault loses; if so the fault is spent
    /// and its event told.
    pub(super) fn loses(&mut self, command: GripperCommand) -> bool {
        if !(self.faults.closes_to_lose > 0 && matches!(command, GripperCommand::Close { .. })) {
            return false;
        }
        self.faults.closes_to_lose -= 1;
        self.fault_event(
            FaultKind::GripperNoClose,
            "a close command lost: the fingers stay as they were".into(),
        );
        true
    }

    /// Faults still to come.
    pub fn faults_due(&self) -> usize {
        self.faults.due.len()
            + self.faults.closes_to_lose
            + self.faults.stops_to_trip
            + self.faults.slips_to_make
            + self.faults.pushes.len()
    }
}
