//! Drives one run: queued, running round after round, then succeeded, failed or cancelled.
//!
//! Round 0 evaluates the initial gait (the spec's warm start, or the random one of its seed);
//! each later round mutates the best gait into the run's
//! candidates, queues them all at once, waits for every result, and keeps the best if it walks
//! farther. Each round's record carries the best fitness so far and the time of each phase.
//! A candidate whose evaluation failed (a diverged simulation) cannot win its round; if the
//! initial gait fails, the run fails with the worker's message. Each round is committed to
//! the store before it shows in the status; a resumed run starts after its last committed
//! round, and since candidates depend only on the seed, the round, the index and the best
//! gait, it ends exactly as an uninterrupted run would.
//!
//! A round is committed while the next one is out with the workers: the next round's
//! candidates depend only on the selection, so they are issued first, and the commit (on a
//! blocking thread, so the network is not held up) overlaps their evaluation instead of
//! adding to every round's time (issue 13; docs/performance.md). Rounds are still committed
//! in order, each before the next one's results are collected, and a run ends (cancelled,
//! failed or done) only after its last selected round is committed, so nothing it finished is
//! lost; a crash loses only rounds not yet committed (the one in flight and, while its commit
//! runs, its predecessor), which a resume evaluates again to the same bits.
//!
//! How a round's candidates follow from the last round's fitness is the run's [`Strategy`]:
//! asked for the candidates, told their fitness, its state committed with each round and read
//! back on resuming. The run's best gait ever is kept here, whatever the strategy climbs from.
//! A verified run (`replicas` > 1) gets one result per candidate all the same: the scheduler
//! settles each once enough workers agree, and the round's record names them all.
//!
//! A physical run's candidates go to its trial gate ([`crate::physical::trials`]) instead of the
//! scheduler: each is performed on the robot as one or more trials, waiting on the operator
//! as the run says, and its result comes back as from the scheduler.
//! On a robot with a safety envelope (robot.toml's `[safety]`), every gait the strategy gives,
//! the initial one included, is clamped into it ([`trot_worker::envelope`]) before it is
//! issued: the clamped gait is the candidate, stored, evaluated, told to the strategy and
//! selected, so no worker is ever sent a gait outside the envelope. Each round counts its
//! clamped candidates (`RoundRecord.candidates_clamped`). The clamp is deterministic, so a
//! resumed run clamps as the uninterrupted one did.
//!
//! Noisy fitness (`champion_reevaluations` = k > 0, [`crate::search::champion`]): each round after
//! round 0 also issues the champion (the best gait) k times, as candidates M..M+k-1; their
//! fitness is folded into the champion's mean, which is then the best fitness a challenger
//! must beat (the strategy is told it too), and each round's record stores the champion's mean
//! and evaluation count after its selection, which a resumed run reads back. With k = 0 none
//! of this happens.
//!
//! Robust fitness (`robustness`, a rough terrain): every task of a round, champion
//! re-evaluations included, carries the round's K conditions ([`crate::search::conditions`]), drawn
//! from the run's seed and the round alone, so a resumed round is issued exactly as before.

use crate::dispatch::scheduler::{Evaluated, Scheduler};
use crate::dispatch::worker_kinds::Needs;
use crate::metrics::Metrics;
use crate::pause_points;
use crate::physical::trials::{self, Gate};
use crate::runs::handle::RunHandle;
use crate::search::champion::Champion;
use crate::search::climb::{self, Climber};
use crate::search::strategy::{self, Parent, StateError, Strategy};
use crate::spec::StrategyChoice;
use crate::storage::store::{EvaluationRow, Store, StoreError};
use std::collections::BTreeSet;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;
use tokio::time::MissedTickBehavior;
use tracing::Instrument;
use trot_proto::{self as proto, RunState};
use trot_worker::{Envelope, Gait};

/// How often a run whose queued tasks no worker may take refreshes its `waiting_for_workers`
/// flag and its reason.
const IDLE_CHECK: Duration = Duration::from_millis(250);

