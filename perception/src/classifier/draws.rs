//! burn's flex backend draws every random number (initial weights, dropout masks, the seeds of
//! the kernels' dropout) from one generator per process, which `Device::seed` resets. Two
//! trainings in one process at once, or a training beside a network drawn at random, would take
//! turns at it, and neither would draw what its seed gives: the test binaries run their tests two
//! at a time, and a training whose losses a test reads came out different on a loaded machine.
//! Whatever draws a sequence that must stay in order holds [`in_order`] for as long as it draws.

use std::cell::Cell;
use std::sync::{Mutex, MutexGuard};

static GENERATOR: Mutex<()> = Mutex::new(());

thread_local! {
    /// Whether this thread holds the generator already (a training draws its network's initial
    /// weights while it holds it).
    static HELD: Cell<bool> = const { Cell::new(false) };
}

/// The process's random draws held for one sequence; released when dropped.
#[derive(Debug)]
pub struct InOrder {
    guard: Option<MutexGuard<'static, ()>>,
}

/// Waits until no other thread is drawing a sequence, then holds the generator; a thread that
/// holds it already gets a guard that holds nothing more.
pub fn in_order() -> InOrder {
    if HELD.with(Cell::get) {
        return InOrder { guard: None };
    }
    // A sequence that panicked left nothing to repair: the lock guards no data.
    let guard = GENERATOR
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    HELD.with(|held| held.set(true));
    InOrder { guard: Some(guard) }
}

impl Drop for InOrder {
    fn drop(&mut self) {
        if self.guard.is_some() {
            HELD.with(|held| held.set(false));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_thread_that_holds_the_draws_takes_them_again_and_another_waits() {
        let outer = in_order();
        let inner = in_order();
        assert!(outer.guard.is_some() && inner.guard.is_none());
        drop(inner);
        // Still held by `outer`: another thread cannot take it.
        std::thread::scope(|s| {
            s.spawn(|| assert!(GENERATOR.try_lock().is_err()));
        });
        drop(outer);
        // Released: this thread takes it afresh (after any other test's sequence ends).
        assert!(!HELD.with(Cell::get));
        assert!(in_order().guard.is_some());
    }
}
