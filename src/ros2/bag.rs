//! `twinpick run --mcap FILE`: the run as a ROS 2 bag, the topics `twinpick twin --ros2`
//! publishes live. The world's state is written as it steps, at the controller's rate of sim
//! time; each camera frame the cell took, as it took it. Trials follow one another on one
//! clock: a trial's times start where the last one's ended.

use super::{BridgeError, Broadcaster, camera_frames};
use crate::cell::sight::Sight;
use crate::cell::{CellEvent, Observer};
use crate::run::score::{Attempt, ObjectOutcome};
use crate::run::{CalibrationReport, RunWatcher};
use nalgebra::Isometry3;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, PoisonError};
use twinpick_perception::RgbdFrame;
use twinpick_ros2::camera::DepthEncoding;
use twinpick_ros2::msg::Time;
use twinpick_ros2::{Bag, Topics, TopicsConfig};
use twinpick_sim::world::lock;
use twinpick_sim::{SharedWorld, StepListener, World};

#[derive(Debug)]
struct Shared {
    bag: Option<Bag>,
    broadcaster: Option<Broadcaster>,
    /// Sim time of the trials before this one, seconds.
    offset_s: f64,
    error: Option<String>,
}

type Writer = Arc<Mutex<Shared>>;

fn shared(w: &Writer) -> std::sync::MutexGuard<'_, Shared> {
    w.lock().unwrap_or_else(PoisonError::into_inner)
}

impl Shared {
    fn stamp(&self, t_s: f64) -> Time {
        Time::from_secs(self.offset_s + t_s)
    }

    /// Runs `write` on the bag and the broadcaster, keeping the first failure.
    fn with(&mut self, write: impl FnOnce(&mut Bag, &Broadcaster) -> Result<(), BridgeError>) {
        if self.error.is_some() {
            return;
        }
        if let (Some(bag), Some(b)) = (self.bag.as_mut(), self.broadcaster.as_ref())
            && let Err(e) = write(bag, b)
        {
            self.error = Some(e.to_string());
        }
    }
}

/// Records a run as a bag: give it to `run_scenario` as its watcher, then
/// [`BagRecorder::finish`].
#[derive(Debug)]
pub struct BagRecorder {
    writer: Writer,
    path: PathBuf,
    topics: TopicsConfig,
    depth: DepthEncoding,
    state_period_s: f64,
    calibrated: Option<Isometry3<f64>>,
    world: Option<SharedWorld>,
}

impl BagRecorder {
    /// A bag at `path`, the state written every `state_period_s` of sim time.
    pub fn create(
        path: &Path,
        topics: TopicsConfig,
        depth: DepthEncoding,
        state_period_s: f64,
    ) -> Result<BagRecorder, BridgeError> {
        Ok(BagRecorder {
            writer: Arc::new(Mutex::new(Shared {
                bag: Some(Bag::create(path)?),
                broadcaster: None,
                offset_s: 0.0,
                error: None,
            })),
            path: path.to_path_buf(),
            topics,
            depth,
            state_period_s,
            calibrated: None,
            world: None,
        })
    }

    /// Closes the bag: its messages written, or the first failure.
    pub fn finish(self) -> Result<(PathBuf, u64), BridgeError> {
        let mut s = shared(&self.writer);
        if let Some(e) = s.error.take() {
            return Err(BridgeError::Bag {
                path: self.path.display().to_string(),
                reason: e,
            });
        }
        let Some(bag) = s.bag.take() else {
            return Ok((self.path.clone(), 0));
        };
        let messages = bag.messages();
        Ok((bag.finish()?, messages))
    }
}

/// Writes the world's state into the bag as it steps.
struct StateSampler {
    writer: Writer,
    every_s: f64,
    next_s: f64,
}

impl StepListener for StateSampler {
    fn stepped(&mut self, w: &World) {
        let now = w.time_s();
        if now + 1e-9 < self.next_s {
            return;
        }
        // On the rate's own grid, not a period after whichever step came: steps are 1/240 s.
        self.next_s = (self.next_s + self.every_s).max(now - self.every_s);
        let mut s = shared(&self.writer);
        let stamp = s.stamp(now);
        s.with(|bag, b| b.state(bag, w, stamp));
    }
}

impl Observer for BagRecorder {
    fn event(&mut self, _event: &CellEvent) {}

    fn frame(&mut self, frame: &RgbdFrame, _sight: &Sight, _base_from_camera: &Isometry3<f64>) {
        let mut s = shared(&self.writer);
        let stamp = s.stamp(frame.timestamp_secs);
        s.with(|bag, b| b.frame(bag, frame, stamp));
    }
}

impl RunWatcher for BagRecorder {
    fn calibrated(
        &mut self,
        estimate: &Isometry3<f64>,
        _truth: &Isometry3<f64>,
        _report: &CalibrationReport,
    ) {
        self.calibrated = Some(*estimate);
        // The world before the bag, as the world's stepping takes them.
        let w = self.world.as_ref().map(lock);
        let mut s = shared(&self.writer);
        if let Some(b) = s.broadcaster.as_mut() {
            b.set_calibrated(*estimate);
        }
        if let Some(w) = w {
            let stamp = s.stamp(w.time_s());
            s.with(|bag, b| b.statics(bag, &w, stamp));
        }
    }

    fn trial_started(&mut self, _trial: usize, world: &SharedWorld) {
        let mut w = lock(world);
        let mut s = shared(&self.writer);
        if s.broadcaster.is_none() {
            match Broadcaster::new(
                &w,
                Topics::new(&self.topics),
                camera_frames(&self.topics.camera),
                self.depth,
            ) {
                Ok(mut b) => {
                    if let Some(c) = self.calibrated {
                        b.set_calibrated(c);
                    }
                    s.broadcaster = Some(b);
                }
                Err(e) => {
                    s.error.get_or_insert(e.to_string());
                }
            }
        }
        let stamp = s.stamp(w.time_s());
        s.with(|bag, b| b.statics(bag, &w, stamp));
        drop(s);
        let sampler = StateSampler {
            writer: self.writer.clone(),
            every_s: self.state_period_s.max(w.dt()),
            next_s: w.time_s(),
        };
        w.listen(Box::new(sampler));
        drop(w);
        self.world = Some(world.clone());
    }

    fn trial_ended(
        &mut self,
        _trial: usize,
        _outcomes: &[ObjectOutcome],
        _attempts: &[Attempt],
        _error: Option<&str>,
    ) {
        if let Some(world) = self.world.take() {
            let end_s = lock(&world).time_s();
            shared(&self.writer).offset_s += end_s;
        }
    }
}
