//! What the dashboard's JSON API answers: runs, rounds, studies and workers as plain JSON
//! objects the page's script reads (field names in snake case, states as lowercase words,
//! a best fitness not yet known as null), built from the wire's messages so that the page and
//! `trot run get` always show the same numbers.

use crate::runs::handle::Runs;
use crate::storage::store::StudyRecord;
use serde::Serialize;
use trot_proto as proto;
use trot_proto::states::state_name;

/// The most recent runs the overview lists: a coordinator keeps every finished run, so the
/// overview's size is bounded by this, not by the coordinator's age.
pub const OVERVIEW_RUNS: usize = 200;

/// A run without its rounds.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RunView {
    pub id: String,
    pub robot: String,
    pub state: String,
    pub round: u32,
    pub total_rounds: u32,
    pub candidates: u32,
    pub seed: u64,
    pub replicas: u32,
    pub duration_s: f64,
    pub evaluations_done: u64,
    /// The initial gait's evaluation and every round's candidates.
    pub evaluations_total: u64,
    pub best_fitness: f64,
    pub workers: Vec<String>,
    pub waiting_reason: String,
    pub error: String,
}

impl From<&proto::Run> for RunView {
    fn from(run: &proto::Run) -> RunView {
        let spec = run.spec.clone().unwrap_or_default();
        RunView {
            id: run.id.clone(),
            robot: spec.robot.clone(),
            state: state_name(run.state()).into(),
            round: run.round,
            total_rounds: run.total_rounds,
            candidates: spec.candidates,
            seed: spec.seed(),
            replicas: spec.replicas,
            duration_s: spec.settings.unwrap_or_default().duration,
            evaluations_done: run.evaluations_done,
            evaluations_total: evaluations_after(run.total_rounds, spec.candidates),
            best_fitness: run.best_fitness,
            workers: run.workers.clone(),
            waiting_reason: run.waiting_reason.clone(),
            error: run.error.clone(),
        }
    }
}

/// Evaluations a run has done once round `round` is committed: the initial gait's (round 0)
/// and `candidates` for each round after it.
pub fn evaluations_after(round: u32, candidates: u32) -> u64 {
    1 + u64::from(round) * u64::from(candidates)
}

/// One committed round: a row of the rounds table and a point of the best-so-far chart.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RoundView {
    pub round: u32,
    /// Evaluations done once this round was committed (the chart's x).
    pub evaluations: u64,
    pub best_fitness: f64,
    pub round_best: f64,
    pub improved: bool,
    pub wall_s: f64,
    pub waiting_s: f64,
}

impl RoundView {
    pub fn of(record: &proto::RoundRecord, candidates: u32) -> RoundView {
        let times = record.times.unwrap_or_default();
        RoundView {
            round: record.round,
            evaluations: evaluations_after(record.round, candidates),
            best_fitness: record.best_fitness,
            round_best: record.round_best,
            improved: record.improved,
            wall_s: times.wall,
            waiting_s: times.waiting,
        }
    }
}

/// A run and rounds of it: the run whole (its every round), or an update as its event stream
/// sends it (the run now and the rounds committed since the last update, all in the first).
#[derive(Debug, Serialize)]
pub struct RunRoundsView {
    pub run: RunView,
    pub rounds: Vec<RoundView>,
}

impl RunRoundsView {
    pub fn of(run: &proto::Run, rounds: &[proto::RoundRecord]) -> RunRoundsView {
        let candidates = run.spec.as_ref().map_or(1, |s| s.candidates);
        RunRoundsView {
            run: RunView::from(run),
            rounds: rounds
                .iter()
                .map(|r| RoundView::of(r, candidates))
                .collect(),
        }
    }
}

/// A study and its runs, one entry each.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct StudyView {
    pub id: String,
    pub name: String,
    pub kind: String,
    pub state: String,
    pub seeds: u32,
    pub configs: Vec<String>,
    pub evaluations_done: u64,
    pub evaluations_total: u64,
    pub waiting: bool,
    pub runs: Vec<StudyRunView>,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct StudyRunView {
    pub run_id: String,
    pub config: u32,
    pub seed_index: u32,
    pub state: String,
    pub evaluations_done: u64,
    pub best_fitness: f64,
}

