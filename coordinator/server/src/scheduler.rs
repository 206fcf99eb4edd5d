//! The one queue all runs share, and the workers that drain it.
//!
//! Each run queues its round's candidates as tasks; whenever a worker has a free slot, the
//! scheduler hands it the next task of the next run in turn (round-robin over runs with work
//! waiting), so a run of single candidates is never starved by one of eight. Slots are
//! granted by the workers' own work requests.
//!
//! Each run is served by one build: its tasks go only to workers whose determinism
//! fingerprint (`trot_worker::fingerprint`) is the run's ([`Session::serves`], the one place
//! where workers are matched to runs), so that the first worker to answer cannot choose a
//! run's bits. A worker of another fingerprint keeps its session but takes no task of the run;
//! a run that no connected worker may serve says why ([`Unserved`]).
//!
//! A task handed out is leased to its worker. The lease ends with a result, with the loss of
//! the worker's stream, or when the worker has been silent (no heartbeat, no message) for the
//! lease timeout; the task is then queued again, first in line, with its attempt counted. A
//! silent worker keeps its leases until its stream goes: if it wakes up, its late result is
//! accepted if it comes first. The first result for a task wins; any later one, and any result
//! for a task the worker does not hold, is ignored and logged. Evaluation is deterministic, so
//! a re-issued task yields the same fitness. Every outcome is checked first
//! ([`crate::outcome_check`]): one that cannot be an honest episode is refused as the worker's
//! fault. A failure that is the worker's own (it could not load the robot, it crashed, it
//! lied) sends the task to another worker: a worker is not given a task it failed while a
//! speaking worker that has not failed it is connected, busy or not, so one broken worker
//! cannot use up a task's attempts. The task is given up, with every worker's message, and
//! its run fails, once every speaking worker has failed it, or after [`MAX_WORKER_FAULTS`]
//! failures in all.
//!
//! A worker that is stopping hands back the tasks it will not finish: they are queued again,
//! first in line, as if never issued (no fault, no attempt). When the coordinator stops, the
//! scheduler issues nothing more, says Goodbye to every worker and closes their streams; their
//! tasks stay queued, unanswered, so their rounds are never committed half done.

use crate::outcome_check;
use std::collections::{BTreeMap, HashMap, VecDeque};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;
use tonic::Status;
use trot_proto::{self as proto, coordinator_message, task_result};

/// Worker faults, on any workers, after which a task is given up.
pub const MAX_WORKER_FAULTS: usize = 5;

/// What the scheduler sends down a worker's stream.
pub type Outbox = mpsc::UnboundedSender<Result<proto::CoordinatorMessage, Status>>;

/// One evaluated candidate, as its run receives it.
#[derive(Debug, Clone)]
pub struct Evaluated {
    pub candidate: u32,
    pub result: Result<proto::Outcome, String>,
    pub worker: String,
    /// Times the task was issued (1 unless a worker was lost, fell silent or failed).
    pub attempts: u32,
    /// The task was given up after failing on several workers: its run cannot go on.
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

/// A task from submission to its first result.
struct Outstanding {
    task: proto::Task,
    /// The fingerprint of the workers that may evaluate it: its run's.
    fingerprint: String,
    reply: mpsc::UnboundedSender<Evaluated>,
    queued: Instant,
    attempts: u32,
    leases: Vec<Lease>,
    /// The workers' own failures on this task.
    faults: Vec<Fault>,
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

    /// Whether some speaking worker that serves this task and has not failed it is connected.
    fn has_untried_worker(&self, workers: &BTreeMap<u64, Session>) -> bool {
        workers
            .iter()
            .any(|(key, s)| !s.silent && s.serves(&self.fingerprint) && !self.faulted_on(*key))
    }

