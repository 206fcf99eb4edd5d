//! A task from submission to its result: its leases, the workers' faults on it, its ballot
//! of answers, and how it ends for its run.

use super::Evaluated;
use super::session::Session;
use crate::dispatch::verification::{Answer, Ballot, Verdict};
use crate::dispatch::worker_kinds::Needs;
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;
use tokio::sync::mpsc;
use trot_proto as proto;

pub(super) struct Lease {
    pub(super) worker: u64,
    pub(super) dispatched: Instant,
}

/// A task from submission to its result.
pub(super) struct Outstanding {
    pub(super) task: proto::Task,
    /// What its run needs of the workers that may evaluate it (shared by the run's tasks).
    pub(super) needs: Arc<Needs>,
    pub(super) reply: mpsc::UnboundedSender<Evaluated>,
    pub(super) queued: Instant,
    pub(super) attempts: u32,
    pub(super) leases: Vec<Lease>,
    /// The workers' own failures on this task.
    pub(super) faults: Vec<Fault>,
    /// Its answers so far, until enough agree (one does, for an unverified run).
    pub(super) ballot: Ballot,
    /// In its run's queue now.
    pub(super) in_queue: bool,
}

/// A worker's own failure on a task.
pub(super) struct Fault {
    pub(super) worker: u64,
    /// The worker's name and what it said.
    pub(super) message: String,
}

impl Outstanding {
    pub(super) fn faulted_on(&self, worker: u64) -> bool {
        self.faults.iter().any(|f| f.worker == worker)
    }

    /// Whether the worker `key` could add an answer this task lacks: neither it nor another
    /// session of the same worker has answered it or holds it.
    pub(super) fn may_answer(
        &self,
        key: u64,
        session: &Session,
        workers: &BTreeMap<u64, Session>,
    ) -> bool {
        let same = |worker: u64| {
            worker == key
                || workers
                    .get(&worker)
                    .is_some_and(|s| s.fence == session.fence)
        };
        !self.ballot.answered_by(&session.fence) && !self.leases.iter().any(|l| same(l.worker))
    }

    /// Whether some available worker that serves this task and has not failed it could still
    /// answer it (it may be evaluating it now).
    pub(super) fn has_untried_worker(&self, workers: &BTreeMap<u64, Session>) -> bool {
        workers.iter().any(|(key, s)| {
            s.available()
                && s.serves(&self.needs)
                && !self.faulted_on(*key)
                && !self.ballot.answered_by(&s.fence)
        })
    }

    /// Whether worker `key` may be given this task: it serves the task's run and could answer
    /// it, and it has not failed it, or no other can take it.
    pub(super) fn may_go_to(&self, key: u64, workers: &BTreeMap<u64, Session>) -> bool {
        workers.get(&key).is_some_and(|session| {
            session.serves(&self.needs)
                && self.may_answer(key, session, workers)
                && (!self.faulted_on(key) || !self.has_untried_worker(workers))
        })
    }

    /// Whether the task belongs in the queue: it wants more answers than the leases of
    /// speaking workers will bring.
    pub(super) fn is_short(&self, workers: &BTreeMap<u64, Session>) -> bool {
        let live = self
            .leases
            .iter()
            .filter(|l| workers.get(&l.worker).is_some_and(|s| !s.silent))
            .count();
        self.ballot.wanted() > live
    }

    /// Ends `worker`'s lease; returns when it was issued, if it held one.
    pub(super) fn end_lease(&mut self, worker: u64) -> Option<Instant> {
        let at = self.leases.iter().position(|l| l.worker == worker)?;
        Some(self.leases.remove(at).dispatched)
    }
}

/// How a task ended, for its run.
pub(super) struct Settled {
    pub(super) result: Answer,
    pub(super) worker: String,
    pub(super) confirmed_by: Vec<String>,
    pub(super) given_up: bool,
    pub(super) dispatched: Instant,
}

impl From<Verdict> for Settled {
    /// An agreed answer as its run receives it.
    fn from(verdict: Verdict) -> Settled {
        Settled {
            result: verdict.accepted.answer,
            worker: verdict.accepted.who.name,
            confirmed_by: verdict.confirmed.into_iter().map(|v| v.who.name).collect(),
            given_up: false,
            dispatched: verdict.accepted.dispatched,
        }
    }
}

/// Sends a task's end to its run (a cancelled run has dropped its receiver: the result goes
/// nowhere, harmlessly).
pub(super) fn deliver(task: Outstanding, settled: Settled) {
    let evaluated = Evaluated {
        candidate: task.task.candidate,
        result: settled.result,
        worker: settled.worker,
        confirmed_by: settled.confirmed_by,
        attempts: task.attempts,
        given_up: settled.given_up,
        waited: settled.dispatched.saturating_duration_since(task.queued),
        dispatched: settled.dispatched,
        finished: Instant::now(),
    };
    task.reply.send(evaluated).ok();
}
