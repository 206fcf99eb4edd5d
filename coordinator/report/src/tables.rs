//! `runs.csv` and `rounds.csv`: the study's raw numbers, for spreadsheets and scripts. The
//! `csv` crate writes them from serde rows, so labels and ids are quoted when they need it and
//! the header always matches the fields. A failed run's distance is an empty cell.

use super::data::{ConfigData, RunData, StudyData};
use super::error::ReportError;
use serde::Serialize;
use std::path::Path;

#[derive(Serialize)]
struct RunRow<'a> {
    config: &'a str,
    seed_index: u32,
    seed: u64,
    run_id: &'a str,
    state: &'a str,
    failed: bool,
    final_fitness_m: Option<f64>,
    /// The best gait's distance on the study's long window, if assessed.
    assessed_fitness_m: Option<f64>,
    evaluations: u64,
    candidates: u32,
    duration_s: f64,
    rounds: usize,
    wall_s: f64,
    sequential_s: f64,
    mutation_s: f64,
    evaluation_s: f64,
    selection_s: f64,
    waiting_s: f64,
}

#[derive(Serialize)]
struct RoundRow<'a> {
    config: &'a str,
    seed_index: u32,
    run_id: &'a str,
    round: u32,
    evaluations: u64,
    best_so_far_m: f64,
    mutation_s: f64,
    evaluation_s: f64,
    selection_s: f64,
    waiting_s: f64,
    wall_s: f64,
}

/// Every run of the study with its configuration.
fn runs(study: &StudyData) -> impl Iterator<Item = (&ConfigData, &RunData)> {
    study
        .configs
        .iter()
        .flat_map(|c| c.runs.iter().map(move |r| (c, r)))
}

fn run_row<'a>(config: &'a ConfigData, run: &'a RunData) -> RunRow<'a> {
    let phase = |i: usize| run.rounds.iter().map(|r| r.phases()[i]).sum();
    RunRow {
        config: &config.label,
        seed_index: run.seed_index,
        seed: run.seed,
        run_id: &run.run_id,
        state: &run.state,
        failed: !run.succeeded(),
        final_fitness_m: run.succeeded().then_some(run.final_fitness),
        assessed_fitness_m: run.assessed_fitness,
        evaluations: config.evaluations,
        candidates: config.candidates,
        duration_s: config.duration_s,
        rounds: run.rounds.len(),
        wall_s: run.wall_s,
        sequential_s: run.episode_s,
        mutation_s: phase(0),
        evaluation_s: phase(1),
        selection_s: phase(2),
        waiting_s: phase(3),
    }
}

/// Writes `runs.csv` and `rounds.csv` into `dir`.
pub fn write(study: &StudyData, dir: &Path) -> Result<(), ReportError> {
    write_rows(
        &dir.join("runs.csv"),
        runs(study).map(|(c, r)| run_row(c, r)),
    )?;
    let rounds = runs(study).flat_map(|(c, run)| {
        run.rounds.iter().map(move |r| RoundRow {
            config: &c.label,
            seed_index: run.seed_index,
            run_id: &run.run_id,
            round: r.round,
            evaluations: r.evaluations,
            best_so_far_m: r.best_so_far,
            mutation_s: r.mutation_s,
            evaluation_s: r.evaluation_s,
            selection_s: r.selection_s,
            waiting_s: r.waiting_s,
            wall_s: r.wall_s,
        })
    });
    write_rows(&dir.join("rounds.csv"), rounds)
}

fn write_rows<T: Serialize>(path: &Path, rows: impl Iterator<Item = T>) -> Result<(), ReportError> {
    let error = |source| ReportError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let mut writer = csv::Writer::from_path(path).map_err(error)?;
    for row in rows {
        writer.serialize(row).map_err(error)?;
    }
    writer.flush().map_err(|e| error(csv::Error::from(e)))
}
