//! Time as the cell sees it. The real cell waits on the wall clock; the twin's clock is its
//! simulation's, which only advances when something steps it, so waiting steps the world.

/// What the cell reads the time from and waits on.
pub trait Clock: Send {
    /// Seconds since some fixed start, on the same clock as the camera's frame stamps.
    fn now_s(&self) -> f64;
    /// Lets `seconds` pass.
    fn wait(&mut self, seconds: f64);
}

/// The wall clock, for the real cell.
#[derive(Debug, Clone, Copy)]
pub struct WallClock {
    start: std::time::Instant,
}

impl Default for WallClock {
    fn default() -> Self {
        WallClock {
            start: std::time::Instant::now(),
        }
    }
}

impl Clock for WallClock {
    fn now_s(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    fn wait(&mut self, seconds: f64) {
        if seconds > 0.0 {
            std::thread::sleep(std::time::Duration::from_secs_f64(seconds));
        }
    }
}
