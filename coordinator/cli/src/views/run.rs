//! A run as `trot run create/get --json` and run.json show it (whole), as `trot run list
//! --json` lists it (its summary: the coordinator lists runs without their rounds), as `trot
//! run get` and `trot run list` print it, and its round history as history.csv.
//!
//! A run of a strategy other than the paper's hill-climber shows it in its spec (`strategy`,
//! and `restart_after` for restarts) and each round's strategy state (`strategy_state`); a
//! hill-climber run shows neither, so its output is what it was before strategies existed.
//! Likewise a run on another terrain than the flat plane shows it (`settings.terrain`), and a
//! robust run its `robustness`; a flat run without robustness shows neither.

use serde::Serialize;
use std::fmt::Write;
use trot_proto as proto;
use trot_proto::states::state_name;
use trot_worker::Gait;

/// A run's status, with the best gait in the form `trot eval --gait` reads, and its rounds.
#[derive(Debug, Serialize)]
pub struct RunView {
    #[serde(flatten)]
    summary: RunSummaryView,
    rounds: Vec<RoundView>,
}

/// A run's status without its rounds, as `trot run list --json` shows each run.
#[derive(Debug, Serialize)]
pub struct RunSummaryView {
    id: String,
    state: &'static str,
    robot: String,
    bundle_hash: String,
    spec: SpecView,
    round: u32,
    total_rounds: u32,
    evaluations_done: u64,
    /// None until a gait has been evaluated.
    best_fitness: Option<f64>,
    best_gait: Gait,
    workers: Vec<String>,
    waiting_for_workers: bool,
    /// Why it waits ("" unless waiting_for_workers).
    waiting_reason: String,
    /// Inside the bit-identical contract (it requires simulator=rapier): the same spec, robot
    /// and seed give the same run, bit for bit.
    bit_identical: bool,
    /// Candidates clamped into the robot's safety envelope before dispatch; absent when none
    /// was (always, for a robot without `[safety]`).
    #[serde(skip_serializing_if = "is_zero")]
    candidates_clamped: u64,
    /// Re-evaluations of the champion done, beside evaluations_done; absent when none were.
    #[serde(skip_serializing_if = "is_zero")]
    champion_reevaluations_done: u64,
    error: String,
    /// A physical run's trials: how they wait on the operator, and how many wait now; absent
    /// for any other run.
    #[serde(skip_serializing_if = "Option::is_none")]
    trials: Option<TrialsView>,
}

#[derive(Debug, Serialize)]
struct TrialsView {
    approval: bool,
    operator_fitness: bool,
    max_attempts: u32,
    awaiting_approval: u32,
    awaiting_fitness: u32,
}

#[derive(Debug, Serialize)]
struct SpecView {
    evaluations: u64,
    candidates: u32,
    seed: u64,
    mutation_scale: f64,
    /// The rule's name in the wire protocol (`MUTATION_RULE_PAPER`, ...).
    mutation_rule: &'static str,
    mutation_rate: f64,
    settings: SettingsView,
    /// Workers that must agree on each candidate: 1 for an unverified run (the wire's 0 too).
    replicas: u32,
    /// The fingerprint of the workers that may serve it; "" for the coordinator's own (or, for
    /// a run outside the bit-identical contract, any).
    worker_fingerprint: String,
    /// What its workers must offer.
    requires: Vec<String>,
    /// The strategy's name in the wire protocol (`STRATEGY_ADAPTIVE`, ...); absent for the
    /// hill-climber.
    #[serde(skip_serializing_if = "Option::is_none")]
    strategy: Option<&'static str>,
    /// Flat rounds before a restart; absent but for the restarts strategy.
    #[serde(skip_serializing_if = "Option::is_none")]
    restart_after: Option<u32>,
    /// The warm start's gait; absent for a run that started from a random gait.
    #[serde(skip_serializing_if = "Option::is_none")]
    initial_gait: Option<Gait>,
    /// Re-evaluations of the champion each round (noisy fitness); absent when off.
    #[serde(skip_serializing_if = "Option::is_none")]
    champion_reevaluations: Option<u32>,
    /// Robust fitness (conditions per candidate, start yaw and offset); absent when off.
    #[serde(skip_serializing_if = "Option::is_none")]
    robustness: Option<RobustnessView>,
}

#[derive(Debug, Serialize)]
struct SettingsView {
    duration: f64,
    settle: f64,
    step_hz: f64,
    /// The ground; absent for the flat plane.
    #[serde(skip_serializing_if = "Option::is_none")]
    terrain: Option<TerrainView>,
}

