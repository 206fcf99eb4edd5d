//! A physical run's trials: the gate between its runner and the scheduler, where each of its
//! candidates becomes one or more trials on the robot, waiting on the operator as the run's
//! [`Policy`] says (docs/physical.md).
//!
//! A physical run (`requires` holds `robot=physical:NAME`, [`crate::spec::physical`]) hands
//! each round's candidates to its [`Gate`] instead of the scheduler. For each candidate the
//! gate makes a trial (attempt 1): with `approval` it waits (AWAITING_APPROVAL) until an
//! operator approves it (then it is submitted to the scheduler, QUEUED, and RUNNING while a
//! worker holds it) or rejects it (REJECTED: the candidate fails with the reason); without, it
//! is submitted at once. A performed trial is DONE with the evaluator's fitness, or, with
//! `operator_fitness`, waits (AWAITING_FITNESS) for the operator's. An invalid trial (the
//! evaluator's `Outcome.invalid`, or the operator's verdict) is repeated as the candidate's
//! next attempt, not counted; once `max_attempts` trials of a candidate were invalid, the
//! candidate fails. An evaluator's error fails the candidate (FAILED), as a failed episode
//! does. The runner gets one result per candidate, as from the scheduler, so that it and the
//! scheduler need not know about trials.
//!
//! Every change of a trial is written to the store at once ([`Store::record_trial`]), before
//! it is acted on, so that a restart never performs a trial again: a resumed run issues its
//! round in flight again (the same candidates: they depend only on committed rounds), and the
//! gate takes each candidate's trials from the store: a DONE, REJECTED or FAILED one settles
//! the candidate at once; one AWAITING_APPROVAL or AWAITING_FITNESS waits again as it was; a
//! QUEUED or RUNNING one had no result when the coordinator died, so it is queued again (the
//! robot may be asked to perform it a second time: its first performance was never reported).
//! Trial ids (`RUN-ROUND-CANDIDATE-ATTEMPT`) are made of what is stored, so they too survive
//! restarts.
//!
//! Store writes happen on the async thread that drives the change: a trial changes state a few
//! times per trial on a robot (seconds to minutes each), so they cost nothing worth a thread.

use crate::dispatch::scheduler::{Evaluated, Scheduler};
use crate::dispatch::worker_kinds::Needs;
use crate::runs::handle::RunHandle;
use crate::spec::limits::MAX_REASON_BYTES;
use crate::storage::store::{Store, StoreError, trial_id};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::mpsc;
use trot_proto::states::is_finished;
use trot_proto::{self as proto, TrialState};

/// The run, round, candidate and attempt a trial id names, if it is one.
fn parse_trial_id(id: &str) -> Option<(&str, u32, u32, u32)> {
    let mut parts = id.rsplitn(4, '-');
    let attempt = parts.next()?.parse().ok()?;
    let candidate = parts.next()?.parse().ok()?;
    let round = parts.next()?.parse().ok()?;
    let run = parts.next().filter(|r| !r.is_empty() && !r.contains('-'))?;
    Some((run, round, candidate, attempt))
}

/// How a physical run's trials wait on the operator (RunSpec.trials, resolved).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Policy {
    pub approval: bool,
    pub operator_fitness: bool,
    pub max_attempts: u32,
}

impl Policy {
    /// The policy of a run of `spec` (resolved and checked), if it is physical.
    pub fn of(spec: &proto::RunSpec) -> Option<Policy> {
        crate::spec::physical(spec).then(|| {
            let trials = spec.trials.unwrap_or_default();
            Policy {
                approval: trials.approval,
                operator_fitness: trials.operator_fitness,
                max_attempts: trials.max_attempts.max(1),
            }
        })
    }
}

/// What the operator says of a trial that waits for its fitness.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    Fitness(f64),
    Invalid(String),
}

