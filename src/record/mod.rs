//! Recordings of runs for the rerun viewer: every frame's images under the camera's pinhole,
//! the cloud after each stage of segmentation, the detections, the grasp, the arm and gripper
//! as their URDF meshes, the planned and executed TCP paths, the gripper's opening and force,
//! the objects' true poses, and the cell's events as a text log.
//!
//! Frames as the tree names them: `world` is the robot's base frame (z up, metres), and
//! `world/camera` the camera's optical frame (x right, y down, z forward) where the
//! calibration the cell holds puts it, so that the camera's cloud lands on the belt; its true
//! pose is `world/camera_true`. Time is the sim's, run on across trials (`sim_time`), with a
//! counter of camera frames beside it (`frame`).
//!
//! - `mod.rs`: the recorder, and what it hears from the cell;
//! - `world.rs`: the world sampled as it steps (the robot, the objects, the gripper);
//! - `frames.rs`: a camera frame and what the cell saw in it;
//! - `convert.rs`: poses, points and colours as rerun takes them;
//! - `rerun.rs`: the names taken from rerun's SDK crates.

mod convert;
mod frames;
mod rerun;
mod world;

use crate::cell::sight::Sight;
use crate::cell::{CellEvent, Observer};
use crate::run::score::{Attempt, ObjectOutcome};
use crate::run::{CalibrationReport, RunWatcher};
use convert::{colour, points, transform};
use nalgebra::{Isometry3, Point3};
use rerun::RecordingStream;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, PoisonError};
use twinpick_perception::RgbdFrame;
use twinpick_sim::SharedWorld;
use twinpick_sim::world::lock;

/// Where a recording goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RecordTarget {
    /// An `.rrd` file, for `rerun FILE.rrd`.
    File(PathBuf),
    /// A viewer already running, at a gRPC proxy address (`rerun+http://HOST:PORT/proxy`).
    Connect(String),
}

/// How much a recording keeps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordConfig {
    /// The robot, the objects and the gripper are posed this often, sim seconds.
    pub pose_every_s: f64,
    /// Images and stage clouds are kept for frames with something in view this far apart at
    /// least, sim seconds, and for every frame of a last look before a grasp (the detections
    /// of every frame are kept): a running belt's frames, 0.25 s apart, would otherwise cost
    /// the run a fifth of its time.
    pub detail_every_s: f64,
    /// ...and for frames with nothing in view this far apart.
    pub empty_every_s: f64,
}

impl Default for RecordConfig {
    fn default() -> Self {
        RecordConfig {
            pose_every_s: 1.0 / 30.0,
            detail_every_s: 0.5,
            empty_every_s: 2.0,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("cannot start the recording: {source}: {target}")]
    Start {
        target: String,
        #[source]
        source: rerun::RecordingStreamError,
    },
    #[error("cannot record: {0}")]
    Log(String),
    #[error("cannot read the robot's looks for the recording: {0}")]
    Robot(#[from] twinpick_sim::Error),
}

/// What the recorder and the world's sampler share: where the run's clock stands.
#[derive(Debug, Default)]
struct Clock {
    /// Sim time of the trials before this one, seconds.
    offset_s: f64,
    frames: i64,
    /// The TCP's way since the last decision, base frame.
    executed: Vec<[f32; 3]>,
    error: Option<String>,
}

type SharedClock = Arc<Mutex<Clock>>;

fn clock(shared: &SharedClock) -> std::sync::MutexGuard<'_, Clock> {
    shared.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Sets the stream's time to sim time `t_s` of the current trial.
fn at(stream: &RecordingStream, c: &Clock, t_s: f64) {
    stream.set_duration_secs("sim_time", c.offset_s + t_s);
    stream.set_time_sequence("frame", c.frames);
}

/// Logs, keeping the first failure for the end of the run.
fn log(
    stream: &RecordingStream,
    c: &mut Clock,
    path: &str,
    what: &impl rerun::AsComponents,
    timeless: bool,
) {
    let result = if timeless {
        stream.log_static(path, what)
    } else {
        stream.log(path, what)
    };
    if let Err(e) = result
        && c.error.is_none()
    {
        c.error = Some(format!("{path}: {e}"));
    }
}

/// Records a run: give it to `run_scenario` as its watcher, then [`Recorder::finish`].
pub struct Recorder {
    stream: RecordingStream,
    config: RecordConfig,
    clock: SharedClock,
    trial_time_s: f64,
    last_full_frame_s: Option<f64>,
    /// Between the pre-grasp and the grasp: the cell's last look, every frame of it kept.
    looking_again: bool,
    robot_logged: bool,
    world: Option<SharedWorld>,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("config", &self.config)
            .finish_non_exhaustive()
    }
}

impl Recorder {
    /// A recording of application `twinpick`, named `name` (the scenario's), to `target`.
    pub fn new(
        name: &str,
        target: &RecordTarget,
        config: RecordConfig,
    ) -> Result<Self, RecordError> {
        let builder = rerun::RecordingStreamBuilder::new("twinpick").recording_name(name);
        let (stream, shown) = match target {
            RecordTarget::File(path) => (builder.save(path), path.display().to_string()),
            RecordTarget::Connect(url) => (builder.connect_grpc_opts(url.clone()), url.clone()),
        };
        let stream = stream.map_err(|source| RecordError::Start {
            target: shown,
            source,
        })?;
        let recorder = Recorder {
            stream,
            config,
            clock: SharedClock::default(),
            trial_time_s: 0.0,
            last_full_frame_s: None,
            looking_again: false,
            robot_logged: false,
            world: None,
        };
        let mut c = clock(&recorder.clock);
        log(
            &recorder.stream,
            &mut c,
            "world",
            &rerun::ViewCoordinates::RIGHT_HAND_Z_UP(),
            true,
        );
        drop(c);
        Ok(recorder)
    }