pub struct Runner {
    pub run: Arc<RunHandle>,
    pub scheduler: Arc<Scheduler>,
    pub store: Arc<Store>,
    /// Counts its committed rounds and evaluations, and its end.
    pub metrics: Arc<Metrics>,
    pub climber: Climber,
    /// The strategy the spec names.
    pub strategy: StrategyChoice,
    /// The robot's safety envelope, every candidate clamped into; `None` without `[safety]`.
    pub envelope: Option<Envelope>,
    pub spec: proto::RunSpec,
    pub bundle_hash: String,
    /// What the workers that may evaluate its candidates must offer, and their fingerprint.
    pub needs: Needs,
    pub rounds: u32,
    /// Where a resumed run stands; None for a new run.
    pub resume: Option<ResumePoint>,
    /// A physical run's trial gate, through which its candidates go to the scheduler.
    pub trials: Option<Arc<Gate>>,
}

/// Where a run stands after a committed round: the round, the best gait after it and the
/// strategy's state. A resumed run goes on from its last one, a new run from its initial
/// round.
#[derive(Clone)]
pub struct ResumePoint {
    pub round: u32,
    pub best: Gait,
    pub best_fitness: f64,
    pub strategy_state: Option<proto::StrategyState>,
    /// The champion's mean fitness and evaluations, for a run that re-evaluates it.
    pub champion: Option<Champion>,
}

/// Why a run stops before its last round.
enum Stop {
    /// A client cancelled it.
    Cancelled,
    /// It cannot go on.
    Failed(Failure),
}

/// What made a run fail; the message is the run's `error`.
#[derive(Debug, thiserror::Error)]
enum Failure {
    /// A task that no worker could evaluate.
    #[error("candidate {candidate} of round {round} {error}")]
    GivenUp {
        candidate: u32,
        round: u32,
        error: String,
    },
    #[error("the initial gait failed: {0}")]
    InitialGait(String),
    #[error("the store could not commit round {round}: {error}")]
    Commit { round: u32, error: StoreError },
    #[error("round {round}'s strategy state cannot be resumed from: {error}")]
    StrategyState { round: u32, error: StateError },
    /// A gait the strategy drew that the safety envelope cannot clamp (not of the robot's
    /// shape, or not finite).
    #[error("a gait of round {round} cannot be clamped into the safety envelope: {error}")]
    Envelope {
        round: u32,
        error: trot_worker::GaitError,
    },
    #[error("the commit of round {round} stopped: {error}")]
    CommitStopped {
        round: u32,
        error: tokio::task::JoinError,
    },
}

impl From<Failure> for Stop {
    fn from(failure: Failure) -> Stop {
        Stop::Failed(failure)
    }
}

/// A finished round as its record reports it.
struct RoundSummary {
    round: u32,
    /// The best fitness after the round.
    best_fitness: f64,
    /// The best fitness among the round's candidates (-inf if all failed).
    round_best: f64,
    /// Whether a candidate replaced the best gait.
    improved: bool,
    /// How many of its candidates were clamped into the safety envelope.
    clamped: u32,
    /// The champion after the round, for a run that re-evaluates it.
    champion: Option<Champion>,
    /// How many of its results are re-evaluations of the champion (the last ones).
    reevaluations: u32,
}

/// What a round took in all (`wall`), and its mutation and selection.
struct Timing {
    wall: Duration,
    mutation: Duration,
    selection: Duration,
}

/// A selected round waiting to be committed, with everything its record needs.
struct Selected {
    summary: RoundSummary,
    best: Gait,
    candidates: Vec<Gait>,
    results: Vec<Evaluated>,
    timing: Timing,
    /// The strategy's state after the round.
    strategy_state: Option<proto::StrategyState>,
}

/// A round's tasks out with the workers: their results arrive on `results`.
struct Issued {
    round: u32,
    count: usize,
    results: mpsc::UnboundedReceiver<Evaluated>,
}

/// What a commit needs besides its round: shared with the blocking thread it runs on.
struct Recorder {
    run: Arc<RunHandle>,
    store: Arc<Store>,
    metrics: Arc<Metrics>,
}

impl Runner {
    pub async fn drive(self) {
        self.run.update(|r| r.set_state(RunState::Running));
        let (state, error) = match self.climb().await {
            Ok(()) => {
                pause_points::point(pause_points::LAST_ROUND_COMMITTED).await;
                (RunState::Succeeded, String::new())
            }
            Err(Stop::Cancelled) => (RunState::Cancelled, String::new()),
            Err(Stop::Failed(failure)) => (RunState::Failed, failure.to_string()),
        };
        self.scheduler.cancel(&self.run.id);
        let error = match self.store.set_state(&self.run.id, state, &error) {
            Ok(()) => error,
            Err(e) => format!("{error} (and the store could not record the end: {e})"),
        };
        self.run.end(state, error);
        if let Some(gate) = &self.trials {
            gate.close();
        }
        self.metrics.run_ended(state);
    }

