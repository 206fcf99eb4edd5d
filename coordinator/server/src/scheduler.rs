//! The one queue all runs share, and the workers that drain it.
//!
//! Each run queues its round's candidates as tasks; whenever a worker has a free slot, the
//! scheduler hands it the next task of the next run in turn (round-robin over runs with work
//! waiting), so a run of single candidates is never starved by one of eight. Slots are
//! granted by the workers' own work requests.
//!
//! Each run's tasks go only to workers of a kind that serves it ([`crate::worker_kinds`],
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
//! fitness. Every outcome is checked first ([`crate::outcome_check`]): one that cannot be an
//! honest episode is refused as the worker's fault. A failure that is the worker's own (it
//! could not load the robot, it crashed, it lied) sends the task to another worker: a worker
//! is not given a task it failed while a speaking worker that has not failed it is connected,
//! busy or not, so one broken worker cannot use up a task's attempts. The task is given up,
//! with every worker's message, and its run fails, once every speaking worker has failed it,
//! or after [`MAX_WORKER_FAULTS`] failures in all.
//!
//! A verified run's task (`replicas` N > 1) is issued to N different workers at once, and its
//! result is the answer N of them agree on ([`crate::verification`]): "the first result"
//! above is then the first agreed answer, and the task stays queued while it wants answers
//! that its leases will not bring. A worker that answered otherwise is fenced off
//! ([`crate::fences`]): it gets no task of any run, its leases are withdrawn (the worker is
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

use crate::fences::{Cleared, FenceKey, Fences, Unfence, UnfenceError};
use crate::metrics::Metrics;
use crate::outcome_check;
use crate::verification::{self, Answer, Ballot, Tally, Verdict, Vote};
use crate::worker_kinds::{Kind, Kinds, Needs};
use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet, VecDeque};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::mpsc;
use trot_proto::capabilities::{Capabilities, RAPIER};
use trot_proto::{self as proto, coordinator_message, task_result};

/// Worker faults, on any workers, after which a task is given up.
pub const MAX_WORKER_FAULTS: usize = 5;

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

struct Lease {
    worker: u64,
    dispatched: Instant,
}

/// A task from submission to its result.
struct Outstanding {
    task: proto::Task,
    /// What its run needs of the workers that may evaluate it (shared by the run's tasks).
    needs: Arc<Needs>,
    reply: mpsc::UnboundedSender<Evaluated>,
    queued: Instant,
    attempts: u32,
    leases: Vec<Lease>,
    /// The workers' own failures on this task.
    faults: Vec<Fault>,
    /// Its answers so far, until enough agree (one does, for an unverified run).
    ballot: Ballot,
    /// In its run's queue now.
    in_queue: bool,
}

/// A worker's own failure on a task.
struct Fault {
    worker: u64,
    /// The worker's name and what it said.
    message: String,
}

impl Outstanding {
    fn faulted_on(&self, worker: u64) -> bool {
        self.faults.iter().any(|f| f.worker == worker)
    }

    /// Whether the worker `key` could add an answer this task lacks: neither it nor another
    /// session of the same worker has answered it or holds it.
    fn may_answer(&self, key: u64, session: &Session, workers: &BTreeMap<u64, Session>) -> bool {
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
    fn has_untried_worker(&self, workers: &BTreeMap<u64, Session>) -> bool {
        workers.iter().any(|(key, s)| {
            s.available()
                && s.serves(&self.needs)
                && !self.faulted_on(*key)
                && !self.ballot.answered_by(&s.fence)
        })
    }

    /// Whether worker `key` may be given this task: it serves the task's run and could answer
    /// it, and it has not failed it, or no other can take it.
    fn may_go_to(&self, key: u64, workers: &BTreeMap<u64, Session>) -> bool {
        workers.get(&key).is_some_and(|session| {
            session.serves(&self.needs)
                && self.may_answer(key, session, workers)
                && (!self.faulted_on(key) || !self.has_untried_worker(workers))
        })
    }

    /// Whether the task belongs in the queue: it wants more answers than the leases of
    /// speaking workers will bring.
    fn is_short(&self, workers: &BTreeMap<u64, Session>) -> bool {
        let live = self
            .leases
            .iter()
            .filter(|l| workers.get(&l.worker).is_some_and(|s| !s.silent))
            .count();
        self.ballot.wanted() > live
    }

    /// Ends `worker`'s lease; returns when it was issued, if it held one.
    fn end_lease(&mut self, worker: u64) -> Option<Instant> {
        let at = self.leases.iter().position(|l| l.worker == worker)?;
        Some(self.leases.remove(at).dispatched)
    }
}

struct Session {
    id: String,
    name: String,
    version: String,
    /// Its determinism fingerprint and capabilities, from its Hello (shared by its kind's
    /// sessions).
    kind: Arc<Kind>,
    /// The worker's identity for fences and for verification.
    fence: FenceKey,
    /// Fenced off: given no work until the fence is cleared (mirrors `State::fences`).
    fenced: bool,
    slots: u32,
    free: u32,
    evaluations: u64,
    last_seen: Instant,
    /// Silent past the lease timeout: given no work until it speaks again.
    silent: bool,
    /// The tasks it holds a lease on.
    leases: HashSet<u64>,
    /// Its place in its kind's ready queue, while it is ready.
    ready_at: Option<u64>,
    outbox: Outbox,
}

impl Session {
    /// Whether it may be given work now (busy or not).
    fn available(&self) -> bool {
        !self.silent && !self.fenced
    }

    /// Whether it may be given a task now: available, with a free slot.
    fn ready(&self) -> bool {
        self.free > 0 && self.available()
    }

    /// Whether this worker may evaluate the tasks of a run that needs `needs`.
    fn serves(&self, needs: &Needs) -> bool {
        self.kind.serves(needs)
    }

    fn send(&self, kind: coordinator_message::Kind) -> bool {
        self.outbox
            .send(Box::new(proto::CoordinatorMessage { kind: Some(kind) }))
            .is_ok()
    }
}

/// Why a run's queued tasks wait with no connected worker that may take them, the most
/// useful reason first.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Unserved {
    #[error("no worker is connected")]
    NoWorker,
    /// No speaking worker offers every capability the run requires.
    #[error("no connected worker offers {lacking}; connected workers offer: {offered}")]
    NoCapability {
        /// The requirements no worker offers (or, if each is offered by some, all of them
        /// "together").
        lacking: String,
        /// Each set of capabilities the speaking workers offer, with how many offer it.
        offered: String,
    },
    #[error(
        "no connected worker has the run's fingerprint {fingerprint}: {others} of other builds \
         that offer what it requires are connected (`trot workers` shows their fingerprints)"
    )]
    NoMatch { fingerprint: String, others: usize },
    #[error(
        "every connected worker of the run's fingerprint is fenced ({fenced}; `trot workers \
         unfence` clears them)"
    )]
    Fenced { fenced: usize },
    #[error(
        "a task needs another worker ({replicas} different ones must answer each candidate): of \
         the {serving} connected workers of the run's fingerprint, {fenced} are fenced and the \
         others already answered it or hold it"
    )]
    Answered {
        replicas: usize,
        serving: usize,
        fenced: usize,
    },
}