    /// Flushes what is still buffered; the first error any log met, if one did.
    pub fn finish(self) -> Result<(), RecordError> {
        self.stream
            .flush_blocking()
            .map_err(|e| RecordError::Log(e.to_string()))?;
        match clock(&self.clock).error.take() {
            Some(e) => Err(RecordError::Log(e)),
            None => Ok(()),
        }
    }

    fn now_s(&self) -> f64 {
        self.world
            .as_ref()
            .map_or(self.trial_time_s, |w| lock(w).time_s())
    }

    fn text(&mut self, time_s: f64, level: &str, text: String) {
        let mut c = clock(&self.clock);
        at(&self.stream, &c, time_s);
        log(
            &self.stream,
            &mut c,
            "log",
            &rerun::TextLog::new(text).with_level(level),
            false,
        );
    }
}

/// An event as one line of the text log, and how loud it is.
fn describe(event: &CellEvent) -> Option<(&'static str, String)> {
    use rerun::TextLogLevel as L;
    let fmt = |p: &[f64; 3]| format!("({:.3}, {:.3}, {:.3})", p[0], p[1], p[2]);
    Some(match event {
        CellEvent::Perceived { objects, .. } if !objects.is_empty() => (
            L::DEBUG,
            format!(
                "detections: {}",
                objects
                    .iter()
                    .map(|o| format!(
                        "{} {:.2} at {}",
                        o.class.as_deref().unwrap_or("?"),
                        o.confidence,
                        fmt(&o.position_m)
                    ))
                    .collect::<Vec<_>>()
                    .join("; ")
            ),
        ),
        CellEvent::Perceived { .. } | CellEvent::Idle { .. } => return None,
        CellEvent::Chosen {
            class,
            confidence,
            grasp_m,
            yaw_rad,
            intercept_s,
            ..
        } => (
            L::INFO,
            format!(
                "grasp: {class} ({confidence:.2}) at {}, yaw {:.0}°{}",
                fmt(grasp_m),
                yaw_rad.to_degrees(),
                intercept_s.map_or(String::new(), |t| format!(", meeting it at {t:.2} s"))
            ),
        ),
        CellEvent::Failed { stage, reason, .. } => {
            let level = if reason.contains("slip") {
                L::WARN
            } else {
                L::ERROR
            };
            (level, format!("failed at {stage:?}: {reason}"))
        }
        CellEvent::Unlocked { reason, .. } => (
            L::WARN,
            format!("protective stop, unlocked as an operator would: {reason}"),
        ),
        CellEvent::Refused { motion, reason, .. } => {
            (L::ERROR, format!("refused to move ({motion}): {reason}"))
        }
        CellEvent::CloseIgnored { .. } => (
            L::WARN,
            "the gripper stayed open after a close: closing again".to_string(),
        ),
        CellEvent::BeltChanged {
            from_mps, to_mps, ..
        } => (
            L::WARN,
            format!("the belt changed speed: {from_mps:.3} to {to_mps:.3} m/s"),
        ),
        CellEvent::CameraLost { reason, .. } => (
            L::WARN,
            format!("no frame from the camera, waiting for it: {reason}"),
        ),
        CellEvent::CameraBack { outage_s, .. } => (
            L::INFO,
            format!("frames again after {outage_s:.1} s without"),
        ),
        other => (
            L::INFO,
            serde_json::to_string(other).unwrap_or_else(|_| format!("{other:?}")),
        ),
    })
}

impl Observer for Recorder {
    fn event(&mut self, event: &CellEvent) {
        let time_s = event.time_s();
        self.trial_time_s = time_s;
        self.looking_again = matches!(event, CellEvent::AtPreGrasp { .. })
            || (self.looking_again && matches!(event, CellEvent::Perceived { .. }));
        if let Some((level, text)) = describe(event) {
            self.text(time_s, level, text);
        }
        let mut c = clock(&self.clock);
        at(&self.stream, &c, time_s);
        match event {
            CellEvent::Chosen {
                class,
                confidence,
                grasp_m,
                yaw_rad,
                ..
            } => {
                let pose = crate::cell::plan::tool_down(Point3::from(*grasp_m), *yaw_rad);
                log(
                    &self.stream,
                    &mut c,
                    "world/grasp",
                    &transform(&pose),
                    false,
                );
                log(
                    &self.stream,
                    &mut c,
                    "world/grasp/axes",
                    &rerun::TransformAxes3D::new(0.08),
                    false,
                );
                log(
                    &self.stream,
                    &mut c,
                    "world/grasp/point",
                    &rerun::Points3D::new([[0.0f32, 0.0, 0.0]])
                        .with_radii([0.008])
                        .with_colors([colour([1.0, 0.55, 0.0])])
                        .with_labels([format!("{class} {confidence:.2}")]),
                    false,
                );
                c.executed.clear();
            }
            CellEvent::Home { .. }
            | CellEvent::InBin { .. }
            | CellEvent::Failed { .. }
            | CellEvent::Released { .. } => {
                let strip = c.executed.clone();
                if strip.len() >= 2 {
                    log(
                        &self.stream,
                        &mut c,
                        "world/tcp/executed",
                        &rerun::LineStrips3D::new([strip])
                            .with_colors([colour([0.1, 0.8, 0.3])])
                            .with_radii([0.003]),
                        false,
                    );
                }
            }
            _ => {}
        }
    }

