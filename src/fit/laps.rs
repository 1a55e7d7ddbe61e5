//! A fit's stages, timed and open to being called off: each stage's end
//! is logged (`-vv`), and a fit whose `halt` flag is set stops there. The
//! daemon halts a refit that a refit over more points has made moot.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

pub struct Laps<'a> {
    clock: Instant,
    halt: &'a AtomicBool,
}

impl<'a> Laps<'a> {
    pub fn new(halt: &'a AtomicBool) -> Laps<'a> {
        Laps {
            clock: Instant::now(),
            halt,
        }
    }

    /// Logs that `stage` is done; `None` when the fit is to stop.
    pub fn done(&self, stage: &str) -> Option<()> {
        tracing::debug!("{stage}: {:.3} s", self.clock.elapsed().as_secs_f64());
        self.go_on()
    }

    /// Whether the fit is to stop: a long stage asks between its parts
    /// and skips the rest, which its [`Laps::done`] then calls off.
    pub fn halted(&self) -> bool {
        self.halt.load(Ordering::Relaxed)
    }

    /// `None` when the fit is to stop: between the parts of a stage that
    /// have nothing to skip inside them.
    pub fn go_on(&self) -> Option<()> {
        (!self.halted()).then_some(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_set_flag_stops_at_the_next_stage() {
        let halt = AtomicBool::new(false);
        let laps = Laps::new(&halt);
        assert_eq!(laps.done("one"), Some(()));
        halt.store(true, Ordering::Relaxed);
        assert_eq!(laps.done("two"), None);
        assert!(laps.halted());
        assert_eq!(laps.go_on(), None);
    }
}
