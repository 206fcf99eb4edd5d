//! Runs as the coordinator keeps them: a status (the wire's `Run`) behind a watch channel, so
//! that clients read it at any time and watchers wake at every round, and a cancel signal.

use crate::registry::Registry;
use std::sync::Arc;
use tokio::sync::watch;
use trot_proto::{Run, RunState};

pub struct RunHandle {
    pub id: String,
    status: watch::Sender<Run>,
    cancel: watch::Sender<bool>,
}

impl RunHandle {
    pub fn new(run: Run) -> Arc<RunHandle> {
        Arc::new(RunHandle {
            id: run.id.clone(),
            status: watch::Sender::new(run),
            cancel: watch::Sender::new(false),
        })
    }

    pub fn status(&self) -> Run {
        self.status.borrow().clone()
    }

    /// Reads the status in place, for a field or two without copying every round.
    pub fn peek<R>(&self, read: impl FnOnce(&Run) -> R) -> R {
        read(&self.status.borrow())
    }

    pub fn update(&self, change: impl FnOnce(&mut Run)) {
        self.status.send_modify(change);
    }

    pub fn subscribe(&self) -> watch::Receiver<Run> {
        self.status.subscribe()
    }

    /// Asks the run to stop; returns false if it had already ended.
    pub fn cancel(&self) -> bool {
        if self.peek(is_finished) {
            return false;
        }
        self.cancel.send_replace(true);
        true
    }

    pub fn cancelled(&self) -> watch::Receiver<bool> {
        self.cancel.subscribe()
    }
}

pub fn is_finished(run: &Run) -> bool {
    has_ended(run.state())
}

/// Succeeded, failed or cancelled: nothing more will happen.
pub fn has_ended(state: RunState) -> bool {
    matches!(
        state,
        RunState::Succeeded | RunState::Failed | RunState::Cancelled
    )
}

/// Every run of this coordinator, by id, listed in creation order.
pub type Runs = Registry<RunHandle>;
