//! The twin as the cell's hardware: the synthetic Xtion, the simulated arm and gripper, and
//! the simulation's clock, all over one shared world. The scenario runner keeps the world
//! handle to score against ground truth; the cell gets only these four, through their traits.

use crate::cell::Clock;
use twinpick_sim::world::{SharedWorld, lock};
use twinpick_sim::{SimArm, SimGripper, XtionSim};

/// The twin's clock: waiting steps the physics.
#[derive(Debug, Clone)]
pub struct TwinClock {
    world: SharedWorld,
}

impl TwinClock {
    pub fn new(world: SharedWorld) -> Self {
        TwinClock { world }
    }
}

impl Clock for TwinClock {
    fn now_s(&self) -> f64 {
        lock(&self.world).time_s()
    }

    fn wait(&mut self, seconds: f64) {
        if seconds > 0.0 {
            lock(&self.world).run_for(seconds);
        }
    }
}

/// The four parts a cell runs on, in the twin.
#[derive(Debug)]
pub struct TwinParts {
    pub camera: XtionSim,
    pub arm: SimArm,
    pub gripper: SimGripper,
    pub clock: TwinClock,
}

impl TwinParts {
    pub fn new(world: &SharedWorld) -> Result<Self, twinpick_sim::Error> {
        Ok(TwinParts {
            camera: XtionSim::new(world.clone())?,
            arm: SimArm::new(world.clone()),
            gripper: SimGripper::new(world.clone()),
            clock: TwinClock::new(world.clone()),
        })
    }
}
