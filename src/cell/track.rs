//! Objects followed over successive frames on a running belt: each sighting joins the track
//! whose prediction lies nearest within a gate, or starts a new one; a track's velocity is the
//! least-squares slope of its positions over time, and its position at any later time is
//! predicted along it.

use super::sight::Sighting;
use nalgebra::{Point3, Vector3};
use std::collections::BTreeMap;

/// Where an object was seen and when: sim seconds, its support centre in the base frame.
pub type TimedPositions = Vec<(f64, Point3<f64>)>;

#[derive(Debug, Clone)]
pub struct Track {
    pub id: usize,
    /// When it was seen and where (its support centre), oldest first.
    pub seen: TimedPositions,
    /// The latest sighting, for its shape, named as the track's frames add up to: the class
    /// whose confidences sum highest over them, with their mean over every frame.
    pub last: Sighting,
    /// Each class's confidences summed over the track's frames.
    pub votes: BTreeMap<String, f64>,
}

impl Track {
    fn new(id: usize, time_s: f64, s: &Sighting) -> Track {
        let mut track = Track {
            id,
            seen: Vec::new(),
            last: s.clone(),
            votes: BTreeMap::new(),
        };
        track.join(time_s, s);
        track
    }

    /// `s`, seen at `time_s`, joins the track: one frame is one view, and a view that names the
    /// object wrongly (half turned away, a glint) is outvoted by the others.
    fn join(&mut self, time_s: f64, s: &Sighting) {
        self.seen.push((time_s, s.centre_m));
        if let Some(class) = &s.class {
            *self.votes.entry(class.clone()).or_default() += f64::from(s.confidence);
        }
        let mut last = s.clone();
        if let Some((class, sum)) = self.votes.iter().max_by(|a, b| a.1.total_cmp(b.1)) {
            last.class = Some(class.clone());
            last.confidence = (sum / self.seen.len() as f64) as f32;
        }
        self.last = last;
    }

    /// Velocity along `direction` (the belt's, a unit vector), m/s: the belt moves objects
    /// only that way, so the noise across it is left out.
    pub fn velocity_along(&self, direction: &Vector3<f64>) -> Vector3<f64> {
        direction * self.velocity().dot(direction)
    }

    /// Velocity in the belt plane, m/s (zero until two sightings).
    pub fn velocity(&self) -> Vector3<f64> {
        LineFit::of(&self.seen).map_or(Vector3::zeros(), |f| f.velocity)
    }

    /// Where it will be at `time_s`.
    pub fn predict(&self, time_s: f64) -> Point3<f64> {
        let (t, p) = self
            .seen
            .last()
            .copied()
            .unwrap_or((time_s, Point3::origin()));
        p + self.velocity() * (time_s - t)
    }
}

/// The least-squares line through timed positions: constant velocity in the belt plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFit {
    pub mean_time_s: f64,
    pub mean_m: Point3<f64>,
    pub velocity: Vector3<f64>,
    /// From the first position to the last, s.
    pub span_s: f64,
}

impl LineFit {
    /// None until two positions at different times.
    pub fn of(seen: &[(f64, Point3<f64>)]) -> Option<LineFit> {
        let n = seen.len();
        if n < 2 {
            return None;
        }
        let mean_t = seen.iter().map(|s| s.0).sum::<f64>() / n as f64;
        let mean_p = seen
            .iter()
            .fold(Vector3::zeros(), |acc, s| acc + s.1.coords)
            / n as f64;
        let (mut stt, mut stp) = (0.0, Vector3::zeros());
        for (t, p) in seen {
            stt += (t - mean_t).powi(2);
            stp += (t - mean_t) * (p.coords - mean_p);
        }
        if stt <= 0.0 {
            return None;
        }
        let mut velocity = stp / stt;
        velocity.z = 0.0;
        let (first, last) = seen
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
                (lo.min(s.0), hi.max(s.0))
            });
        Some(LineFit {
            mean_time_s: mean_t,
            mean_m: Point3::from(mean_p),
            velocity,
            span_s: last - first,
        })
    }

    /// The same line with its velocity kept to `direction` (a unit vector): the belt moves
    /// objects only that way, so the noise across it is left out.
    pub fn along(mut self, direction: &Vector3<f64>) -> LineFit {
        self.velocity = direction * self.velocity.dot(direction);
        self
    }

    pub fn at(&self, time_s: f64) -> Point3<f64> {
        self.mean_m + self.velocity * (time_s - self.mean_time_s)
    }
}