    fn wants_detail(&self) -> bool {
        true
    }

    fn frame(&mut self, frame: &RgbdFrame, sight: &Sight, base_from_camera: &Isometry3<f64>) {
        let mut c = clock(&self.clock);
        c.frames += 1;
        at(&self.stream, &c, frame.timestamp_secs);
        let every = if sight.sightings.is_empty() {
            self.config.empty_every_s
        } else {
            self.config.detail_every_s
        };
        let full = self.looking_again
            || self
                .last_full_frame_s
                .is_none_or(|last| frame.timestamp_secs - last >= every - 1e-6);
        if full {
            self.last_full_frame_s = Some(frame.timestamp_secs);
        }
        frames::log_frame(&self.stream, &mut c, frame, sight, base_from_camera, full);
    }

    fn planned(&mut self, tcp_path_m: &[Point3<f64>]) {
        let time_s = self.now_s();
        let mut c = clock(&self.clock);
        at(&self.stream, &c, time_s);
        log(
            &self.stream,
            &mut c,
            "world/tcp/planned",
            &rerun::LineStrips3D::new([points(tcp_path_m)])
                .with_colors([colour([0.95, 0.85, 0.1])])
                .with_radii([0.002]),
            false,
        );
    }
}

impl RunWatcher for Recorder {
    fn calibrated(
        &mut self,
        estimate: &Isometry3<f64>,
        truth: &Isometry3<f64>,
        report: &CalibrationReport,
    ) {
        let mut c = clock(&self.clock);
        at(&self.stream, &c, 0.0);
        log(
            &self.stream,
            &mut c,
            "world/camera_true",
            &transform(truth),
            false,
        );
        frames::log_camera_pose(&self.stream, &mut c, estimate);
        drop(c);
        self.text(
            0.0,
            rerun::TextLogLevel::INFO,
            format!(
                "calibration ({}, {} points): {:.2} mm and {:.3}° from the true pose, residual rms {:.2} mm",
                report.method,
                report.points,
                report.translation_error_mm,
                report.rotation_error_deg,
                report.rms_mm
            ),
        );
    }

