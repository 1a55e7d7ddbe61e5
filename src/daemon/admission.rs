//! Client slots. A client that must show a token (on a listener beyond
//! loopback) waits in a small pool of its own until it does, and is closed
//! when it has not within the token timeout: idle connections that never
//! authenticate cannot fill the slots of the crew's tablets. When that
//! pool is full, its oldest connection makes room for the newest (as
//! sshd's MaxStartups does): a tablet sends its token within a round
//! trip, so idle connections would have to be opened faster than that to
//! keep it out. Admitted clients (with a token, or on loopback and the
//! Unix socket) have `max_clients` slots.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::sync::Notify;

/// The counters and limits the slots are taken from.
#[derive(Debug)]
pub struct Slots {
    /// Admitted clients, counted in STATUS `clients`.
    pub admitted: Arc<AtomicU64>,
    pub max_clients: usize,
    /// Clients still to show a token, oldest first, each with the bell
    /// that tells it to make room.
    pending: Mutex<VecDeque<(u64, Arc<Notify>)>>,
    next_id: AtomicU64,
    pub max_pending: usize,
    /// A pending client shows its token within this, or is closed.
    pub token_timeout: Duration,
}

impl Slots {
    pub fn new(
        admitted: Arc<AtomicU64>,
        max_clients: usize,
        max_pending: usize,
        token_timeout: Duration,
    ) -> Slots {
        Slots {
            admitted,
            max_clients,
            pending: Mutex::new(VecDeque::new()),
            next_id: AtomicU64::new(0),
            max_pending: max_pending.max(1),
            token_timeout,
        }
    }

    /// Whether one more admitted client fits.
    pub fn full(&self) -> bool {
        self.admitted.load(Ordering::Relaxed) as usize >= self.max_clients
    }

    fn admit(&self) -> Option<Admitted<'_>> {
        let held = Admitted(&self.admitted);
        let n = self.admitted.fetch_add(1, Ordering::Relaxed) + 1;
        (n as usize <= self.max_clients).then_some(held)
    }

    fn wait(&self) -> Pending<'_> {
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        let bell = Arc::new(Notify::new());
        if let Ok(mut q) = self.pending.lock() {
            while q.len() >= self.max_pending {
                if let Some((_, oldest)) = q.pop_front() {
                    oldest.notify_one();
                }
            }
            q.push_back((id, bell.clone()));
        }
        Pending {
            slots: self,
            id,
            bell,
        }
    }
}

/// One client's place: freed when dropped.
#[derive(Debug)]
pub enum Slot<'a> {
    Pending(Pending<'a>),
    Admitted(Admitted<'a>),
}

/// A place among the admitted.
#[derive(Debug)]
pub struct Admitted<'a>(&'a AtomicU64);

impl Drop for Admitted<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Relaxed);
    }
}

/// A place among those still to show a token.
#[derive(Debug)]
pub struct Pending<'a> {
    slots: &'a Slots,
    id: u64,
    /// Rung when a newer connection needs the place.
    bell: Arc<Notify>,
}

impl Drop for Pending<'_> {
    fn drop(&mut self) {
        if let Ok(mut q) = self.slots.pending.lock() {
            q.retain(|(id, _)| *id != self.id);
        }
    }
}

fn too_many(slots: &Slots) -> String {
    format!("too many clients (at most {})", slots.max_clients)
}

impl<'a> Slot<'a> {
    /// A place for a client that has (`admitted`) or has not yet shown
    /// what it needs, or why there is none.
    pub fn take(slots: &'a Slots, admitted: bool) -> Result<Slot<'a>, String> {
        if admitted {
            slots
                .admit()
                .map(Slot::Admitted)
                .ok_or_else(|| too_many(slots))
        } else {
            Ok(Slot::Pending(slots.wait()))
        }
    }

    /// Moves a client that has shown its token into the admitted pool.
    pub fn admit(&mut self, slots: &'a Slots) -> Result<(), String> {
        if let Slot::Pending(_) = self {
            *self = Slot::Admitted(slots.admit().ok_or_else(|| too_many(slots))?);
        }
        Ok(())
    }

    pub fn is_pending(&self) -> bool {
        matches!(self, Slot::Pending(_))
    }

    /// Resolves when a pending client must make room for a newer one;
    /// never for an admitted one.
    pub async fn evicted(&self) {
        match self {
            Slot::Pending(p) => p.bell.notified().await,
            Slot::Admitted(_) => std::future::pending().await,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn the_oldest_pending_client_makes_room_and_admission_has_its_own_limit() {
        let slots = Slots::new(Arc::new(AtomicU64::new(0)), 1, 2, Duration::from_secs(10));
        let mut a = Slot::take(&slots, false).unwrap();
        let b = Slot::take(&slots, false).unwrap();
        let c = Slot::take(&slots, false).unwrap();
        // `a` was rung (the bell keeps a permit for whoever waits next).
        tokio::time::timeout(Duration::from_secs(1), a.evicted())
            .await
            .unwrap();
        assert_eq!(slots.pending.lock().unwrap().len(), 2);
        let admitted = Slot::take(&slots, true).unwrap();
        assert!(slots.full());
        assert!(a.admit(&slots).unwrap_err().contains("too many clients"));
        drop(admitted);
        a.admit(&slots).unwrap();
        assert!(!a.is_pending() && slots.full());
        drop((b, c));
        assert!(slots.pending.lock().unwrap().is_empty());
    }
}
