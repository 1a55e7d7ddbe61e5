//! A full refit: a copy of the store fitted on a thread of its own, at a
//! lower priority than ingest, its plan sent back to the fitting loop and
//! then, if asked for, the suggested setups made from it.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crossbeam_channel::Sender;

use super::Stage;
use crate::daemon::stages::Stage as Step;
use crate::fit::{Params, Plan, fit_default_unless_halted};

/// What a refit thread sends back: its plan (none if it was halted), the
/// points it covered and what it took.
pub(super) struct Refitted {
    pub plan: Option<Plan>,
    pub covered: usize,
    pub took: Duration,
}

/// A refit running on its own thread.
pub(super) struct InFlight {
    pub covered: usize,
    halt: Arc<AtomicBool>,
    /// When it was called off: its winding down delays the refit after it.
    pub halted_at: Option<Instant>,
}

impl InFlight {
    /// Calls the refit off at its next stage: a refit over more points has
    /// made it moot.
    pub fn halt(&mut self) {
        self.halt.store(true, Ordering::Relaxed);
        self.halted_at.get_or_insert_with(Instant::now);
    }
}

impl Stage {
    /// A refit of the store as it stands, on its own thread, and after its
    /// plan the suggestions if asked for.
    pub(super) fn start_refit(&self, done: Sender<Refitted>, with_suggestions: bool) -> InFlight {
        let frozen = self.store.freeze();
        let covered = frozen.len();
        let halt = Arc::new(AtomicBool::new(false));
        let suggest = with_suggestions.then(|| self.suggest.clone());
        let counters = self.counters.clone();
        let halted = halt.clone();
        std::thread::spawn(move || {
            lower_priority();
            let clock = Instant::now();
            let stages = &counters.stages;
            let input = stages.time(Step::RefitCopy, || {
                frozen.to_fit_input(Params::default().cell)
            });
            let plan = stages.time(Step::Refit, || {
                fit_default_unless_halted(&input, &Params::default(), &halted)
            });
            let kept = suggest.is_some().then(|| plan.clone()).flatten();
            let took = clock.elapsed();
            let _ = done.send(Refitted {
                plan,
                covered,
                took,
            });
            hand_back_free_memory();
            // After the plan, which never waits for these; only when a
            // setup or the scan ends, or a client asks, so a long scan's
            // ingest keeps its cores.
            if let (Some(s), Some(kept)) = (suggest, kept) {
                stages.time(Step::Suggest, || {
                    let coverage = crate::suggest::coverage::interior_coverage(&kept, &input);
                    if let Ok(mut slot) = counters.interior.lock() {
                        *slot = coverage;
                    }
                    s.make(&kept, &input);
                });
            }
        });
        InFlight {
            covered,
            halt,
            halted_at: None,
        }
    }
}

/// Hands the free memory of every arena back to the system: what a
/// refit's buffers left free (`serve` lets arenas keep 64 MB) is not to
/// add to the peak of what follows.
fn hand_back_free_memory() {
    #[cfg(target_env = "gnu")]
    // SAFETY: a plain call into the allocator, which locks its arenas.
    unsafe {
        libc::malloc_trim(0);
    }
}

/// Refits yield the processor to ingest: points are never slowed for a
/// plan, which can lag a little instead (Linux: nice 10 for this thread).
pub(crate) fn lower_priority() {
    // SAFETY: plain system calls on the calling thread, no pointers.
    let r = unsafe { libc::setpriority(libc::PRIO_PROCESS, libc::gettid() as libc::id_t, 10) };
    if r != 0 {
        tracing::debug!("setpriority: {}", std::io::Error::last_os_error());
    }
}