    /// The rounds after the start, each issued before its predecessor is committed; the last
    /// selected round is committed whatever ends the climb.
    async fn climb(&self) -> Result<(), Stop> {
        let (start, mut pending) = match &self.resume {
            Some(resume) => (resume.clone(), None),
            None => {
                let initial = self.initial_round().await?;
                let start = ResumePoint {
                    round: 0,
                    best: initial.best.clone(),
                    best_fitness: initial.summary.best_fitness,
                    strategy_state: None,
                    champion: initial.summary.champion,
                };
                (start, Some(initial))
            }
        };
        let mut strategy = self.strategy_at(&start)?;
        if let Some(initial) = &mut pending {
            initial.strategy_state = strategy.state();
        }
        let (mut best, mut best_fitness) = (start.best, start.best_fitness);
        let reevaluations = self.spec.champion_reevaluations;
        let mut champion =
            (reevaluations > 0).then(|| start.champion.unwrap_or(Champion::new(best_fitness)));
        let reissued = if champion.is_some() { reevaluations } else { 0 };
        // A round's wall time starts where its predecessor's selection ended, so that the
        // rounds tile the run's time; its predecessor's commit overlaps it.
        let mut round_started = Instant::now();
        for round in start.round + 1..=self.rounds {
            let mutating = Instant::now();
            let (mut gaits, clamped) =
                self.enveloped(round, strategy.ask(round, self.spec.candidates))?;
            let count = gaits.len();
            gaits.extend(std::iter::repeat_n(best.clone(), reissued as usize));
            let mutation = mutating.elapsed();
            let issued = self.issue(round, gaits.clone());
            if let Some(previous) = pending.take() {
                self.commit(previous).await?;
            }
            let results = self
                .collect(issued)
                .instrument(tracing::info_span!("round", round))
                .await?;
            let selecting = Instant::now();
            let all: Vec<Option<f64>> = results
                .iter()
                .map(|e| e.result.as_ref().ok().map(|o| o.fitness))
                .collect();
            let (fitness, reevaluated) = all.split_at(count);
            let round_best = fitness
                .iter()
                .flatten()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max);
            if let Some(champion) = &mut champion {
                champion.reevaluated(reevaluated);
                best_fitness = champion.mean;
                strategy.champion_reevaluated(&best, champion.mean);
            }
            let winner = climb::select(best_fitness, fitness);
            if let Some(k) = winner {
                best = gaits[k].clone();
                best_fitness = fitness[k].expect("a valid winner");
                champion = champion.map(|_| Champion::new(best_fitness));
            }
            strategy.tell(&gaits[..count], fitness);
            let selected = Instant::now();
            let timing = Timing {
                wall: selected - round_started,
                mutation,
                selection: selected - selecting,
            };
            round_started = selected;
            pending = Some(Selected {
                summary: RoundSummary {
                    round,
                    best_fitness,
                    round_best,
                    improved: winner.is_some(),
                    clamped,
                    champion,
                    reevaluations: reissued,
                },
                best: best.clone(),
                candidates: gaits,
                results,
                timing,
                strategy_state: strategy.state(),
            });
        }
        match pending {
            Some(last) => self.commit(last).await,
            None => Ok(()),
        }
    }

    /// The run's strategy, its climb at `start`'s best gait and in `start`'s state.
    fn strategy_at(&self, start: &ResumePoint) -> Result<Box<dyn Strategy>, Failure> {
        let parent = Parent {
            gait: start.best.clone(),
            fitness: start.best_fitness,
        };
        let state = start.strategy_state.as_ref();
        strategy::build(self.strategy, self.climber.clone(), parent, state).map_err(|error| {
            Failure::StrategyState {
                round: start.round,
                error,
            }
        })
    }

    /// Round 0: the initial gait, evaluated alone.
    async fn initial_round(&self) -> Result<Selected, Stop> {
        let started = Instant::now();
        let initial = match &self.spec.initial_gait {
            Some(warm) => Gait::from(warm.clone()),
            None => self.climber.initial(),
        };
        let (mut initial, clamped) = self.enveloped(0, vec![initial])?;
        let initial = initial.remove(0);
        let mutation = started.elapsed();
        let issued = self.issue(0, vec![initial.clone()]);
        let results = self
            .collect(issued)
            .instrument(tracing::info_span!("round", round = 0))
            .await?;
        let fitness = match &results[0].result {
            Ok(outcome) => outcome.fitness,
            Err(error) => return Err(Failure::InitialGait(error.clone()).into()),
        };
        Ok(Selected {
            summary: RoundSummary {
                round: 0,
                best_fitness: fitness,
                round_best: fitness,
                improved: true,
                clamped,
                champion: (self.spec.champion_reevaluations > 0).then(|| Champion::new(fitness)),
                reevaluations: 0,
            },
            best: initial.clone(),
            candidates: vec![initial],
            results,
            timing: Timing {
                wall: started.elapsed(),
                mutation,
                selection: Duration::ZERO,
            },
            strategy_state: None,
        })
    }

    /// Round `round`'s `gaits` clamped into the robot's safety envelope, and how many the
    /// clamp changed; as they are without one.
    fn enveloped(&self, round: u32, gaits: Vec<Gait>) -> Result<(Vec<Gait>, u32), Failure> {
        let Some(envelope) = &self.envelope else {
            return Ok((gaits, 0));
        };
        let mut clamped = 0;
        let gaits = gaits
            .iter()
            .map(|gait| {
                let inside = envelope
                    .clamp(gait)
                    .map_err(|error| Failure::Envelope { round, error })?;
                clamped += u32::from(inside.parameters > 0);
                Ok(inside.gait)
            })
            .collect::<Result<_, Failure>>()?;
        Ok((gaits, clamped))
    }

    /// Queues one round's gaits as tasks, each with the round's conditions (a robust run's,
    /// [`crate::search::conditions`]).
    fn issue(&self, round: u32, gaits: Vec<Gait>) -> Issued {
        let (reply, results) = mpsc::unbounded_channel();
        let conditions = crate::search::conditions::of_round(&self.spec, round);
        let tasks = gaits
            .into_iter()
            .enumerate()
            .map(|(k, gait)| proto::Task {
                task_id: 0,
                run_id: self.run.id.clone(),
                round,
                candidate: k as u32,
                gait: Some(gait.into()),
                settings: self.spec.settings,
                bundle_hash: self.bundle_hash.clone(),
                conditions: conditions.clone(),
            })
            .collect::<Vec<_>>();
        let count = tasks.len();
        match &self.trials {
            Some(gate) => gate.issue(round, tasks, &reply),
            None => {
                self.scheduler
                    .submit(&self.run.id, &self.needs, self.spec.replicas, tasks, &reply);
            }
        }
        Issued {
            round,
            count,
            results,
        }
    }

    /// Waits for all of a round's results, in candidate order.
    async fn collect(&self, issued: Issued) -> Result<Vec<Evaluated>, Stop> {
        let Issued {
            round,
            count,
            mut results,
        } = issued;
        let mut cancelled = self.run.cancelled();
        let mut idle_check =
            tokio::time::interval_at(tokio::time::Instant::now() + IDLE_CHECK, IDLE_CHECK);
        idle_check.set_missed_tick_behavior(MissedTickBehavior::Delay);
        let mut done: Vec<Option<Evaluated>> = vec![None; count];
        let mut remaining = count;
        while remaining > 0 {
            tokio::select! {
                Some(evaluated) = results.recv() => {
                    let evaluated = match self.trials {
                        Some(_) => evaluated,
                        None => trials::outside_trials(evaluated),
                    };
                    let slot = &mut done[evaluated.candidate as usize];
                    if slot.is_none() {
                        *slot = Some(evaluated);
                        remaining -= 1;
                    }
                }
                _ = cancelled.wait_for(|c| *c) => return Err(Stop::Cancelled),
                _ = idle_check.tick() => {
                    let unserved = self.scheduler.unserved(&self.run.id);
                    self.run.set_waiting(unserved.map(|u| u.to_string()));
                }
            }
        }
        self.run.set_waiting(None);
        let done: Vec<Evaluated> = done
            .into_iter()
            .map(|e| e.expect("every candidate"))
            .collect();
        if let Some(lost) = done.iter().find(|e| e.given_up) {
            return Err(Failure::GivenUp {
                candidate: lost.candidate,
                round,
                error: lost.result.clone().err().unwrap_or_default(),
            }
            .into());
        }
        Ok(done)
    }

    /// Commits a selected round on a blocking thread, so that the network is not held up.
    async fn commit(&self, selected: Selected) -> Result<(), Stop> {
        let recorder = Recorder {
            run: self.run.clone(),
            store: self.store.clone(),
            metrics: self.metrics.clone(),
        };
        let round = selected.summary.round;
        // The run's span goes along, so that the commit's log lines name the run.
        let span = tracing::Span::current();
        tokio::task::spawn_blocking(move || span.in_scope(|| recorder.record(selected)))
            .await
            .map_err(|error| Failure::CommitStopped { round, error })?
            .map_err(Stop::from)
    }
}