/// How a task ended, for its run.
struct Settled {
    result: Answer,
    worker: String,
    confirmed_by: Vec<String>,
    given_up: bool,
    dispatched: Instant,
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

#[derive(Default)]
struct State {
    /// The last task id handed out. It starts at a random point drawn for each coordinator
    /// process, so that the ids of one lifetime do not meet those of an earlier one on a
    /// worker that outlived it (its session's cancellations, its late results).
    next_task: u64,
    next_worker: u64,
    tasks: HashMap<u64, Outstanding>,
    /// Per run, the ids of its tasks waiting for a slot.
    queues: HashMap<String, VecDeque<u64>>,
    /// Runs with queued tasks, in serving order.
    turns: VecDeque<String>,
    workers: BTreeMap<u64, Session>,
    /// The connected workers' kinds, each with its workers that may be given a task now
    /// ([`Session::ready`]) longest waiting first: dispatch visits the kinds that serve the
    /// queued runs and their ready workers, never every worker, and spreads tasks over the
    /// fleet.
    kinds: Kinds,
    /// The next place in a ready queue.
    next_ready: u64,
    /// The speaking workers by when they were last heard, longest silent first: lease expiry
    /// looks at the front only.
    heard: BTreeSet<(Instant, u64)>,
    /// Per run, the ids of its outstanding tasks (queued or leased), for its cancellation.
    run_tasks: HashMap<String, HashSet<u64>>,
    fences: Fences,
    /// The coordinator is stopping: nothing more is issued.
    stopping: bool,
    /// Counts faults, re-issues, expired leases and refused results as they happen.
    metrics: Arc<Metrics>,
}

/// How much work is queued and leased, and the workers' slots, as metrics report them.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct Load {
    pub tasks_queued: u64,
    pub tasks_in_flight: u64,
    pub workers: u64,
    pub workers_silent: u64,
    pub workers_fenced: u64,
    pub slots: u64,
    pub slots_busy: u64,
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
            ..State::default()
        };
        Scheduler {
            state: Mutex::new(state),
            lease_timeout,
        }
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
    /// workers get no more work until they speak. Call it periodically.
    pub fn expire_silent(&self) {
        let mut state = self.lock();
        let now = Instant::now();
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

/// What no connected worker offers of `requires`, the sets `offered` being what they do: the
/// requirements none offers, or, if each is offered by some, all of them together.
fn lacking(requires: &Capabilities, offered: &[&Capabilities]) -> String {
    let nowhere: Vec<&str> = requires
        .iter()
        .filter(|r| !offered.iter().any(|o| o.contains(r)))
        .collect();
    if nowhere.is_empty() {
        format!("{requires} together")
    } else {
        nowhere.join(", ")
    }
}

/// Each set of capabilities in `offered`, with how many offer it: "simulator=rapier (2);
/// simulator=pybullet, gpu=none (1)".
fn offers(offered: &[&Capabilities]) -> String {
    let mut counts: BTreeMap<&Capabilities, usize> = BTreeMap::new();
    for set in offered {
        *counts.entry(*set).or_default() += 1;
    }
    let listed: Vec<String> = counts
        .iter()
        .map(|(set, count)| format!("{set} ({count})"))
        .collect();
    listed.join("; ")
}

/// Why a task was given up: how often it failed, on how many workers, and what each said.
fn given_up_message(faults: &[Fault]) -> String {
    let workers: std::collections::BTreeSet<u64> = faults.iter().map(|f| f.worker).collect();
    let messages: Vec<&str> = faults.iter().map(|f| f.message.as_str()).collect();
    format!(
        "failed {} times on {} workers: {}",
        faults.len(),
        workers.len(),
        messages.join("; ")
    )
}

impl State {
    /// See [`Scheduler::grant`].
    fn grant(&mut self, worker: u64, slots: u32) {
        if let Some(session) = self.workers.get_mut(&worker) {
            session.free = (session.free + slots).min(session.slots);
        }
        self.reindex(worker);
        self.dispatch_to(worker);
    }

    /// See [`Scheduler::complete`].
    fn complete(&mut self, worker: u64, result: proto::TaskResult) {
        let held = self
            .workers
            .get(&worker)
            .filter(|s| s.leases.contains(&result.task_id))
            .and_then(|_| self.tasks.get(&result.task_id));
        let Some(held) = held else {
            self.metrics.rejected_unheld.inc();
            tracing::warn!(
                worker,
                task = result.task_id,
                "ignored a result for a task this worker does not hold (or already done)"
            );
            return;
        };
        let answered = matches!(result.result, Some(task_result::Result::Outcome(_)));
        let result = outcome_check::vetted(result, &held.task);
        if answered && result.worker_fault {
            self.metrics.rejected_implausible.inc();
        }
        if result.worker_fault {
            let error = match result.result {
                Some(task_result::Result::Error(error)) => error,
                _ => "unknown worker failure".into(),
            };
            self.fault(worker, result.task_id, error);
            return;
        }
        let answer = match result.result {
            Some(task_result::Result::Outcome(outcome)) => Ok(outcome),
            Some(task_result::Result::Error(error)) => Err(error),
            None => Err("the worker sent an empty result".into()),
        };
        self.answer(worker, result.task_id, answer);
    }

    fn name_of(&self, worker: u64) -> String {
        self.workers
            .get(&worker)
            .map(|s| s.name.clone())
            .unwrap_or_default()
    }

    /// `worker` failed task `id` (its own fault, saying `error`): the task goes to another
    /// worker, or is given up once none is left to try or it has failed too often.
    fn fault(&mut self, worker: u64, id: u64, error: String) {
        let name = self.name_of(worker);
        tracing::warn!(worker = %name, task = id, "worker failed a task: {error}");
        self.metrics.worker_faults.inc();
        let dispatched = self.end_lease(id, worker).unwrap_or_else(Instant::now);
        let task = self.tasks.get_mut(&id).expect("held task");
        task.faults.push(Fault {
            worker,
            message: format!("{name}: {error}"),
        });
        if task.faults.len() < MAX_WORKER_FAULTS && task.has_untried_worker(&self.workers) {
            self.requeue_if_short(id);
            self.dispatch();
            return;
        }
        let task = self.remove_task(id).expect("held task");
        let settled = Settled {
            result: Err(given_up_message(&task.faults)),
            worker: name,
            confirmed_by: Vec::new(),
            given_up: true,
            dispatched,
        };
        deliver(task, settled);
    }

    /// `worker`'s answer to task `id`: counted on the task's ballot; once enough agree, the
    /// task's result goes to its run and the workers that answered otherwise are fenced off.
    fn answer(&mut self, worker: u64, id: u64, answer: Answer) {
        let Some(session) = self.workers.get_mut(&worker) else {
            return;
        };
        session.evaluations += 1;
        let who = session.fence.clone();
        let dispatched = self.end_lease(id, worker).unwrap_or_else(Instant::now);
        let task = self.tasks.get_mut(&id).expect("held task");
        if task.ballot.answered_by(&who) {
            tracing::warn!(
                worker,
                task = id,
                "ignored a second answer from the same worker"
            );
            self.requeue_if_short(id);
            self.dispatch();
            return;
        }
        let vote = Vote {
            worker,
            who,
            answer,
            dispatched,
        };
        match task.ballot.cast(vote) {
            Tally::Open => {
                self.requeue_if_short(id);
                self.dispatch();
            }
            Tally::Agreed(verdict) => {
                let task = self.remove_task(id).expect("held task");
                for dissent in &verdict.dissent {
                    let reason = verification::dissent_reason(&task.task, &verdict, dissent);
                    self.fence(&dissent.who, reason);
                }
                let fenced = !verdict.dissent.is_empty();
                deliver(task, Settled::from(verdict));
                if fenced {
                    self.dispatch();
                }
            }
            Tally::Hung(why) => {
                let task = self.remove_task(id).expect("held task");
                let settled = Settled {
                    result: Err(why),
                    worker: self.name_of(worker),
                    confirmed_by: Vec::new(),
                    given_up: true,
                    dispatched,
                };
                deliver(task, settled);
            }
        }
    }

    /// Fences `who` off for `reason`: its sessions get no more work, their leases are
    /// withdrawn (they are told to skip those tasks), and its answers still being compared are
    /// struck; the tasks this leaves short are queued again.
    fn fence(&mut self, who: &FenceKey, reason: String) {
        if !self.fences.raise(who, reason.clone()) {
            return;
        }
        tracing::warn!(worker = %who, "fenced off: {reason}");
        let sessions: Vec<u64> = self
            .workers
            .iter_mut()
            .filter(|(_, s)| s.fence == *who)
            .map(|(key, s)| {
                s.fenced = true;
                *key
            })
            .collect();
        for key in &sessions {
            self.reindex(*key);
        }
        let mut touched = Vec::new();
        for (id, task) in &mut self.tasks {
            let withdrawn: Vec<u64> = sessions
                .iter()
                .filter(|key| task.end_lease(**key).is_some())
                .copied()
                .collect();
            let answered = task.ballot.answered_by(who);
            task.ballot.strike(who);
            if answered || !withdrawn.is_empty() {
                touched.push((*id, withdrawn));
            }
        }
        let mut skip: BTreeMap<u64, Vec<u64>> = BTreeMap::new();
        for (id, withdrawn) in touched {
            for key in withdrawn {
                if let Some(session) = self.workers.get_mut(&key) {
                    session.leases.remove(&id);
                }
                skip.entry(key).or_default().push(id);
            }
            self.requeue_if_short(id);
        }
        for (key, task_ids) in skip {
            self.tell_to_skip(key, task_ids);
        }
    }

    /// Tells worker `key` to skip `task_ids` (their results are unwanted).
    fn tell_to_skip(&self, key: u64, task_ids: Vec<u64>) {
        if let Some(session) = self.workers.get(&key) {
            session.send(coordinator_message::Kind::Cancel(proto::Cancel {
                task_ids,
            }));
        }
    }

    /// Drops the leases of `worker` (whose session is gone) on tasks `held`; tasks left short
    /// are queued again.
    fn release_leases(&mut self, worker: u64, held: &HashSet<u64>) {
        for id in held {
            if let Some(task) = self.tasks.get_mut(id) {
                task.end_lease(worker);
                self.requeue_if_short(*id);
            }
        }
    }

    /// Queues again the tasks `worker` (now silent) holds that the leases of speaking workers
    /// leave short, keeping its leases so that a late result can still count; returns how many
    /// it holds.
    fn requeue_tasks_of(&mut self, worker: u64) -> u64 {
        let held: Vec<u64> = self
            .workers
            .get(&worker)
            .map(|s| s.leases.iter().copied().collect())
            .unwrap_or_default();
        let count = held.len() as u64;
        for id in held {
            self.requeue_if_short(id);
        }
        count
    }

    /// Ends `worker`'s lease on task `id`; returns when it was issued, if it held one.
    fn end_lease(&mut self, id: u64, worker: u64) -> Option<Instant> {
        let dispatched = self.tasks.get_mut(&id)?.end_lease(worker)?;
        if let Some(session) = self.workers.get_mut(&worker) {
            session.leases.remove(&id);
        }
        Some(dispatched)
    }

    /// Forgets task `id` (settled, given up or cancelled): its run's set and its workers'
    /// leases no longer hold it.
    fn remove_task(&mut self, id: u64) -> Option<Outstanding> {
        let task = self.tasks.remove(&id)?;
        for lease in &task.leases {
            if let Some(session) = self.workers.get_mut(&lease.worker) {
                session.leases.remove(&id);
            }
        }
        let run = &task.task.run_id;
        if let Some(ids) = self.run_tasks.get_mut(run) {
            ids.remove(&id);
            if ids.is_empty() {
                self.run_tasks.remove(run);
            }
        }
        Some(task)
    }

    /// Puts worker `key` at the end of its kind's ready queue, or takes it out, as
    /// [`Session::ready`] says: call it after any change to its free slots, silence or fence.
    /// A worker still ready keeps its place.
    fn reindex(&mut self, key: u64) {
        let Some(session) = self.workers.get_mut(&key) else {
            return;
        };
        match (session.ready(), session.ready_at) {
            (true, None) => {
                let at = self.next_ready;
                self.next_ready += 1;
                session.ready_at = Some(at);
                self.kinds.line_up(&session.kind, at, key);
            }
            (false, Some(at)) => {
                session.ready_at = None;
                self.kinds.step_out(&session.kind, at);
            }
            _ => {}
        }
    }

    /// Queues task `id` again, first in line, if it wants more answers than its leases of
    /// speaking workers will bring.
    fn requeue_if_short(&mut self, id: u64) {
        if self
            .tasks
            .get(&id)
            .is_some_and(|t| t.is_short(&self.workers))
        {
            self.requeue(id);
        }
    }

    fn requeue(&mut self, id: u64) {
        let Some(task) = self.tasks.get(&id) else {
            return;
        };
        if task.reply.is_closed() {
            self.remove_task(id);
            return;
        }
        if task.in_queue {
            return;
        }
        let run = task.task.run_id.clone();
        self.tasks.get_mut(&id).expect("a task").in_queue = true;
        self.queues.entry(run.clone()).or_default().push_front(id);
        if !self.turns.contains(&run) {
            self.turns.push_front(run);
        }
    }

    /// Hands queued tasks to the ready workers of the kinds that serve the queued runs, kind
    /// by kind and each kind's longest waiting first, until no queued task a kind serves is
    /// left or every ready worker of it has been offered the queue. Only the serving kinds'
    /// ready workers are visited ([`State::kinds`]), each once.
    fn dispatch(&mut self) {
        if self.stopping {
            return;
        }
        let needs: HashSet<Arc<Needs>> = self
            .turns
            .iter()
            .filter_map(|run| self.queued_needs(run).cloned())
            .collect();
        let needs: Vec<Arc<Needs>> = needs.into_iter().collect();
        for kind in self.kinds.serving(&needs) {
            let mut from = 0;
            while let Some((at, key)) = self.kinds.next_ready(&kind, from) {
                from = at + 1;
                self.dispatch_to(key);
                if !self
                    .turns
                    .iter()
                    .any(|run| self.queued_needs(run).is_some_and(|n| kind.serves(n)))
                {
                    break;
                }
            }
        }
    }

    /// What `run`'s queued tasks need of their workers, if it has some queued.
    fn queued_needs(&self, run: &str) -> Option<&Arc<Needs>> {
        let id = self.queues.get(run)?.front()?;
        self.tasks.get(id).map(|t| &t.needs)
    }

    /// Hands queued tasks to worker `key` while it is ready and a queued task may go to it. A
    /// task that still wants more answers after a lease (a verified one) stays first in line.
    fn dispatch_to(&mut self, key: u64) {
        if self.stopping {
            return;
        }
        while self.workers.get(&key).is_some_and(Session::ready) {
            let Some(id) = self.next_task_for(key) else {
                break;
            };
            let (Some(task), Some(session)) = (self.tasks.get_mut(&id), self.workers.get_mut(&key))
            else {
                continue;
            };
            if !session.send(coordinator_message::Kind::Task(task.task.clone())) {
                // The stream is closing; `leave` will follow. Put the task back.
                session.free = 0;
                self.requeue(id);
                break;
            }
            tracing::debug!(
                task = %id,
                run = %task.task.run_id,
                round = task.task.round,
                candidate = task.task.candidate,
                worker = %session.name,
                "task issued"
            );
            session.free -= 1;
            session.leases.insert(id);
            if task.attempts as usize >= task.ballot.replicas() {
                self.metrics.tasks_reissued.inc();
            }
            task.attempts += 1;
            task.leases.push(Lease {
                worker: key,
                dispatched: Instant::now(),
            });
            self.requeue_if_short(id);
        }
        self.reindex(key);
    }

    /// The next queued task id that may go to `worker`, in round-robin order over runs: the
    /// first such task of the first run in turn that has one.
    fn next_task_for(&mut self, worker: u64) -> Option<u64> {
        let (tasks, workers, queues) = (&self.tasks, &self.workers, &mut self.queues);
        self.turns.retain(|run| queues.contains_key(run));
        let may_take = |id: &u64| tasks.get(id).is_none_or(|t| t.may_go_to(worker, workers));
        for turn in 0..self.turns.len() {
            let queue = queues.get_mut(&self.turns[turn]).expect("a queue per turn");
            let Some(at) = queue.iter().position(may_take) else {
                continue;
            };
            let id = queue.remove(at).expect("a queued task");
            let run = self.turns.remove(turn).expect("a turn");
            if queue.is_empty() {
                queues.remove(&run);
            } else {
                self.turns.push_back(run);
            }
            if let Some(task) = self.tasks.get_mut(&id) {
                task.in_queue = false;
            }
            return Some(id);
        }
        None
    }
}

/// Sends a task's end to its run (a cancelled run has dropped its receiver: the result goes
/// nowhere, harmlessly).
fn deliver(task: Outstanding, settled: Settled) {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn task(run: &str, candidate: u32) -> proto::Task {
        proto::Task {
            run_id: run.into(),
            candidate,
            ..Default::default()
        }
    }

    type Inbox = mpsc::UnboundedReceiver<Box<proto::CoordinatorMessage>>;

    fn dispatched(rx: &mut Inbox) -> Vec<proto::Task> {
        let mut tasks = Vec::new();
        while let Ok(message) = rx.try_recv() {
            if let Some(coordinator_message::Kind::Task(task)) = message.kind {
                tasks.push(task);
            }
        }
        tasks
    }

    /// The fingerprint of the test workers and of the runs they serve.
    const OWN: &str = "own-build";

    fn worker(scheduler: &Scheduler, name: &str, slots: u32) -> (u64, Inbox) {
        worker_of(scheduler, name, OWN, slots)
    }

    fn worker_of(scheduler: &Scheduler, name: &str, fingerprint: &str, slots: u32) -> (u64, Inbox) {
        offering(scheduler, name, fingerprint, &[RAPIER], slots)
    }

    /// A worker of `fingerprint` that offers `capabilities`, with all its slots free.
    fn offering(
        scheduler: &Scheduler,
        name: &str,
        fingerprint: &str,
        capabilities: &[&str],
        slots: u32,
    ) -> (u64, Inbox) {
        let (outbox, inbox) = mpsc::unbounded_channel();
        let kind = kind_of(fingerprint, capabilities);
        let (key, _) = scheduler.join(name, "test", kind, slots, outbox);
        scheduler.grant(key, slots);
        (key, inbox)
    }

    fn kind_of(fingerprint: &str, capabilities: &[&str]) -> Kind {
        Kind {
            fingerprint: fingerprint.into(),
            capabilities: Capabilities::from_iter(capabilities.iter().copied()),
        }
    }

    /// What a run inside the bit-identical contract needs: rapier workers of `fingerprint`.
    fn inside(fingerprint: &str) -> Needs {
        Needs {
            requires: Capabilities::rapier(),
            fingerprint: Some(fingerprint.into()),
        }
    }

    /// What a run outside the contract needs: workers offering `requires`, of any build.
    fn outside(requires: &[&str]) -> Needs {
        Needs {
            requires: Capabilities::from_iter(requires.iter().copied()),
            fingerprint: None,
        }
    }

    fn result(id: u64) -> proto::TaskResult {
        proto::TaskResult {
            task_id: id,
            result: Some(task_result::Result::Outcome(proto::Outcome::default())),
            worker_fault: false,
        }
    }

    fn fault(id: u64) -> proto::TaskResult {
        proto::TaskResult {
            task_id: id,
            result: Some(task_result::Result::Error("no robot".into())),
            worker_fault: true,
        }
    }

    #[test]
    fn a_task_failing_on_every_worker_is_given_up_with_their_messages() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, mut results) = mpsc::unbounded_channel();
        let mut workers: Vec<(u64, Inbox)> = (0..3)
            .map(|i| worker(&scheduler, &format!("w{i}"), 1))
            .collect();
        scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
        for (attempt, (key, inbox)) in workers.iter_mut().enumerate() {
            let issued = dispatched(inbox);
            assert_eq!(issued.len(), 1, "attempt {attempt}");
            assert!(results.try_recv().is_err());
            scheduler.complete(*key, fault(issued[0].task_id));
        }
        let evaluated = results.try_recv().unwrap();
        assert!(evaluated.given_up);
        let message = evaluated.result.unwrap_err();
        assert!(
            message.contains("failed 3 times on 3 workers") && message.contains("w2: no robot"),
            "{message}"
        );
    }

    #[test]
    fn a_task_is_not_given_again_to_a_worker_that_failed_it_while_another_can_take_it() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, mut results) = mpsc::unbounded_channel();
        let (broken, mut broken_inbox) = worker(&scheduler, "broken", 1);
        let (healthy, mut healthy_inbox) = worker(&scheduler, "healthy", 1);
        scheduler.submit(
            "run",
            &inside(OWN),
            1,
            vec![task("run", 0), task("run", 1)],
            &reply,
        );
        let first = dispatched(&mut broken_inbox);
        let second = dispatched(&mut healthy_inbox);
        scheduler.complete(broken, fault(first[0].task_id));
        // The broken worker asks again while the healthy one is busy: it gets nothing.
        scheduler.grant(broken, 1);
        assert!(dispatched(&mut broken_inbox).is_empty());
        scheduler.complete(healthy, result(second[0].task_id));
        scheduler.grant(healthy, 1);
        let again = dispatched(&mut healthy_inbox);
        assert_eq!(again[0].task_id, first[0].task_id);
        scheduler.complete(healthy, result(again[0].task_id));
        let evaluated: Vec<Evaluated> = std::iter::from_fn(|| results.try_recv().ok()).collect();
        assert!(evaluated.iter().all(|e| !e.given_up && e.result.is_ok()));
        assert_eq!(evaluated.len(), 2);
    }

    #[test]
    fn a_task_is_given_up_after_a_bounded_number_of_faults_in_all() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, mut results) = mpsc::unbounded_channel();
        let (_idle, _idle_inbox) = worker(&scheduler, "never-free", 0);
        scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
        for attempt in 0..MAX_WORKER_FAULTS {
            // A new session each time (a worker that reconnects), so never every worker failed.
            assert!(results.try_recv().is_err(), "given up after {attempt}");
            let (key, mut inbox) = worker(&scheduler, &format!("w{attempt}"), 1);
            let issued = dispatched(&mut inbox);
            scheduler.complete(key, fault(issued[0].task_id));
            scheduler.leave(key);
        }
        let evaluated = results.try_recv().unwrap();
        assert!(evaluated.given_up);
        assert!(
            evaluated
                .result
                .unwrap_err()
                .starts_with(&format!("failed {MAX_WORKER_FAULTS} times")),
        );
    }

    #[test]
    fn an_implausible_outcome_is_the_worker_s_fault_and_goes_to_another_worker() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, mut results) = mpsc::unbounded_channel();
        let (liar, mut liar_inbox) = worker(&scheduler, "liar", 1);
        let (honest, mut honest_inbox) = worker(&scheduler, "honest", 1);
        scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
        let issued = dispatched(&mut liar_inbox);
        let lie = proto::Outcome {
            fitness: f64::INFINITY,
            ..proto::Outcome::default()
        };
        scheduler.complete(
            liar,
            proto::TaskResult {
                task_id: issued[0].task_id,
                result: Some(task_result::Result::Outcome(lie)),
                worker_fault: false,
            },
        );
        assert!(results.try_recv().is_err(), "the lie was accepted");
        let again = dispatched(&mut honest_inbox);
        assert_eq!(again[0].task_id, issued[0].task_id);
        scheduler.complete(honest, result(again[0].task_id));
        let evaluated = results.try_recv().unwrap();
        assert_eq!(
            (evaluated.worker.as_str(), evaluated.attempts),
            ("honest", 2)
        );
    }

    #[test]
    fn runs_take_turns_for_free_slots() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, _results) = mpsc::unbounded_channel();
        scheduler.submit(
            "big",
            &inside(OWN),
            1,
            (0..8).map(|k| task("big", k)).collect(),
            &reply,
        );
        scheduler.submit("small", &inside(OWN), 1, vec![task("small", 0)], &reply);
        let (_, mut inbox) = worker(&scheduler, "w", 4);
        let runs: Vec<String> = dispatched(&mut inbox)
            .into_iter()
            .map(|t| t.run_id)
            .collect();
        assert_eq!(runs, ["big", "small", "big", "big"]);
    }

    #[test]
    fn a_lost_worker_s_tasks_are_issued_again_and_stray_results_ignored() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, mut results) = mpsc::unbounded_channel();
        scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
        let (first, mut first_inbox) = worker(&scheduler, "first", 1);
        let issued = dispatched(&mut first_inbox);
        assert_eq!(issued.len(), 1);
        scheduler.leave(first);

        let (second, mut second_inbox) = worker(&scheduler, "second", 1);
        let again = dispatched(&mut second_inbox);
        assert_eq!(again[0].task_id, issued[0].task_id);

        scheduler.complete(first, result(again[0].task_id)); // not held: ignored
        assert!(results.try_recv().is_err());
        scheduler.complete(second, result(again[0].task_id));
        let evaluated = results.try_recv().unwrap();
        assert_eq!(
            (evaluated.worker.as_str(), evaluated.attempts),
            ("second", 2)
        );
        scheduler.complete(second, result(again[0].task_id)); // duplicate: ignored
        assert!(results.try_recv().is_err());
    }

    #[test]
    fn re_issues_expired_leases_faults_and_refused_results_are_counted() {
        let metrics = Arc::new(Metrics::new());
        let scheduler = Scheduler::new(Duration::from_millis(10), metrics.clone());
        let (reply, _results) = mpsc::unbounded_channel();
        scheduler.submit(
            "run",
            &inside(OWN),
            1,
            vec![task("run", 0), task("run", 1)],
            &reply,
        );
        let (first, mut first_inbox) = worker(&scheduler, "first", 2);
        let issued = dispatched(&mut first_inbox);
        assert_eq!(metrics.tasks_reissued.get(), 0);
        std::thread::sleep(Duration::from_millis(20));
        scheduler.expire_silent();
        assert_eq!(metrics.leases_expired.get(), 2);
        let (second, mut second_inbox) = worker(&scheduler, "second", 2);
        let again = dispatched(&mut second_inbox);
        assert_eq!(again.len(), 2);
        assert_eq!(metrics.tasks_reissued.get(), 2);
        scheduler.complete(second, fault(again[0].task_id));
        assert_eq!(metrics.worker_faults.get(), 1);
        let mut implausible = result(again[1].task_id);
        if let Some(task_result::Result::Outcome(outcome)) = &mut implausible.result {
            outcome.fitness = f64::INFINITY;
        }
        scheduler.complete(second, implausible);
        assert_eq!(metrics.rejected_implausible.get(), 1);
        assert_eq!(metrics.worker_faults.get(), 2);
        scheduler.leave(first);
        scheduler.complete(first, result(issued[0].task_id));
        assert_eq!(metrics.rejected_unheld.get(), 1);
    }

    #[test]
    fn a_batch_of_results_counts_each_one_held_ignores_the_rest_and_frees_its_slots() {
        let metrics = Arc::new(Metrics::new());
        let scheduler = Scheduler::new(Duration::from_secs(10), metrics.clone());
        let (reply, mut results) = mpsc::unbounded_channel();
        let tasks = (0..6).map(|k| task("run", k)).collect();
        scheduler.submit("run", &inside(OWN), 1, tasks, &reply);
        let (key, mut inbox) = worker(&scheduler, "batcher", 3);
        let issued = dispatched(&mut inbox);
        assert_eq!(issued.len(), 3);
        let unheld = issued.iter().map(|t| t.task_id).max().unwrap() + 1000;
        let batch = vec![
            result(issued[0].task_id),
            result(unheld),
            result(issued[1].task_id),
            result(issued[2].task_id),
        ];
        scheduler.finish(key, batch, 2);
        assert_eq!(metrics.rejected_unheld.get(), 1);
        let mut settled: Vec<u32> = std::iter::from_fn(|| results.try_recv().ok())
            .map(|e: Evaluated| e.candidate)
            .collect();
        settled.sort();
        let mut expected: Vec<u32> = issued.iter().map(|t| t.candidate).collect();
        expected.sort();
        assert_eq!(settled, expected);
        // The batch freed two slots: two of the queued tasks go out, not the third.
        assert_eq!(dispatched(&mut inbox).len(), 2);
    }

    #[test]
    fn the_load_counts_queued_tasks_leases_and_busy_slots() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, _results) = mpsc::unbounded_channel();
        scheduler.submit(
            "run",
            &inside(OWN),
            1,
            (0..5).map(|k| task("run", k)).collect(),
            &reply,
        );
        let (_, _inbox) = worker(&scheduler, "w", 3);
        let (outbox, _idle) = mpsc::unbounded_channel();
        scheduler.join("idle", "test", kind_of(OWN, &[RAPIER]), 4, outbox);
        let load = scheduler.load();
        assert_eq!(
            load,
            Load {
                tasks_queued: 2,
                tasks_in_flight: 3,
                workers: 2,
                workers_silent: 0,
                workers_fenced: 0,
                slots: 7,
                slots_busy: 7,
            }
        );
    }

    #[test]
    fn a_silent_worker_s_late_result_counts_once_if_first() {
        let scheduler = Scheduler::new(Duration::from_millis(10), Arc::default());
        let (reply, mut results) = mpsc::unbounded_channel();
        scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
        let (sleepy, mut sleepy_inbox) = worker(&scheduler, "sleepy", 1);
        let issued = dispatched(&mut sleepy_inbox);
        std::thread::sleep(Duration::from_millis(20));
        let (awake, mut awake_inbox) = worker(&scheduler, "awake", 1);
        scheduler.expire_silent();
        let again = dispatched(&mut awake_inbox);
        assert_eq!(again[0].task_id, issued[0].task_id);
        // The silent worker wakes and answers first: its result wins, the other is dropped.
        scheduler.touch(sleepy);
        scheduler.complete(sleepy, result(issued[0].task_id));
        scheduler.complete(awake, result(issued[0].task_id));
        assert_eq!(results.try_recv().unwrap().worker, "sleepy");
        assert!(results.try_recv().is_err());
    }

    #[test]
    fn a_silent_worker_that_speaks_again_is_given_queued_work_at_once() {
        let scheduler = Scheduler::new(Duration::from_millis(10), Arc::default());
        let (reply, _results) = mpsc::unbounded_channel();
        let (sleepy, mut inbox) = worker(&scheduler, "sleepy", 2);
        scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
        let first = dispatched(&mut inbox);
        std::thread::sleep(Duration::from_millis(20));
        scheduler.expire_silent();
        scheduler.submit("run", &inside(OWN), 1, vec![task("run", 1)], &reply);
        assert!(
            dispatched(&mut inbox).is_empty(),
            "a silent worker got work"
        );
        // Any message wakes it: its free slot takes the new task (it still holds the first).
        scheduler.touch(sleepy);
        let again = dispatched(&mut inbox);
        assert_eq!(again.len(), 1);
        assert_ne!(again[0].task_id, first[0].task_id);
        assert_eq!(again[0].candidate, 1);
    }

    #[test]
    fn tasks_go_to_the_workers_that_have_waited_longest_not_the_lowest_numbered() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, _results) = mpsc::unbounded_channel();
        let mut workers: Vec<(u64, Inbox)> = (0..4)
            .map(|i| worker(&scheduler, &format!("w{i}"), 1))
            .collect();
        // w0 and w1 take a task each, answer and ask again: now w2 and w3 have waited longest.
        scheduler.submit(
            "run",
            &inside(OWN),
            1,
            vec![task("run", 0), task("run", 1)],
            &reply,
        );
        for (key, inbox) in workers.iter_mut().take(2) {
            let issued = dispatched(inbox);
            scheduler.complete(*key, result(issued[0].task_id));
            scheduler.grant(*key, 1);
        }
        scheduler.submit(
            "run",
            &inside(OWN),
            1,
            vec![task("run", 2), task("run", 3)],
            &reply,
        );
        let counts: Vec<usize> = workers
            .iter_mut()
            .map(|(_, inbox)| dispatched(inbox).len())
            .collect();
        assert_eq!(counts, [0, 0, 1, 1]);
    }

    #[test]
    fn a_round_of_the_largest_allowed_size_is_issued_once_each_and_every_result_arrives() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, mut results) = mpsc::unbounded_channel();
        let candidates = crate::spec::MAX_CANDIDATES;
        let mut workers: Vec<(u64, Inbox)> = (0..100)
            .map(|i| worker(&scheduler, &format!("w{i}"), 7))
            .collect();
        scheduler.submit(
            "big",
            &inside(OWN),
            1,
            (0..candidates).map(|k| task("big", k)).collect(),
            &reply,
        );
        let mut issued = std::collections::BTreeSet::new();
        while issued.len() < candidates as usize {
            let before = issued.len();
            for (key, inbox) in workers.iter_mut() {
                for t in dispatched(inbox) {
                    assert!(
                        issued.insert(t.candidate),
                        "candidate {} issued twice",
                        t.candidate
                    );
                    scheduler.complete(*key, result(t.task_id));
                    scheduler.grant(*key, 1);
                }
            }
            assert!(issued.len() > before, "stalled at {before} of {candidates}");
        }
        let evaluated: Vec<Evaluated> = std::iter::from_fn(|| results.try_recv().ok()).collect();
        assert_eq!(evaluated.len(), candidates as usize);
        assert!(
            evaluated
                .iter()
                .all(|e| e.result.is_ok() && e.attempts == 1)
        );
    }

    #[test]
    fn a_handed_back_task_is_issued_again_without_counting_an_attempt() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, mut results) = mpsc::unbounded_channel();
        scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
        let (leaving, mut leaving_inbox) = worker(&scheduler, "leaving", 1);
        let issued = dispatched(&mut leaving_inbox);
        let (staying, mut staying_inbox) = worker(&scheduler, "staying", 1);
        scheduler.hand_back(leaving, &[issued[0].task_id]);
        let again = dispatched(&mut staying_inbox);
        assert_eq!(again[0].task_id, issued[0].task_id);
        scheduler.complete(staying, result(again[0].task_id));
        let evaluated = results.try_recv().unwrap();
        assert_eq!(
            (
                evaluated.worker.as_str(),
                evaluated.attempts,
                evaluated.given_up
            ),
            ("staying", 1, false)
        );
        // Handing back frees no slot: the leaving worker is given nothing more.
        scheduler.submit("run", &inside(OWN), 1, vec![task("run", 1)], &reply);
        assert!(dispatched(&mut leaving_inbox).is_empty());
    }

    #[test]
    fn a_stopping_scheduler_says_goodbye_closes_streams_and_issues_nothing_more() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, mut results) = mpsc::unbounded_channel();
        scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
        let (_, mut inbox) = worker(&scheduler, "w", 1);
        assert_eq!(dispatched(&mut inbox).len(), 1);
        scheduler.stop();
        let goodbye = inbox.try_recv().unwrap();
        assert!(matches!(
            goodbye.kind,
            Some(coordinator_message::Kind::Goodbye(_))
        ));
        assert!(matches!(
            inbox.try_recv(),
            Err(mpsc::error::TryRecvError::Disconnected)
        ));
        assert!(scheduler.workers(OWN).is_empty());
        let (_, mut late_inbox) = worker(&scheduler, "late", 1);
        scheduler.submit("run", &inside(OWN), 1, vec![task("run", 1)], &reply);
        assert!(dispatched(&mut late_inbox).is_empty());
        assert!(results.try_recv().is_err());
    }

    /// Answers `task` with an outcome of the final height `height` (the test tasks' zero
    /// settings leave every other field one value that passes the outcome check).
    fn answer(scheduler: &Scheduler, worker: u64, task: &proto::Task, height: f64) {
        let outcome = proto::Outcome {
            final_height: height,
            ..proto::Outcome::default()
        };
        let result = proto::TaskResult {
            task_id: task.task_id,
            result: Some(task_result::Result::Outcome(outcome)),
            worker_fault: false,
        };
        scheduler.complete(worker, result);
    }

    fn info(scheduler: &Scheduler, name: &str) -> proto::WorkerInfo {
        let workers = scheduler.workers(OWN);
        workers.into_iter().find(|w| w.name == name).unwrap()
    }

    #[test]
    fn a_verified_task_goes_to_two_workers_at_once_and_counts_when_they_agree() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, mut results) = mpsc::unbounded_channel();
        let (a, mut a_inbox) = worker(&scheduler, "a", 2);
        let (b, mut b_inbox) = worker(&scheduler, "b", 2);
        scheduler.submit("run", &inside(OWN), 2, vec![task("run", 0)], &reply);
        let (to_a, to_b) = (dispatched(&mut a_inbox), dispatched(&mut b_inbox));
        assert_eq!((to_a.len(), to_b.len()), (1, 1), "not once to each worker");
        assert_eq!(to_a[0].task_id, to_b[0].task_id);
        answer(&scheduler, a, &to_a[0], 0.5);
        assert!(results.try_recv().is_err(), "counted on one answer");
        answer(&scheduler, b, &to_b[0], 0.5);
        let evaluated = results.try_recv().unwrap();
        assert_eq!(evaluated.result.unwrap().final_height, 0.5);
        assert_eq!(
            (
                evaluated.worker.as_str(),
                evaluated.confirmed_by,
                evaluated.attempts
            ),
            ("a", vec!["b".to_string()], 2)
        );
        assert!(scheduler.workers(OWN).iter().all(|w| !w.fenced));
    }

    #[test]
    fn a_third_worker_decides_and_the_dissenter_is_fenced_off_every_run_until_cleared() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, mut results) = mpsc::unbounded_channel();
        let (liar, mut liar_inbox) = worker(&scheduler, "liar", 2);
        let (a, mut a_inbox) = worker(&scheduler, "a", 1);
        scheduler.submit("run", &inside(OWN), 2, vec![task("run", 0)], &reply);
        scheduler.submit("run", &inside(OWN), 2, vec![task("run", 1)], &reply);
        let (lied, first) = (dispatched(&mut liar_inbox), dispatched(&mut a_inbox));
        assert_eq!((lied.len(), first.len()), (2, 1));
        assert_eq!(lied[0].task_id, first[0].task_id);
        answer(&scheduler, liar, &lied[0], 9.0);
        answer(&scheduler, a, &first[0], 0.5);
        let (b, mut b_inbox) = worker(&scheduler, "b", 1);
        let third = dispatched(&mut b_inbox);
        assert_eq!(third[0].task_id, lied[0].task_id);
        answer(&scheduler, b, &third[0], 0.5);
        let evaluated = results.try_recv().unwrap();
        assert_eq!(
            (evaluated.worker.as_str(), evaluated.confirmed_by),
            ("a", vec!["b".to_string()])
        );

        // The liar is fenced: its other task is withdrawn (it is told to skip it) and goes to
        // the honest workers, and it gets nothing of another run.
        let fenced = info(&scheduler, "liar");
        assert!(fenced.fenced);
        assert_eq!(
            fenced.fence_reason,
            "disagreed with a and b on candidate 0 of round 0 of run run: final_height = 9.0 \
             where they found 0.5"
        );
        let skipped = liar_inbox.try_recv().unwrap();
        assert!(matches!(
            skipped.kind,
            Some(coordinator_message::Kind::Cancel(c)) if c.task_ids == [lied[1].task_id]
        ));
        answer(&scheduler, liar, &lied[1], 9.0); // withdrawn: ignored
        scheduler.submit("other", &inside(OWN), 1, vec![task("other", 0)], &reply);
        let mut evaluated = Vec::new();
        for _ in 0..4 {
            scheduler.grant(liar, 2);
            scheduler.grant(a, 1);
            scheduler.grant(b, 1);
            assert!(
                dispatched(&mut liar_inbox).is_empty(),
                "a fenced worker got work"
            );
            for (key, inbox) in [(a, &mut a_inbox), (b, &mut b_inbox)] {
                for t in dispatched(inbox) {
                    answer(&scheduler, key, &t, 0.5);
                }
            }
            evaluated.extend(std::iter::from_fn(|| results.try_recv().ok()));
        }
        let runs: Vec<(&str, usize)> = evaluated
            .iter()
            .map(|e| (e.worker.as_str(), e.confirmed_by.len()))
            .collect();
        assert_eq!(runs.len(), 2, "{evaluated:?}");
        assert!(runs.iter().all(|(w, _)| *w != "liar"));
        assert_eq!(runs.iter().map(|(_, c)| c).sum::<usize>(), 1);

        // A new session of the same worker is fenced too, until the fence is cleared: of a
        // task wanting three workers, the honest two take theirs and it waits for a third.
        scheduler.leave(liar);
        let (_again, mut again_inbox) = worker(&scheduler, "liar", 1);
        assert!(info(&scheduler, "liar").fenced);
        // The fence holds the name and the fingerprint: the same name of another build is not
        // fenced.
        let (_other_build, _) = worker_of(&scheduler, "liar", "other-build", 1);
        let listed = scheduler.workers(OWN);
        let fenced: Vec<(&str, bool)> = listed
            .iter()
            .filter(|w| w.name == "liar")
            .map(|w| (w.fingerprint.as_str(), w.fenced))
            .collect();
        assert_eq!(fenced, [(OWN, true), ("other-build", false)]);
        scheduler.submit("third", &inside(OWN), 3, vec![task("third", 0)], &reply);
        assert!(dispatched(&mut again_inbox).is_empty());
        assert_eq!(
            scheduler.unserved("third"),
            Some(Unserved::Answered {
                replicas: 3,
                serving: 3,
                fenced: 1
            })
        );
        let cleared = scheduler.unfence(&Unfence::Named("liar".into())).unwrap();
        assert_eq!(cleared.len(), 1);
        assert!(!info(&scheduler, "liar").fenced);
        assert_eq!(
            dispatched(&mut again_inbox).len(),
            1,
            "not given work once cleared"
        );
    }

    #[test]
    fn a_verified_task_with_one_worker_waits_for_a_second() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, mut results) = mpsc::unbounded_channel();
        let (only, mut inbox) = worker(&scheduler, "only", 2);
        scheduler.submit("run", &inside(OWN), 2, vec![task("run", 0)], &reply);
        let issued = dispatched(&mut inbox);
        assert_eq!(issued.len(), 1, "given twice to one worker");
        answer(&scheduler, only, &issued[0], 0.5);
        scheduler.grant(only, 1);
        assert!(dispatched(&mut inbox).is_empty());
        assert_eq!(
            scheduler.unserved("run").unwrap().to_string(),
            "a task needs another worker (2 different ones must answer each candidate): of the \
             1 connected workers of the run's fingerprint, 0 are fenced and the others already \
             answered it or hold it"
        );
        assert!(results.try_recv().is_err());
        let (second, mut second_inbox) = worker(&scheduler, "second", 1);
        let issued = dispatched(&mut second_inbox);
        answer(&scheduler, second, &issued[0], 0.5);
        assert_eq!(results.try_recv().unwrap().confirmed_by, ["second"]);
    }

    #[test]
    fn a_run_whose_only_workers_of_its_fingerprint_are_fenced_waits_saying_so() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, mut results) = mpsc::unbounded_channel();
        let (liar, mut liar_inbox) = worker(&scheduler, "liar", 1);
        let (a, mut a_inbox) = worker(&scheduler, "a", 1);
        scheduler.submit("run", &inside(OWN), 2, vec![task("run", 0)], &reply);
        answer(&scheduler, liar, &dispatched(&mut liar_inbox)[0], 9.0);
        answer(&scheduler, a, &dispatched(&mut a_inbox)[0], 0.5);
        let (b, mut b_inbox) = worker(&scheduler, "b", 1);
        answer(&scheduler, b, &dispatched(&mut b_inbox)[0], 0.5);
        assert!(results.try_recv().is_ok());
        scheduler.leave(a);
        scheduler.leave(b);
        let (_foreign, _) = worker_of(&scheduler, "foreign", "other-build", 1);
        scheduler.submit("plain", &inside(OWN), 1, vec![task("plain", 0)], &reply);
        assert_eq!(
            scheduler.unserved("plain").unwrap().to_string(),
            "every connected worker of the run's fingerprint is fenced (1; `trot workers \
             unfence` clears them)"
        );
    }

    #[test]
    fn a_worker_of_another_fingerprint_takes_no_task_and_the_run_says_why() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, mut results) = mpsc::unbounded_channel();
        scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
        assert_eq!(scheduler.unserved("run"), Some(Unserved::NoWorker));
        let (_, mut foreign_inbox) = worker_of(&scheduler, "foreign", "other-build", 2);
        assert!(dispatched(&mut foreign_inbox).is_empty());
        let unserved = scheduler.unserved("run").unwrap();
        assert_eq!(
            unserved.to_string(),
            "no connected worker has the run's fingerprint own-build: 1 of other builds that \
             offer what it requires are connected (`trot workers` shows their fingerprints)"
        );
        let listed = scheduler.workers(OWN);
        assert_eq!(
            (
                listed[0].fingerprint.as_str(),
                listed[0].fingerprint_mismatch
            ),
            ("other-build", true)
        );
        let (own, mut own_inbox) = worker(&scheduler, "own", 1);
        assert_eq!(scheduler.unserved("run"), None);
        let issued = dispatched(&mut own_inbox);
        scheduler.complete(own, result(issued[0].task_id));
        assert_eq!(results.try_recv().unwrap().worker, "own");
        assert!(dispatched(&mut foreign_inbox).is_empty());
        assert!(!scheduler.workers(OWN)[1].fingerprint_mismatch);
    }

    #[test]
    fn a_pinned_run_goes_only_to_workers_of_its_fingerprint() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, _results) = mpsc::unbounded_channel();
        let (_, mut own_inbox) = worker(&scheduler, "own", 4);
        let (_, mut foreign_inbox) = worker_of(&scheduler, "foreign", "other-build", 4);
        scheduler.submit(
            "pinned",
            &inside("other-build"),
            1,
            (0..2).map(|k| task("pinned", k)).collect(),
            &reply,
        );
        scheduler.submit(
            "plain",
            &inside(OWN),
            1,
            (0..2).map(|k| task("plain", k)).collect(),
            &reply,
        );
        let runs = |inbox: &mut Inbox| -> Vec<String> {
            dispatched(inbox).into_iter().map(|t| t.run_id).collect()
        };
        assert_eq!(runs(&mut foreign_inbox), ["pinned", "pinned"]);
        assert_eq!(runs(&mut own_inbox), ["plain", "plain"]);
    }

    #[test]
    fn a_task_failed_by_every_worker_of_its_fingerprint_is_given_up_beside_foreign_ones() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, mut results) = mpsc::unbounded_channel();
        let (_, _foreign_inbox) = worker_of(&scheduler, "foreign", "other-build", 1);
        let (own, mut own_inbox) = worker(&scheduler, "own", 1);
        scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
        let issued = dispatched(&mut own_inbox);
        scheduler.complete(own, fault(issued[0].task_id));
        let evaluated = results.try_recv().unwrap();
        assert!(
            evaluated.given_up,
            "waiting for a worker that may never take it"
        );
    }

    #[test]
    fn a_mixed_fleet_keeps_each_run_on_its_own_kind() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, _results) = mpsc::unbounded_channel();
        let (_, mut rapier_a) = worker(&scheduler, "rapier-a", 4);
        let (_, mut rapier_b) = worker(&scheduler, "rapier-b", 4);
        let (_, mut pybullet) = offering(
            &scheduler,
            "pybullet",
            "py-build",
            &["simulator=pybullet"],
            4,
        );
        let (_, mut rig) = offering(
            &scheduler,
            "rig",
            "rig-build",
            &["robot=physical:rig", "simulator=none"],
            4,
        );
        let tasks = |run: &str, n: u32| (0..n).map(|k| task(run, k)).collect::<Vec<_>>();
        scheduler.submit("sim", &inside(OWN), 1, tasks("sim", 6), &reply);
        let bullet = outside(&["simulator=pybullet"]);
        scheduler.submit("bullet", &bullet, 1, tasks("bullet", 3), &reply);
        scheduler.submit(
            "real",
            &outside(&["robot=physical:rig"]),
            1,
            tasks("real", 2),
            &reply,
        );
        let runs = |inbox: &mut Inbox| -> BTreeSet<String> {
            dispatched(inbox).into_iter().map(|t| t.run_id).collect()
        };
        let only = |run: &str| BTreeSet::from([run.to_string()]);
        assert_eq!(runs(&mut rapier_a), only("sim"));
        assert_eq!(runs(&mut rapier_b), only("sim"), "not spread over both");
        assert_eq!(runs(&mut pybullet), only("bullet"));
        assert_eq!(runs(&mut rig), only("real"));
        let listed = scheduler.workers(OWN);
        let offered: Vec<(&str, &[String], bool)> = listed
            .iter()
            .map(|w| {
                (
                    w.name.as_str(),
                    w.capabilities.as_slice(),
                    w.fingerprint_mismatch,
                )
            })
            .collect();
        assert_eq!(
            offered[2..],
            [
                ("pybullet", &["simulator=pybullet".to_string()][..], false),
                (
                    "rig",
                    &[
                        "robot=physical:rig".to_string(),
                        "simulator=none".to_string()
                    ][..],
                    false
                )
            ]
        );
        assert_eq!(offered[0].1, [RAPIER]);
    }

    #[test]
    fn a_run_needing_what_no_worker_offers_waits_saying_so_and_starts_when_one_joins() {
        let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
        let (reply, mut results) = mpsc::unbounded_channel();
        let (_, mut rapier_a) = worker(&scheduler, "rapier-a", 1);
        let (_, _rapier_b) = worker(&scheduler, "rapier-b", 1);
        let bullet = outside(&["simulator=pybullet"]);
        scheduler.submit("bullet", &bullet, 1, vec![task("bullet", 0)], &reply);
        assert!(dispatched(&mut rapier_a).is_empty());
        assert_eq!(
            scheduler.unserved("bullet").unwrap().to_string(),
            "no connected worker offers simulator=pybullet; connected workers offer: \
             simulator=rapier (2)"
        );
        // Each requirement offered, but by different workers: none serves the run.
        let (_, _gpu) = offering(&scheduler, "gpu", "g", &["gpu=cuda"], 1);
        let both = outside(&["gpu=cuda", "simulator=pybullet"]);
        scheduler.submit("both", &both, 1, vec![task("both", 0)], &reply);
        let (key, mut inbox) = offering(
            &scheduler,
            "pybullet",
            "py-build",
            &["simulator=pybullet"],
            1,
        );
        assert_eq!(
            scheduler.unserved("both").unwrap().to_string(),
            "no connected worker offers gpu=cuda, simulator=pybullet together; connected workers \
             offer: gpu=cuda (1); simulator=pybullet (1); simulator=rapier (2)"
        );
        assert_eq!(scheduler.unserved("bullet"), None);
        let issued = dispatched(&mut inbox);
        assert_eq!(issued[0].run_id, "bullet");
        scheduler.complete(key, result(issued[0].task_id));
        assert_eq!(results.try_recv().unwrap().worker, "pybullet");
    }
}