/// Whether two belt-plane velocities agree: within `tolerance_mps` plus a quarter of
/// `reference`'s speed (a track's slope is good to a few percent).
pub fn agrees(v: &Vector3<f64>, reference: &Vector3<f64>, tolerance_mps: f64) -> bool {
    (v - reference).norm() <= tolerance_mps + 0.25 * reference.norm()
}

/// The belt changed speed: what the tracks before showed, and what the tracks of the frame
/// that showed the change agree on, m/s in the belt plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeltChange {
    pub from: Vector3<f64>,
    pub to: Vector3<f64>,
}

/// The belt's velocity from every object that rode it: each track's line, weighted by the
/// square of its span (a slope's error falls with it), the latest fit of a track replacing
/// its earlier ones. The tracks of one frame are taken together: where every one of them
/// disagrees with the belt's velocity and they agree with each other, the belt itself changed
/// (stopped, restarted, sped up) and the tracks before are forgotten; where only some
/// disagree, those are objects moving on their own (sliding, stuck on a rail) and are left
/// out.
#[derive(Debug, Clone, Default)]
pub struct BeltVelocity {
    by_track: BTreeMap<usize, (Vector3<f64>, f64)>,
}

impl BeltVelocity {
    /// Adds the lines of the tracks one frame holds, by track id.
    pub fn add_frame(
        &mut self,
        fits: &[(usize, LineFit)],
        tolerance_mps: f64,
    ) -> Option<BeltChange> {
        let entry = |fit: &LineFit| (fit.velocity, fit.span_s * fit.span_s);
        let Some(before) = self.mean() else {
            for (id, fit) in fits {
                self.by_track.insert(*id, entry(fit));
            }
            return None;
        };
        type Fits = Vec<(usize, LineFit)>;
        let (odd, even): (Fits, Fits) = fits
            .iter()
            .copied()
            .partition(|(_, fit)| !agrees(&fit.velocity, &before, tolerance_mps));
        let together = odd.first().is_some_and(|(_, first)| {
            odd.iter()
                .all(|(_, f)| agrees(&f.velocity, &first.velocity, tolerance_mps))
        });
        if even.is_empty() && together {
            self.by_track.clear();
            for (id, fit) in &odd {
                self.by_track.insert(*id, entry(fit));
            }
            return self.mean().map(|to| BeltChange { from: before, to });
        }
        for (id, _) in &odd {
            self.by_track.remove(id);
        }
        for (id, fit) in &even {
            self.by_track.insert(*id, entry(fit));
        }
        None
    }

    pub fn mean(&self) -> Option<Vector3<f64>> {
        let (sum, weight) = self
            .by_track
            .values()
            .fold((Vector3::zeros(), 0.0), |(s, w), (v, wv)| {
                (s + v * *wv, w + wv)
            });
        (weight > 0.0).then(|| sum / weight)
    }
}

#[derive(Debug, Clone, Default)]
pub struct Tracker {
    pub tracks: Vec<Track>,
    next_id: usize,
}

/// How far from a track's prediction a sighting may lie and still join it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gate {
    pub radius_m: f64,
    /// The belt's direction (a unit vector) and the fastest it runs, m/s: a track seen once
    /// has no velocity yet, and may have gone on downstream by as much as that since.
    pub along: Vector3<f64>,
    pub max_speed_mps: f64,
}

impl Gate {
    /// How far `p`, seen at `time_s`, lies from where `track` may be then.
    fn distance(&self, track: &Track, p: &Point3<f64>, time_s: f64) -> f64 {
        match track.seen.as_slice() {
            [(t, last)] => {
                let furthest = last + self.along * self.max_speed_mps * (time_s - t).max(0.0);
                distance_to_segment(p, last, &furthest)
            }
            _ => (p - track.predict(time_s)).xy().norm(),
        }
    }
}

/// The distance in the belt plane from `p` to the segment from `a` to `b`.
pub fn distance_to_segment(p: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>) -> f64 {
    let (p, a, b) = (p.xy(), a.xy(), b.xy());
    let ab = b - a;
    let along = if ab.norm_squared() > 0.0 {
        ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * along)).norm()
}

