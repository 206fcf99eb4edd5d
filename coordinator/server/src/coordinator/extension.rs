//! Extending a succeeded run by more evaluations (ExtendRun): its budget grows by N, and it
//! goes on from its last committed round as a resumed run does, so that it ends bit for bit
//! as one run of the total budget would. That holds because a run's candidates depend on the
//! seed, the round, the index and the strategy's state after the round before, never on how
//! many rounds the run has in all (docs/cluster.md, "Extending a run").
//!
//! Everything is checked before anything changes: the run must have succeeded and belong to
//! no study (a study compares its runs at equal budgets), N must be a positive multiple of its
//! candidates with the total within the spec's range, and the coordinator must have room for
//! one more unfinished run. The run is then taken back to queued atomically (of two
//! extensions at once, one goes ahead), its longer spec stored before it goes on, so that a
//! coordinator restarted after an extension resumes it with its new budget.

use crate::coordinator::Coordinator;
use crate::pause_points;
use crate::runs::capacity::AtCapacity;
use crate::runs::study;
use crate::spec::{self, SpecError};
use crate::storage::bundles::Accepted;
use crate::storage::store::StoreError;
use std::sync::Arc;
use trot_proto::states::state_name;
use trot_proto::{self as proto, RunState};
use trot_worker::BundleError;

/// Why an extension was refused or failed; the run is as it was.
#[derive(Debug, thiserror::Error)]
pub enum ExtendError {
    #[error("no run with id '{0}'")]
    UnknownRun(String),
    #[error("run {id} is {state}: only a succeeded run can be extended")]
    NotSucceeded { id: String, state: &'static str },
    #[error(
        "run {run} belongs to study {study}: a study compares its runs at equal budgets, so \
         they are not extended one by one"
    )]
    InStudy { run: String, study: String },
    #[error(
        "evaluations = {more}: must be a positive multiple of the run's candidates \
         ({candidates})"
    )]
    Evaluations { more: u64, candidates: u32 },
    #[error("the extended spec is refused: {0}")]
    Spec(SpecError),
    #[error(transparent)]
    AtCapacity(#[from] AtCapacity),
    #[error("its robot bundle {hash} cannot be reopened: {source}")]
    Bundle {
        hash: String,
        source: Box<BundleError>,
    },
    #[error("the store could not extend the run: {0}")]
    Store(#[from] StoreError),
    /// The task reopening the bundle was lost (the coordinator is shutting down).
    #[error("the extension was interrupted: {0}")]
    Interrupted(tokio::task::JoinError),
}

/// Extends the succeeded run `id` by `more` evaluations and sets it going again; answers its
/// status, queued.
pub async fn extend(
    coordinator: &Arc<Coordinator>,
    id: &str,
    more: u64,
) -> Result<proto::Run, ExtendError> {
    // Held until the run is launched again: a deletion (which takes the bundles' removal guard,
    // the other side of this lock) waits for it, and finds the run unfinished, or goes first,
    // and this finds no run. Either way no deleted run comes back, and its bundle stays.
    let _claim = coordinator.bundles.claim().await;
    let run = coordinator
        .runs
        .get(id)
        .ok_or_else(|| ExtendError::UnknownRun(id.to_string()))?;
    let status = run.summary();
    if status.state() != RunState::Succeeded {
        return Err(ExtendError::NotSucceeded {
            id: id.to_string(),
            state: state_name(status.state()),
        });
    }
    if let Some(study) = study::holding(&coordinator.studies, id) {
        return Err(ExtendError::InStudy {
            run: id.to_string(),
            study: study.id.clone(),
        });
    }
    let mut extended = status.spec.clone().unwrap_or_default();
    let candidates = extended.candidates;
    if more == 0 || !more.is_multiple_of(u64::from(candidates.max(1))) {
        return Err(ExtendError::Evaluations { more, candidates });
    }
    extended.evaluations = extended.evaluations.saturating_add(more);
    let search = spec::check(&extended).map_err(ExtendError::Spec)?;
    pause_points::point(pause_points::EXTEND_CHECKED).await;
    let reservation = coordinator.reserve(1)?;
    let accepted = reopen(coordinator, &status.bundle_hash).await?;
    let rounds = coordinator.store.load_rounds(id, 0)?;
    let total_rounds = spec::rounds(&extended);
    let stored = extended.clone();
    let reopened = run.reopen(|r| {
        r.spec = Some(extended);
        r.total_rounds = total_rounds;
        r.rounds = rounds;
        r.error.clear();
    });
    if !reopened {
        let state = run.peek(|r| r.state());
        return Err(ExtendError::NotSucceeded {
            id: id.to_string(),
            state: state_name(state),
        });
    }
    if let Err(error) = coordinator.store.extend_run(id, &stored, total_rounds) {
        // Back as it was: succeeded, with its old spec; the store holds that still.
        run.end(RunState::Succeeded, String::new());
        run.update(|r| {
            r.spec = status.spec.clone();
            r.total_rounds = status.total_rounds;
        });
        return Err(error.into());
    }
    tracing::info!(run = %id, evaluations = more, total_rounds, "run extended");
    let answer = run.summary();
    coordinator.launch(reservation, vec![(run, search)], &accepted);
    Ok(answer)
}

/// The run's bundle, read back from the data folder if it is not in memory.
async fn reopen(coordinator: &Arc<Coordinator>, hash: &str) -> Result<Arc<Accepted>, ExtendError> {
    let reading = coordinator.clone();
    let owned = hash.to_string();
    tokio::task::spawn_blocking(move || reading.bundles.reopen(&owned))
        .await
        .map_err(ExtendError::Interrupted)?
        .map_err(|source| ExtendError::Bundle {
            hash: hash.to_string(),
            source: Box::new(source),
        })
}
