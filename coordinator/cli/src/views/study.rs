//! A study as `trot study get --json` shows it, and as `trot study get`, `trot study list`
//! and the study commands' closing message print it.

use serde::Serialize;
use std::fmt::Write;
use trot_proto::states::state_name;
use trot_proto::{self as proto, StudyKind};

/// A kind as the commands (and the default study name) call it.
pub fn kind_name(kind: StudyKind) -> &'static str {
    match kind {
        StudyKind::Split => "split",
        StudyKind::Iterations => "iterations",
        StudyKind::Duration => "duration",
        StudyKind::Strategies => "strategies",
        StudyKind::Unspecified => "unknown",
    }
}

#[derive(Debug, Serialize)]
pub struct StudyView {
    id: String,
    name: String,
    kind: &'static str,
    state: &'static str,
    bundle_hash: String,
    evaluations_done: u64,
    evaluations_total: u64,
    waiting_for_workers: bool,
    seeds: u32,
    first_seed: u64,
    /// The long window (s) each run's best gait is assessed on; absent without an assessment.
    #[serde(skip_serializing_if = "Option::is_none")]
    assessment_duration: Option<f64>,
    configs: Vec<ConfigView>,
    runs: Vec<StudyRunView>,
}

#[derive(Debug, Serialize)]
struct ConfigView {
    label: String,
    evaluations: u64,
    candidates: u32,
    duration: f64,
}

/// One run of the study: which configuration and seed it is, and how far it got.
#[derive(Debug, Serialize)]
struct StudyRunView {
    id: String,
    config: u32,
    seed_index: u32,
    state: &'static str,
    evaluations_done: u64,
    /// None until a gait has been evaluated.
    best_fitness: Option<f64>,
}

impl From<&proto::Study> for StudyView {
    fn from(study: &proto::Study) -> StudyView {
        let spec = study.spec.clone().unwrap_or_default();
        StudyView {
            id: study.id.clone(),
            kind: kind_name(spec.kind()),
            name: spec.name,
            state: state_name(study.state()),
            bundle_hash: study.bundle_hash.clone(),
            evaluations_done: study.evaluations_done,
            evaluations_total: study.evaluations_total,
            waiting_for_workers: study.waiting_for_workers,
            seeds: spec.seeds,
            first_seed: spec.first_seed,
            assessment_duration: spec.assessment.map(|a| a.duration),
            configs: spec
                .configs
                .iter()
                .map(|c| ConfigView {
                    label: c.label.clone(),
                    evaluations: c.evaluations,
                    candidates: c.candidates,
                    duration: c.duration,
                })
                .collect(),
            runs: study
                .runs
                .iter()
                .map(|r| StudyRunView {
                    id: r.run_id.clone(),
                    config: r.config,
                    seed_index: r.seed_index,
                    state: state_name(r.state()),
                    evaluations_done: r.evaluations_done,
                    best_fitness: r.best_fitness.is_finite().then_some(r.best_fitness),
                })
                .collect(),
        }
    }
}

/// A study's status as text: its state, then a line per configuration.
pub fn describe(study: &proto::Study) -> Result<String, std::fmt::Error> {
    let spec = study.spec.clone().unwrap_or_default();
    let mut out = String::new();
    writeln!(
        out,
        "study {} ({}, {}): {}, {}/{} evaluations{}",
        study.id,
        spec.name,
        kind_name(spec.kind()),
        state_name(study.state()),
        study.evaluations_done,
        study.evaluations_total,
        if study.waiting_for_workers {
            ", waiting for workers"
        } else {
            ""
        }
    )?;
    for (i, config) in spec.configs.iter().enumerate() {
        let runs: Vec<&proto::StudyRun> =
            study.runs.iter().filter(|r| r.config == i as u32).collect();
        let best: Vec<String> = runs
            .iter()
            .map(|r| {
                if r.best_fitness.is_finite() {
                    format!("{:.3}", r.best_fitness)
                } else {
                    "-".into()
                }
            })
            .collect();
        writeln!(
            out,
            "  {:<18} {} runs, best so far (m): {}",
            config.label,
            runs.len(),
            best.join(" ")
        )?;
    }
    Ok(out)
}

/// Studies as a table: one line each.
pub fn table(studies: &[proto::Study]) -> Result<String, std::fmt::Error> {
    let mut out = String::from("id            state       kind        runs  name\n");
    for study in studies {
        let spec = study.spec.clone().unwrap_or_default();
        writeln!(
            out,
            "{:<13} {:<11} {:<11} {:>4}  {}",
            study.id,
            state_name(study.state()),
            kind_name(spec.kind()),
            study.runs.len(),
            spec.name
        )?;
    }
    Ok(out)
}
