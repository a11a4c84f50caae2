//! The controller's clock, for a cell driving a robot over the network: the time is the
//! latest RTDE state's stamp, and waiting waits for the controller's time to pass. A twin
//! served faster than real time then keeps the cell's waits in step with its world, and the
//! twin camera's frames carry the same clock.

use crate::cell::Clock;
use std::time::Duration;
use twinpick_robot::ur_client::UrRobot;

#[derive(Debug, Clone)]
pub struct ControllerClock {
    robot: UrRobot,
    /// The last time read, for when the link is down.
    last_s: f64,
}

impl ControllerClock {
    pub fn new(robot: UrRobot) -> Self {
        let last_s = robot.time_s().unwrap_or(0.0);
        ControllerClock { robot, last_s }
    }
}

impl Clock for ControllerClock {
    fn now_s(&self) -> f64 {
        self.robot.time_s().unwrap_or(self.last_s)
    }

    fn wait(&mut self, seconds: f64) {
        if seconds <= 0.0 {
            return;
        }
        let Ok(start) = self.robot.time_s() else {
            // No controller to count with: wait on the wall clock, so the cell does not spin.
            std::thread::sleep(Duration::from_secs_f64(seconds.min(1.0)));
            return;
        };
        let until = start + seconds;
        loop {
            match self.robot.link.next_state() {
                Ok(s) if s.timestamp_s >= until => {
                    self.last_s = s.timestamp_s;
                    return;
                }
                Ok(s) => self.last_s = s.timestamp_s,
                // The next call on the arm reports the lost link; here the wait just ends.
                Err(_) => return,
            }
        }
    }
}
