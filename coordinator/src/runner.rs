//! Drives one run: queued, running round after round, then succeeded, failed or cancelled.
//!
//! Round 0 evaluates the initial gait; each later round mutates the best gait into the run's
//! candidates, queues them all at once, waits for every result, and keeps the best if it walks
//! farther. Each round's record carries the best fitness so far and the time of each phase.
//! A candidate whose evaluation failed (a diverged simulation) cannot win its round; if the
//! initial gait fails, the run fails with the worker's message.

use crate::climb::{self, Climber};
use crate::run::RunHandle;
use crate::scheduler::{Evaluated, Scheduler};
use std::collections::BTreeSet;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;
use trot_proto::{self as proto, RunState};
use trot_worker::Gait;

/// How often a run waiting on an empty cluster refreshes its `waiting_for_workers` flag.
const IDLE_CHECK: Duration = Duration::from_millis(250);

pub struct Runner {
    pub run: Arc<RunHandle>,
    pub scheduler: Arc<Scheduler>,
    pub climber: Climber,
    pub spec: proto::RunSpec,
    pub bundle_hash: String,
    pub rounds: u32,
}

enum Stop {
    Cancelled,
}

/// When a round started and what its mutation and selection took.
struct Timing {
    started: Instant,
    mutation: Duration,
    selection: Duration,
}

impl Runner {
    pub async fn drive(self) {
        self.run.update(|r| r.set_state(RunState::Running));
        match self.climb().await {
            Ok(()) => self.run.update(|r| r.set_state(RunState::Succeeded)),
            Err(Ok(Stop::Cancelled)) => self.run.update(|r| r.set_state(RunState::Cancelled)),
            Err(Err(error)) => self.run.update(|r| {
                r.set_state(RunState::Failed);
                r.error = error;
            }),
        }
        self.run.update(|r| r.waiting_for_workers = false);
        self.scheduler.cancel(&self.run.id);
    }

    async fn climb(&self) -> Result<(), Result<Stop, String>> {
        let started = Instant::now();
        let initial = self.climber.initial();
        let mutation = started.elapsed();
        let results = self.evaluate(0, vec![initial.clone()]).await.map_err(Ok)?;
        let timing = Timing {
            started,
            mutation,
            selection: Duration::ZERO,
        };
        let mut best = initial;
        let mut best_fitness = match &results[0].result {
            Ok(outcome) => outcome.fitness,
            Err(error) => return Err(Err(format!("the initial gait failed: {error}"))),
        };
        self.record(0, best_fitness, best_fitness, true, &best, &results, timing);

        for round in 1..=self.rounds {
            let round_started = Instant::now();
            let candidates: Vec<Gait> = (0..self.spec.candidates)
                .map(|k| self.climber.candidate(&best, round, k))
                .collect();
            let mutation = round_started.elapsed();
            let results = self.evaluate(round, candidates.clone()).await.map_err(Ok)?;
            let started = Instant::now();
            let fitness: Vec<Option<f64>> = results
                .iter()
                .map(|e| e.result.as_ref().ok().map(|o| o.fitness))
                .collect();
            let round_best = fitness
                .iter()
                .flatten()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max);
            let winner = climb::select(best_fitness, &fitness);
            if let Some(k) = winner {
                best = candidates[k].clone();
                best_fitness = fitness[k].expect("a valid winner");
            }
            let timing = Timing {
                started: round_started,
                mutation,
                selection: started.elapsed(),
            };
            let improved = winner.is_some();
            self.record(
                round,
                best_fitness,
                round_best,
                improved,
                &best,
                &results,
                timing,
            );
        }
        Ok(())
    }

    /// Queues one round's gaits and waits for all their results, in candidate order.
    async fn evaluate(&self, round: u32, gaits: Vec<Gait>) -> Result<Vec<Evaluated>, Stop> {
        let (reply, mut results) = mpsc::unbounded_channel();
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
            })
            .collect::<Vec<_>>();
        let count = tasks.len();
        self.scheduler.submit(&self.run.id, tasks, &reply);
        let mut cancelled = self.run.cancelled();
        let mut done: Vec<Option<Evaluated>> = vec![None; count];
        let mut remaining = count;
        while remaining > 0 {
            tokio::select! {
                Some(evaluated) = results.recv() => {
                    let slot = &mut done[evaluated.candidate as usize];
                    if slot.is_none() {
                        *slot = Some(evaluated);
                        remaining -= 1;
                    }
                }
                _ = cancelled.wait_for(|c| *c) => return Err(Stop::Cancelled),
                _ = tokio::time::sleep(IDLE_CHECK) => {
                    let waiting = !self.scheduler.has_workers();
                    self.run.update(|r| r.waiting_for_workers = waiting);
                }
            }
        }
        self.run.update(|r| r.waiting_for_workers = false);
        Ok(done
            .into_iter()
            .map(|e| e.expect("every candidate"))
            .collect())
    }

    #[allow(clippy::too_many_arguments)] // one round's facts, recorded together
    fn record(
        &self,
        round: u32,
        best_fitness: f64,
        round_best: f64,
        improved: bool,
        best: &Gait,
        results: &[Evaluated],
        timing: Timing,
    ) {
        let first = results.iter().map(|e| e.dispatched).min();
        let last = results.iter().map(|e| e.finished).max();
        let evaluation = match (first, last) {
            (Some(first), Some(last)) => last - first,
            _ => Duration::ZERO,
        };
        let waiting =
            results.iter().map(|e| e.waited).sum::<Duration>() / results.len().max(1) as u32;
        let slowest_candidate = results
            .iter()
            .filter_map(|e| e.result.as_ref().ok().map(|o| o.wall_time_s))
            .fold(0.0, f64::max);
        let times = proto::PhaseTimes {
            mutation: timing.mutation.as_secs_f64(),
            evaluation: evaluation.as_secs_f64(),
            selection: timing.selection.as_secs_f64(),
            waiting: waiting.as_secs_f64(),
            wall: timing.started.elapsed().as_secs_f64(),
            slowest_candidate,
        };
        self.run.update(|r| {
            r.round = round;
            r.evaluations_done += results.len() as u64;
            r.best_fitness = best_fitness;
            r.best_gait = Some(best.clone().into());
            r.rounds.push(proto::RoundRecord {
                round,
                best_fitness,
                round_best,
                improved,
                times: Some(times),
            });
            let mut workers: BTreeSet<String> = r.workers.drain(..).collect();
            workers.extend(results.iter().map(|e| e.worker.clone()));
            r.workers = workers.into_iter().collect();
        });
    }
}
