//! Scoring a run against ground truth, which the cell never reads: the scorer hears the cell's
//! events and looks into the world at each of them to see what they meant, which object the
//! cell went for, how far the TCP was from it, where it ended.

use crate::cell::{CellEvent, Observer, PickStage};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use twinpick_sim::world::{SharedWorld, World, lock};
use twinpick_sim::{EventKind, ObjectState};

/// A sighting belongs to the true object within this distance in the belt plane.
const MATCH_M: f64 = 0.05;

/// One pick attempt, as ground truth saw it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Attempt {
    pub trial: usize,
    /// The true object the cell went for, if one was there.
    pub object: Option<usize>,
    pub family: String,
    pub instance: String,
    /// The object's name in the world, unique in it (`World::object_name`); empty when no
    /// object was there.
    #[serde(default)]
    pub name: String,
    /// The class the cell acted on.
    pub class_seen: String,
    pub wanted: bool,
    /// The TCP's offset from the object's true footprint centre in the belt plane, less the
    /// offset the cell meant (the shift that lets every finger meet an elongated section at
    /// once), metres: the error of the position estimate and of the arm together.
    pub position_error_m: Option<f64>,
    /// The offset the cell meant, metres.
    pub planned_offset_m: Option<[f64; 2]>,
    /// When the cell meant to meet a moving object, sim seconds.
    pub intercept_s: Option<f64>,
    /// Where the TCP and the object's footprint centre were then, base frame x, y.
    pub tcp_xy_m: Option<[f64; 2]>,
    pub object_xy_m: Option<[f64; 2]>,
    pub lifted: bool,
    pub released: bool,
    pub failure: Option<String>,
    /// Sim seconds from the capture to home again.
    pub cycle_s: Option<f64>,
    /// Standing as modelled when the cell chose it (tipped under 20°), the object lay tipped
    /// over 45° when the pick failed on the way down or at the close: the approach knocked it
    /// over.
    #[serde(default)]
    pub knocked_over: bool,
}

/// Tipped less than this, an object stands as it was modelled to, degrees.
const STANDING_DEG: f64 = 20.0;
/// Tipped more than this, it was knocked over, degrees.
const KNOCKED_DEG: f64 = 45.0;

/// A wanted object the cell left alone, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Skip {
    pub trial: usize,
    pub time_s: f64,
    pub class: String,
    pub position_m: [f64; 3],
    pub reason: String,
}

/// One true object of a trial, at the trial's end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectOutcome {
    pub trial: usize,
    pub object: usize,
    pub family: String,
    pub instance: String,
    /// Unique in the world, as [`Attempt::name`].
    #[serde(default)]
    pub name: String,
    pub wanted: bool,
    /// Seen in at least one frame.
    pub detected: bool,
    /// Frames it was seen in, and in how many of them classified as its family.
    pub frames_seen: usize,
    pub frames_right: usize,
    pub attempts: usize,
    /// The first attempt on it positioned within tolerance.
    pub positioned: bool,
    pub position_error_m: Option<f64>,
    pub in_bin: bool,
    /// Moved by the cell although not wanted.
    pub wrongly_moved: bool,
    /// Carried off the belt's end into the reject bin.
    #[serde(default)]
    pub rejected: bool,
    /// When it appeared, and when it settled where it ended (in the bin, the reject bin), sim
    /// seconds into its trial.
    #[serde(default)]
    pub arrived_s: Option<f64>,
    #[serde(default)]
    pub settled_s: Option<f64>,
    /// What it was doing when the trial ended, and where its origin (the middle of its base
    /// as modelled) was then, base frame.
    #[serde(default)]
    pub ended: Option<ObjectState>,
    #[serde(default)]
    pub ended_xyz_m: Option<[f64; 3]>,
}

/// Timings of one frame, wall clock.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrameTiming {
    pub segmentation_ms: f64,
    pub classification_ms: f64,
}

impl FrameTiming {
    pub fn total_ms(&self) -> f64 {
        self.segmentation_ms + self.classification_ms
    }
}

/// The observer the runner hands the cell in the twin.
#[derive(Debug)]
pub struct Scorer {
    world: SharedWorld,
    trial: usize,
    wanted: Vec<String>,
    /// Score the positioning when the fingers close (running belt) rather than at pre-grasp.
    at_close: bool,
    pub attempts: Vec<Attempt>,
    pub frames: Vec<FrameTiming>,
    pub skips: Vec<Skip>,
    /// Per object: frames seen, frames classified right.
    seen: Vec<(usize, usize)>,
    /// Where each object stood when the trial began, to see which ones the cell moved.
    start_xy: Vec<Option<Vector2<f64>>>,
    pub events: Vec<CellEvent>,
    /// Whether the object of the latest attempt stood as modelled when it was chosen.
    chosen_standing: bool,
}

/// How far object `id` is tipped from how it was modelled to stand, degrees.
fn tilt_of(w: &World, id: usize) -> Option<f64> {
    w.truth()
        .objects
        .iter()
        .find(|o| o.id == id)
        .map(|o| o.pose.tilt_deg())
}