impl Tracker {
    /// Joins one frame's sightings to the tracks (nearest prediction first, within the
    /// gate); tracks not seen in this frame are dropped, as they left the view or were picked.
    pub fn update(&mut self, time_s: f64, sightings: &[Sighting], gate: &Gate) {
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (ti, track) in self.tracks.iter().enumerate() {
            for (si, s) in sightings.iter().enumerate() {
                let d = gate.distance(track, &s.centre_m, time_s);
                if d <= gate.radius_m {
                    pairs.push((d, ti, si));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut track_taken = vec![false; self.tracks.len()];
        let mut sighting_taken = vec![false; sightings.len()];
        for (_, ti, si) in pairs {
            if track_taken[ti] || sighting_taken[si] {
                continue;
            }
            track_taken[ti] = true;
            sighting_taken[si] = true;
            self.tracks[ti].join(time_s, &sightings[si]);
        }
        let mut kept: Vec<Track> = self
            .tracks
            .drain(..)
            .zip(track_taken)
            .filter_map(|(t, taken)| taken.then_some(t))
            .collect();
        for (s, taken) in sightings.iter().zip(sighting_taken) {
            if !taken {
                kept.push(Track::new(self.next_id, time_s, s));
                self.next_id += 1;
            }
        }
        self.tracks = kept;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::sight::can_at as at;

    /// The shipped belt's gate: 5 cm, the belt along +y at up to 0.35 m/s.
    fn gate() -> Gate {
        Gate {
            radius_m: 0.05,
            along: Vector3::y(),
            max_speed_mps: 0.35,
        }
    }

    #[test]
    fn two_objects_keep_their_tracks_and_velocities() {
        let mut tracker = Tracker::default();
        for k in 0..4 {
            let t = 0.25 * f64::from(k);
            // Listed in a different order each frame.
            let mut frame = vec![at(0.6, -0.3 + 0.1 * t), at(0.8, 0.2 + 0.2 * t)];
            if k % 2 == 1 {
                frame.reverse();
            }
            tracker.update(t, &frame, &gate());
        }
        assert_eq!(tracker.tracks.len(), 2);
        for track in &tracker.tracks {
            let v = track.velocity();
            let want = if track.last.centre_m.x < 0.7 {
                0.1
            } else {
                0.2
            };
            assert!((v.y - want).abs() < 1e-9 && v.x.abs() < 1e-9, "{v:?}");
            assert_eq!(track.seen.len(), 4);
        }
        let slow = tracker
            .tracks
            .iter()
            .find(|t| t.last.centre_m.x < 0.7)
            .expect("track");
        assert!((slow.predict(2.75).y - (-0.3 + 0.275)).abs() < 1e-9);
    }

    #[test]
    fn a_line_through_noisy_positions_over_a_long_span_holds_its_velocity() {
        // Three frames early and three late, each off by up to 3 mm: the slope over the span
        // is what a last look adds to a short track.
        let offsets = [0.003, 0.0, -0.003, 0.002, -0.002, 0.001];
        let times = [0.0, 0.25, 0.5, 3.0, 3.1, 3.2];
        let seen: Vec<(f64, Point3<f64>)> = times
            .iter()
            .zip(offsets)
            .map(|(&t, e)| (t, Point3::new(0.7 + e, -0.5 + 0.1 * t + e, 0.0)))
            .collect();
        let along = Vector3::y();
        let fit = LineFit::of(&seen).expect("fit").along(&along);
        assert!((fit.velocity.y - 0.1).abs() < 0.002, "{:?}", fit.velocity);
        assert_eq!(fit.velocity.x, 0.0);
        assert!((fit.at(5.0).y - 0.0).abs() < 0.004);
        assert!((fit.span_s - 3.2).abs() < 1e-12);
        let short = LineFit::of(&seen[..3]).expect("fit");
        assert!(
            (short.velocity.y - 0.1).abs() > 0.005,
            "the short track alone is worse"
        );
        assert!(LineFit::of(&seen[..1]).is_none());
    }

    fn line(v: f64, span_s: f64) -> LineFit {
        LineFit {
            mean_time_s: 0.0,
            mean_m: Point3::origin(),
            velocity: Vector3::new(0.0, v, 0.0),
            span_s,
        }
    }

    #[test]
    fn an_object_on_its_own_changes_nothing_and_a_whole_frame_shows_the_belt_changed() {
        let mut belt = BeltVelocity::default();
        assert_eq!(
            belt.add_frame(&[(0, line(0.1, 1.0)), (1, line(0.104, 2.0))], 0.02),
            None
        );
        // A can stuck against the rail beside one riding the belt: left out.
        assert_eq!(
            belt.add_frame(&[(2, line(0.0, 1.0)), (3, line(0.1, 2.0))], 0.02),
            None
        );
        assert!((belt.mean().expect("mean").y - 0.101_777_777).abs() < 1e-6);
        // Every object in view stands still: the belt stopped.
        let change = belt
            .add_frame(&[(4, line(0.002, 1.0))], 0.02)
            .expect("the belt stopped");
        assert!((change.from.y - 0.101_777_777).abs() < 1e-6 && change.to.y.abs() < 0.003);
        // Restarted, faster.
        let change = belt
            .add_frame(&[(5, line(0.2, 1.0)), (6, line(0.19, 1.0))], 0.02)
            .expect("restarted");
        assert!((change.to.y - 0.195).abs() < 1e-9, "{change:?}");
        // Noise within a quarter of the speed is the same belt; two that disagree with each
        // other are no change.
        assert_eq!(belt.add_frame(&[(7, line(0.23, 1.0))], 0.02), None);
        assert_eq!(
            belt.add_frame(&[(8, line(0.0, 1.0)), (9, line(0.4, 1.0))], 0.02),
            None
        );
    }

    #[test]
    fn a_sighting_beyond_the_gate_starts_a_new_track() {
        let mut tracker = Tracker::default();
        tracker.update(0.0, &[at(0.7, 0.0)], &gate());
        // Faster than the belt runs.
        tracker.update(0.25, &[at(0.7, 0.2)], &gate());
        assert_eq!(tracker.tracks.len(), 1);
        assert_eq!(tracker.tracks[0].id, 1);
        assert_eq!(tracker.tracks[0].seen.len(), 1);
        // Upstream, or across the belt, beyond the gate.
        for moved_to in [at(0.7, 0.14), at(0.78, 0.2)] {
            let before = tracker.tracks[0].id;
            tracker.update(0.5, &[moved_to], &gate());
            assert_ne!(tracker.tracks[0].id, before);
        }
    }

    #[test]
    fn a_track_is_named_as_its_frames_add_up_and_a_stray_view_is_outvoted() {
        let named = |class: &str, confidence: f32, y: f64| {
            let mut s = at(0.7, y);
            s.class = Some(class.into());
            s.confidence = confidence;
            s
        };
        let mut tracker = Tracker::default();
        let views = [
            ("apple", 0.9),
            ("ball", 0.95),
            ("apple", 0.8),
            ("apple", 0.7),
        ];
        for (k, (class, confidence)) in views.into_iter().enumerate() {
            let t = 0.25 * k as f64;
            tracker.update(t, &[named(class, confidence, 0.1 * t)], &gate());
            let last = &tracker.tracks[0].last;
            let want = if k == 1 { "ball" } else { "apple" };
            assert_eq!(last.class.as_deref(), Some(want), "after frame {k}");
        }
        let last = &tracker.tracks[0].last;
        // The apple's confidences over all four frames: 2.4 / 4.
        assert!(
            (f64::from(last.confidence) - 0.6).abs() < 1e-6,
            "{}",
            last.confidence
        );
        assert_eq!(tracker.tracks.len(), 1);
    }

    #[test]
    fn an_object_at_a_third_of_a_metre_a_second_keeps_its_track_from_its_second_frame() {
        // 7.5 cm a frame apart: beyond the gate of where it was, within what the belt allows.
        let mut tracker = Tracker::default();
        for k in 0..4 {
            let t = 0.25 * f64::from(k);
            tracker.update(t, &[at(0.7, -0.3 + 0.3 * t)], &gate());
        }
        assert_eq!(tracker.tracks.len(), 1);
        let track = &tracker.tracks[0];
        assert_eq!(track.seen.len(), 4);
        assert!((track.velocity().y - 0.3).abs() < 1e-9);
    }
}
