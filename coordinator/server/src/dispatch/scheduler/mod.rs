//! The one queue all runs share, and the workers that drain it.
//!
//! Each run queues its round's candidates as tasks; whenever a worker has a free slot, the
//! scheduler hands it the next task of the next run in turn (round-robin over runs with work
//! waiting), so a run of single candidates is never starved by one of eight. Slots are
//! granted by the workers' own work requests.
//!
//! Each run's tasks go only to workers of a kind that serves it ([`crate::dispatch::worker_kinds`],
//! the one place where workers are matched to runs): workers that offer every capability the
//! run requires (`simulator=rapier` unless it says otherwise) and, for a run inside the
//! bit-identical contract (one that requires `simulator=rapier`), whose determinism
//! fingerprint (`trot_worker::fingerprint`) is the run's, so that the first worker to answer
//! cannot choose a run's bits. A run that requires another simulator or a physical robot is
//! outside that contract: its workers' fingerprint is not pinned (unless the run names one). A
//! worker of another kind keeps its session but takes no task of the run. A run whose queued
//! tasks no connected worker may take says why ([`Unserved`]): none offers what it requires
//! (and what they do offer), none has its fingerprint, and so on.
//!
//! A task handed out is leased to its worker. The lease ends with a result, with the loss of
//! the worker's stream, or when the worker has been silent (no heartbeat, no message) for the
//! lease timeout; the task is then queued again, first in line, with its attempt counted. A
//! silent worker keeps its leases until its stream goes: if it wakes up, its late result is
//! accepted if it comes first. A task is never leased twice to one worker at once. The first
//! result for a task wins; any later one, and any result for a task the worker does not hold,
//! is ignored and logged. Evaluation is deterministic, so a re-issued task yields the same
//! fitness. Every outcome is checked first ([`crate::dispatch::outcome_check`]): one that cannot be an
//! honest episode is refused as the worker's fault. A failure that is the worker's own (it
//! could not load the robot, it crashed, it lied) sends the task to another worker: a worker
//! is not given a task it failed while a speaking worker that has not failed it is connected,
//! busy or not, so one broken worker cannot use up a task's attempts. The task is given up,
//! with every worker's message, and its run fails, once every speaking worker has failed it,
//! or after [`MAX_WORKER_FAULTS`] failures in all.
//!
//! A verified run's task (`replicas` N > 1) is issued to N different workers at once, and its
//! result is the answer N of them agree on ([`crate::dispatch::verification`]): "the first result"
//! above is then the first agreed answer, and the task stays queued while it wants answers
//! that its leases will not bring. A worker that answered otherwise is fenced off
//! ([`crate::dispatch::fences`]): it gets no task of any run, its leases are withdrawn (the worker is
//! told to skip them) and its answers still being compared are struck, until an operator
//! clears the fence or the coordinator restarts. A fenced worker cannot answer, so it is not
//! counted among the workers that could still take a task.
//!
//! No per-task or per-heartbeat step visits every worker or every task (issue 13; the profile
//! in docs/performance.md found dispatch on every message scanning every worker to be the
//! coordinator's bottleneck): a message from a speaking worker only moves it in the order of
//! workers by when they were last heard (lease expiry looks at the front of that order); a
//! work request offers the queue to that worker alone; new or re-queued tasks are offered to
//! the ready workers (available, with a free slot) of the kinds that serve their runs, each
//! kind's longest waiting first, so that a fleet shares the work rather than the
//! lowest-numbered workers taking it all (ready workers are indexed by kind, and a fleet has
//! few kinds, one per build and evaluator, and many workers: a dispatch visits the kinds that
//! serve the queued runs and their ready workers, never every worker); each
//! session knows the tasks it holds and each run its outstanding tasks, so that a worker's loss
//! and a run's cancellation touch those alone. Only rare events still look further: a fence
//! (every task's ballot), a worker's fault (whether another could take the task) and a run
//! that has waited without results (why no worker takes its tasks).
//!
//! A worker that is stopping hands back the tasks it will not finish: they are queued again,
//! first in line, as if never issued (no fault, no attempt). When the coordinator stops, the
//! scheduler issues nothing more, says Goodbye to every worker and closes their streams; their
//! tasks stay queued, unanswered, so their rounds are never committed half done.

