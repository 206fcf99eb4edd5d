//! The one queue all runs share, and the workers that drain it.
//!
//! Each run queues its round's candidates as tasks; whenever a worker has a free slot, the
//! scheduler hands it the next task of the next run in turn (round-robin over runs with work
//! waiting), so a run of single candidates is never starved by one of eight. A task handed
//! out is leased to its worker until the result comes back; if the worker's stream is lost,
//! its leased tasks go back to the front of their runs' queues and are issued again (the
//! evaluation is deterministic, so a re-issued task yields the same fitness). A result for a
//! task the worker does not hold is ignored and logged. Slots are granted by the worker's own
//! work requests.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;
use tonic::Status;
use trot_proto::{self as proto, coordinator_message, task_result};

/// What the scheduler sends down a worker's stream.
pub type Outbox = mpsc::UnboundedSender<Result<proto::CoordinatorMessage, Status>>;

/// One evaluated candidate, as its run receives it.
#[derive(Debug, Clone)]
pub struct Evaluated {
    pub candidate: u32,
    pub result: Result<proto::Outcome, String>,
    pub worker: String,
    /// Time from queueing to dispatch.
    pub waited: Duration,
    pub dispatched: Instant,
    pub finished: Instant,
}

struct Queued {
    task: proto::Task,
    reply: mpsc::UnboundedSender<Evaluated>,
    queued: Instant,
}

struct Lease {
    worker: u64,
    queued: Queued,
    dispatched: Instant,
}

struct Session {
    id: String,
    name: String,
    version: String,
    slots: u32,
    free: u32,
    evaluations: u64,
    outbox: Outbox,
}

#[derive(Default)]
struct State {
    next_task: u64,
    next_worker: u64,
    queues: HashMap<String, VecDeque<Queued>>,
    /// Runs with queued tasks, in serving order.
    turns: VecDeque<String>,
    workers: BTreeMap<u64, Session>,
    leases: HashMap<u64, Lease>,
}

#[derive(Default)]
pub struct Scheduler {
    state: Mutex<State>,
}

impl Scheduler {
    pub fn new() -> Scheduler {
        Scheduler::default()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().expect("scheduler state")
    }

    /// Queues `tasks` (their ids are assigned here) for `run`; results arrive on `reply`.
    pub fn submit(
        &self,
        run: &str,
        tasks: Vec<proto::Task>,
        reply: &mpsc::UnboundedSender<Evaluated>,
    ) {
        let mut state = self.lock();
        let now = Instant::now();
        for mut task in tasks {
            state.next_task += 1;
            task.task_id = state.next_task;
            let queued = Queued {
                task,
                reply: reply.clone(),
                queued: now,
            };
            state
                .queues
                .entry(run.to_string())
                .or_default()
                .push_back(queued);
        }
        if !state.turns.iter().any(|r| r == run) {
            state.turns.push_back(run.to_string());
        }
        state.dispatch();
    }

    /// Drops the queued tasks of `run` and tells the workers holding its leased tasks to skip
    /// them; their results, if any still come, will be discarded.
    pub fn cancel(&self, run: &str) {
        let mut state = self.lock();
        state.queues.remove(run);
        state.turns.retain(|r| r != run);
        let mut by_worker: BTreeMap<u64, Vec<u64>> = BTreeMap::new();
        for (task, lease) in &state.leases {
            if lease.queued.task.run_id == run {
                by_worker.entry(lease.worker).or_default().push(*task);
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

    /// Registers a worker's session; returns its key and id.
    pub fn join(&self, name: &str, version: &str, slots: u32, outbox: Outbox) -> (u64, String) {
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
                slots,
                free: 0,
                evaluations: 0,
                outbox,
            },
        );
        (key, id)
    }

    /// The worker has `slots` more free slots.
    pub fn grant(&self, worker: u64, slots: u32) {
        let mut state = self.lock();
        if let Some(session) = state.workers.get_mut(&worker) {
            session.free = (session.free + slots).min(session.slots);
        }
        state.dispatch();
    }

    /// A result from `worker`; delivered once to its run, or ignored if not held.
    pub fn complete(&self, worker: u64, result: proto::TaskResult) {
        let mut state = self.lock();
        let held = state
            .leases
            .get(&result.task_id)
            .is_some_and(|lease| lease.worker == worker);
        if !held {
            tracing::warn!(
                worker,
                task = result.task_id,
                "ignored a result for a task this worker does not hold"
            );
            return;
        }
        let lease = state.leases.remove(&result.task_id).expect("held lease");
        let name = match state.workers.get_mut(&worker) {
            Some(session) => {
                session.evaluations += 1;
                session.name.clone()
            }
            None => String::new(),
        };
        let outcome = match result.result {
            Some(task_result::Result::Outcome(outcome)) => Ok(outcome),
            Some(task_result::Result::Error(error)) => Err(error),
            None => Err("the worker sent an empty result".into()),
        };
        let evaluated = Evaluated {
            candidate: lease.queued.task.candidate,
            result: outcome,
            worker: name,
            waited: lease.dispatched - lease.queued.queued,
            dispatched: lease.dispatched,
            finished: Instant::now(),
        };
        // A cancelled run has dropped its receiver: the result goes nowhere, harmlessly.
        lease.queued.reply.send(evaluated).ok();
    }

    /// The worker's stream is gone: its leased tasks are queued again, first in line.
    pub fn leave(&self, worker: u64) {
        let mut state = self.lock();
        state.workers.remove(&worker);
        let lost: Vec<u64> = state
            .leases
            .iter()
            .filter(|(_, lease)| lease.worker == worker)
            .map(|(task, _)| *task)
            .collect();
        for task in lost {
            let lease = state.leases.remove(&task).expect("lease");
            if lease.queued.reply.is_closed() {
                continue;
            }
            let run = lease.queued.task.run_id.clone();
            state
                .queues
                .entry(run.clone())
                .or_default()
                .push_front(lease.queued);
            if !state.turns.contains(&run) {
                state.turns.push_front(run);
            }
        }
        state.dispatch();
    }

    pub fn has_workers(&self) -> bool {
        !self.lock().workers.is_empty()
    }

    pub fn workers(&self) -> Vec<proto::WorkerInfo> {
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
            })
            .collect()
    }
}

