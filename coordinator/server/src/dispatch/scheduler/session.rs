//! A worker's session: its kind, fence identity, slots, leases and outbox.

use super::Outbox;
use crate::dispatch::fences::FenceKey;
use crate::dispatch::worker_kinds::{Kind, Needs};
use std::collections::HashSet;
use std::sync::Arc;
use std::time::Instant;
use trot_proto::{self as proto, coordinator_message};

pub(super) struct Session {
    pub(super) id: String,
    pub(super) name: String,
    pub(super) version: String,
    /// Its determinism fingerprint and capabilities, from its Hello (shared by its kind's
    /// sessions).
    pub(super) kind: Arc<Kind>,
    /// The worker's identity for fences and for verification.
    pub(super) fence: FenceKey,
    /// Fenced off: given no work until the fence is cleared (mirrors `State::fences`).
    pub(super) fenced: bool,
    pub(super) slots: u32,
    pub(super) free: u32,
    pub(super) evaluations: u64,
    pub(super) last_seen: Instant,
    /// Silent past the lease timeout: given no work until it speaks again.
    pub(super) silent: bool,
    /// The tasks it holds a lease on.
    pub(super) leases: HashSet<u64>,
    /// Its place in its kind's ready queue, while it is ready.
    pub(super) ready_at: Option<u64>,
    pub(super) outbox: Outbox,
}

impl Session {
    /// Whether it may be given work now (busy or not).
    pub(super) fn available(&self) -> bool {
        !self.silent && !self.fenced
    }

    /// Whether it may be given a task now: available, with a free slot.
    pub(super) fn ready(&self) -> bool {
        self.free > 0 && self.available()
    }

    /// Whether this worker may evaluate the tasks of a run that needs `needs`.
    pub(super) fn serves(&self, needs: &Needs) -> bool {
        self.kind.serves(needs)
    }

    pub(super) fn send(&self, kind: coordinator_message::Kind) -> bool {
        self.outbox
            .send(Box::new(proto::CoordinatorMessage { kind: Some(kind) }))
            .is_ok()
    }
}