mod session;
mod state;
mod task;
#[cfg(test)]
mod tests;
mod unserved;

pub use unserved::Unserved;

use crate::dispatch::fences::{Cleared, FenceKey, Unfence, UnfenceError};
use crate::dispatch::verification::Ballot;
use crate::dispatch::worker_kinds::{Kind, Needs};
use crate::metrics::{Load, Metrics};
use session::Session;
use state::State;
use std::collections::{BTreeMap, HashSet};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use task::Outstanding;
use tokio::sync::mpsc;
use trot_proto::capabilities::{Capabilities, RAPIER};
use trot_proto::{self as proto, coordinator_message};
use unserved::{lacking, offers};

/// Worker faults, on any workers, after which a task is given up.
pub const MAX_WORKER_FAULTS: usize = 5;
/// Different workers (by name and fingerprint) whose failures on one task give it up: one bad
/// worker alone, the first up under scale-from-zero say, cannot fail a run.
pub const GIVE_UP_AFTER_WORKERS: usize = 3;
/// How long a task that every connected worker has failed waits, by default, for a worker that
/// has not, before it is given up (`trot coordinator --fault-wait`).
pub const DEFAULT_FAULT_WAIT: Duration = Duration::from_secs(300);

/// What the scheduler sends down a worker's stream. Boxed: the channel holds its messages in
/// blocks of 32 slots, and a slot of the unboxed message (about 180 bytes) made each idle
/// session's block about 5.5 KiB (docs/performance.md, "Coordinator memory").
pub type Outbox = mpsc::UnboundedSender<Box<proto::CoordinatorMessage>>;

/// One evaluated candidate, as its run receives it.
#[derive(Debug, Clone)]
pub struct Evaluated {
    pub candidate: u32,
    pub result: Result<proto::Outcome, String>,
    pub worker: String,
    /// For a verified run: the other workers whose answers agreed with `worker`'s.
    pub confirmed_by: Vec<String>,
    /// Times the task was issued (1 unless a worker was lost, fell silent or failed, or the
    /// run is verified: then at least its replicas).
    pub attempts: u32,
    /// The task was given up after failing on several workers, or its answers did not agree:
    /// its run cannot go on.
    pub given_up: bool,
    /// Time from queueing to the dispatch that produced the result.
    pub waited: Duration,
    pub dispatched: Instant,
    pub finished: Instant,
}

pub struct Scheduler {
    state: Mutex<State>,
    lease_timeout: Duration,
}

impl Scheduler {
    /// A scheduler that ends the leases of workers silent for `lease_timeout`, counting what
    /// happens in `metrics`.
    pub fn new(lease_timeout: Duration, metrics: Arc<Metrics>) -> Scheduler {
        let state = State {
            next_task: rand::random(),
            metrics,
            fault_wait: DEFAULT_FAULT_WAIT,
            ..State::default()
        };
        Scheduler {
            state: Mutex::new(state),
            lease_timeout,
        }
    }

    /// The same, with tasks every connected worker has failed waiting `fault_wait` for another
    /// worker.
    pub fn with_fault_wait(self, fault_wait: Duration) -> Scheduler {
        self.lock().fault_wait = fault_wait;
        self
    }

    /// How often workers should send heartbeats: several per lease timeout.
    pub fn heartbeat_interval(&self) -> Duration {
        self.lease_timeout / 4
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().expect("scheduler state")
    }

