//! A task from submission to its result: its leases, the workers' faults on it, its ballot
//! of answers, and how it ends for its run.

use super::session::Session;
use super::{Evaluated, GIVE_UP_AFTER_WORKERS, MAX_WORKER_FAULTS};
use crate::dispatch::fences::FenceKey;
use crate::dispatch::verification::{Answer, Ballot, Verdict};
use crate::dispatch::worker_kinds::Needs;
use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;
use std::time::{Duration, Instant};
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
    /// The session that failed it.
    pub(super) worker: u64,
    /// The worker behind the session (its name and fingerprint): a worker that reconnects is a
    /// new session but the same worker.
    pub(super) who: FenceKey,
    /// The worker's name and what it said.
    pub(super) message: String,
    pub(super) at: Instant,
}

impl Outstanding {
    pub(super) fn faulted_on(&self, worker: u64) -> bool {
        self.faults.iter().any(|f| f.worker == worker)
    }

    /// How many different workers have failed it.
    pub(super) fn faulting_workers(&self) -> usize {
        let who: BTreeSet<&FenceKey> = self.faults.iter().map(|f| &f.who).collect();
        who.len()
    }

    /// Whether it must be given up now: failed [`MAX_WORKER_FAULTS`] times in all, or by
    /// [`GIVE_UP_AFTER_WORKERS`] different workers, or it has waited `fault_wait` since its
    /// first failure with no worker that has not failed it.
    pub(super) fn past_its_faults(
        &self,
        workers: &BTreeMap<u64, Session>,
        fault_wait: Duration,
        now: Instant,
    ) -> bool {
        let Some(first) = self.faults.first() else {
            return false;
        };
        self.faults.len() >= MAX_WORKER_FAULTS
            || self.faulting_workers() >= GIVE_UP_AFTER_WORKERS
            || (now.duration_since(first.at) >= fault_wait
                && self.leases.is_empty()
                && !self.has_untried_worker(workers))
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

    /// Whether worker `key` may be given this task: it serves the task's run, could answer
    /// it, and has not failed it. A task every connected worker has failed waits for another
    /// ([`Outstanding::past_its_faults`] says for how long).
    pub(super) fn may_go_to(&self, key: u64, workers: &BTreeMap<u64, Session>) -> bool {
        workers.get(&key).is_some_and(|session| {
            session.serves(&self.needs)
                && self.may_answer(key, session, workers)
                && !self.faulted_on(key)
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