/// Why an operator's call on a trial was refused.
#[derive(Debug, thiserror::Error)]
pub enum TrialError {
    #[error(
        "no trial with id {0:?} (trial ids are RUN-ROUND-CANDIDATE-ATTEMPT, as ListTrials gives them)"
    )]
    Unknown(String),
    #[error("trial {id} is {state}: {needs}")]
    WrongState {
        id: String,
        state: &'static str,
        needs: String,
    },
    #[error("trial {id} is {state}, and its run has ended: nothing more happens to it")]
    RunEnded { id: String, state: &'static str },
    /// A stored trial of a run the coordinator is resuming, whose round is not issued yet.
    #[error("trial {id} is {state}, but its run is still resuming its round: try again shortly")]
    Resuming { id: String, state: &'static str },
    #[error("fitness = {0}: must be a finite number (m walked forward)")]
    NotFinite(f64),
    #[error("{field}: {why}")]
    Reason {
        field: &'static str,
        why: &'static str,
    },
    #[error("the store could not record trial {id}: {error}")]
    Store { id: String, error: StoreError },
}

/// A run's trials are read from the store; it could not.
#[derive(Debug, thiserror::Error)]
#[error("the store could not read the trials of run {run}: {error}")]
pub struct Unreadable {
    run: String,
    error: StoreError,
}

/// The operator's name for a state, as messages and the command line print it.
pub fn state_name(state: TrialState) -> &'static str {
    match state {
        TrialState::Unspecified => "unspecified",
        TrialState::AwaitingApproval => "awaiting-approval",
        TrialState::Queued => "queued",
        TrialState::Running => "running",
        TrialState::AwaitingFitness => "awaiting-fitness",
        TrialState::Done => "done",
        TrialState::Invalid => "invalid",
        TrialState::Rejected => "rejected",
        TrialState::Failed => "failed",
    }
}

/// The gates of the physical runs being driven, by run id.
#[derive(Default)]
pub struct Gates {
    gates: Mutex<HashMap<String, Arc<Gate>>>,
}

impl Gates {
    pub fn insert(&self, gate: Arc<Gate>) {
        let mut gates = self.gates.lock().expect("trial gates");
        gates.insert(gate.run.id.clone(), gate);
    }

    pub fn remove(&self, run: &str) {
        self.gates.lock().expect("trial gates").remove(run);
    }

    fn get(&self, run: &str) -> Option<Arc<Gate>> {
        self.gates.lock().expect("trial gates").get(run).cloned()
    }

    /// The trials of run `run` as stored, those of the round in flight as they stand now (a
    /// queued one that a worker holds is RUNNING), only those in `state` unless it is
    /// unspecified.
    pub fn list(
        &self,
        store: &Store,
        run: &str,
        state: TrialState,
    ) -> Result<Vec<proto::Trial>, Unreadable> {
        let mut trials = store.load_trials(run, None).map_err(|error| Unreadable {
            run: run.to_string(),
            error,
        })?;
        if let Some(gate) = self.get(run) {
            gate.overlay(&mut trials);
        }
        trials.retain(|t| state == TrialState::Unspecified || t.state() == state);
        Ok(trials)
    }

    /// Approves trial `id`: it goes to the robot.
    pub fn approve(&self, store: &Store, id: &str) -> Result<proto::Trial, TrialError> {
        self.act(store, id, |gate, key| gate.approve(key))
    }

    /// Rejects trial `id` for `reason`: its candidate fails.
    pub fn reject(
        &self,
        store: &Store,
        id: &str,
        reason: &str,
    ) -> Result<proto::Trial, TrialError> {
        check_reason("reason", reason)?;
        self.act(store, id, |gate, key| gate.reject(key, reason))
    }

    /// The operator's verdict on trial `id`, performed and waiting for its fitness.
    pub fn set_fitness(
        &self,
        store: &Store,
        id: &str,
        verdict: Verdict,
    ) -> Result<proto::Trial, TrialError> {
        match &verdict {
            Verdict::Fitness(f) if !f.is_finite() => return Err(TrialError::NotFinite(*f)),
            Verdict::Fitness(_) => {}
            Verdict::Invalid(reason) => check_reason("invalid", reason)?,
        }
        self.act(store, id, |gate, key| gate.set_fitness(key, verdict))
    }

