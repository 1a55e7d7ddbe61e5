//! A fit's stages, timed and open to being called off: each stage's end
//! is logged (`-vv`) with how many cores it kept busy, and a fit whose
//! `halt` flag is set stops there. The daemon halts a refit that a refit
//! over more points has made moot.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

pub struct Laps<'a> {
    clock: Instant,
    /// The wall clock and the process's CPU time at the last stage's end,
    /// seconds.
    last: Mutex<(f64, f64)>,
    halt: &'a AtomicBool,
}

/// The CPU time of every thread of the process so far, seconds.
fn process_cpu() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec for the call to fill.
    let ok = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) } == 0;
    if ok {
        t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
    } else {
        0.0
    }
}

impl<'a> Laps<'a> {
    pub fn new(halt: &'a AtomicBool) -> Laps<'a> {
        Laps {
            clock: Instant::now(),
            last: Mutex::new((0.0, process_cpu())),
            halt,
        }
    }

    /// Logs that `stage` is done (the fit's time so far, and the cores the
    /// stage kept busy: its CPU time over its wall time); `None` when the
    /// fit is to stop.
    pub fn done(&self, stage: &str) -> Option<()> {
        let (wall, cpu) = (self.clock.elapsed().as_secs_f64(), process_cpu());
        if let Ok(mut last) = self.last.lock() {
            let cores = (cpu - last.1) / (wall - last.0).max(1e-9);
            tracing::debug!("{stage}: {wall:.3} s ({cores:.1} cores)");
            *last = (wall, cpu);
        }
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