#[derive(Debug, Serialize)]
struct TerrainView {
    /// The kind's name in the wire protocol (`TERRAIN_KIND_ROUGH`, ...).
    kind: &'static str,
    #[serde(skip_serializing_if = "is_zero")]
    slope_deg: f64,
    #[serde(skip_serializing_if = "is_zero")]
    roughness_m: f64,
    #[serde(skip_serializing_if = "is_zero")]
    cell_m: f64,
}

#[derive(Debug, Serialize)]
struct RobustnessView {
    conditions: u32,
    yaw_deg: f64,
    offset_m: f64,
}

#[derive(Debug, Serialize)]
struct RoundView {
    round: u32,
    best_fitness: f64,
    round_best: f64,
    improved: bool,
    times: TimesView,
    /// The strategy's state after the round, as the wire has it; absent for the hill-climber.
    #[serde(skip_serializing_if = "Option::is_none")]
    strategy_state: Option<StrategyStateView>,
    /// Candidates clamped into the robot's safety envelope; absent when none was.
    #[serde(skip_serializing_if = "is_zero")]
    candidates_clamped: u32,
    /// The champion after the round, for a run that re-evaluates it; absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    champion: Option<ChampionView>,
}

/// The champion of a run that re-evaluates it: its mean fitness over its evaluations since it
/// became champion, and how many they are.
#[derive(Debug, Serialize)]
struct ChampionView {
    mean: f64,
    evaluations: u32,
}

/// A round's strategy state.
#[derive(Debug, Serialize)]
#[serde(rename_all = "snake_case")]
enum StrategyStateView {
    Adaptive {
        scale: f64,
    },
    Restarts {
        current: Gait,
        /// None while no candidate of the current climb has a fitness.
        current_fitness: Option<f64>,
        flat_rounds: u32,
        restarts: u32,
    },
    /// CMA-ES's distribution in the normalised parameter space (CmaState).
    Cma {
        mean: Vec<f64>,
        sigma: f64,
        /// n x n, row-major.
        covariance: Vec<f64>,
        path_sigma: Vec<f64>,
        path_c: Vec<f64>,
        generation: u32,
    },
}

impl StrategyStateView {
    fn of(state: &proto::StrategyState) -> Option<StrategyStateView> {
        use proto::strategy_state::State;
        Some(match state.state.as_ref()? {
            State::Adaptive(a) => StrategyStateView::Adaptive { scale: a.scale },
            State::Restarts(r) => StrategyStateView::Restarts {
                current: r.current.clone().unwrap_or_default().into(),
                current_fitness: r.current_fitness.is_finite().then_some(r.current_fitness),
                flat_rounds: r.flat_rounds,
                restarts: r.restarts,
            },
            State::Cma(c) => StrategyStateView::Cma {
                mean: c.mean.clone(),
                sigma: c.sigma,
                covariance: c.covariance.clone(),
                path_sigma: c.path_sigma.clone(),
                path_c: c.path_c.clone(),
                generation: c.generation,
            },
        })
    }
}

/// What a round took, in seconds.
#[derive(Debug, Serialize)]
struct TimesView {
    mutation: f64,
    evaluation: f64,
    selection: f64,
    waiting: f64,
    wall: f64,
    slowest_candidate: f64,
}

impl From<&proto::Run> for RunView {
    fn from(run: &proto::Run) -> RunView {
        RunView {
            summary: RunSummaryView::from(run),
            rounds: run.rounds.iter().map(RoundView::from).collect(),
        }
    }
}

