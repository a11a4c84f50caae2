//! A run's topics, those `twinpick twin --ros2` publishes, into any sink: a bag for
//! `twinpick run --mcap FILE`, the DDS domain for `twinpick run --ros2`. The world's state is
//! written as it steps, at the controller's rate of sim time; each camera frame the cell
//! took, as it took it; the camera's calibrated pose once the cell has it. Trials follow one
//! another on one clock: a trial's times start where the last one's ended.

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
use twinpick_ros2::{Bag, Sink, Topics, TopicsConfig};
use twinpick_sim::world::lock;
use twinpick_sim::{SharedWorld, StepListener, World};

#[derive(Debug)]
struct Shared<S> {
    sink: Option<S>,
    broadcaster: Option<Broadcaster>,
    /// Sim time of the trials before this one, seconds.
    offset_s: f64,
    error: Option<String>,
}

type Writer<S> = Arc<Mutex<Shared<S>>>;

fn shared<S>(w: &Writer<S>) -> std::sync::MutexGuard<'_, Shared<S>> {
    w.lock().unwrap_or_else(PoisonError::into_inner)
}

impl<S: Sink> Shared<S> {
    fn stamp(&self, t_s: f64) -> Time {
        Time::from_secs(self.offset_s + t_s)
    }

    /// Runs `write` on the sink and the broadcaster, keeping the first failure.
    fn with(&mut self, write: impl FnOnce(&mut S, &Broadcaster) -> Result<(), BridgeError>) {
        if self.error.is_some() {
            return;
        }
        if let (Some(sink), Some(b)) = (self.sink.as_mut(), self.broadcaster.as_ref())
            && let Err(e) = write(sink, b)
        {
            self.error = Some(e.to_string());
        }
    }
}

/// Writes a run's topics into a sink: give it to `run_scenario` as its watcher, then
/// [`TopicWatcher::finish`].
#[derive(Debug)]
pub struct TopicWatcher<S> {
    writer: Writer<S>,
    topics: TopicsConfig,
    depth: DepthEncoding,
    state_period_s: f64,
    calibrated: Option<Isometry3<f64>>,
    world: Option<SharedWorld>,
}

/// A run as a ROS 2 bag.
pub type BagRecorder = TopicWatcher<Bag>;

impl<S: Sink + Send + 'static> TopicWatcher<S> {
    /// Into `sink`, the state every `state_period_s` of sim time.
    pub fn new(sink: S, topics: TopicsConfig, depth: DepthEncoding, state_period_s: f64) -> Self {
        TopicWatcher {
            writer: Arc::new(Mutex::new(Shared {
                sink: Some(sink),
                broadcaster: None,
                offset_s: 0.0,
                error: None,
            })),
            topics,
            depth,
            state_period_s,
            calibrated: None,
            world: None,
        }
    }

    /// The sink back, or the first failure to write to it.
    pub fn finish(self) -> Result<S, BridgeError> {
        let mut s = shared(&self.writer);
        if let Some(reason) = s.error.take() {
            return Err(BridgeError::Sink(reason));
        }
        s.sink
            .take()
            .ok_or_else(|| BridgeError::Sink("finished twice".into()))
    }
}

impl BagRecorder {
    /// A bag at `path`.
    pub fn create(
        path: &Path,
        topics: TopicsConfig,
        depth: DepthEncoding,
        state_period_s: f64,
    ) -> Result<BagRecorder, BridgeError> {
        Ok(TopicWatcher::new(
            Bag::create(path)?,
            topics,
            depth,
            state_period_s,
        ))
    }

    /// Closes the bag: where it is and how many messages it holds.
    pub fn close(self) -> Result<(PathBuf, u64), BridgeError> {
        let bag = self.finish()?;
        let messages = bag.messages();
        Ok((bag.finish()?, messages))
    }
}

/// Writes the world's state into the sink as it steps.
struct StateSampler<S> {
    writer: Writer<S>,
    every_s: f64,
    next_s: f64,
}

impl<S: Sink + Send> StepListener for StateSampler<S> {
    fn stepped(&mut self, w: &World) {
        let now = w.time_s();
        if now + 1e-9 < self.next_s {
            return;
        }
        // On the rate's own grid, not a period after whichever step came: steps are 1/240 s.
        self.next_s = (self.next_s + self.every_s).max(now - self.every_s);
        let mut s = shared(&self.writer);
        let stamp = s.stamp(now);
        s.with(|sink, b| b.state(sink, w, stamp));
    }
}

impl<S: Sink + Send + 'static> Observer for TopicWatcher<S> {
    fn event(&mut self, _event: &CellEvent) {}

    fn frame(&mut self, frame: &RgbdFrame, _sight: &Sight, _base_from_camera: &Isometry3<f64>) {
        let mut s = shared(&self.writer);
        let stamp = s.stamp(frame.timestamp_secs);
        s.with(|sink, b| b.frame(sink, frame, stamp));
    }
}

impl<S: Sink + Send + 'static> RunWatcher for TopicWatcher<S> {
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
            s.with(|sink, b| b.statics(sink, &w, stamp));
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
        s.with(|sink, b| b.statics(sink, &w, stamp));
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