    /// Whether `worker` may be given this task: it serves the task's run, and it has not failed
    /// the task or no other can take it.
    fn may_go_to(&self, worker: u64, workers: &BTreeMap<u64, Session>) -> bool {
        workers
            .get(&worker)
            .is_some_and(|s| s.serves(&self.fingerprint))
            && (!self.faulted_on(worker) || !self.has_untried_worker(workers))
    }
}

struct Session {
    id: String,
    name: String,
    version: String,
    /// The determinism fingerprint from its Hello.
    fingerprint: String,
    slots: u32,
    free: u32,
    evaluations: u64,
    last_seen: Instant,
    /// Silent past the lease timeout: given no work until it speaks again.
    silent: bool,
    outbox: Outbox,
}

impl Session {
    /// Whether this worker may evaluate the tasks of a run whose fingerprint is
    /// `fingerprint`: only a worker of that very build may.
    fn serves(&self, fingerprint: &str) -> bool {
        self.fingerprint == fingerprint
    }
}

/// Why a run's tasks wait with no worker that may take them.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Unserved {
    #[error("no worker is connected")]
    NoWorker,
    #[error(
        "no connected worker has the run's fingerprint {fingerprint}: {others} of other builds \
         are connected (`trot workers` shows their fingerprints)"
    )]
    NoMatch { fingerprint: String, others: usize },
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
    /// The coordinator is stopping: nothing more is issued.
    stopping: bool,
}

pub struct Scheduler {
    state: Mutex<State>,
    lease_timeout: Duration,
}

