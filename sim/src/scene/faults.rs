//! Faults the twin injects while it runs, as a production cell meets them: the camera stops
//! sending frames for a while, its depth has holes over the objects, the gripper's close
//! command is lost once, a held object slips out, an object is pushed after the cell saw it,
//! the belt stops, restarts or changes speed, the safety input stops the arm mid-move, a
//! person walks into the cell's protective zone and out again. Each
//! comes at a set time or at one drawn from its own seed in a window, so a scenario's trials
//! meet it at different moments of their cycles.

use crate::error::{Result, bad_field};
use serde::{Deserialize, Serialize};
use std::path::Path;
use twinpick_rng::SplitMix64;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// No frames for `duration_s`: a capture in that time fails as a stalled stream's does.
    CameraDropout,
    /// The first close command at or after the fault's time is lost: the fingers stay open.
    GripperNoClose,
    /// The belt is set to `speed_mps` (0 stops it).
    BeltSpeed,
    /// The safety input trips a protective stop during the first arm motion at or after the
    /// fault's time (a light curtain, a door), as a controller's wired input would.
    ProtectiveStop,
    /// For `duration_s`, the depth image has holes over the objects: `share` of each object's
    /// pixels, in blocks, read no depth (a dark or shiny surface, sunlight on the belt).
    DepthHoles,
    /// The first object held 2.5 s while the arm moves, at or after the fault's time,
    /// slips out: the fingers' grip gives for a moment (a pressure drop), then closes on
    /// nothing.
    GraspSlip,
    /// The first object the tool comes over at or after the fault's time (the cell about to go
    /// down to it) is pushed `distance_m` across the belt, as a jam or a hand would.
    ObjectPushed,
    /// A person walks from outside the cell toward the robot's base, to `closest_m` from it,
    /// stays there `duration_s` and walks back out, at a walking speed; the safety scanner
    /// round the base sees them (the scene's `[robot.scanner]`).
    PersonEnters,
    /// The bin fills to its rim for `duration_s` (other parts of the line, a bin not
    /// emptied), then an operator empties it; its fill-level sensor says so meanwhile.
    BinFull,
}

impl FaultKind {
    /// The name scenario files and reports give it.
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::CameraDropout => "camera_dropout",
            FaultKind::GripperNoClose => "gripper_no_close",
            FaultKind::BeltSpeed => "belt_speed",
            FaultKind::ProtectiveStop => "protective_stop",
            FaultKind::DepthHoles => "depth_holes",
            FaultKind::GraspSlip => "grasp_slip",
            FaultKind::ObjectPushed => "object_pushed",
            FaultKind::PersonEnters => "person_enters",
            FaultKind::BinFull => "bin_full",
        }
    }
}

/// One `[[fault]]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultConfig {
    pub kind: FaultKind,
    /// When it comes, sim seconds; or give `between_s` instead.
    #[serde(default)]
    pub at_s: Option<f64>,
    /// A window the time is drawn from, uniformly, with `seed`.
    #[serde(default)]
    pub between_s: Option<[f64; 2]>,
    #[serde(default)]
    pub seed: u64,
    /// `camera_dropout`, `depth_holes`, `bin_full`: how long it lasts; `person_enters`: how
    /// long the person stays at their closest, seconds.
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// `belt_speed`: the belt's speed from then on, m/s.
    #[serde(default)]
    pub speed_mps: Option<f64>,
    /// `depth_holes`: the share of each object's pixels that read no depth, above 0, at most 1.
    #[serde(default)]
    pub share: Option<f64>,
    /// `object_pushed`: how far the object is pushed, metres.
    #[serde(default)]
    pub distance_m: Option<f64>,
    /// `person_enters`: how near the robot's base the person comes, metres (their nearest
    /// side, in the floor's plane).
    #[serde(default)]
    pub closest_m: Option<f64>,
}

/// The longest dropout or spell of holes a scene may ask for, seconds.
const MAX_DROPOUT_S: f64 = 600.0;
/// The farthest push: about the belt's half width.
const MAX_PUSH_M: f64 = 0.3;
/// How near a person may come, metres: from beside the base to the scanner's reach.
const CLOSEST_PERSON_M: [f64; 2] = [0.3, 4.0];

