//! The scheduler's state behind its one lock: tasks, per-run queues and turns, sessions, kinds
//! and fences, and the moves between them (grant, complete, fault, requeue, dispatch).

use super::session::Session;
use super::task::{Fault, Lease, Outstanding, Settled, deliver};
use super::unserved::given_up_message;
use crate::dispatch::fences::{FenceKey, Fences};
use crate::dispatch::outcome_check;
use crate::dispatch::verification::{self, Answer, Tally, Vote};
use crate::dispatch::worker_kinds::{Kinds, Needs};
use crate::metrics::Metrics;
use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet, VecDeque};
use std::sync::Arc;
use std::time::{Duration, Instant};
use trot_proto::{self as proto, coordinator_message, task_result};

#[derive(Default)]
pub(super) struct State {
    /// The last task id handed out. It starts at a random point drawn for each coordinator
    /// process, so that the ids of one lifetime do not meet those of an earlier one on a
    /// worker that outlived it (its session's cancellations, its late results).
    pub(super) next_task: u64,
    pub(super) next_worker: u64,
    pub(super) tasks: HashMap<u64, Outstanding>,
    /// Per run, the ids of its tasks waiting for a slot.
    pub(super) queues: HashMap<String, VecDeque<u64>>,
    /// Runs with queued tasks, in serving order.
    pub(super) turns: VecDeque<String>,
    pub(super) workers: BTreeMap<u64, Session>,
    /// The connected workers' kinds, each with its workers that may be given a task now
    /// ([`Session::ready`]) longest waiting first: dispatch visits the kinds that serve the
    /// queued runs and their ready workers, never every worker, and spreads tasks over the
    /// fleet.
    pub(super) kinds: Kinds,
    /// The next place in a ready queue.
    pub(super) next_ready: u64,
    /// The speaking workers by when they were last heard, longest silent first: lease expiry
    /// looks at the front only.
    pub(super) heard: BTreeSet<(Instant, u64)>,
    /// Per run, the ids of its outstanding tasks (queued or leased), for its cancellation.
    pub(super) run_tasks: HashMap<String, HashSet<u64>>,
    pub(super) fences: Fences,
    /// The coordinator is stopping: nothing more is issued.
    pub(super) stopping: bool,
    /// How long a task every connected worker has failed waits for another worker.
    pub(super) fault_wait: Duration,
    /// Counts faults, re-issues, expired leases and refused results as they happen.
    pub(super) metrics: Arc<Metrics>,
}

impl State {
    /// See [`Scheduler::grant`].
    pub(super) fn grant(&mut self, worker: u64, slots: u32) {
        if let Some(session) = self.workers.get_mut(&worker) {
            session.free = (session.free + slots).min(session.slots);
        }
        self.reindex(worker);
        self.dispatch_to(worker);
    }

    /// See [`Scheduler::complete`].
    pub(super) fn complete(&mut self, worker: u64, result: proto::TaskResult) {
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

    pub(super) fn name_of(&self, worker: u64) -> String {
        self.workers
            .get(&worker)
            .map(|s| s.name.clone())
            .unwrap_or_default()
    }

    /// `worker` failed task `id` (its own fault, saying `error`): the task goes to another
    /// worker, or is given up once none is left to try or it has failed too often.
    pub(super) fn fault(&mut self, worker: u64, id: u64, error: String) {
        let name = self.name_of(worker);
        tracing::warn!(worker = %name, task = id, "worker failed a task: {error}");
        self.metrics.worker_faults.inc();
        let dispatched = self.end_lease(id, worker).unwrap_or_else(Instant::now);
        let who = self.workers.get(&worker).map(|s| s.fence.clone());
        let task = self.tasks.get_mut(&id).expect("held task");
        task.faults.push(Fault {
            worker,
            who: who.unwrap_or_else(|| FenceKey::of(&name, "")),
            message: format!("{name}: {error}"),
            at: Instant::now(),
        });
        if task.past_its_faults(&self.workers, self.fault_wait, Instant::now()) {
            self.give_up(id, name, dispatched);
            return;
        }
        self.requeue_if_short(id);
        self.dispatch();
    }

    /// Ends task `id` for its run as failed, with every worker's message.
    fn give_up(&mut self, id: u64, worker: String, dispatched: Instant) {
        let task = self.remove_task(id).expect("held task");
        let settled = Settled {
            result: Err(given_up_message(&task.faults)),
            worker,
            confirmed_by: Vec::new(),
            given_up: true,
            dispatched,
        };
        deliver(task, settled);
    }

    /// Gives up the tasks that have waited [`State::fault_wait`] for a worker that has not
    /// failed them.
    pub(super) fn give_up_stranded(&mut self, now: Instant) {
        let stranded: Vec<u64> = self
            .tasks
            .iter()
            .filter(|(_, t)| t.past_its_faults(&self.workers, self.fault_wait, now))
            .map(|(id, _)| *id)
            .collect();
        for id in stranded {
            let last = self.tasks[&id].faults.last();
            let (worker, at) = last.map(|f| (f.who.name.clone(), f.at)).expect("a fault");
            self.give_up(id, worker, at);
        }
    }

    /// `worker`'s answer to task `id`: counted on the task's ballot; once enough agree, the
    /// task's result goes to its run and the workers that answered otherwise are fenced off.
    pub(super) fn answer(&mut self, worker: u64, id: u64, answer: Answer) {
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
    pub(super) fn fence(&mut self, who: &FenceKey, reason: String) {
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
    pub(super) fn tell_to_skip(&self, key: u64, task_ids: Vec<u64>) {
        if let Some(session) = self.workers.get(&key) {
            session.send(coordinator_message::Kind::Cancel(proto::Cancel {
                task_ids,
            }));
        }
    }

    /// Drops the leases of `worker` (whose session is gone) on tasks `held`; tasks left short
    /// are queued again.
    pub(super) fn release_leases(&mut self, worker: u64, held: &HashSet<u64>) {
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
    pub(super) fn requeue_tasks_of(&mut self, worker: u64) -> u64 {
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
    pub(super) fn end_lease(&mut self, id: u64, worker: u64) -> Option<Instant> {
        let dispatched = self.tasks.get_mut(&id)?.end_lease(worker)?;
        if let Some(session) = self.workers.get_mut(&worker) {
            session.leases.remove(&id);
        }
        Some(dispatched)
    }

    /// Forgets task `id` (settled, given up or cancelled): its run's set and its workers'
    /// leases no longer hold it.
    pub(super) fn remove_task(&mut self, id: u64) -> Option<Outstanding> {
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
    pub(super) fn reindex(&mut self, key: u64) {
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
    pub(super) fn requeue_if_short(&mut self, id: u64) {
        if self
            .tasks
            .get(&id)
            .is_some_and(|t| t.is_short(&self.workers))
        {
            self.requeue(id);
        }
    }

    pub(super) fn requeue(&mut self, id: u64) {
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
    pub(super) fn dispatch(&mut self) {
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
    pub(super) fn queued_needs(&self, run: &str) -> Option<&Arc<Needs>> {
        let id = self.queues.get(run)?.front()?;
        self.tasks.get(id).map(|t| &t.needs)
    }

    /// Hands queued tasks to worker `key` while it is ready and a queued task may go to it. A
    /// task that still wants more answers after a lease (a verified one) stays first in line.
    pub(super) fn dispatch_to(&mut self, key: u64) {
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
    pub(super) fn next_task_for(&mut self, worker: u64) -> Option<u64> {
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