impl StudyView {
    pub fn of(record: &StudyRecord, runs: &Runs) -> StudyView {
        let study = record.status(runs);
        StudyView {
            id: study.id.clone(),
            name: record.spec.name.clone(),
            kind: record
                .spec
                .kind()
                .as_str_name()
                .trim_start_matches("STUDY_KIND_")
                .to_lowercase(),
            state: state_name(study.state()).into(),
            seeds: record.spec.seeds,
            configs: record
                .spec
                .configs
                .iter()
                .map(|c| c.label.clone())
                .collect(),
            evaluations_done: study.evaluations_done,
            evaluations_total: study.evaluations_total,
            waiting: study.waiting_for_workers,
            runs: study
                .runs
                .iter()
                .map(|r| StudyRunView {
                    run_id: r.run_id.clone(),
                    config: r.config,
                    seed_index: r.seed_index,
                    state: state_name(r.state()).into(),
                    evaluations_done: r.evaluations_done,
                    best_fitness: r.best_fitness,
                })
                .collect(),
        }
    }
}

/// A connected worker.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct WorkerView {
    pub name: String,
    pub slots: u32,
    pub busy: u32,
    pub version: String,
    pub evaluations: u64,
    /// Seconds since it was last heard from, rounded to tenths so that an unchanged cluster
    /// does not look changed at every read.
    pub last_heard_s: f64,
    pub silent: bool,
    pub fenced: bool,
    pub fence_reason: String,
    pub fingerprint: String,
    pub fingerprint_mismatch: bool,
    /// What it offers (`simulator=rapier`, ...).
    pub capabilities: Vec<String>,
}

impl From<&proto::WorkerInfo> for WorkerView {
    fn from(w: &proto::WorkerInfo) -> WorkerView {
        WorkerView {
            name: w.name.clone(),
            slots: w.slots,
            busy: w.busy,
            version: w.version.clone(),
            evaluations: w.evaluations,
            last_heard_s: (w.last_heard_s * 10.0).round() / 10.0,
            silent: w.silent,
            fenced: w.fenced,
            fence_reason: w.fence_reason.clone(),
            fingerprint: w.fingerprint.clone(),
            fingerprint_mismatch: w.fingerprint_mismatch,
            capabilities: w.capabilities.clone(),
        }
    }
}

/// The overview page: the most recent runs (newest first), every study, every worker.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct OverviewView {
    pub runs: Vec<RunView>,
    /// Runs older than those listed.
    pub runs_not_shown: usize,
    pub studies: Vec<StudyView>,
    pub workers: Vec<WorkerView>,
}

impl OverviewView {
    pub fn of(coordinator: &crate::coordinator::Coordinator) -> OverviewView {
        let all = coordinator.runs.list();
        let shown = all.len().min(OVERVIEW_RUNS);
        OverviewView {
            runs: all
                .iter()
                .rev()
                .take(shown)
                .map(|run| run.peek(|r| RunView::from(r)))
                .collect(),
            runs_not_shown: all.len() - shown,
            studies: coordinator
                .studies
                .list()
                .iter()
                .rev()
                .map(|s| StudyView::of(s, &coordinator.runs))
                .collect(),
            workers: workers_by_name(coordinator),
        }
    }
}

/// The connected workers, by name (and id, for two of one name).
fn workers_by_name(coordinator: &crate::coordinator::Coordinator) -> Vec<WorkerView> {
    let mut workers = coordinator.workers();
    workers.sort_by(|a, b| a.name.cmp(&b.name).then_with(|| a.id.cmp(&b.id)));
    workers.iter().map(WorkerView::from).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use trot_proto::RunState;

    #[test]
    fn a_run_shows_its_state_as_a_word_and_counts_the_initial_evaluation() {
        let mut run = proto::Run {
            id: "r".into(),
            spec: Some(proto::RunSpec {
                candidates: 4,
                ..Default::default()
            }),
            total_rounds: 5,
            best_fitness: f64::NEG_INFINITY,
            ..Default::default()
        };
        run.set_state(RunState::Cancelled);
        let view = RunView::from(&run);
        assert_eq!(view.state, "cancelled");
        assert_eq!(view.evaluations_total, 21);
        // Not yet known: null in JSON, which the page shows as a dash.
        let json = serde_json::to_value(&view).unwrap();
        assert!(json["best_fitness"].is_null(), "{json}");
        let round = proto::RoundRecord {
            round: 2,
            ..Default::default()
        };
        assert_eq!(RoundView::of(&round, 4).evaluations, 9);
    }
}