/// A field only some kinds read: given, finite and `valid` where `kind` (its name, and whether
/// it reads the field) reads it, absent where it does not.
fn kind_field(
    path: &Path,
    field: &str,
    (kind, reads): (&str, bool),
    value: Option<f64>,
    valid: impl Fn(f64) -> bool,
    expected: &str,
    meaning: &str,
) -> Result<()> {
    let name = field.rsplit('.').next().unwrap_or(field);
    match (value, reads) {
        (Some(v), true) if v.is_finite() && valid(v) => Ok(()),
        (Some(v), true) => Err(bad_field(
            path,
            field,
            format!("expected {expected}, got {v}"),
        )),
        (None, true) => Err(bad_field(
            path,
            field,
            format!("a {kind} fault needs {name}, {meaning}"),
        )),
        (Some(_), false) => Err(bad_field(
            path,
            field,
            format!("a {kind} fault does not read {name}"),
        )),
        (None, false) => Ok(()),
    }
}

impl FaultConfig {
    /// Checks `fault[index]`: one time given, and exactly the fields its kind reads.
    pub fn validate(&self, path: &Path, index: usize) -> Result<()> {
        let field = |f: &str| format!("fault[{index}].{f}");
        let kind = self.kind.name();
        match (self.at_s, self.between_s) {
            (Some(t), None) if t.is_finite() && t >= 0.0 => {}
            (Some(t), None) => {
                return Err(bad_field(
                    path,
                    field("at_s"),
                    format!("expected a time >= 0, got {t}"),
                ));
            }
            (None, Some([a, b])) if a.is_finite() && b.is_finite() && 0.0 <= a && a <= b => {}
            (None, Some([a, b])) => {
                return Err(bad_field(
                    path,
                    field("between_s"),
                    format!(
                        "expected [earliest, latest] with 0 <= earliest <= latest, got [{a}, {b}]"
                    ),
                ));
            }
            (Some(_), Some(_)) => {
                return Err(bad_field(
                    path,
                    field("between_s"),
                    "expected either at_s or between_s, not both",
                ));
            }
            (None, None) => {
                return Err(bad_field(
                    path,
                    field("at_s"),
                    format!("a {kind} fault needs a time: at_s, or a window between_s"),
                ));
            }
        }
        kind_field(
            path,
            &field("duration_s"),
            (
                kind,
                matches!(
                    self.kind,
                    FaultKind::CameraDropout
                        | FaultKind::DepthHoles
                        | FaultKind::PersonEnters
                        | FaultKind::BinFull
                ),
            ),
            self.duration_s,
            |d| d > 0.0 && d <= MAX_DROPOUT_S,
            &format!("a duration above 0 and at most {MAX_DROPOUT_S} s"),
            "how long it lasts",
        )?;
        kind_field(
            path,
            &field("share"),
            (kind, self.kind == FaultKind::DepthHoles),
            self.share,
            |s| s > 0.0 && s <= 1.0,
            "a share above 0 and at most 1",
            "the share of each object's pixels that read no depth",
        )?;
        kind_field(
            path,
            &field("distance_m"),
            (kind, self.kind == FaultKind::ObjectPushed),
            self.distance_m,
            |d| d > 0.0 && d <= MAX_PUSH_M,
            &format!("a distance above 0 and at most {MAX_PUSH_M} m"),
            "how far the object is pushed",
        )?;
        let [nearest, farthest] = CLOSEST_PERSON_M;
        kind_field(
            path,
            &field("closest_m"),
            (kind, self.kind == FaultKind::PersonEnters),
            self.closest_m,
            |d| (nearest..=farthest).contains(&d),
            &format!("a distance from {nearest} to {farthest} m"),
            "how near the robot's base the person comes",
        )?;
        kind_field(
            path,
            &field("speed_mps"),
            (kind, self.kind == FaultKind::BeltSpeed),
            self.speed_mps,
            |v| v.abs() <= 2.0,
            "a speed of at most 2 m/s either way",
            "the belt's new speed (0 stops it)",
        )?;
        Ok(())
    }

    /// When the fault comes, sim seconds: its time, or the one its seed draws in its window.
    pub fn time_s(&self) -> f64 {
        match (self.at_s, self.between_s) {
            (Some(t), _) => t,
            (None, Some([a, b])) => SplitMix64::new(self.seed).between(a, b),
            (None, None) => 0.0,
        }
    }

    /// `object_pushed`: which way, radians about the vertical, drawn from the seed apart from
    /// the time (a fault at a set time still pushes the way its seed says).
    pub fn push_direction_rad(&self) -> f64 {
        let mut draw = SplitMix64::new(self.seed ^ 0x7075_7368);
        draw.between(-std::f64::consts::PI, std::f64::consts::PI)
    }