    /// Queues `tasks` (their ids are assigned here) for `run`, to be evaluated only by workers
    /// of a kind that serves `needs`, each answered alike by `replicas` different workers
    /// (0 or 1: by one); results arrive on `reply`. Returns the ids given, in order.
    pub fn submit(
        &self,
        run: &str,
        needs: &Needs,
        replicas: u32,
        tasks: Vec<proto::Task>,
        reply: &mpsc::UnboundedSender<Evaluated>,
    ) -> Vec<u64> {
        let mut state = self.lock();
        let now = Instant::now();
        let needs = Arc::new(needs.clone());
        let mut ids = Vec::with_capacity(tasks.len());
        for mut task in tasks {
            state.next_task = state.next_task.wrapping_add(1);
            let id = state.next_task;
            task.task_id = id;
            ids.push(id);
            state
                .run_tasks
                .entry(run.to_string())
                .or_default()
                .insert(id);
            state.tasks.insert(
                id,
                Outstanding {
                    task,
                    needs: needs.clone(),
                    reply: reply.clone(),
                    queued: now,
                    attempts: 0,
                    leases: Vec::new(),
                    faults: Vec::new(),
                    ballot: Ballot::new(replicas),
                    in_queue: true,
                },
            );
            state
                .queues
                .entry(run.to_string())
                .or_default()
                .push_back(id);
        }
        if !state.turns.iter().any(|r| r == run) {
            state.turns.push_back(run.to_string());
        }
        state.dispatch();
        ids
    }

    /// The name of the worker holding a lease on task `id`, if one does (the first, for a
    /// verified task): a physical run's trial is then being performed.
    pub fn holder(&self, id: u64) -> Option<String> {
        let state = self.lock();
        let lease = state.tasks.get(&id)?.leases.first()?;
        state.workers.get(&lease.worker).map(|s| s.name.clone())
    }

    /// Drops every task of `run` and tells the workers holding some to skip them.
    pub fn cancel(&self, run: &str) {
        let mut state = self.lock();
        state.queues.remove(run);
        state.turns.retain(|r| r != run);
        let ids = state.run_tasks.get(run).cloned().unwrap_or_default();
        let mut by_worker: BTreeMap<u64, Vec<u64>> = BTreeMap::new();
        for id in ids {
            let Some(task) = state.remove_task(id) else {
                continue;
            };
            for lease in task.leases {
                by_worker.entry(lease.worker).or_default().push(id);
            }
        }
        for (worker, task_ids) in by_worker {
            state.tell_to_skip(worker, task_ids);
        }
    }

    /// Registers a worker's session, of `kind` (its build's fingerprint and its capabilities);
    /// returns its key and id. A worker whose name and fingerprint are fenced is fenced from the
    /// start.
    pub fn join(
        &self,
        name: &str,
        version: &str,
        kind: Kind,
        slots: u32,
        outbox: Outbox,
    ) -> (u64, String) {
        let mut state = self.lock();
        state.next_worker += 1;
        let key = state.next_worker;
        let id = format!("w{key}-{name}");
        let fence = FenceKey::of(name, &kind.fingerprint);
        let fenced = state.fences.reason(&fence).is_some();
        let now = Instant::now();
        if fenced {
            tracing::warn!(worker = %id, "a fenced worker joined: it is given no work");
        }
        let kind = state.kinds.enter(kind);
        state.workers.insert(
            key,
            Session {
                id: id.clone(),
                name: name.to_string(),
                version: version.to_string(),
                kind,
                fence,
                fenced,
                slots,
                free: 0,
                evaluations: 0,
                last_seen: now,
                silent: false,
                leases: HashSet::new(),
                ready_at: None,
                outbox,
            },
        );
        state.heard.insert((now, key));
        (key, id)
    }

    /// The worker said something (any message counts as a heartbeat). A silent worker that
    /// speaks again may be given work again; anyone else's message changes nothing to give.
    pub fn touch(&self, worker: u64) {
        let mut state = self.lock();
        let State { workers, heard, .. } = &mut *state;
        let Some(session) = workers.get_mut(&worker) else {
            return;
        };
        let now = Instant::now();
        let woke = session.silent;
        if woke {
            tracing::info!(worker = %session.id, "silent worker speaks again");
            session.silent = false;
        } else {
            heard.remove(&(session.last_seen, worker));
        }
        session.last_seen = now;
        heard.insert((now, worker));
        if woke {
            state.reindex(worker);
            state.dispatch_to(worker);
        }
    }

    /// The worker has `slots` more free slots.
    pub fn grant(&self, worker: u64, slots: u32) {
        self.lock().grant(worker, slots);
    }