/// Object `id`'s velocity in the belt plane.
fn velocity_of(truth: &twinpick_sim::GroundTruth, id: usize) -> Vector2<f64> {
    truth
        .objects
        .iter()
        .find(|o| o.id == id)
        .map_or(Vector2::zeros(), |o| {
            Vector2::new(o.linvel_mps[0], o.linvel_mps[1])
        })
}

/// An object's footprint centre: the middle of its axis, projected on the belt. (Its frame's
/// origin is the centre of its base only while it stands as placed: a ball set rolling by the
/// belt carries its origin round with it.)
fn xy_of(w: &World, id: usize) -> Option<Vector2<f64>> {
    let half = w.object_model(id)?.spec.shape.height_m() / 2.0;
    let pose = w.object_pose(id)?;
    Some((pose * nalgebra::Point3::new(0.0, 0.0, half)).coords.xy())
}

impl Scorer {
    pub fn new(world: SharedWorld, trial: usize, wanted: &[String], at_close: bool) -> Self {
        Scorer {
            world,
            trial,
            wanted: wanted.to_vec(),
            at_close,
            attempts: Vec::new(),
            frames: Vec::new(),
            skips: Vec::new(),
            seen: Vec::new(),
            start_xy: Vec::new(),
            events: Vec::new(),
            chosen_standing: false,
        }
    }

    fn is_wanted(&self, family: &str) -> bool {
        self.wanted.is_empty() || self.wanted.iter().any(|w| w == family)
    }

