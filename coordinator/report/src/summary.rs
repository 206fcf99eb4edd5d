//! The numbers of a study, per configuration: the spread of the final distance over the seeds
//! that succeeded, wall time against the sequential equivalent, the time per phase per round,
//! and in a strategies study the paired difference from the first configuration; and for the
//! whole study, its parallel speed-up. `summary.json` is this, serialised;
//! the tables, plots and comparison read it too.
//!
//! The speed-up is the study's, not a configuration's: the runs of a study share the cluster's
//! slots side by side, so one run's wall time includes its turns behind the others and says
//! nothing about parallelism on its own. The workers are those that served the study, as the
//! store records them per evaluation (not those connected when the report is written); it
//! records no worker's slots, so the speed-up has no stated bound.

use super::data::{ConfigData, RoundData, RunData, StudyData, StudyKind};
use super::error::ReportError;
use super::pareto::{self, Pareto};
use super::plateau::{self, Plateau};
use super::stats::{Spread, mean};
use serde::Serialize;

#[derive(Debug, Clone, Serialize)]
pub struct StudySummary {
    pub id: String,
    pub name: String,
    pub kind: StudyKind,
    pub robot: String,
    pub requires: Vec<String>,
    /// Distinct workers that evaluated the study's candidates (by name, over every run).
    pub workers: usize,
    pub configs: Vec<ConfigSummary>,
    pub cluster: ClusterUse,
    /// A duration study with an assessment: long-window speed against training CPU seconds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pareto: Option<Pareto>,
}