    /// `person_enters`: from which way the person comes, radians about the vertical from the
    /// base's +x (toward the belt): drawn from the seed within 60 degrees of straight behind
    /// the base, the side a cell leaves open for people.
    pub fn approach_direction_rad(&self) -> f64 {
        let mut draw = SplitMix64::new(self.seed ^ 0x7061_7468);
        std::f64::consts::PI + draw.between(-1.0, 1.0) * std::f64::consts::FRAC_PI_3
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<FaultConfig> {
        let fault: FaultConfig = twinpick_files::parse_toml(Path::new("f.toml"), text)?;
        fault.validate(Path::new("f.toml"), 0)?;
        Ok(fault)
    }

    #[test]
    fn each_kind_reads_its_own_fields_and_refuses_the_others() {
        let ok = parse("kind = \"camera_dropout\"\nat_s = 3.0\nduration_s = 2.0").unwrap();
        assert_eq!(ok.time_s(), 3.0);
        parse("kind = \"belt_speed\"\nat_s = 3.0\nspeed_mps = 0.0").unwrap();
        parse("kind = \"gripper_no_close\"\nat_s = 0.0").unwrap();
        parse("kind = \"depth_holes\"\nat_s = 1.0\nduration_s = 2.0\nshare = 0.5").unwrap();
        parse("kind = \"grasp_slip\"\nat_s = 1.0").unwrap();
        parse("kind = \"bin_full\"\nat_s = 1.0\nduration_s = 9.0").unwrap();
        parse("kind = \"object_pushed\"\nat_s = 1.0\ndistance_m = 0.1").unwrap();
        parse("kind = \"person_enters\"\nat_s = 1.0\nduration_s = 5.0\nclosest_m = 1.0").unwrap();
        for (text, field, says) in [
            (
                "kind = \"camera_dropout\"\nat_s = 3.0",
                "duration_s",
                "needs duration_s",
            ),
            (
                "kind = \"gripper_no_close\"\nat_s = 1.0\nduration_s = 2.0",
                "duration_s",
                "does not read duration_s",
            ),
            (
                "kind = \"camera_dropout\"\nat_s = 1.0\nduration_s = 2.0\nspeed_mps = 0.1",
                "speed_mps",
                "does not read speed_mps",
            ),
            (
                "kind = \"belt_speed\"\nat_s = 1.0",
                "speed_mps",
                "needs speed_mps",
            ),
            (
                "kind = \"belt_speed\"\nat_s = 1.0\nspeed_mps = 3.0",
                "speed_mps",
                "at most 2",
            ),
            (
                "kind = \"depth_holes\"\nat_s = 1.0\nduration_s = 2.0",
                "share",
                "needs share",
            ),
            (
                "kind = \"depth_holes\"\nat_s = 1.0\nduration_s = 2.0\nshare = 1.5",
                "share",
                "at most 1",
            ),
            (
                "kind = \"object_pushed\"\nat_s = 1.0",
                "distance_m",
                "needs distance_m",
            ),
            (
                "kind = \"object_pushed\"\nat_s = 1.0\ndistance_m = 2.0",
                "distance_m",
                "at most 0.3",
            ),
            (
                "kind = \"person_enters\"\nat_s = 1.0\nduration_s = 5.0",
                "closest_m",
                "needs closest_m",
            ),
            (
                "kind = \"person_enters\"\nat_s = 1.0\nduration_s = 5.0\nclosest_m = 0.1",
                "closest_m",
                "from 0.3 to 4",
            ),
            (
                "kind = \"grasp_slip\"\nat_s = 1.0\nshare = 0.5",
                "share",
                "does not read share",
            ),
            ("kind = \"gripper_no_close\"", "at_s", "needs a time"),
            ("kind = \"gripper_no_close\"\nat_s = -1.0", "at_s", ">= 0"),
            (
                "kind = \"gripper_no_close\"\nat_s = 1.0\nbetween_s = [1.0, 2.0]",
                "between_s",
                "not both",
            ),
            (
                "kind = \"gripper_no_close\"\nbetween_s = [3.0, 2.0]",
                "between_s",
                "earliest <= latest",
            ),
        ] {
            let err = parse(text).expect_err(text).to_string();
            assert!(
                err.contains(&format!("fault[0].{field}")) && err.contains(says),
                "{text}: {err}"
            );
        }
        let err = parse("kind = \"camera_blink\"\nat_s = 1.0")
            .unwrap_err()
            .to_string();
        assert!(err.contains("camera_dropout"), "{err}");
    }

    #[test]
    fn a_window_draws_its_time_from_the_seed() {
        let at = |seed: u64| {
            parse(&format!(
                "kind = \"gripper_no_close\"\nbetween_s = [10.0, 20.0]\nseed = {seed}"
            ))
            .unwrap()
            .time_s()
        };
        assert_eq!(at(4), at(4));
        assert_ne!(at(4), at(5));
        assert!((0..50).map(at).all(|t| (10.0..20.0).contains(&t)));
    }
}