    fn trial_started(&mut self, trial: usize, world: &SharedWorld) {
        self.last_full_frame_s = None;
        let mut w = lock(world);
        let mut c = clock(&self.clock);
        at(&self.stream, &c, w.time_s());
        if !self.robot_logged {
            match world::log_cell(&self.stream, &mut c, &w) {
                Ok(()) => self.robot_logged = true,
                Err(e) => {
                    c.error.get_or_insert(e.to_string());
                }
            }
        }
        // What the last trial left is gone: its world is.
        log(
            &self.stream,
            &mut c,
            "world/objects",
            &rerun::Clear::recursive(),
            false,
        );
        drop(c);
        match world::Sampler::new(self.stream.clone(), self.clock.clone(), &w, self.config) {
            Ok(sampler) => w.listen(Box::new(sampler)),
            Err(e) => {
                clock(&self.clock).error.get_or_insert(e.to_string());
            }
        }
        drop(w);
        self.world = Some(world.clone());
        self.text(
            0.0,
            rerun::TextLogLevel::INFO,
            format!("trial {trial} starts"),
        );
    }

    fn trial_ended(
        &mut self,
        trial: usize,
        outcomes: &[ObjectOutcome],
        attempts: &[Attempt],
        error: Option<&str>,
    ) {
        let end_s = self.now_s();
        for o in outcomes.iter().filter(|o| o.wanted) {
            let (level, verdict) = if o.in_bin {
                (rerun::TextLogLevel::INFO, "success: in the bin".to_string())
            } else {
                let why = attempts
                    .iter()
                    .filter(|a| a.object == Some(o.object))
                    .find_map(|a| a.failure.clone())
                    .unwrap_or_else(|| match o.attempts {
                        0 => "never attempted".to_string(),
                        _ => "not in the bin".to_string(),
                    });
                (rerun::TextLogLevel::WARN, format!("failure: {why}"))
            };
            let positioned = o
                .position_error_m
                .map_or(String::from("not positioned"), |e| {
                    format!("positioned {:.1} mm off", e * 1e3)
                });
            self.text(
                end_s,
                level,
                format!(
                    "trial {trial}, object {} ({}): {verdict}; {positioned}",
                    o.object, o.family
                ),
            );
        }
        if let Some(e) = error {
            self.text(end_s, rerun::TextLogLevel::ERROR, e.to_string());
        }
        let mut c = clock(&self.clock);
        c.offset_s += end_s;
        c.executed.clear();
        drop(c);
        self.world = None;
        self.trial_time_s = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::PickStage;

    #[test]
    fn events_read_as_log_lines_at_their_level() {
        let slip = CellEvent::Failed {
            time_s: 3.0,
            stage: PickStage::Transfer,
            reason: "slip: the gripper reports Closed instead of holding".into(),
        };
        let (level, text) = describe(&slip).expect("logged");
        assert_eq!(level, rerun::TextLogLevel::WARN);
        assert!(text.contains("Transfer") && text.contains("slip"), "{text}");
        let stop = CellEvent::Failed {
            time_s: 3.0,
            stage: PickStage::Descend,
            reason: "protective stop: wrist_3_link touched the belt".into(),
        };
        assert_eq!(
            describe(&stop).map(|d| d.0),
            Some(rerun::TextLogLevel::ERROR)
        );
        let chosen = CellEvent::Chosen {
            time_s: 1.0,
            class: "water_bottle".into(),
            confidence: 0.98,
            object_m: [0.7, 0.0, 0.0],
            grasp_m: [0.7, 0.0, 0.12],
            yaw_rad: 0.5,
            intercept_s: None,
        };
        let (_, text) = describe(&chosen).expect("logged");
        assert!(
            text.contains("water_bottle (0.98) at (0.700, 0.000, 0.120)"),
            "{text}"
        );
        let nothing = CellEvent::Perceived {
            time_s: 0.0,
            objects: Vec::new(),
            segmentation_ms: 1.0,
            classification_ms: 0.0,
        };
        assert!(describe(&nothing).is_none(), "an empty frame is no news");
        assert!(describe(&CellEvent::Idle { time_s: 0.0 }).is_none());
    }
}