    /// A result from `worker`: a fault sends the task to another worker; an answer counts
    /// toward the task's result, which goes to its run once settled. A result for a task the
    /// worker does not hold (or no longer) is ignored.
    pub fn complete(&self, worker: u64, result: proto::TaskResult) {
        self.lock().complete(worker, result);
    }

    /// Results that finished together and then `slots` more free slots, under one lock: each
    /// result as [`Scheduler::complete`] takes it (one the worker does not hold is ignored,
    /// the others count), then [`Scheduler::grant`].
    pub fn finish(&self, worker: u64, results: Vec<proto::TaskResult>, slots: u32) {
        let mut state = self.lock();
        for result in results {
            state.complete(worker, result);
        }
        if slots > 0 {
            state.grant(worker, slots);
        }
    }

    /// The worker will not finish `task_ids` (it is stopping): those it holds are queued again,
    /// first in line, with neither a fault nor an attempt counted. Its slots are not freed.
    pub fn hand_back(&self, worker: u64, task_ids: &[u64]) {
        let mut state = self.lock();
        for id in task_ids {
            if state.end_lease(*id, worker).is_none() {
                continue;
            }
            if let Some(task) = state.tasks.get_mut(id) {
                task.attempts = task.attempts.saturating_sub(1);
            }
            state.requeue_if_short(*id);
        }
        tracing::info!(worker, tasks = task_ids.len(), "worker handed tasks back");
        state.dispatch();
    }

    /// The coordinator is stopping: nothing more is issued, every worker is told Goodbye and
    /// its stream closed (its session ends here, its tasks are queued again, unissued).
    pub fn stop(&self) {
        let mut state = self.lock();
        state.stopping = true;
        state.kinds.clear();
        state.heard.clear();
        let workers = std::mem::take(&mut state.workers);
        for (key, session) in workers {
            session.send(coordinator_message::Kind::Goodbye(proto::Goodbye {}));
            // Dropping the session's outbox ends the stream once Goodbye has gone out.
            state.release_leases(key, &session.leases);
        }
    }

    pub fn is_stopping(&self) -> bool {
        self.lock().stopping
    }

    /// The worker's stream is gone: its leases end, and tasks left short are queued again.
    pub fn leave(&self, worker: u64) {
        let mut state = self.lock();
        let Some(session) = state.workers.remove(&worker) else {
            return;
        };
        if let Some(at) = session.ready_at {
            state.kinds.step_out(&session.kind, at);
        }
        state.kinds.leave(&session.kind);
        state.heard.remove(&(session.last_seen, worker));
        state.release_leases(worker, &session.leases);
        state.dispatch();
    }

    /// Ends, for workers silent past the lease timeout, the only leases of their tasks; the
    /// workers get no more work until they speak. And gives up the tasks that every connected
    /// worker has failed and that have waited the fault wait for another. Call it periodically.
    pub fn expire_silent(&self) {
        let mut state = self.lock();
        let now = Instant::now();
        state.give_up_stranded(now);
        let mut silent = Vec::new();
        while let Some(&(seen, key)) = state.heard.first() {
            if now.duration_since(seen) <= self.lease_timeout {
                break;
            }
            state.heard.pop_first();
            if let Some(s) = state.workers.get_mut(&key) {
                tracing::warn!(worker = %s.id, "no heartbeat for {:?}: its tasks are issued again", self.lease_timeout);
                s.silent = true;
                silent.push(key);
            }
        }
        if silent.is_empty() {
            return;
        }
        for worker in silent {
            state.reindex(worker);
            let held = state.requeue_tasks_of(worker);
            state.metrics.leases_expired.inc_by(held);
        }
        state.dispatch();
    }

