//! Meeting an object on a running belt: which track goes first, the velocity it is met with,
//! where it will be once the arm is there, and the wrist angles that put a finger downstream.
//! Pure geometry over tracks and a planner handed in as a function, so that it can be tested
//! on made-up tracks without a camera, an arm or physics.

use super::config::BaseBox;
use super::refusal::NoMeeting;
use super::sight::Sighting;
use super::track::Track;
use nalgebra::{Point3, Vector3};

/// What the intercept needs to know of the belt and the cell.
#[derive(Debug, Clone, Copy)]
pub struct Belt<'a> {
    /// Unit vector downstream along the belt, base frame.
    pub along: Vector3<f64>,
    /// Objects slower than this are still, m/s.
    pub still_below_mps: f64,
    /// A track off the belt's velocity by more than this (plus a quarter of it) moves on its
    /// own, m/s.
    pub change_mps: f64,
    /// Where a moving object can be met: the belt's region of interest.
    pub region: &'a BaseBox,
    /// Extra time on top of the planned moves before the object's arrival, seconds.
    pub margin_s: f64,
    /// The gripper's fingers, evenly spaced around the TCP.
    pub fingers: usize,
}

/// Where and when an object is met, with what the planner made of it.
#[derive(Debug, Clone)]
pub struct Meeting<P> {
    /// The track's last sighting moved to where the object will be.
    pub sighting: Sighting,
    pub planned: P,
    /// When the object reaches the grasp; `None` for a still object.
    pub at_s: Option<f64>,
    /// Its velocity; `None` for a still object.
    pub velocity: Option<Vector3<f64>>,
}

/// Orders tracks so that the one furthest downstream, which leaves the view first, comes
/// first; still objects, which wait, come last.
pub fn leaving_first(tracks: &mut [Track], belt: &Belt<'_>, now_s: f64) {
    let ahead = |track: &Track| {
        let v = track.velocity_along(&belt.along);
        if v.norm() < belt.still_below_mps {
            f64::NEG_INFINITY
        } else {
            track.predict(now_s).coords.dot(&v.normalize())
        }
    };
    tracks.sort_by(|a, b| ahead(b).total_cmp(&ahead(a)));
}

/// The velocity a track is met with: an object moving with the belt takes the belt's
/// velocity, which every track so far has measured over seconds where its own spans a
/// fraction of one; a still object, and one that moves otherwise than the belt did (sliding,
/// or the belt changed speed), keeps its own.
pub fn meeting_velocity(
    track: &Track,
    belt_mean: Option<Vector3<f64>>,
    belt: &Belt<'_>,
) -> Vector3<f64> {
    let own = track.velocity_along(&belt.along);
    match belt_mean {
        Some(mean)
            if own.norm() >= belt.still_below_mps
                && super::track::agrees(&own, &mean, belt.change_mps) =>
        {
            mean
        }
        _ => own,
    }
}

/// The wrist angles to try: for a moving object, each finger in turn pointing downstream
/// (the same placing, another wrist angle); for a still one, whatever the grasp prefers.
pub fn wrist_yaws(velocity: &Vector3<f64>, moving: bool, fingers: usize) -> Vec<Option<f64>> {
    if !moving {
        return vec![None];
    }
    let downstream = velocity.y.atan2(velocity.x);
    let period = std::f64::consts::TAU / fingers.max(1) as f64;
    (0..fingers)
        .map(|k| Some(downstream + period * k as f64))
        .collect()
}

/// The track's last sighting, its points and centre moved to `at`.
pub fn moved_to(track: &Track, at: Point3<f64>) -> Sighting {
    let shift = at - track.last.centre_m;
    let mut sighting = track.last.clone();
    sighting.points_m = track.last.points_m.iter().map(|p| p + shift).collect();
    sighting.centre_m = at;
    sighting
}

/// A meeting is planned where the object stands now, then twice more where the last plan's
/// time puts it: the plan's time changes little with a few centimetres of belt.
const PLANS_PER_MEETING: usize = 3;

