//! Runs as the coordinator keeps them: a status (the wire's `Run`) behind a watch channel, so
//! that clients read it at any time and watchers wake when it changes, and a cancel signal.
//!
//! An unfinished run's status holds its rounds; once the run has ended they are dropped from
//! memory ([`RunHandle::end`]) and read from the store when a client asks for them
//! ([`crate::runs::history`]), so that a finished run costs the coordinator its summary only.
//! [`changes`] wakes one reader when any of several runs changes (a study's watch, the
//! dashboard's streams).

use crate::pause_points;
use crate::runs::registry::Registry;
use std::sync::Arc;
use tokio::sync::mpsc::error::TrySendError;
use tokio::sync::{mpsc, watch};
use trot_proto::states::is_finished;
use trot_proto::{Run, RunState};

pub struct RunHandle {
    pub id: String,
    status: watch::Sender<Run>,
    cancel: watch::Sender<bool>,
}

impl RunHandle {
    /// A run of status `run`; a finished run's rounds are not kept.
    pub fn new(mut run: Run) -> Arc<RunHandle> {
        if is_finished(&run) {
            run.rounds = Vec::new();
        }
        Arc::new(RunHandle {
            id: run.id.clone(),
            status: watch::Sender::new(run),
            cancel: watch::Sender::new(false),
        })
    }

    /// The status as held: with its rounds while the run is unfinished, without once it ended.
    pub fn status(&self) -> Run {
        self.status.borrow().clone()
    }

    /// Reads the status in place, for a field or two without copying every round.
    pub fn peek<R>(&self, read: impl FnOnce(&Run) -> R) -> R {
        read(&self.status.borrow())
    }

    /// The status without its rounds, as ListRuns and watch updates carry it.
    pub fn summary(&self) -> Run {
        self.peek(summary)
    }

    pub fn update(&self, change: impl FnOnce(&mut Run)) {
        self.status.send_modify(change);
    }

    /// Sets why the run waits for workers (`None`: it does not), waking watchers only if that
    /// changed.
    pub fn set_waiting(&self, reason: Option<String>) {
        self.status.send_if_modified(|run| {
            let reason = reason.unwrap_or_default();
            let waiting = !reason.is_empty();
            let changed = run.waiting_for_workers != waiting || run.waiting_reason != reason;
            run.waiting_for_workers = waiting;
            run.waiting_reason = reason;
            changed
        });
    }

    /// Ends the run in `state` with `error` (empty unless it failed), and drops its rounds
    /// from memory: the store holds every one of them.
    pub fn end(&self, state: RunState, error: String) {
        self.update(|run| {
            run.set_state(state);
            run.error = error;
            run.waiting_for_workers = false;
            run.waiting_reason.clear();
            run.rounds = Vec::new();
        });
    }

    /// Takes a succeeded run back to queued with `extended` (its longer spec, its total
    /// rounds and every round so far), if it is still succeeded; answers whether it was.
    /// Atomic, so that of two extensions at once only one goes ahead. A cancel that came as the
    /// run's last round committed (too late to stop it) is forgotten: it was for the run that
    /// ended, not for its extension.
    pub fn reopen(&self, extended: impl FnOnce(&mut Run)) -> bool {
        let mut reopened = false;
        self.status.send_if_modified(|run| {
            if run.state() != RunState::Succeeded {
                return false;
            }
            extended(run);
            run.set_state(RunState::Queued);
            reopened = true;
            true
        });
        if reopened {
            self.cancel.send_replace(false);
        }
        reopened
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
        pause_points::reached(pause_points::CANCEL_REQUESTED);
        true
    }

    /// Resolves once the run has ended (at once if it has). Its status sender lives in this
    /// handle, so the wait cannot lose it.
    pub async fn ended(&self) {
        let _ = self.status.subscribe().wait_for(is_finished).await;
    }

    pub fn cancelled(&self) -> watch::Receiver<bool> {
        self.cancel.subscribe()
    }
}

/// `run` without its rounds. Every field is named, so that a field added to `Run` must be
/// placed here too.
pub fn summary(run: &Run) -> Run {
    let Run {
        id,
        spec,
        bundle_hash,
        state,
        round,
        total_rounds,
        evaluations_done,
        best_fitness,
        best_gait,
        rounds: _,
        workers,
        waiting_for_workers,
        error,
        waiting_reason,
        bit_identical,
        trials_awaiting_approval,
        trials_awaiting_fitness,
        candidates_clamped,
        champion_reevaluations_done,
    } = run;
    Run {
        id: id.clone(),
        spec: spec.clone(),
        bundle_hash: bundle_hash.clone(),
        state: *state,
        round: *round,
        total_rounds: *total_rounds,
        evaluations_done: *evaluations_done,
        best_fitness: *best_fitness,
        best_gait: best_gait.clone(),
        rounds: Vec::new(),
        workers: workers.clone(),
        waiting_for_workers: *waiting_for_workers,
        error: error.clone(),
        waiting_reason: waiting_reason.clone(),
        bit_identical: *bit_identical,
        trials_awaiting_approval: *trials_awaiting_approval,
        trials_awaiting_fitness: *trials_awaiting_fitness,
        candidates_clamped: *candidates_clamped,
        champion_reevaluations_done: *champion_reevaluations_done,
    }
}

/// A wake-up whenever one of `runs` changes (several changes before it is read make one),
/// without copying their statuses; closed once every run has ended or the reader has gone.
pub fn changes(runs: Vec<Arc<RunHandle>>) -> mpsc::Receiver<()> {
    let (wake, changes) = mpsc::channel(1);
    for run in runs {
        let wake = wake.clone();
        let mut status = run.subscribe();
        tokio::spawn(async move {
            while !is_finished(&status.borrow_and_update()) {
                tokio::select! {
                    changed = status.changed() => if changed.is_err() { return },
                    () = wake.closed() => return,
                }
                if let Err(TrySendError::Closed(())) = wake.try_send(()) {
                    return;
                }
            }
        });
    }
    changes
}

/// Every run of this coordinator, by id, listed in creation order.
pub type Runs = Registry<RunHandle>;

#[cfg(test)]
mod tests {
    use super::*;

    fn running() -> Arc<RunHandle> {
        let mut run = Run {
            id: "r".into(),
            ..Run::default()
        };
        run.set_state(RunState::Running);
        RunHandle::new(run)
    }

    #[test]
    fn a_cancel_that_came_as_the_last_round_committed_does_not_cancel_the_extension() {
        let run = running();
        assert!(run.cancel(), "a running run takes a cancel");
        run.end(RunState::Succeeded, String::new());
        assert!(run.reopen(|_| {}));
        assert!(
            !*run.cancelled().borrow(),
            "the reopened run starts uncancelled"
        );
        assert!(run.cancel(), "and a cancel after it reopened still counts");
        assert!(*run.cancelled().borrow());
    }

    #[test]
    fn only_a_succeeded_run_reopens() {
        let run = running();
        assert!(!run.reopen(|_| {}));
        run.end(RunState::Cancelled, String::new());
        assert!(!run.reopen(|_| {}));
        assert_eq!(run.peek(|r| r.state()), RunState::Cancelled);
    }
}
