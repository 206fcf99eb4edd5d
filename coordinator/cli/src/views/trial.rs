//! A physical run's trials as `trot trial list` prints them (`--json`, or a table), and the
//! line an operator's change of a trial prints. States are named as the coordinator's messages
//! and `--state` name them (`awaiting-approval`, ...).

use serde::Serialize;
use std::fmt::Write;
use trot_coordinator::physical::trials::state_name;
use trot_proto as proto;
use trot_worker::Gait;

#[derive(Debug, Serialize)]
pub struct TrialView {
    id: String,
    run_id: String,
    round: u32,
    candidate: u32,
    attempt: u32,
    state: &'static str,
    gait: Gait,
    /// The fitness that counts; None until the trial is done.
    fitness: Option<f64>,
    /// The evaluator's fitness, once performed (None before).
    evaluator_fitness: Option<f64>,
    reason: String,
    worker: String,
    created_unix: f64,
    updated_unix: f64,
}

impl From<&proto::Trial> for TrialView {
    fn from(trial: &proto::Trial) -> TrialView {
        TrialView {
            id: trial.id.clone(),
            run_id: trial.run_id.clone(),
            round: trial.round,
            candidate: trial.candidate,
            attempt: trial.attempt,
            state: state_name(trial.state()),
            gait: trial.gait.clone().unwrap_or_default().into(),
            fitness: trial.fitness,
            evaluator_fitness: trial.outcome.as_ref().map(|o| o.fitness),
            reason: trial.reason.clone(),
            worker: trial.worker.clone(),
            created_unix: trial.created_unix,
            updated_unix: trial.updated_unix,
        }
    }
}

/// Trials as a table: one line each.
pub fn table(trials: &[proto::Trial]) -> Result<String, std::fmt::Error> {
    let mut out = String::from(
        "trial                  state              fitness (m)  worker           reason\n",
    );
    for t in trials {
        let fitness = t
            .fitness
            .map_or_else(|| "-".to_string(), |f| format!("{f:.4}"));
        writeln!(
            out,
            "{:<22} {:<18} {:>11}  {:<16} {}",
            t.id,
            state_name(t.state()),
            fitness,
            if t.worker.is_empty() { "-" } else { &t.worker },
            t.reason
        )?;
    }
    Ok(out)
}

/// What a change of a trial prints: its id and the state it is in now.
pub fn changed(trial: &proto::Trial) -> String {
    let mut line = format!("trial {} {}", trial.id, state_name(trial.state()));
    if let Some(fitness) = trial.fitness {
        line.push_str(&format!(", fitness {fitness}"));
    }
    if !trial.reason.is_empty() {
        line.push_str(&format!(": {}", trial.reason));
    }
    line + "\n"
}