    /// Does `action` on the live trial `id`; a trial that is not live is refused, as unknown
    /// if the store does not hold it either.
    fn act(
        &self,
        store: &Store,
        id: &str,
        action: impl FnOnce(&Arc<Gate>, &Key) -> Option<Result<proto::Trial, TrialError>>,
    ) -> Result<proto::Trial, TrialError> {
        let unknown = || TrialError::Unknown(id.to_string());
        let (run, round, candidate, attempt) = parse_trial_id(id).ok_or_else(unknown)?;
        let key = Key {
            round,
            candidate,
            attempt,
        };
        let gate = self.get(run);
        if let Some(done) = gate.as_ref().and_then(|gate| action(gate, &key)) {
            return done;
        }
        // Not the live trial of its candidate: say what it is, from the store.
        let stored = store
            .load_trials(run, Some(round))
            .map_err(|error| TrialError::Store {
                id: id.to_string(),
                error,
            })?
            .into_iter()
            .find(|t| t.id == id)
            .ok_or_else(unknown)?;
        let state = state_name(stored.state());
        let waiting = matches!(
            stored.state(),
            TrialState::AwaitingApproval | TrialState::AwaitingFitness | TrialState::Queued
        );
        Err(match gate {
            Some(gate) if gate.run.peek(is_finished) => TrialError::RunEnded {
                id: id.to_string(),
                state,
            },
            Some(_) if waiting => TrialError::Resuming {
                id: id.to_string(),
                state,
            },
            Some(_) => TrialError::WrongState {
                id: id.to_string(),
                state,
                needs: "a later trial of its candidate has replaced it, or its round is over"
                    .to_string(),
            },
            _ => TrialError::RunEnded {
                id: id.to_string(),
                state,
            },
        })
    }
}

fn check_reason(field: &'static str, reason: &str) -> Result<(), TrialError> {
    let why = if reason.trim().is_empty() {
        "give a reason (it is the candidate's error, or why the trial is repeated)"
    } else if reason.len() > MAX_REASON_BYTES {
        "at most 1000 bytes"
    } else {
        return Ok(());
    };
    Err(TrialError::Reason { field, why })
}

/// A trial by round, candidate and attempt (its run is its gate's).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Key {
    round: u32,
    candidate: u32,
    attempt: u32,
}

/// A physical run's trials of the round in flight.
pub struct Gate {
    run: Arc<RunHandle>,
    scheduler: Arc<Scheduler>,
    store: Arc<Store>,
    needs: Needs,
    policy: Policy,
    round: Mutex<Option<Round>>,
}

/// The round in flight.
struct Round {
    number: u32,
    /// Where each candidate's result goes, once: the runner's.
    reply: mpsc::UnboundedSender<Evaluated>,
    /// Each candidate's task and its latest trial, by candidate.
    candidates: Vec<Candidate>,
}

struct Candidate {
    task: proto::Task,
    /// Its latest trial.
    trial: proto::Trial,
    /// Its trials that were invalid, the latest's included if it is.
    invalid: u32,
    /// The scheduler's id of the latest trial's task while it is submitted.
    task_id: Option<u64>,
    /// The latest trial's result, while it waits for the operator's fitness.
    performed: Option<Evaluated>,
    /// Its result went to the runner.
    settled: bool,
}

/// What to do once the round's lock is released: submit trials, send results.
#[derive(Default)]
struct Effects {
    submit: Vec<(u32, proto::Task, Key)>,
    send: Vec<Evaluated>,
}