impl From<&proto::Run> for RunSummaryView {
    fn from(run: &proto::Run) -> RunSummaryView {
        let spec = run.spec.clone().unwrap_or_default();
        let settings = spec.settings.unwrap_or_default();
        RunSummaryView {
            id: run.id.clone(),
            state: state_name(run.state()),
            robot: spec.robot.clone(),
            bundle_hash: run.bundle_hash.clone(),
            spec: SpecView {
                evaluations: spec.evaluations,
                candidates: spec.candidates,
                seed: spec.seed(),
                mutation_scale: spec.mutation_scale,
                mutation_rule: spec.mutation_rule().as_str_name(),
                mutation_rate: spec.mutation_rate,
                settings: SettingsView {
                    duration: settings.duration,
                    settle: settings.settle,
                    step_hz: settings.step_hz,
                    terrain: settings.terrain.map(|t| TerrainView {
                        kind: t.kind().as_str_name(),
                        slope_deg: t.slope_deg,
                        roughness_m: t.roughness_m,
                        cell_m: t.cell_m,
                    }),
                },
                replicas: spec.replicas.max(1),
                worker_fingerprint: spec.worker_fingerprint.clone(),
                requires: spec.requires.clone(),
                strategy: strategy_name(&spec),
                restart_after: (spec.strategy() == proto::Strategy::Restarts)
                    .then_some(spec.restart_after),
                initial_gait: spec.initial_gait.clone().map(Gait::from),
                champion_reevaluations: (spec.champion_reevaluations > 0)
                    .then_some(spec.champion_reevaluations),
                robustness: spec.robustness.map(|r| RobustnessView {
                    conditions: r.conditions,
                    yaw_deg: r.yaw_deg,
                    offset_m: r.offset_m,
                }),
            },
            round: run.round,
            total_rounds: run.total_rounds,
            evaluations_done: run.evaluations_done,
            best_fitness: run.best_fitness.is_finite().then_some(run.best_fitness),
            best_gait: run.best_gait.clone().unwrap_or_default().into(),
            workers: run.workers.clone(),
            waiting_for_workers: run.waiting_for_workers,
            waiting_reason: run.waiting_reason.clone(),
            bit_identical: run.bit_identical,
            candidates_clamped: run.candidates_clamped,
            champion_reevaluations_done: run.champion_reevaluations_done,
            error: run.error.clone(),
            trials: spec.trials.map(|t| TrialsView {
                approval: t.approval,
                operator_fitness: t.operator_fitness,
                max_attempts: t.max_attempts,
                awaiting_approval: run.trials_awaiting_approval,
                awaiting_fitness: run.trials_awaiting_fitness,
            }),
        }
    }
}

impl From<&proto::RoundRecord> for RoundView {
    fn from(round: &proto::RoundRecord) -> RoundView {
        let t = round.times.unwrap_or_default();
        RoundView {
            round: round.round,
            best_fitness: round.best_fitness,
            round_best: round.round_best,
            improved: round.improved,
            times: TimesView {
                mutation: t.mutation,
                evaluation: t.evaluation,
                selection: t.selection,
                waiting: t.waiting,
                wall: t.wall,
                slowest_candidate: t.slowest_candidate,
            },
            strategy_state: round
                .strategy_state
                .as_ref()
                .and_then(StrategyStateView::of),
            candidates_clamped: round.candidates_clamped,
            champion: (round.champion_evaluations > 0).then_some(ChampionView {
                mean: round.champion_mean,
                evaluations: round.champion_evaluations,
            }),
        }
    }
}

/// The wire's name of the strategy `spec` names, but for the hill-climber (the default).
fn strategy_name(spec: &proto::RunSpec) -> Option<&'static str> {
    match proto::Strategy::try_from(spec.strategy) {
        Ok(proto::Strategy::Unspecified | proto::Strategy::HillClimber) => None,
        Ok(other) => Some(other.as_str_name()),
        Err(_) => Some("unknown"),
    }
}

/// What a status line says of a run or study waiting for workers: nothing if it is not,
/// else why, when the coordinator said.
pub fn waiting_note(waiting_for_workers: bool, reason: &str) -> String {
    match (waiting_for_workers, reason) {
        (false, _) => String::new(),
        (true, "") => " (waiting for workers)".into(),
        (true, reason) => format!(" (waiting for workers: {reason})"),
    }
}

/// A run's status as text.
pub fn describe(run: &proto::Run) -> Result<String, std::fmt::Error> {
    let mut out = String::new();
    let spec = run.spec.clone().unwrap_or_default();
    writeln!(out, "run           {}", run.id)?;
    writeln!(
        out,
        "robot         {} (bundle {})",
        spec.robot,
        &run.bundle_hash[..12.min(run.bundle_hash.len())]
    )?;
    writeln!(
        out,
        "budget        {} evaluations, {} candidates per round, seed {}, mutation scale {}",
        spec.evaluations,
        spec.candidates,
        spec.seed(),
        spec.mutation_scale
    )?;
    if let Some(strategy) = strategy_name(&spec) {
        writeln!(out, "strategy      {strategy}")?;
    }
    if spec.replicas > 1 {
        writeln!(
            out,
            "verified      each candidate by {} different workers that must agree",
            spec.replicas
        )?;
    }
    writeln!(
        out,
        "requires      {}{}",
        spec.requires.join(", "),
        if run.bit_identical {
            ""
        } else {
            " (outside the bit-identical contract: its fitness need not repeat bit for bit)"
        }
    )?;
    if let Some(trials) = spec.trials {
        writeln!(
            out,
            "trials        {}, {} fitness, at most {} attempts per candidate; waiting on the \
             operator: {} for approval, {} for a fitness",
            if trials.approval {
                "each approved by the operator"
            } else {
                "no approval"
            },
            if trials.operator_fitness {
                "the operator's"
            } else {
                "the evaluator's"
            },
            trials.max_attempts,
            run.trials_awaiting_approval,
            run.trials_awaiting_fitness
        )?;
    }
    if !spec.worker_fingerprint.is_empty() {
        writeln!(
            out,
            "workers       of fingerprint {} only (pinned)",
            spec.worker_fingerprint
        )?;
    }
    writeln!(
        out,
        "state         {}{}",
        state_name(run.state()),
        waiting_note(run.waiting_for_workers, &run.waiting_reason)
    )?;
    writeln!(
        out,
        "progress      round {} of {}, {} evaluations done",
        run.round, run.total_rounds, run.evaluations_done
    )?;
    if run.best_fitness.is_finite() {
        writeln!(out, "best          {:.4} m", run.best_fitness)?;
    }
    if run.candidates_clamped > 0 {
        writeln!(
            out,
            "envelope      {} candidates clamped into the robot's safety envelope",
            run.candidates_clamped
        )?;
    }
    if !run.workers.is_empty() {
        writeln!(out, "workers       {}", run.workers.join(", "))?;
    }
    if !run.error.is_empty() {
        writeln!(out, "error         {}", run.error)?;
    }
    if let Some(last) = run.rounds.last() {
        let t = last.times.unwrap_or_default();
        writeln!(
            out,
            "last round    mutation {:.6} s, evaluation {:.3} s, selection {:.6} s, waiting {:.3} s",
            t.mutation, t.evaluation, t.selection, t.waiting
        )?;
    }
    Ok(out)
}