/// What the study as a whole took on the cluster.
#[derive(Debug, Clone, Serialize)]
pub struct ClusterUse {
    /// The longest run's wall time (s): the runs start together, so it is the study's.
    pub wall_s: f64,
    /// Every episode's simulation time, summed (s): one worker doing it all.
    pub sequential_s: f64,
    /// sequential_s / wall_s: at most the slots that served the study, which the store does
    /// not record.
    pub speedup: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct ConfigSummary {
    pub label: String,
    pub evaluations: u64,
    pub candidates: u32,
    pub duration_s: f64,
    pub runs: usize,
    /// Ids of the runs without a distance; they are left out of every statistic below.
    pub failed: Vec<String>,
    /// Final distance (m) over the runs that succeeded.
    pub final_fitness: Option<Spread>,
    /// Final distance / duration (m/s).
    pub speed_m_per_s: Option<Spread>,
    /// Strategies studies, but the first configuration: its final distance minus the first
    /// configuration's, seed index by seed index (the same seed, so the same initial gait),
    /// over the seeds where both succeeded.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub paired_vs_first: Option<Spread>,
    /// Iterations studies: where its seeds' improvement per 1,000 evaluations falls below the
    /// threshold.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plateau: Option<Plateau>,
    pub seeds: Vec<SeedValue>,
    pub mean_wall_s: Option<f64>,
    /// Mean of the summed episode times: the wall time of one worker doing it all.
    pub mean_sequential_s: Option<f64>,
    /// Mean wall time of a round (s).
    pub mean_round_s: Option<f64>,
    /// Mean time of each phase in a round (s).
    pub mean_phase_s: Option<PhaseTimes>,
}

#[derive(Debug, Clone, Serialize)]
pub struct SeedValue {
    pub seed_index: u32,
    pub seed: u64,
    pub run_id: String,
    pub state: String,
    /// None for a failed run.
    pub final_fitness: Option<f64>,
    /// The best gait's distance on the study's long window (m), if assessed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub assessed_fitness: Option<f64>,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct PhaseTimes {
    pub mutation: f64,
    pub evaluation: f64,
    pub selection: f64,
    pub waiting: f64,
}

impl PhaseTimes {
    pub fn as_array(&self) -> [f64; 4] {
        [self.mutation, self.evaluation, self.selection, self.waiting]
    }
}

/// Summarises `study`, refusing one without configurations or with a configuration without
/// runs (a report of nothing would only mislead).
pub fn summarise(study: &StudyData) -> Result<StudySummary, ReportError> {
    if study.configs.is_empty() {
        return Err(ReportError::NoConfigs(study.name.clone()));
    }
    if let Some(empty) = study.configs.iter().find(|c| c.runs.is_empty()) {
        return Err(ReportError::NoRuns {
            study: study.name.clone(),
            config: empty.label.clone(),
        });
    }
    Ok(StudySummary {
        id: study.id.clone(),
        name: study.name.clone(),
        kind: study.kind,
        robot: study.robot.clone(),
        requires: study.requires.clone(),
        workers: workers_of(study),
        configs: study
            .configs
            .iter()
            .map(|config| ConfigSummary {
                paired_vs_first: match study.kind {
                    StudyKind::Strategies => paired(&study.configs[0], config),
                    _ => None,
                },
                plateau: match study.kind {
                    StudyKind::Iterations => plateau::of(config, study.plateau_threshold),
                    _ => None,
                },
                ..summarise_config(config)
            })
            .collect(),
        cluster: cluster_use(study),
        pareto: match (study.kind, study.assessment_s) {
            (StudyKind::Duration, Some(window)) => {
                pareto::of(&study.configs, window).map(|front| pareto::Pareto {
                    starts: study.assessment_starts,
                    ..front
                })
            }
            _ => None,
        },
    })
}

fn cluster_use(study: &StudyData) -> ClusterUse {
    let runs = study.configs.iter().flat_map(|c| &c.runs);
    let wall_s = runs.clone().map(|r| r.wall_s).fold(0.0, f64::max);
    let sequential_s = runs.map(|r| r.episode_s).sum();
    ClusterUse {
        wall_s,
        sequential_s,
        speedup: (wall_s > 0.0).then(|| sequential_s / wall_s),
    }
}

/// How many distinct workers evaluated the study's candidates, over all its runs.
fn workers_of(study: &StudyData) -> usize {
    study
        .configs
        .iter()
        .flat_map(|c| &c.runs)
        .flat_map(|r| &r.workers)
        .collect::<std::collections::BTreeSet<_>>()
        .len()
}

/// `config`'s final distance minus `first`'s, seed index by seed index where both succeeded;
/// none for the first itself or without a pair.
fn paired(first: &ConfigData, config: &ConfigData) -> Option<Spread> {
    if std::ptr::eq(first, config) {
        return None;
    }
    let differences: Vec<f64> = config
        .runs
        .iter()
        .filter(|r| r.succeeded())
        .filter_map(|r| {
            let twin = first
                .runs
                .iter()
                .find(|f| f.seed_index == r.seed_index && f.succeeded())?;
            Some(r.final_fitness - twin.final_fitness)
        })
        .collect();
    Spread::of(&differences)
}

fn summarise_config(config: &ConfigData) -> ConfigSummary {
    let ok: Vec<&RunData> = config.runs.iter().filter(|r| r.succeeded()).collect();
    let fitness: Vec<f64> = ok.iter().map(|r| r.final_fitness).collect();
    let speeds: Vec<f64> = fitness.iter().map(|f| f / config.duration_s).collect();
    let mean_wall_s = mean(ok.iter().map(|r| r.wall_s));
    let mean_sequential_s = mean(ok.iter().map(|r| r.episode_s));
    let rounds: Vec<&RoundData> = ok.iter().flat_map(|r| &r.rounds).collect();
    let per_round = |k: usize| mean(rounds.iter().map(|r| r.phases()[k]));
    let mean_phase_s = per_round(0).map(|mutation| PhaseTimes {
        mutation,
        evaluation: per_round(1).unwrap_or_default(),
        selection: per_round(2).unwrap_or_default(),
        waiting: per_round(3).unwrap_or_default(),
    });
    ConfigSummary {
        label: config.label.clone(),
        evaluations: config.evaluations,
        candidates: config.candidates,
        duration_s: config.duration_s,
        runs: config.runs.len(),
        failed: config
            .runs
            .iter()
            .filter(|r| !r.succeeded())
            .map(|r| r.run_id.clone())
            .collect(),
        final_fitness: Spread::of(&fitness),
        speed_m_per_s: Spread::of(&speeds).filter(|_| config.duration_s > 0.0),
        paired_vs_first: None,
        plateau: None,
        seeds: config
            .runs
            .iter()
            .map(|r| SeedValue {
                seed_index: r.seed_index,
                seed: r.seed,
                run_id: r.run_id.clone(),
                state: r.state.clone(),
                final_fitness: r.succeeded().then_some(r.final_fitness),
                assessed_fitness: r.assessed_fitness,
            })
            .collect(),
        mean_wall_s,
        mean_sequential_s,
        mean_round_s: mean(rounds.iter().map(|r| r.wall_s)),
        mean_phase_s,
    }
}

impl StudySummary {
    /// The configuration with the highest mean distance, if any run succeeded.
    pub fn best(&self) -> Option<&ConfigSummary> {
        self.configs
            .iter()
            .filter(|c| c.final_fitness.is_some())
            .max_by(|a, b| a.mean_fitness().total_cmp(&b.mean_fitness()))
    }

    /// The configurations' labels, in order.
    pub fn labels(&self) -> Vec<String> {
        self.configs.iter().map(|c| c.label.clone()).collect()
    }

    /// Every failed run, as (configuration, run id).
    pub fn failures(&self) -> impl Iterator<Item = (&str, &str)> {
        self.configs
            .iter()
            .flat_map(|c| c.failed.iter().map(|id| (c.label.as_str(), id.as_str())))
    }
}

impl ConfigSummary {
    /// Mean wall time and mean sequential equivalent (s), the two times plots set side by side.
    pub fn times(&self) -> [Option<f64>; 2] {
        [self.mean_wall_s, self.mean_sequential_s]
    }

    /// Mean final distance, NaN when every run failed.
    pub fn mean_fitness(&self) -> f64 {
        self.final_fitness.as_ref().map_or(f64::NAN, |s| s.mean)
    }
}