impl Scheduler {
    /// A scheduler that ends the leases of workers silent for `lease_timeout`.
    pub fn new(lease_timeout: Duration) -> Scheduler {
        let state = State {
            next_task: rand::random(),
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
    /// whose fingerprint is `fingerprint`; results arrive on `reply`.
    pub fn submit(
        &self,
        run: &str,
        fingerprint: &str,
        tasks: Vec<proto::Task>,
        reply: &mpsc::UnboundedSender<Evaluated>,
    ) {
        let mut state = self.lock();
        let now = Instant::now();
        for mut task in tasks {
            state.next_task = state.next_task.wrapping_add(1);
            let id = state.next_task;
            task.task_id = id;
            state.tasks.insert(
                id,
                Outstanding {
                    task,
                    fingerprint: fingerprint.to_string(),
                    reply: reply.clone(),
                    queued: now,
                    attempts: 0,
                    leases: Vec::new(),
                    faults: Vec::new(),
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
    }

    /// Drops every task of `run` and tells the workers holding some to skip them.
    pub fn cancel(&self, run: &str) {
        let mut state = self.lock();
        state.queues.remove(run);
        state.turns.retain(|r| r != run);
        let ids: Vec<u64> = state
            .tasks
            .iter()
            .filter(|(_, t)| t.task.run_id == run)
            .map(|(id, _)| *id)
            .collect();
        let mut by_worker: BTreeMap<u64, Vec<u64>> = BTreeMap::new();
        for id in ids {
            let task = state.tasks.remove(&id).expect("task");
            for lease in task.leases {
                by_worker.entry(lease.worker).or_default().push(id);
            }
        }
        for (worker, task_ids) in by_worker {
            if let Some(session) = state.workers.get(&worker) {
                let cancel = coordinator_message::Kind::Cancel(proto::Cancel { task_ids });
                session
                    .outbox
                    .send(Ok(proto::CoordinatorMessage { kind: Some(cancel) }))
                    .ok();
            }
        }
    }

    /// Registers a worker's session, of the build whose fingerprint is `fingerprint`; returns
    /// its key and id.
    pub fn join(
        &self,
        name: &str,
        version: &str,
        fingerprint: &str,
        slots: u32,
        outbox: Outbox,
    ) -> (u64, String) {
        let mut state = self.lock();
        state.next_worker += 1;
        let key = state.next_worker;
        let id = format!("w{key}-{name}");
        state.workers.insert(
            key,
            Session {
                id: id.clone(),
                name: name.to_string(),
                version: version.to_string(),
                fingerprint: fingerprint.to_string(),
                slots,
                free: 0,
                evaluations: 0,
                last_seen: Instant::now(),
                silent: false,
                outbox,
            },
        );
        (key, id)
    }

    /// The worker said something (any message counts as a heartbeat).
    pub fn touch(&self, worker: u64) {
        let mut state = self.lock();
        if let Some(session) = state.workers.get_mut(&worker) {
            session.last_seen = Instant::now();
            if session.silent {
                tracing::info!(worker = %session.id, "silent worker speaks again");
                session.silent = false;
            }
        }
        state.dispatch();
    }

    /// The worker has `slots` more free slots.
    pub fn grant(&self, worker: u64, slots: u32) {
        let mut state = self.lock();
        if let Some(session) = state.workers.get_mut(&worker) {
            session.free = (session.free + slots).min(session.slots);
        }
        state.dispatch();
    }

    /// A result from `worker`: delivered to its run if it is the task's first, else ignored.
    pub fn complete(&self, worker: u64, result: proto::TaskResult) {
        let mut state = self.lock();
        let held = state
            .tasks
            .get(&result.task_id)
            .filter(|t| t.leases.iter().any(|l| l.worker == worker));
        let Some(held) = held else {
            tracing::warn!(
                worker,
                task = result.task_id,
                "ignored a result for a task this worker does not hold (or already done)"
            );
            return;
        };
        let result = outcome_check::vetted(result, &held.task);
        let name = state
            .workers
            .get(&worker)
            .map(|s| s.name.clone())
            .unwrap_or_default();
        if result.worker_fault {
            let State { tasks, workers, .. } = &mut *state;
            let task = tasks.get_mut(&result.task_id).expect("held task");
            let error = match &result.result {
                Some(task_result::Result::Error(error)) => error.clone(),
                _ => "unknown worker failure".into(),
            };
            tracing::warn!(worker = %name, task = result.task_id, "worker failed a task: {error}");
            task.faults.push(Fault {
                worker,
                message: format!("{name}: {error}"),
            });
            task.leases.retain(|l| l.worker != worker);
            if task.faults.len() < MAX_WORKER_FAULTS && task.has_untried_worker(workers) {
                if task.leases.is_empty() {
                    state.requeue(result.task_id);
                }
                state.dispatch();
                return;
            }
        }
        let task = state.tasks.remove(&result.task_id).expect("held task");
        let dispatched = task
            .leases
            .iter()
            .find(|l| l.worker == worker)
            .map_or_else(Instant::now, |l| l.dispatched);
        let name = match state.workers.get_mut(&worker) {
            Some(session) => {
                session.evaluations += 1;
                session.name.clone()
            }
            None => String::new(),
        };
        let given_up = result.worker_fault;
        let outcome = match result.result {
            _ if given_up => Err(given_up_message(&task.faults)),
            Some(task_result::Result::Outcome(outcome)) => Ok(outcome),
            Some(task_result::Result::Error(error)) => Err(error),
            None => Err("the worker sent an empty result".into()),
        };
        let evaluated = Evaluated {
            candidate: task.task.candidate,
            result: outcome,
            worker: name,
            attempts: task.attempts,
            given_up,
            waited: dispatched.saturating_duration_since(task.queued),
            dispatched,
            finished: Instant::now(),
        };
        // A cancelled run has dropped its receiver: the result goes nowhere, harmlessly.
        task.reply.send(evaluated).ok();
    }

    /// The worker will not finish `task_ids` (it is stopping): those it holds are queued again,
    /// first in line, with neither a fault nor an attempt counted. Its slots are not freed.
    pub fn hand_back(&self, worker: u64, task_ids: &[u64]) {
        let mut state = self.lock();
        for id in task_ids {
            let Some(task) = state.tasks.get_mut(id) else {
                continue;
            };
            let before = task.leases.len();
            task.leases.retain(|l| l.worker != worker);
            if task.leases.len() == before {
                continue;
            }
            task.attempts = task.attempts.saturating_sub(1);
            if task.leases.is_empty() {
                state.requeue(*id);
            }
        }
        tracing::info!(worker, tasks = task_ids.len(), "worker handed tasks back");
        state.dispatch();
    }

    /// The coordinator is stopping: nothing more is issued, every worker is told Goodbye and
    /// its stream closed (its session ends here, its tasks are queued again, unissued).
    pub fn stop(&self) {
        let mut state = self.lock();
        state.stopping = true;
        let workers = std::mem::take(&mut state.workers);
        for (key, session) in workers {
            let goodbye = coordinator_message::Kind::Goodbye(proto::Goodbye {});
            session
                .outbox
                .send(Ok(proto::CoordinatorMessage {
                    kind: Some(goodbye),
                }))
                .ok();
            // Dropping the session's outbox ends the stream once Goodbye has gone out.
            state.release_leases_of(key);
        }
    }

    pub fn is_stopping(&self) -> bool {
        self.lock().stopping
    }

    /// The worker's stream is gone: its leases end, and tasks left without one are queued again.
    pub fn leave(&self, worker: u64) {
        let mut state = self.lock();
        state.workers.remove(&worker);
        state.release_leases_of(worker);
        state.dispatch();
    }

    /// Ends, for workers silent past the lease timeout, the only leases of their tasks; the
    /// workers get no more work until they speak. Call it periodically.
    pub fn expire_silent(&self) {
        let mut state = self.lock();
        let now = Instant::now();
        let silent: Vec<u64> = state
            .workers
            .iter_mut()
            .filter(|(_, s)| !s.silent && now.duration_since(s.last_seen) > self.lease_timeout)
            .map(|(key, s)| {
                tracing::warn!(worker = %s.id, "no heartbeat for {:?}: its tasks are issued again", self.lease_timeout);
                s.silent = true;
                *key
            })
            .collect();
        for worker in silent {
            state.requeue_tasks_of(worker);
        }
        state.dispatch();
    }

    /// Why no connected worker may evaluate the tasks of a run whose fingerprint is
    /// `fingerprint`, or None if some speaking worker may.
    pub fn unserved(&self, fingerprint: &str) -> Option<Unserved> {
        let state = self.lock();
        let mut speaking = state.workers.values().filter(|s| !s.silent).peekable();
        if speaking.peek().is_none() {
            return Some(Unserved::NoWorker);
        }
        let others = speaking.clone().filter(|s| !s.serves(fingerprint)).count();
        (others == speaking.count()).then(|| Unserved::NoMatch {
            fingerprint: fingerprint.to_string(),
            others,
        })
    }

    /// The connected workers, each marked if its fingerprint is not `own` (the coordinator's).
    pub fn workers(&self, own: &str) -> Vec<proto::WorkerInfo> {
        self.lock()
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
                fingerprint: s.fingerprint.clone(),
                fingerprint_mismatch: !s.serves(own),
            })
            .collect()
    }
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
    /// Drops `worker`'s leases; tasks left with no lease are queued again.
    fn release_leases_of(&mut self, worker: u64) {
        let mut orphans = Vec::new();
        for (id, task) in &mut self.tasks {
            let before = task.leases.len();
            task.leases.retain(|l| l.worker != worker);
            if task.leases.len() < before && task.leases.is_empty() {
                orphans.push(*id);
            }
        }
        for id in orphans {
            self.requeue(id);
        }
    }

    /// Queues again the tasks whose every lease is held by `worker` (or by silent workers),
    /// keeping the leases so that a late result can still count.
    fn requeue_tasks_of(&mut self, worker: u64) {
        let workers = &self.workers;
        let stranded: Vec<u64> = self
            .tasks
            .iter()
            .filter(|(_, t)| {
                t.leases.iter().any(|l| l.worker == worker)
                    && t.leases
                        .iter()
                        .all(|l| workers.get(&l.worker).is_none_or(|s| s.silent))
            })
            .map(|(id, _)| *id)
            .collect();
        for id in stranded {
            self.requeue(id);
        }
    }

    fn requeue(&mut self, id: u64) {
        let Some(task) = self.tasks.get(&id) else {
            return;
        };
        if task.reply.is_closed() {
            self.tasks.remove(&id);
            return;
        }
        let run = task.task.run_id.clone();
        let queue = self.queues.entry(run.clone()).or_default();
        if !queue.contains(&id) {
            queue.push_front(id);
        }
        if !self.turns.contains(&run) {
            self.turns.push_front(run);
        }
    }

    /// Hands queued tasks to free slots of speaking workers, lowest-numbered first, until
    /// every free slot is used or no queued task may go to a worker with one.
    fn dispatch(&mut self) {
        if self.stopping {
            return;
        }
        let ready: Vec<u64> = self
            .workers
            .iter()
            .filter(|(_, s)| s.free > 0 && !s.silent)
            .map(|(key, _)| *key)
            .collect();
        for key in ready {
            while self.workers.get(&key).is_some_and(|s| s.free > 0) {
                let Some(id) = self.next_task_for(key) else {
                    break;
                };
                let (Some(task), Some(session)) =
                    (self.tasks.get_mut(&id), self.workers.get_mut(&key))
                else {
                    continue;
                };
                let message = proto::CoordinatorMessage {
                    kind: Some(coordinator_message::Kind::Task(task.task.clone())),
                };
                if session.outbox.send(Ok(message)).is_err() {
                    // The stream is closing; `leave` will follow. Put the task back.
                    session.free = 0;
                    self.requeue(id);
                    break;
                }
                session.free -= 1;
                task.attempts += 1;
                task.leases.push(Lease {
                    worker: key,
                    dispatched: Instant::now(),
                });
            }
        }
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
            return Some(id);
        }
        None
    }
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

    type Inbox = mpsc::UnboundedReceiver<Result<proto::CoordinatorMessage, Status>>;

    fn dispatched(rx: &mut Inbox) -> Vec<proto::Task> {
        let mut tasks = Vec::new();
        while let Ok(Ok(message)) = rx.try_recv() {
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
        let (outbox, inbox) = mpsc::unbounded_channel();
        let (key, _) = scheduler.join(name, "test", fingerprint, slots, outbox);
        scheduler.grant(key, slots);
        (key, inbox)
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
        let scheduler = Scheduler::new(Duration::from_secs(10));
        let (reply, mut results) = mpsc::unbounded_channel();
        let mut workers: Vec<(u64, Inbox)> = (0..3)
            .map(|i| worker(&scheduler, &format!("w{i}"), 1))
            .collect();
        scheduler.submit("run", OWN, vec![task("run", 0)], &reply);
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
        let scheduler = Scheduler::new(Duration::from_secs(10));
        let (reply, mut results) = mpsc::unbounded_channel();
        let (broken, mut broken_inbox) = worker(&scheduler, "broken", 1);
        let (healthy, mut healthy_inbox) = worker(&scheduler, "healthy", 1);
        scheduler.submit("run", OWN, vec![task("run", 0), task("run", 1)], &reply);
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
        let scheduler = Scheduler::new(Duration::from_secs(10));
        let (reply, mut results) = mpsc::unbounded_channel();
        let (_idle, _idle_inbox) = worker(&scheduler, "never-free", 0);
        scheduler.submit("run", OWN, vec![task("run", 0)], &reply);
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
        let scheduler = Scheduler::new(Duration::from_secs(10));
        let (reply, mut results) = mpsc::unbounded_channel();
        let (liar, mut liar_inbox) = worker(&scheduler, "liar", 1);
        let (honest, mut honest_inbox) = worker(&scheduler, "honest", 1);
        scheduler.submit("run", OWN, vec![task("run", 0)], &reply);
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
        let scheduler = Scheduler::new(Duration::from_secs(10));
        let (reply, _results) = mpsc::unbounded_channel();
        scheduler.submit("big", OWN, (0..8).map(|k| task("big", k)).collect(), &reply);
        scheduler.submit("small", OWN, vec![task("small", 0)], &reply);
        let (_, mut inbox) = worker(&scheduler, "w", 4);
        let runs: Vec<String> = dispatched(&mut inbox)
            .into_iter()
            .map(|t| t.run_id)
            .collect();
        assert_eq!(runs, ["big", "small", "big", "big"]);
    }

    #[test]
    fn a_lost_worker_s_tasks_are_issued_again_and_stray_results_ignored() {
        let scheduler = Scheduler::new(Duration::from_secs(10));
        let (reply, mut results) = mpsc::unbounded_channel();
        scheduler.submit("run", OWN, vec![task("run", 0)], &reply);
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
    fn a_silent_worker_s_late_result_counts_once_if_first() {
        let scheduler = Scheduler::new(Duration::from_millis(10));
        let (reply, mut results) = mpsc::unbounded_channel();
        scheduler.submit("run", OWN, vec![task("run", 0)], &reply);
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
    fn a_handed_back_task_is_issued_again_without_counting_an_attempt() {
        let scheduler = Scheduler::new(Duration::from_secs(10));
        let (reply, mut results) = mpsc::unbounded_channel();
        scheduler.submit("run", OWN, vec![task("run", 0)], &reply);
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
        scheduler.submit("run", OWN, vec![task("run", 1)], &reply);
        assert!(dispatched(&mut leaving_inbox).is_empty());
    }

    #[test]
    fn a_stopping_scheduler_says_goodbye_closes_streams_and_issues_nothing_more() {
        let scheduler = Scheduler::new(Duration::from_secs(10));
        let (reply, mut results) = mpsc::unbounded_channel();
        scheduler.submit("run", OWN, vec![task("run", 0)], &reply);
        let (_, mut inbox) = worker(&scheduler, "w", 1);
        assert_eq!(dispatched(&mut inbox).len(), 1);
        scheduler.stop();
        let goodbye = inbox.try_recv().unwrap().unwrap();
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
        scheduler.submit("run", OWN, vec![task("run", 1)], &reply);
        assert!(dispatched(&mut late_inbox).is_empty());
        assert!(results.try_recv().is_err());
    }

    #[test]
    fn a_worker_of_another_fingerprint_takes_no_task_and_the_run_says_why() {
        let scheduler = Scheduler::new(Duration::from_secs(10));
        let (reply, mut results) = mpsc::unbounded_channel();
        assert_eq!(scheduler.unserved(OWN), Some(Unserved::NoWorker));
        let (_, mut foreign_inbox) = worker_of(&scheduler, "foreign", "other-build", 2);
        scheduler.submit("run", OWN, vec![task("run", 0)], &reply);
        assert!(dispatched(&mut foreign_inbox).is_empty());
        let unserved = scheduler.unserved(OWN).unwrap();
        assert_eq!(
            unserved.to_string(),
            "no connected worker has the run's fingerprint own-build: 1 of other builds are \
             connected (`trot workers` shows their fingerprints)"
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
        assert_eq!(scheduler.unserved(OWN), None);
        let issued = dispatched(&mut own_inbox);
        scheduler.complete(own, result(issued[0].task_id));
        assert_eq!(results.try_recv().unwrap().worker, "own");
        assert!(dispatched(&mut foreign_inbox).is_empty());
        assert!(!scheduler.workers(OWN)[1].fingerprint_mismatch);
    }

    #[test]
    fn a_pinned_run_goes_only_to_workers_of_its_fingerprint() {
        let scheduler = Scheduler::new(Duration::from_secs(10));
        let (reply, _results) = mpsc::unbounded_channel();
        let (_, mut own_inbox) = worker(&scheduler, "own", 4);
        let (_, mut foreign_inbox) = worker_of(&scheduler, "foreign", "other-build", 4);
        scheduler.submit(
            "pinned",
            "other-build",
            (0..2).map(|k| task("pinned", k)).collect(),
            &reply,
        );
        scheduler.submit(
            "plain",
            OWN,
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
        let scheduler = Scheduler::new(Duration::from_secs(10));
        let (reply, mut results) = mpsc::unbounded_channel();
        let (_, _foreign_inbox) = worker_of(&scheduler, "foreign", "other-build", 1);
        let (own, mut own_inbox) = worker(&scheduler, "own", 1);
        scheduler.submit("run", OWN, vec![task("run", 0)], &reply);
        let issued = dispatched(&mut own_inbox);
        scheduler.complete(own, fault(issued[0].task_id));
        let evaluated = results.try_recv().unwrap();
        assert!(
            evaluated.given_up,
            "waiting for a worker that may never take it"
        );
    }
}