/// Runs as a table: one line each.
pub fn table(runs: &[proto::Run]) -> Result<String, std::fmt::Error> {
    let mut out = String::from("id            state       robot        round      best (m)\n");
    for run in runs {
        writeln!(
            out,
            "{:<13} {:<11} {:<12} {:>4}/{:<5} {}",
            run.id,
            state_name(run.state()),
            run.spec.as_ref().map_or("", |s| s.robot.as_str()),
            run.round,
            run.total_rounds,
            if run.best_fitness.is_finite() {
                format!("{:.4}", run.best_fitness)
            } else {
                "-".into()
            }
        )?;
    }
    Ok(out)
}

/// How a round fills one column of history.csv.
type HistoryCell = fn(&RoundView) -> String;

/// history.csv's columns: each one's name and how a round fills it. Numbers are written as
/// Rust prints them (`{}`: never an exponent), as the file always had them.
const HISTORY_COLUMNS: [(&str, HistoryCell); 10] = [
    ("round", |r| r.round.to_string()),
    ("best_fitness_m", |r| r.best_fitness.to_string()),
    ("round_best_m", |r| r.round_best.to_string()),
    ("improved", |r| r.improved.to_string()),
    ("mutation_s", |r| r.times.mutation.to_string()),
    ("evaluation_s", |r| r.times.evaluation.to_string()),
    ("selection_s", |r| r.times.selection.to_string()),
    ("waiting_s", |r| r.times.waiting.to_string()),
    ("wall_s", |r| r.times.wall.to_string()),
    ("slowest_candidate_s", |r| {
        r.times.slowest_candidate.to_string()
    }),
];

/// The round history as CSV: the header (also for a run without rounds), then one row per
/// round, from the same [`RoundView`] as the rounds of `--json` and run.json.
pub fn history_csv(run: &proto::Run) -> Result<Vec<u8>, csv::Error> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    writer.write_record(HISTORY_COLUMNS.map(|(name, _)| name))?;
    for round in run.rounds.iter().map(RoundView::from) {
        writer.write_record(HISTORY_COLUMNS.map(|(_, cell)| cell(&round)))?;
    }
    writer
        .into_inner()
        .map_err(|e| csv::Error::from(e.into_error()))
}

/// Whether a count is zero: such counts are left out of the JSON.
fn is_zero<T: Default + PartialEq>(count: &T) -> bool {
    *count == T::default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_without_rounds_has_a_history_of_its_header() {
        let csv = history_csv(&proto::Run::default()).unwrap();
        assert_eq!(
            String::from_utf8(csv).unwrap(),
            "round,best_fitness_m,round_best_m,improved,mutation_s,evaluation_s,selection_s,\
             waiting_s,wall_s,slowest_candidate_s\n"
        );
    }

    #[test]
    fn history_numbers_are_written_without_exponents() {
        let run = proto::Run {
            rounds: vec![proto::RoundRecord {
                round: 3,
                best_fitness: 1e-7,
                round_best: 2.5e20,
                improved: true,
                times: None,
                ..Default::default()
            }],
            ..Default::default()
        };
        let csv = String::from_utf8(history_csv(&run).unwrap()).unwrap();
        assert_eq!(
            csv.lines().nth(1),
            Some("3,0.0000001,250000000000000000000,true,0,0,0,0,0,0")
        );
    }
}
