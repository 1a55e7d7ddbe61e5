//! The fitting thread's loop: take batches, flush the journal, start a
//! refit when enough has changed and adopt its plan, publish at the
//! publish interval, and when the scan ends (or a folder has nothing
//! waiting) refit over everything and publish that as complete.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, RecvError, Sender, select};

use super::refit::{InFlight, Refitted};
use super::{FLUSH_EVERY, Stage};
use crate::cloud::Batch;
use crate::daemon::arrival::Arrival;
use crate::daemon::notify::{notify, watchdog_interval};

/// Where the loop stands between two turns.
struct Progress {
    /// The batch channel is still open.
    open: bool,
    /// The source has nothing more waiting (a folder between files):
    /// refit over everything and publish it as complete.
    settle: bool,
    /// The refit running, halted or not: one at a time.
    refitting: Option<InFlight>,
    last_publish: Instant,
    last_flush: Instant,
    last_watchdog: Instant,
}

impl Stage {
    /// Restores `journal` and runs until the batch channel closes and the
    /// last plan is out, then stays to tell the watchdog it is alive. With
    /// `stop` set, a closed channel ends it at once: every batch taken is
    /// on disk, the plan is published as it stands, and no last refit is
    /// waited for.
    pub fn run(mut self, journal: Vec<Batch>, batches: Receiver<Arrival>, stop: Arc<AtomicBool>) {
        self.restore(journal);
        self.start_journal_writer();
        let (done_tx, done_rx) = crossbeam_channel::bounded::<Refitted>(1);
        let now = Instant::now();
        let mut p = Progress {
            open: true,
            settle: false,
            refitting: None,
            last_publish: now - Duration::from_secs(1),
            last_flush: now,
            last_watchdog: now,
        };
        let tick = self.config.publish_interval.min(FLUSH_EVERY) / 2;
        let watchdog = watchdog_interval();
        loop {
            // A closed batch channel is always ready: once it is, wait on
            // the refit alone, or this loop would spin through the last one.
            let refit = if p.open {
                select! {
                    recv(batches) -> b => {
                        if !self.take(b, &mut p, &stop) {
                            return;
                        }
                        None
                    },
                    recv(done_rx) -> r => r.ok(),
                    default(tick) => None,
                }
            } else {
                done_rx.recv_timeout(tick).ok()
            };
            if let Some(r) = refit {
                self.refitted(r, &mut p);
            }
            let now = Instant::now();
            if now - p.last_flush >= FLUSH_EVERY {
                self.flush(false);
                p.last_flush = now;
            }
            self.refit_if_due(&mut p, &done_tx);
            if let Some(every) = watchdog
                && now - p.last_watchdog >= every
            {
                // From this loop: it proves ingest and fitting go on.
                notify("WATCHDOG=1");
                p.last_watchdog = now;
            }
            let caught_up = p.refitting.is_none() && self.covered == self.store.len();
            if !p.open && caught_up {
                self.complete();
                // The daemon keeps serving the plan; this thread has
                // nothing left to do but say it is alive.
                idle(watchdog, &stop);
                return;
            }
            if p.settle && caught_up {
                p.settle = false;
                self.flush(false);
                self.publish(true);
                p.last_publish = now;
                continue;
            }
            if self.dirty && now - p.last_publish >= self.config.publish_interval {
                self.publish(false);
                p.last_publish = now;
            }
        }
    }

    fn start_journal_writer(&mut self) {
        if let Some(j) = self.journal.as_mut() {
            let counters = self.counters.clone();
            let writer = j.start_writer(FLUSH_EVERY, move |event| counters.journal(event));
            if let Err(e) = writer {
                tracing::error!("journal writer: {e}");
            }
        }
    }

    /// Takes what the source sent; false when the daemon is stopping and
    /// the loop is to end now.
    fn take(
        &mut self,
        arrival: Result<Arrival, RecvError>,
        p: &mut Progress,
        stop: &AtomicBool,
    ) -> bool {
        match arrival {
            Ok(Arrival::Points(b)) => self.ingest(b),
            Ok(Arrival::Taken(file)) => {
                if let Some(j) = self.journal.as_mut() {
                    j.append_file(&file);
                }
            }
            Ok(Arrival::Idle) => p.settle = true,
            // The scan is over: everything to disk now.
            Err(RecvError) => {
                p.open = false;
                self.flush(true);
                if stop.load(Ordering::Relaxed) {
                    self.publish(false);
                    tracing::info!("stopped: {} points stored", self.store.len());
                    return false;
                }
            }
        }
        true
    }

    /// The refit's plan is adopted, unless it was halted first.
    fn refitted(&mut self, r: Refitted, p: &mut Progress) {
        if let Some(at) = p.refitting.take().and_then(|f| f.halted_at) {
            tracing::debug!(
                "halted refit wound down in {:.3} s",
                at.elapsed().as_secs_f64()
            );
        }
        if let Some(plan) = r.plan {
            self.adopt(plan, r.covered, r.took);
        }
    }

    /// While the scan runs, a refit when enough has changed; once it has
    /// ended, one more over everything.
    fn refit_if_due(&mut self, p: &mut Progress, done: &Sender<Refitted>) {
        let everything = (!p.open || p.settle) && self.covered < self.store.len();
        if everything
            && let Some(f) = &mut p.refitting
            && f.covered < self.store.len()
        {
            // Moot: the refit over everything is what is waited for. It
            // starts when this one has wound down, which is soon: two at
            // once would hold two copies of the store (peak memory +40 %).
            f.halt();
        }
        let asked = self.suggest.asked.load(Ordering::Relaxed) && !self.store.is_empty();
        if p.refitting.is_none() && (self.wants_refit() || everything || asked) {
            // With the last refit of a setup or of the scan, or asked.
            let with_suggestions = asked || self.suggest_due || !p.open || p.settle;
            if with_suggestions {
                self.suggest.asked.store(false, Ordering::Relaxed);
                self.suggest_due = false;
            }
            p.refitting = Some(self.start_refit(done.clone(), with_suggestions));
        }
    }

    /// The scan is over and its last refit adopted: on disk, and out as
    /// complete.
    fn complete(&mut self) {
        self.flush(true);
        self.publish(true);
        tracing::info!(
            "scan complete: {} points stored of {} received",
            self.store.len(),
            self.store.received
        );
    }
}

/// Tells the watchdog this thread is alive until `stop` is set.
fn idle(watchdog: Option<Duration>, stop: &AtomicBool) {
    const POLL: Duration = Duration::from_millis(50);
    let mut last = Instant::now();
    while !stop.load(Ordering::Relaxed) {
        std::thread::sleep(POLL);
        if watchdog.is_some_and(|every| last.elapsed() >= every) {
            notify("WATCHDOG=1");
            last = Instant::now();
        }
    }
}