impl Gate {
    pub fn new(
        run: Arc<RunHandle>,
        scheduler: Arc<Scheduler>,
        store: Arc<Store>,
        needs: Needs,
        policy: Policy,
    ) -> Arc<Gate> {
        Arc::new(Gate {
            run,
            scheduler,
            store,
            needs,
            policy,
            round: Mutex::new(None),
        })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Option<Round>> {
        self.round.lock().expect("trial gate")
    }

    /// Takes a round's tasks (one per candidate, in candidate order): each candidate's result
    /// goes to `reply` once its trials settle it, at once for one the store holds settled.
    pub fn issue(
        self: &Arc<Self>,
        round: u32,
        tasks: Vec<proto::Task>,
        reply: &mpsc::UnboundedSender<Evaluated>,
    ) {
        let stored = match self.store.load_trials(&self.run.id, Some(round)) {
            Ok(stored) => stored,
            Err(error) => {
                let error = Unreadable {
                    run: self.run.id.clone(),
                    error,
                }
                .to_string();
                for task in &tasks {
                    let mut lost = settled(task.candidate, Err(error.clone()), "", 0);
                    lost.given_up = true;
                    reply.send(lost).ok();
                }
                return;
            }
        };
        // The round's lock is held while its trials are made and stored, so that no operator's
        // call sees a stored trial that the gate does not hold yet.
        let mut effects = Effects::default();
        let mut guard = self.lock();
        let mut candidates = Vec::with_capacity(tasks.len());
        for task in tasks {
            let mine: Vec<&proto::Trial> = stored
                .iter()
                .filter(|t| t.candidate == task.candidate)
                .collect();
            candidates.push(self.resume_candidate(round, task, &mine, &mut effects));
        }
        *guard = Some(Round {
            number: round,
            reply: reply.clone(),
            candidates,
        });
        drop(guard);
        self.apply(effects);
    }

    /// A candidate of the round being issued, from its stored trials (none for a new round).
    fn resume_candidate(
        &self,
        round: u32,
        task: proto::Task,
        stored: &[&proto::Trial],
        effects: &mut Effects,
    ) -> Candidate {
        let k = task.candidate;
        // Trials of another gait cannot be this candidate's (they never are: a round's
        // candidates follow from committed rounds); they keep their attempt numbers.
        let same_gait: Vec<&proto::Trial> = stored
            .iter()
            .copied()
            .filter(|t| t.gait == task.gait)
            .collect();
        let invalid = same_gait
            .iter()
            .filter(|t| t.state() == TrialState::Invalid)
            .count() as u32;
        let next_attempt = stored.iter().map(|t| t.attempt).max().unwrap_or(0) + 1;
        let mut candidate = Candidate {
            trial: proto::Trial::default(),
            task,
            invalid,
            task_id: None,
            performed: None,
            settled: false,
        };
        match same_gait.last().map(|t| (t.state(), *t)) {
            Some((TrialState::Done | TrialState::Rejected | TrialState::Failed, trial)) => {
                candidate.trial = trial.clone();
                candidate.settled = true;
                effects.send.push(self.result_of(trial));
            }
            Some((TrialState::AwaitingApproval, trial)) => candidate.trial = trial.clone(),
            Some((TrialState::AwaitingFitness, trial)) => {
                candidate.trial = trial.clone();
                let outcome = trial.outcome.clone().unwrap_or_default();
                candidate.performed = Some(settled(k, Ok(outcome), &trial.worker, trial.attempt));
            }
            Some((TrialState::Queued | TrialState::Running, trial)) => {
                // Approved, and perhaps performed, but no result was stored: asked again.
                candidate.trial = trial.clone();
                candidate.trial.set_state(TrialState::Queued);
                candidate.trial.worker.clear();
                if self.record(&mut candidate.trial, effects, k) {
                    effects
                        .submit
                        .push((k, candidate.task.clone(), key_of(&candidate.trial)));
                }
            }
            Some((TrialState::Invalid | TrialState::Unspecified, _)) | None => {
                candidate.trial = proto::Trial {
                    run_id: self.run.id.clone(),
                    round,
                    candidate: k,
                    attempt: next_attempt - 1,
                    gait: candidate.task.gait.clone(),
                    reason: same_gait
                        .last()
                        .map(|t| t.reason.clone())
                        .unwrap_or_default(),
                    ..Default::default()
                };
                self.next_attempt(&mut candidate, effects);
            }
        }
        candidate
    }

    /// The candidate's next trial, or, if its attempts are used up, its failure.
    fn next_attempt(&self, candidate: &mut Candidate, effects: &mut Effects) {
        let k = candidate.task.candidate;
        if candidate.invalid >= self.policy.max_attempts {
            candidate.settled = true;
            let error = format!(
                "was invalid in all of its {} trials (the last: {})",
                candidate.invalid, candidate.trial.reason
            );
            effects.send.push(settled(
                k,
                Err(error),
                &candidate.trial.worker,
                candidate.trial.attempt,
            ));
            return;
        }
        let attempt = candidate.trial.attempt + 1;
        let mut trial = proto::Trial {
            id: trial_id(&self.run.id, candidate.trial.round, k, attempt),
            run_id: self.run.id.clone(),
            round: candidate.trial.round,
            candidate: k,
            attempt,
            gait: candidate.task.gait.clone(),
            ..Default::default()
        };
        let state = if self.policy.approval {
            TrialState::AwaitingApproval
        } else {
            TrialState::Queued
        };
        trial.set_state(state);
        // Sent only once stored: a trial sent but not stored could be performed twice.
        if self.record(&mut trial, effects, k) && state == TrialState::Queued {
            effects
                .submit
                .push((k, candidate.task.clone(), key_of(&trial)));
        }
        candidate.trial = trial;
        candidate.performed = None;
        candidate.task_id = None;
    }

    /// Writes the trial's change to the store; if it cannot, the candidate is given up (its
    /// run fails, saying why), since an unrecorded trial could be performed twice.
    fn record(&self, trial: &mut proto::Trial, effects: &mut Effects, k: u32) -> bool {
        match self.store.record_trial(trial) {
            Ok(()) => true,
            Err(error) => {
                let error = TrialError::Store {
                    id: trial.id.clone(),
                    error,
                }
                .to_string();
                let mut lost = settled(k, Err(error), &trial.worker, trial.attempt);
                lost.given_up = true;
                effects.send.push(lost);
                false
            }
        }
    }

    /// The result a settled trial gives its candidate.
    fn result_of(&self, trial: &proto::Trial) -> Evaluated {
        let result = match (trial.state(), &trial.outcome, trial.fitness) {
            (TrialState::Done, Some(outcome), Some(fitness)) => Ok(proto::Outcome {
                fitness,
                ..outcome.clone()
            }),
            (TrialState::Rejected, _, _) => {
                Err(format!("was rejected by the operator: {}", trial.reason))
            }
            _ => Err(trial.reason.clone()),
        };
        settled(trial.candidate, result, &trial.worker, trial.attempt)
    }

    /// Submits trials and sends results, outside the round's lock; the counts of trials
    /// waiting on the operator are shown in the run's status.
    fn apply(self: &Arc<Self>, effects: Effects) {
        let reply = self.lock().as_ref().map(|r| r.reply.clone());
        for (k, task, key) in effects.submit {
            let (tx, mut rx) = mpsc::unbounded_channel();
            let ids = self
                .scheduler
                .submit(&self.run.id, &self.needs, 1, vec![task], &tx);
            if let Some(round) = self.lock().as_mut().filter(|r| r.number == key.round) {
                round.candidates[k as usize].task_id = ids.first().copied();
            }
            let gate = self.clone();
            tokio::spawn(async move {
                if let Some(evaluated) = rx.recv().await {
                    gate.performed(key, evaluated);
                }
            });
        }
        if let Some(reply) = reply {
            for evaluated in effects.send {
                reply.send(evaluated).ok();
            }
        }
        self.show_waiting();
    }

    /// Shows how many trials wait for the operator in the run's status.
    fn show_waiting(&self) {
        let (approval, fitness) = self.lock().as_ref().map_or((0, 0), |round| {
            let count = |state| {
                round
                    .candidates
                    .iter()
                    .filter(|c| !c.settled && c.trial.state() == state)
                    .count() as u32
            };
            (
                count(TrialState::AwaitingApproval),
                count(TrialState::AwaitingFitness),
            )
        });
        self.run.update(|r| {
            r.trials_awaiting_approval = approval;
            r.trials_awaiting_fitness = fitness;
        });
    }

    /// The run ended: nothing more is issued, and nothing waits on the operator.
    pub fn close(&self) {
        *self.lock() = None;
        self.show_waiting();
    }

    /// Runs `change` on the live trial `key` of the round in flight; None if it is not live.
    fn change(
        self: &Arc<Self>,
        key: &Key,
        change: impl FnOnce(&Gate, &mut Candidate, &mut Effects) -> Result<(), TrialError>,
    ) -> Option<Result<proto::Trial, TrialError>> {
        let mut effects = Effects::default();
        let answer = {
            let mut guard = self.lock();
            let round = guard.as_mut().filter(|r| r.number == key.round)?;
            let candidate = round.candidates.get_mut(key.candidate as usize)?;
            if key_of(&candidate.trial) != *key {
                return None;
            }
            change(self, candidate, &mut effects).map(|()| candidate.trial.clone())
        };
        self.apply(effects);
        Some(answer)
    }

    fn approve(self: &Arc<Self>, key: &Key) -> Option<Result<proto::Trial, TrialError>> {
        self.change(key, |gate, candidate, effects| {
            expect(candidate, TrialState::AwaitingApproval, "approved")?;
            candidate.trial.set_state(TrialState::Queued);
            let k = candidate.task.candidate;
            if gate.record(&mut candidate.trial, effects, k) {
                effects
                    .submit
                    .push((k, candidate.task.clone(), key_of(&candidate.trial)));
            }
            Ok(())
        })
    }

    fn reject(
        self: &Arc<Self>,
        key: &Key,
        reason: &str,
    ) -> Option<Result<proto::Trial, TrialError>> {
        self.change(key, |gate, candidate, effects| {
            expect(candidate, TrialState::AwaitingApproval, "rejected")?;
            candidate.trial.set_state(TrialState::Rejected);
            candidate.trial.reason = reason.to_string();
            gate.settle(candidate, effects);
            Ok(())
        })
    }

    fn set_fitness(
        self: &Arc<Self>,
        key: &Key,
        verdict: Verdict,
    ) -> Option<Result<proto::Trial, TrialError>> {
        self.change(key, |gate, candidate, effects| {
            expect(candidate, TrialState::AwaitingFitness, "given a fitness")?;
            match verdict {
                Verdict::Fitness(fitness) => {
                    candidate.trial.set_state(TrialState::Done);
                    candidate.trial.fitness = Some(fitness);
                    gate.settle(candidate, effects);
                }
                Verdict::Invalid(reason) => gate.invalid(candidate, reason, effects),
            }
            Ok(())
        })
    }

    /// Records the candidate's settled trial and sends its result.
    fn settle(&self, candidate: &mut Candidate, effects: &mut Effects) {
        let k = candidate.task.candidate;
        if self.record(&mut candidate.trial, effects, k) {
            candidate.settled = true;
            let mut evaluated = self.result_of(&candidate.trial);
            if let Some(performed) = candidate.performed.take() {
                evaluated = Evaluated {
                    result: evaluated.result,
                    ..performed
                };
            }
            effects.send.push(evaluated);
        }
    }

    /// Records the candidate's latest trial invalid, and makes its next one.
    fn invalid(&self, candidate: &mut Candidate, reason: String, effects: &mut Effects) {
        candidate.trial.set_state(TrialState::Invalid);
        candidate.trial.reason = reason;
        candidate.invalid += 1;
        let k = candidate.task.candidate;
        if self.record(&mut candidate.trial, effects, k) {
            self.next_attempt(candidate, effects);
        }
    }

    /// A submitted trial's result, from the scheduler.
    fn performed(self: &Arc<Self>, key: Key, evaluated: Evaluated) {
        let mut effects = Effects::default();
        {
            let mut guard = self.lock();
            let Some(round) = guard.as_mut().filter(|r| r.number == key.round) else {
                return;
            };
            let Some(candidate) = round.candidates.get_mut(key.candidate as usize) else {
                return;
            };
            if key_of(&candidate.trial) != key || candidate.trial.state() != TrialState::Queued {
                return;
            }
            candidate.task_id = None;
            candidate.trial.worker = evaluated.worker.clone();
            let k = key.candidate;
            match evaluated.result.clone() {
                Err(error) => {
                    candidate.trial.set_state(TrialState::Failed);
                    candidate.trial.reason = error;
                    if self.record(&mut candidate.trial, &mut effects, k) {
                        candidate.settled = true;
                        effects.send.push(Evaluated {
                            attempts: key.attempt,
                            ..evaluated
                        });
                    }
                }
                Ok(outcome) => {
                    candidate.trial.outcome = Some(outcome.clone());
                    if !outcome.invalid.is_empty() {
                        self.invalid(candidate, outcome.invalid, &mut effects);
                    } else if self.policy.operator_fitness {
                        candidate.trial.set_state(TrialState::AwaitingFitness);
                        candidate.performed = Some(Evaluated {
                            attempts: key.attempt,
                            ..evaluated
                        });
                        self.record(&mut candidate.trial, &mut effects, k);
                    } else {
                        candidate.trial.set_state(TrialState::Done);
                        candidate.trial.fitness = Some(outcome.fitness);
                        candidate.performed = Some(Evaluated {
                            attempts: key.attempt,
                            ..evaluated
                        });
                        self.settle(candidate, &mut effects);
                    }
                }
            }
        }
        self.apply(effects);
    }

    /// The round in flight's trials as they stand now over their stored rows: a queued trial
    /// that a worker holds is RUNNING, with that worker.
    fn overlay(&self, trials: &mut [proto::Trial]) {
        let guard = self.lock();
        let Some(round) = guard.as_ref() else { return };
        for candidate in &round.candidates {
            let Some(task_id) = candidate.task_id else {
                continue;
            };
            let Some(worker) = self.scheduler.holder(task_id) else {
                continue;
            };
            if let Some(trial) = trials.iter_mut().find(|t| t.id == candidate.trial.id) {
                trial.set_state(TrialState::Running);
                trial.worker = worker;
            }
        }
    }
}

/// Refuses a change of a trial that is not in `wanted`.
fn expect(candidate: &Candidate, wanted: TrialState, done: &'static str) -> Result<(), TrialError> {
    let state = candidate.trial.state();
    if state == wanted {
        return Ok(());
    }
    Err(TrialError::WrongState {
        id: candidate.trial.id.clone(),
        state: state_name(state),
        needs: format!("only a trial {} can be {done}", state_name(wanted)),
    })
}

fn key_of(trial: &proto::Trial) -> Key {
    Key {
        round: trial.round,
        candidate: trial.candidate,
        attempt: trial.attempt,
    }
}

/// A candidate's result as the runner takes it, made by the gate rather than the scheduler.
fn settled(
    candidate: u32,
    result: Result<proto::Outcome, String>,
    worker: &str,
    attempts: u32,
) -> Evaluated {
    let now = Instant::now();
    Evaluated {
        candidate,
        result,
        worker: worker.to_string(),
        confirmed_by: Vec::new(),
        attempts,
        given_up: false,
        waited: Duration::ZERO,
        dispatched: now,
        finished: now,
    }
}

/// A result of a run that is not physical, where an invalid trial means nothing: an outcome
/// that says it was invalid is the candidate's error, naming the reason.
pub fn outside_trials(evaluated: Evaluated) -> Evaluated {
    match &evaluated.result {
        Ok(outcome) if !outcome.invalid.is_empty() => Evaluated {
            result: Err(format!(
                "was reported invalid ({}), but its run is not physical: only a physical run \
                 repeats invalid trials",
                outcome.invalid
            )),
            ..evaluated
        },
        _ => evaluated,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_trial_id_reads_back_and_anything_else_is_no_trial() {
        let id = trial_id("3f2a9c1b0d4e", 2, 1, 3);
        assert_eq!(id, "3f2a9c1b0d4e-2-1-3");
        assert_eq!(parse_trial_id(&id), Some(("3f2a9c1b0d4e", 2, 1, 3)));
        for bad in [
            "",
            "3f2a9c1b0d4e",
            "3f2a9c1b0d4e-2-1",
            "-2-1-3",
            "a-b-2-1-3",
            "x-2-1-y",
        ] {
            assert_eq!(parse_trial_id(bad), None, "{bad}");
        }
    }

    #[test]
    fn a_trial_the_store_cannot_record_is_never_sent_and_fails_its_candidate() {
        use crate::dispatch::worker_kinds::Kind;
        use trot_proto::capabilities::Capabilities;
        let folder = tempfile::tempdir().unwrap();
        let path = folder.path().join("trot.sqlite");
        let store = Arc::new(Store::open(&path).unwrap());
        rusqlite::Connection::open(&path)
            .unwrap()
            .execute_batch(
                "CREATE TRIGGER full_disk BEFORE INSERT ON trials
                 BEGIN SELECT RAISE(ABORT, 'the disk is full'); END;",
            )
            .unwrap();
        let scheduler = Arc::new(Scheduler::new(Duration::from_secs(10), Arc::default()));
        let robot = Capabilities::from_iter(["robot=physical:rig"]);
        let (outbox, mut inbox) = mpsc::unbounded_channel();
        let kind = Kind {
            fingerprint: "rig-build".into(),
            capabilities: robot.clone(),
        };
        let (worker, _) = scheduler.join("rig", "0.1.0", kind, 1, outbox);
        scheduler.grant(worker, 1);
        let run = RunHandle::new(proto::Run {
            id: "r".into(),
            ..Default::default()
        });
        let needs = Needs {
            requires: robot,
            fingerprint: None,
        };
        let policy = Policy {
            approval: false,
            operator_fitness: false,
            max_attempts: 3,
        };
        let gate = Gate::new(run, scheduler, store, needs, policy);
        let (reply, mut results) = mpsc::unbounded_channel();
        let task = proto::Task {
            run_id: "r".into(),
            round: 1,
            candidate: 0,
            gait: Some(proto::Gait::default()),
            ..Default::default()
        };
        gate.issue(1, vec![task], &reply);
        let lost = results.try_recv().expect("the candidate's end");
        assert!(lost.given_up, "{lost:?}");
        assert!(lost.result.unwrap_err().contains("the disk is full"));
        while let Ok(message) = inbox.try_recv() {
            assert!(
                !matches!(
                    message.kind,
                    Some(proto::coordinator_message::Kind::Task(_))
                ),
                "an unrecorded trial was sent to the robot"
            );
        }
    }

    #[test]
    fn an_invalid_outcome_outside_a_physical_run_is_the_candidate_s_error() {
        let invalid = settled(
            0,
            Ok(proto::Outcome {
                invalid: "tracker lost it".into(),
                ..Default::default()
            }),
            "w",
            1,
        );
        let error = outside_trials(invalid).result.unwrap_err();
        assert!(error.contains("tracker lost it") && error.contains("not physical"));
        let valid = settled(0, Ok(proto::Outcome::default()), "w", 1);
        assert!(outside_trials(valid).result.is_ok());
    }
}