    /// Why `run` has tasks waiting that no connected worker may take, or None if some queued
    /// task of it may go to one (or none is queued): no worker is connected (or only silent
    /// ones), none offers every capability the run requires, none of those is of the run's
    /// fingerprint, those that are are fenced, or they have already answered or hold the tasks
    /// (a verified run wanting more different workers).
    pub fn unserved(&self, run: &str) -> Option<Unserved> {
        let state = self.lock();
        let queued: Vec<&Outstanding> = state
            .queues
            .get(run)?
            .iter()
            .filter_map(|id| state.tasks.get(id))
            .collect();
        let takeable = |task: &&Outstanding| {
            state
                .workers
                .iter()
                .any(|(key, s)| s.available() && task.may_go_to(*key, &state.workers))
        };
        let first = *queued.first()?;
        if queued.iter().any(takeable) {
            return None;
        }
        let speaking: Vec<&Session> = state.workers.values().filter(|s| !s.silent).collect();
        let needs = &first.needs;
        let capable: Vec<&Session> = speaking
            .iter()
            .copied()
            .filter(|s| s.kind.capabilities.includes(&needs.requires))
            .collect();
        let serving: Vec<&Session> = capable
            .iter()
            .copied()
            .filter(|s| s.serves(needs))
            .collect();
        let fenced = serving.iter().filter(|s| s.fenced).count();
        Some(if speaking.is_empty() {
            Unserved::NoWorker
        } else if capable.is_empty() {
            let offered: Vec<&Capabilities> =
                speaking.iter().map(|s| &s.kind.capabilities).collect();
            Unserved::NoCapability {
                lacking: lacking(&needs.requires, &offered),
                offered: offers(&offered),
            }
        } else if serving.is_empty() {
            Unserved::NoMatch {
                fingerprint: needs.fingerprint.clone().unwrap_or_default(),
                others: capable.len(),
            }
        } else if fenced == serving.len() {
            Unserved::Fenced { fenced }
        } else if !first.faults.is_empty() {
            Unserved::FailedOnEvery {
                failed: first.faulting_workers(),
                give_up: GIVE_UP_AFTER_WORKERS,
                wait_s: state.fault_wait.as_secs(),
            }
        } else {
            Unserved::Answered {
                replicas: first.ballot.replicas(),
                serving: serving.len(),
                fenced,
            }
        })
    }

    /// Lets the workers `which` names take tasks again; returns the fences cleared.
    pub fn unfence(&self, which: &Unfence) -> Result<Vec<Cleared>, UnfenceError> {
        let mut state = self.lock();
        let cleared = state.fences.clear(which)?;
        let mut unfenced = Vec::new();
        for (key, session) in state.workers.iter_mut() {
            if cleared.iter().any(|c| c.key == session.fence) {
                tracing::info!(worker = %session.id, "fence cleared");
                session.fenced = false;
                unfenced.push(*key);
            }
        }
        for key in unfenced {
            state.reindex(key);
        }
        state.dispatch();
        Ok(cleared)
    }

    /// What is queued and leased, and the connected workers' slots.
    pub fn load(&self) -> Load {
        let state = self.lock();
        let sessions = state.workers.values();
        Load {
            tasks_queued: state.queues.values().map(|q| q.len() as u64).sum(),
            tasks_in_flight: state.tasks.values().map(|t| t.leases.len() as u64).sum(),
            workers: state.workers.len() as u64,
            workers_silent: sessions.clone().filter(|s| s.silent).count() as u64,
            workers_fenced: sessions.clone().filter(|s| s.fenced).count() as u64,
            slots: sessions.clone().map(|s| u64::from(s.slots)).sum(),
            slots_busy: sessions.map(|s| u64::from(s.slots - s.free)).sum(),
        }
    }

    /// The connected workers, each marked if it offers `simulator=rapier` but its fingerprint
    /// is not `own` (the coordinator's).
    pub fn workers(&self, own: &str) -> Vec<proto::WorkerInfo> {
        let state = self.lock();
        state
            .workers
            .values()
            .map(|s| proto::WorkerInfo {
                id: s.id.clone(),
                name: s.name.clone(),
                slots: s.slots,
                busy: s.slots - s.free,
                version: s.version.clone(),
                evaluations: s.evaluations,
                last_heard_s: s.last_seen.elapsed().as_secs_f64(),
                silent: s.silent,
                fingerprint: s.kind.fingerprint.clone(),
                fingerprint_mismatch: s.kind.capabilities.contains(RAPIER)
                    && s.kind.fingerprint != own,
                fenced: s.fenced,
                fence_reason: state.fences.reason(&s.fence).unwrap_or_default().into(),
                capabilities: s.kind.capabilities.to_vec(),
            })
            .collect()
    }
}