impl Recorder {
    /// Commits a selected round to the store, then shows it in the run's status.
    fn record(&self, selected: Selected) -> Result<(), Failure> {
        let Selected {
            summary,
            best,
            candidates,
            results,
            timing,
            strategy_state,
        } = selected;
        let RoundSummary {
            round,
            best_fitness,
            round_best,
            improved,
            clamped,
            champion,
            reevaluations,
        } = summary;
        tracing::info!(
            round,
            best_fitness,
            round_best,
            improved,
            clamped,
            "round committed"
        );
        let first = results.iter().map(|e| e.dispatched).min();
        let last = results.iter().map(|e| e.finished).max();
        let evaluation = match (first, last) {
            (Some(first), Some(last)) => last - first,
            _ => Duration::ZERO,
        };
        let waiting =
            results.iter().map(|e| e.waited).sum::<Duration>() / results.len().max(1) as u32;
        let episode_times = results
            .iter()
            .filter_map(|e| e.result.as_ref().ok().map(|o| o.wall_time_s));
        let slowest_candidate = episode_times.clone().fold(0.0, f64::max);
        let times = proto::PhaseTimes {
            mutation: timing.mutation.as_secs_f64(),
            evaluation: evaluation.as_secs_f64(),
            selection: timing.selection.as_secs_f64(),
            waiting: waiting.as_secs_f64(),
            wall: timing.wall.as_secs_f64(),
            slowest_candidate,
            episodes: episode_times.sum(),
        };
        let record = proto::RoundRecord {
            round,
            best_fitness,
            round_best,
            improved,
            times: Some(times),
            strategy_state,
            candidates_clamped: clamped,
            champion_mean: champion.map_or(0.0, |c| c.mean),
            champion_evaluations: champion.map_or(0, |c| c.evaluations),
        };
        let rows: Vec<EvaluationRow> = results
            .iter()
            .map(|e| EvaluationRow {
                candidate: e.candidate,
                gait: &candidates[e.candidate as usize],
                result: &e.result,
                worker: &e.worker,
                confirmed_by: &e.confirmed_by,
                waited_s: e.waited.as_secs_f64(),
                attempts: e.attempts,
            })
            .collect();
        let committing = Instant::now();
        self.store
            .commit_round(&self.run.id, &record, &best, &rows)
            .map_err(|error| Failure::Commit { round, error })?;
        self.count(committing.elapsed(), &results);
        self.run.update(|r| {
            r.round = round;
            r.evaluations_done += (results.len() - reevaluations as usize) as u64;
            r.candidates_clamped += u64::from(clamped);
            r.champion_reevaluations_done += u64::from(reevaluations);
            r.best_fitness = best_fitness;
            r.best_gait = Some(best.into());
            r.rounds.push(record);
            let mut workers: BTreeSet<String> = r.workers.drain(..).collect();
            // A candidate no worker evaluated (a physical run's trial the operator rejected)
            // names none.
            for e in results.iter().filter(|e| !e.worker.is_empty()) {
                workers.insert(e.worker.clone());
                workers.extend(e.confirmed_by.iter().cloned());
            }
            r.workers = workers.into_iter().collect();
        });
        Ok(())
    }

    /// Counts a round committed in `took`, and its evaluations.
    fn count(&self, took: Duration, results: &[Evaluated]) {
        let metrics = &self.metrics;
        metrics.round_commit_seconds.observe(took.as_secs_f64());
        metrics.rounds_committed.inc();
        for e in results {
            metrics.evaluated(e.finished - e.dispatched, e.waited);
            if e.result.is_err() {
                metrics.episodes_failed.inc();
            }
        }
    }
}