/// Plans the meeting with one track moving at `velocity`: where the object will be once the
/// arm is there, found from the plan's own time to the grasp and refined twice. `plan` takes
/// the moved sighting and a fixed wrist angle (or none) and returns what it planned with the
/// seconds from now to the grasp, or why it cannot. The error says why no meeting works.
pub fn meet<P, E: std::fmt::Display + std::fmt::Debug>(
    track: &Track,
    velocity: Vector3<f64>,
    now_s: f64,
    belt: &Belt<'_>,
    mut plan: impl FnMut(&Sighting, Option<f64>) -> Result<(P, f64), E>,
) -> Result<Meeting<P>, NoMeeting<E>> {
    let moving = velocity.norm() >= belt.still_below_mps;
    let (seen_s, seen_at) = track
        .seen
        .last()
        .copied()
        .unwrap_or((now_s, track.last.centre_m));
    let mut intercept_s = now_s;
    let mut plans = 0;
    loop {
        let at = seen_at + velocity * (intercept_s - seen_s);
        let sighting = moved_to(track, at);
        if moving && !belt.region.contains(at.coords.into()) {
            return Err(NoMeeting::LeavesRegion { x: at.x, y: at.y });
        }
        let mut reasons = Vec::new();
        let mut planned = None;
        for fixed in wrist_yaws(&velocity, moving, belt.fingers) {
            match plan(&sighting, fixed) {
                Ok(p) => {
                    planned = Some(p);
                    break;
                }
                Err(e) => reasons.push(e),
            }
        }
        let Some((planned, to_grasp_s)) = planned else {
            return Err(NoMeeting::Refused {
                x: at.x,
                y: at.y,
                reasons,
            });
        };
        if moving {
            intercept_s = now_s + to_grasp_s + belt.margin_s;
        }
        plans += 1;
        if !moving || plans == PLANS_PER_MEETING {
            return Ok(Meeting {
                sighting,
                planned,
                at_s: moving.then_some(intercept_s),
                velocity: moving.then_some(velocity),
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::sight::can_at;

    fn region() -> BaseBox {
        BaseBox {
            centre_m: [0.7, 0.0, 0.15],
            size_m: [0.8, 1.2, 0.45],
            yaw_deg: 0.0,
        }
    }

    fn belt(region: &BaseBox) -> Belt<'_> {
        Belt {
            along: Vector3::y(),
            still_below_mps: 0.01,
            change_mps: 0.02,
            region,
            margin_s: 0.5,
            fingers: 3,
        }
    }

    /// A can seen every 0.1 s for half a second, moving at `speed` along +y from `(x, y0)`.
    fn track(id: usize, x: f64, y0: f64, speed: f64) -> Track {
        let seen: Vec<(f64, Point3<f64>)> = (0..6)
            .map(|k| {
                let t = 0.1 * f64::from(k);
                (t, Point3::new(x, y0 + speed * t, 0.0))
            })
            .collect();
        let (_, last_at) = *seen.last().expect("seen");
        Track {
            id,
            seen,
            last: can_at(last_at.x, last_at.y),
            votes: Default::default(),
        }
    }

    #[test]
    fn a_moving_object_is_met_where_it_will_be_when_the_plan_reaches_it() {
        let region = region();
        let belt = belt(&region);
        let track = track(0, 0.7, -0.3, 0.2);
        let now = 0.6;
        let to_grasp = 2.0;
        let meeting = meet(&track, Vector3::new(0.0, 0.2, 0.0), now, &belt, |s, _| {
            Ok::<_, String>((s.centre_m, to_grasp))
        })
        .expect("met");
        let at = meeting.at_s.expect("moving");
        assert!((at - (now + to_grasp + belt.margin_s)).abs() < 1e-12);
        // Last seen at y = -0.2 at t = 0.5, then 0.2 m/s until the plan's own time (its
        // second refinement: the third run of the planner is what is kept).
        let expected_y = -0.2 + 0.2 * (now + to_grasp + belt.margin_s - 0.5);
        assert!((meeting.sighting.centre_m.y - expected_y).abs() < 1e-9);
        assert!((meeting.planned.y - expected_y).abs() < 1e-9);
        let shift = meeting.sighting.centre_m - track.last.centre_m;
        for (moved, was) in meeting.sighting.points_m.iter().zip(&track.last.points_m) {
            assert!((moved - was - shift).norm() < 1e-12);
        }
    }

    #[test]
    fn a_longer_plan_meets_a_faster_object_further_downstream() {
        let region = region();
        let belt = belt(&region);
        let met_at = |speed: f64, to_grasp: f64| {
            let track = track(0, 0.7, -0.4, speed);
            meet(&track, Vector3::new(0.0, speed, 0.0), 0.6, &belt, |s, _| {
                Ok::<_, String>(((), to_grasp + 0.1 * s.centre_m.y))
            })
            .expect("met")
            .sighting
            .centre_m
            .y
        };
        assert!(met_at(0.2, 2.0) > met_at(0.1, 2.0));
        assert!(met_at(0.1, 3.0) > met_at(0.1, 2.0));
    }

    #[test]
    fn an_object_that_leaves_the_belt_before_the_arm_arrives_is_refused() {
        let region = region();
        let belt = belt(&region);
        let track = track(0, 0.7, 0.3, 0.3);
        let mut planned = 0;
        let refused = meet(&track, Vector3::new(0.0, 0.3, 0.0), 0.6, &belt, |_, _| {
            planned += 1;
            Ok::<_, String>(((), 2.0))
        })
        .expect_err("gone before the arm");
        assert!(
            matches!(refused, NoMeeting::LeavesRegion { .. }),
            "{refused}"
        );
        assert!(
            refused.to_string().contains("leaves the belt's region"),
            "{refused}"
        );
        assert_eq!(planned, 1, "the first plan's time already carries it out");
    }

    #[test]
    fn out_of_reach_at_every_wrist_angle_names_where_and_every_reason() {
        let region = region();
        let belt = belt(&region);
        let track = track(0, 0.7, -0.3, 0.1);
        let mut yaws = Vec::new();
        let refused = meet(&track, Vector3::new(0.0, 0.1, 0.0), 0.6, &belt, |_, yaw| {
            yaws.push(yaw.expect("fixed for a moving object"));
            Err::<((), f64), _>(format!("wrist {:.0}°", yaw.unwrap_or(0.0).to_degrees()))
        })
        .expect_err("nothing reaches");
        assert_eq!(yaws.len(), 3);
        assert!(
            refused.to_string().starts_with("at (0.70, -0.24)"),
            "{refused}"
        );
        let NoMeeting::Refused { reasons, .. } = &refused else {
            panic!("refused at the meeting point, not before: {refused}");
        };
        assert_eq!(reasons.len(), 3, "{refused}");
        let downstream = std::f64::consts::FRAC_PI_2;
        for (k, yaw) in yaws.iter().enumerate() {
            let expected = downstream + std::f64::consts::TAU / 3.0 * k as f64;
            assert!((yaw - expected).abs() < 1e-12);
        }
    }

    #[test]
    fn the_second_wrist_angle_is_taken_when_the_first_collides() {
        let region = region();
        let belt = belt(&region);
        let track = track(0, 0.7, -0.3, 0.1);
        let meeting = meet(&track, Vector3::new(0.0, 0.1, 0.0), 0.6, &belt, |_, yaw| {
            let yaw = yaw.expect("fixed");
            if (yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-9 {
                Err("finger 0 hits the rail".to_string())
            } else {
                Ok((yaw, 1.5))
            }
        })
        .expect("met");
        let expected = std::f64::consts::FRAC_PI_2 + std::f64::consts::TAU / 3.0;
        assert!((meeting.planned - expected).abs() < 1e-12);
    }

    #[test]
    fn a_still_object_is_met_where_it_stands_with_the_grasp_choosing_the_wrist() {
        let region = region();
        let belt = belt(&region);
        let track = track(0, 0.7, 0.1, 0.0);
        let mut calls = 0;
        let meeting = meet(&track, Vector3::zeros(), 3.0, &belt, |_, yaw| {
            calls += 1;
            assert_eq!(yaw, None);
            Ok::<_, String>(((), 4.0))
        })
        .expect("met");
        assert_eq!(calls, 1, "a still object needs no refinement");
        assert_eq!(meeting.at_s, None);
        assert_eq!(meeting.velocity, None);
        assert!((meeting.sighting.centre_m - track.last.centre_m).norm() < 1e-12);
    }

    #[test]
    fn the_furthest_downstream_goes_first_and_still_objects_last() {
        let region = region();
        let belt = belt(&region);
        let mut tracks = vec![
            track(0, 0.7, 0.2, 0.0),
            track(1, 0.7, -0.4, 0.2),
            track(2, 0.8, 0.0, 0.2),
        ];
        leaving_first(&mut tracks, &belt, 0.6);
        let order: Vec<usize> = tracks.iter().map(|t| t.id).collect();
        assert_eq!(order, [2, 1, 0]);
    }

    #[test]
    fn a_moving_object_takes_the_belts_velocity_and_a_still_one_its_own() {
        let region = region();
        let belt = belt(&region);
        let measured = Vector3::new(0.0, 0.21, 0.0);
        let moving = track(0, 0.7, -0.4, 0.2);
        assert_eq!(meeting_velocity(&moving, Some(measured), &belt), measured);
        let still = track(1, 0.7, 0.0, 0.0);
        assert!(meeting_velocity(&still, Some(measured), &belt).norm() < 1e-9);
        let own = meeting_velocity(&moving, None, &belt);
        assert!((own.y - 0.2).abs() < 1e-9, "{own:?}");
    }
}