    /// The true object nearest `xy` (within the match distance), looking `ahead_s` into the
    /// future along its velocity.
    fn nearest(w: &World, xy: Vector2<f64>, ahead_s: f64) -> Option<usize> {
        let truth = w.truth();
        (0..w.object_count())
            .filter(|&i| {
                matches!(
                    w.object_state(i),
                    Some(ObjectState::OnBelt | ObjectState::Moving | ObjectState::Elsewhere)
                )
            })
            .filter_map(|i| {
                let p = xy_of(w, i)? + velocity_of(&truth, i) * ahead_s;
                Some((i, (p - xy).norm()))
            })
            .filter(|(_, d)| *d <= MATCH_M)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    /// The TCP against the object: where it is, or for a moving object where it will be at
    /// the moment the cell planned to meet it (the fingers close a little before).
    fn position_error(&mut self, riding: bool) {
        let w = lock(&self.world);
        let tcp = w.tcp_pose().translation.vector.xy();
        let now = w.time_s();
        let truth = w.truth();
        if let Some(a) = self.attempts.last_mut()
            && a.position_error_m.is_none()
            && let Some(id) = a.object
            && let Some(xy) = xy_of(&w, id)
        {
            // A tool that went down with the object and rides with it is over it now.
            let ahead = if riding {
                0.0
            } else {
                a.intercept_s.map_or(0.0, |t| t - now)
            };
            let v = truth.objects.get(id).map_or(Vector2::zeros(), |o| {
                Vector2::new(o.linvel_mps[0], o.linvel_mps[1])
            });
            let xy = xy + v * ahead;
            let meant = a.planned_offset_m.map_or(Vector2::zeros(), Vector2::from);
            a.position_error_m = Some((tcp - xy - meant).norm());
            a.tcp_xy_m = Some([tcp.x, tcp.y]);
            a.object_xy_m = Some([xy.x, xy.y]);
        }
    }

    /// Every true object of the trial, at its end.
    pub fn outcomes(&self, tolerance_m: f64) -> Vec<ObjectOutcome> {
        let w = lock(&self.world);
        (0..w.object_count())
            .filter_map(|id| {
                let model = w.object_model(id)?;
                let wanted = self.is_wanted(&model.family);
                let mine: Vec<&Attempt> = self
                    .attempts
                    .iter()
                    .filter(|a| a.object == Some(id))
                    .collect();
                let first_error = mine.first().and_then(|a| a.position_error_m);
                let (frames_seen, frames_right) = self.seen.get(id).copied().unwrap_or((0, 0));
                let in_bin = w.object_state(id) == Some(ObjectState::InBin);
                let ended = w.object_state(id);
                let mine_events = || w.events().iter().filter(move |e| e.object == Some(id));
                let arrived_s = mine_events()
                    .find(|e| e.kind == EventKind::Spawned)
                    .map(|e| e.time_s);
                let settled_s = mine_events()
                    .rev()
                    .find(|e| {
                        matches!(e.kind, EventKind::StateChanged { to, .. } if Some(to) == ended)
                    })
                    .map(|e| e.time_s);
                let moved = match (self.start_xy.get(id).copied().flatten(), xy_of(&w, id)) {
                    (Some(a), Some(b)) => (a - b).norm() > 0.02,
                    _ => false,
                };
                Some(ObjectOutcome {
                    trial: self.trial,
                    object: id,
                    family: model.family.clone(),
                    instance: model.instance.clone(),
                    name: w.object_name(id).unwrap_or_else(|| model.instance.clone()),
                    wanted,
                    detected: frames_seen > 0,
                    frames_seen,
                    frames_right,
                    attempts: mine.len(),
                    positioned: first_error.is_some_and(|e| e <= tolerance_m),
                    position_error_m: first_error,
                    in_bin,
                    // On a running belt everything moves; only what the cell took counts.
                    wrongly_moved: !wanted
                        && (in_bin || !mine.is_empty() || (moved && w.belt_speed() == 0.0)),
                    rejected: ended == Some(ObjectState::InRejectBin),
                    arrived_s,
                    settled_s,
                    ended,
                    ended_xyz_m: w.object_pose(id).map(|p| {
                        let c = p.translation.vector;
                        [c.x, c.y, c.z]
                    }),
                })
            })
            .collect()
    }
}

impl Observer for Scorer {
    fn event(&mut self, event: &CellEvent) {
        self.events.push(event.clone());
        match event {
            CellEvent::Perceived {
                objects,
                segmentation_ms,
                classification_ms,
                ..
            } => {
                self.frames.push(FrameTiming {
                    segmentation_ms: *segmentation_ms,
                    classification_ms: *classification_ms,
                });
                let w = lock(&self.world);
                if self.start_xy.len() < w.object_count() {
                    for id in self.start_xy.len()..w.object_count() {
                        self.start_xy.push(xy_of(&w, id));
                    }
                }
                self.seen.resize(w.object_count(), (0, 0));
                for o in objects.iter().filter(|o| !o.at_image_edge) {
                    let xy = Vector2::new(o.position_m[0], o.position_m[1]);
                    if let Some(id) = Self::nearest(&w, xy, 0.0) {
                        let family = w.object_model(id).map(|m| m.family.clone());
                        let entry = &mut self.seen[id];
                        entry.0 += 1;
                        if o.class.is_some() && o.class == family {
                            entry.1 += 1;
                        }
                    }
                }
            }
            CellEvent::Chosen {
                time_s,
                class,
                object_m,
                grasp_m,
                intercept_s,
                ..
            } => {
                let w = lock(&self.world);
                let ahead = intercept_s.map_or(0.0, |t| t - time_s);
                let object = Self::nearest(&w, Vector2::new(grasp_m[0], grasp_m[1]), ahead);
                let model = object.and_then(|id| w.object_model(id));
                // A grasp where no object stands has no family and no instance: the empty
                // names, with `wanted` false, are how the report shows a pick at nothing.
                let family = model.map(|m| m.family.clone()).unwrap_or_default();
                self.chosen_standing = object
                    .and_then(|id| tilt_of(&w, id))
                    .is_some_and(|t| t < STANDING_DEG);
                let attempt = Attempt {
                    trial: self.trial,
                    object,
                    instance: model.map(|m| m.instance.clone()).unwrap_or_default(),
                    name: object.and_then(|id| w.object_name(id)).unwrap_or_default(),
                    wanted: object.is_some() && self.is_wanted(&family),
                    family,
                    class_seen: class.clone(),
                    position_error_m: None,
                    intercept_s: *intercept_s,
                    planned_offset_m: Some([grasp_m[0] - object_m[0], grasp_m[1] - object_m[1]]),
                    tcp_xy_m: None,
                    object_xy_m: None,
                    lifted: false,
                    released: false,
                    failure: None,
                    cycle_s: None,
                    knocked_over: false,
                };
                drop(w);
                self.attempts.push(attempt);
            }
            CellEvent::Skipped {
                time_s,
                class,
                position_m,
                reason,
            } => self.skips.push(Skip {
                trial: self.trial,
                time_s: *time_s,
                class: class.clone(),
                position_m: *position_m,
                reason: reason.clone(),
            }),
            CellEvent::AtPreGrasp { .. } if !self.at_close => self.position_error(false),
            CellEvent::AtGrasp { riding, .. } if self.at_close => self.position_error(*riding),
            CellEvent::Lifted { .. } => {
                if let Some(a) = self.attempts.last_mut() {
                    a.lifted = true;
                }
            }
            CellEvent::Released { .. } => {
                if let Some(a) = self.attempts.last_mut() {
                    a.released = true;
                }
            }
            CellEvent::Failed { stage, reason, .. } => {
                let on_the_way_down = matches!(
                    stage,
                    PickStage::PreGrasp | PickStage::Descend | PickStage::Close
                );
                let tilt = match self.attempts.last().and_then(|a| a.object) {
                    Some(id) if on_the_way_down && self.chosen_standing => {
                        tilt_of(&lock(&self.world), id)
                    }
                    _ => None,
                };
                if let Some(a) = self.attempts.last_mut()
                    && a.failure.is_none()
                    && a.cycle_s.is_none()
                {
                    a.failure = Some(format!("{}: {reason}", format!("{stage:?}").to_lowercase()));
                    a.knocked_over = tilt.is_some_and(|t| t > KNOCKED_DEG);
                }
            }
            CellEvent::Home { cycle_s, .. } | CellEvent::InBin { cycle_s, .. } => {
                if let Some(a) = self.attempts.last_mut()
                    && a.cycle_s.is_none()
                {
                    a.cycle_s = Some(*cycle_s);
                }
            }
            _ => {}
        }
    }
}