impl State {
    /// Hands queued tasks to free slots until one or the other runs out.
    fn dispatch(&mut self) {
        loop {
            let Some((&key, _)) = self.workers.iter().find(|(_, s)| s.free > 0) else {
                return;
            };
            let Some(queued) = self.next_task() else {
                return;
            };
            let session = self.workers.get_mut(&key).expect("worker");
            let message = proto::CoordinatorMessage {
                kind: Some(coordinator_message::Kind::Task(queued.task.clone())),
            };
            if session.outbox.send(Ok(message)).is_err() {
                // The stream is closing; `leave` will follow. Put the task back.
                session.free = 0;
                let run = queued.task.run_id.clone();
                self.queues
                    .entry(run.clone())
                    .or_default()
                    .push_front(queued);
                if !self.turns.contains(&run) {
                    self.turns.push_front(run);
                }
                continue;
            }
            session.free -= 1;
            self.leases.insert(
                queued.task.task_id,
                Lease {
                    worker: key,
                    queued,
                    dispatched: Instant::now(),
                },
            );
        }
    }

    /// The next task in round-robin order over runs.
    fn next_task(&mut self) -> Option<Queued> {
        while let Some(run) = self.turns.pop_front() {
            let Some(queue) = self.queues.get_mut(&run) else {
                continue;
            };
            let Some(task) = queue.pop_front() else {
                continue;
            };
            if queue.is_empty() {
                self.queues.remove(&run);
            } else {
                self.turns.push_back(run);
            }
            return Some(task);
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

    fn dispatched(
        rx: &mut mpsc::UnboundedReceiver<Result<proto::CoordinatorMessage, Status>>,
    ) -> Vec<proto::Task> {
        let mut tasks = Vec::new();
        while let Ok(Ok(message)) = rx.try_recv() {
            if let Some(coordinator_message::Kind::Task(task)) = message.kind {
                tasks.push(task);
            }
        }
        tasks
    }

    #[test]
    fn runs_take_turns_for_free_slots() {
        let scheduler = Scheduler::new();
        let (reply, _results) = mpsc::unbounded_channel();
        scheduler.submit("big", (0..8).map(|k| task("big", k)).collect(), &reply);
        scheduler.submit("small", vec![task("small", 0)], &reply);
        let (outbox, mut inbox) = mpsc::unbounded_channel();
        let (worker, _) = scheduler.join("w", "test", 4, outbox);
        scheduler.grant(worker, 4);
        let runs: Vec<String> = dispatched(&mut inbox)
            .into_iter()
            .map(|t| t.run_id)
            .collect();
        assert_eq!(runs, ["big", "small", "big", "big"]);
    }

    #[test]
    fn a_lost_worker_s_tasks_are_issued_again_and_stray_results_ignored() {
        let scheduler = Scheduler::new();
        let (reply, mut results) = mpsc::unbounded_channel();
        scheduler.submit("run", vec![task("run", 0)], &reply);
        let (outbox, mut first_inbox) = mpsc::unbounded_channel();
        let (first, _) = scheduler.join("first", "test", 1, outbox);
        scheduler.grant(first, 1);
        let issued = dispatched(&mut first_inbox);
        assert_eq!(issued.len(), 1);
        scheduler.leave(first);

        let (outbox, mut second_inbox) = mpsc::unbounded_channel();
        let (second, _) = scheduler.join("second", "test", 1, outbox);
        scheduler.grant(second, 1);
        let again = dispatched(&mut second_inbox);
        assert_eq!(again[0].task_id, issued[0].task_id);

        let result = |id| proto::TaskResult {
            task_id: id,
            result: Some(task_result::Result::Outcome(proto::Outcome::default())),
        };
        scheduler.complete(first, result(again[0].task_id)); // not held: ignored
        assert!(results.try_recv().is_err());
        scheduler.complete(second, result(again[0].task_id));
        assert_eq!(results.try_recv().unwrap().worker, "second");
        scheduler.complete(second, result(again[0].task_id)); // duplicate: ignored
        assert!(results.try_recv().is_err());
    }
}
