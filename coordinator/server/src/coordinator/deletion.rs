//! Deleting finished runs and studies: from the store (one transaction each), from the
//! registry (GetRun and ListRuns stop knowing them) and, where no run uses their robot bundle
//! any more, the bundle from memory and the data folder. And deleting an uploaded bundle.
//!
//! Only what has ended can go: a queued or running run is refused, naming its state (cancel it
//! first), and so is a study any of whose runs is unfinished. A run of a study is refused on
//! its own, naming the study: a study's report and status are of all its runs, so its runs go
//! together, with `trot study delete`. An uploaded bundle goes only once no stored run or
//! study names it: a run keeps its robot for as long as it is kept, so that it can be resumed,
//! replayed and re-evaluated.

use crate::coordinator::Coordinator;
use crate::pause_points;
use crate::runs::handle::RunHandle;
use crate::runs::study;
use crate::storage::bundles::Removal;
use crate::storage::store::{BundleUsers, StoreError};
use std::collections::BTreeSet;
use trot_proto::states::is_finished;
use trot_proto::states::state_name;

/// What a deletion removed.
#[derive(Debug, Default, PartialEq)]
pub struct Deleted {
    pub runs: Vec<String>,
    /// The study, for a study's deletion.
    pub study: Option<String>,
    /// Bundles no run uses any more, removed from the data folder.
    pub bundles: Vec<String>,
}

/// Why a deletion was refused or failed; nothing was deleted.
#[derive(Debug, thiserror::Error)]
pub enum DeleteError {
    #[error("no run with id '{0}'")]
    UnknownRun(String),
    #[error("no study with id '{0}'")]
    UnknownStudy(String),
    #[error(
        "run {id} is {state}: only a finished run can be deleted (cancel it with `trot run \
         cancel {id}`, or wait for it to end)"
    )]
    RunUnfinished { id: String, state: &'static str },
    #[error(
        "run {run} belongs to study {study}: a study's runs are deleted together, with `trot \
         study delete {study}`"
    )]
    InStudy { run: String, study: String },
    #[error(
        "study {study} has run {run} {state}: only a finished study can be deleted (cancel it \
         with `trot study cancel {study}`, or wait for it to end)"
    )]
    StudyUnfinished {
        study: String,
        run: String,
        state: &'static str,
    },
    #[error(
        "no uploaded bundle with hash '{0}' (ListBundles and `trot robot list` show them; a \
         bundle sent with a run goes with its last run)"
    )]
    UnknownBundle(String),
    #[error("bundle {hash} is used by {users}: delete them first, and the bundle after")]
    BundleInUse { hash: String, users: String },
    #[error("the store could not delete it: {0}")]
    Store(#[from] StoreError),
}

/// The bundle of `run` if it has ended, else its state's name.
fn ended(run: &RunHandle) -> Result<String, &'static str> {
    run.peek(|r| {
        if is_finished(r) {
            Ok(r.bundle_hash.clone())
        } else {
            Err(state_name(r.state()))
        }
    })
}

/// Deletes the finished run `id`, which belongs to no study.
pub async fn delete_run(coordinator: &Coordinator, id: &str) -> Result<Deleted, DeleteError> {
    let removal = coordinator.bundles.removal().await;
    pause_points::point(pause_points::DELETE_LOCKED).await;
    let run = coordinator
        .runs
        .get(id)
        .ok_or_else(|| DeleteError::UnknownRun(id.to_string()))?;
    let bundle = ended(&run).map_err(|state| DeleteError::RunUnfinished {
        id: id.to_string(),
        state,
    })?;
    if let Some(study) = study::holding(&coordinator.studies, id) {
        return Err(DeleteError::InStudy {
            run: id.to_string(),
            study: study.id.clone(),
        });
    }
    coordinator.store.delete_run(id)?;
    coordinator.runs.remove(id);
    coordinator.trials.remove(id);
    tracing::info!(run = %id, "run deleted");
    Ok(Deleted {
        runs: vec![id.to_string()],
        study: None,
        bundles: prune(coordinator, BTreeSet::from([bundle]), &removal),
    })
}

/// Deletes the study `id` and all its runs, every one of which has ended.
pub async fn delete_study(coordinator: &Coordinator, id: &str) -> Result<Deleted, DeleteError> {
    let removal = coordinator.bundles.removal().await;
    let study = coordinator
        .studies
        .get(id)
        .ok_or_else(|| DeleteError::UnknownStudy(id.to_string()))?;
    let mut bundles = BTreeSet::from([study.bundle_hash.clone()]);
    for member in &study.runs {
        let Some(run) = coordinator.runs.get(&member.run_id) else {
            continue;
        };
        let bundle = ended(&run).map_err(|state| DeleteError::StudyUnfinished {
            study: id.to_string(),
            run: member.run_id.clone(),
            state,
        })?;
        bundles.insert(bundle);
    }
    let runs: Vec<String> = study.runs.iter().map(|m| m.run_id.clone()).collect();
    coordinator.store.delete_study(id, &runs)?;
    for run in &runs {
        coordinator.runs.remove(run);
        coordinator.trials.remove(run);
    }
    coordinator.studies.remove(id);
    tracing::info!(study = %id, runs = runs.len(), "study deleted");
    Ok(Deleted {
        runs,
        study: Some(id.to_string()),
        bundles: prune(coordinator, bundles, &removal),
    })
}

/// How many of the runs and studies using a bundle a refusal names.
const USERS_NAMED: usize = 5;

/// Deletes the uploaded bundle `hash`, which no stored run or study names.
pub async fn delete_bundle(coordinator: &Coordinator, hash: &str) -> Result<Deleted, DeleteError> {
    let removal = coordinator.bundles.removal().await;
    let users = coordinator.store.bundle_users(hash, USERS_NAMED)?;
    if !users.is_empty() {
        return Err(DeleteError::BundleInUse {
            hash: hash.to_string(),
            users: named(&users),
        });
    }
    if !coordinator.store.delete_upload(hash)? {
        return Err(DeleteError::UnknownBundle(hash.to_string()));
    }
    tracing::info!(bundle = %hash, "uploaded bundle deleted");
    Ok(Deleted {
        bundles: prune(coordinator, BTreeSet::from([hash.to_string()]), &removal),
        ..Deleted::default()
    })
}

/// The runs and studies of `users` as a refusal names them: "runs a, b and study s".
fn named(users: &BundleUsers) -> String {
    let group = |noun: &str, ids: &[String]| {
        let more = if ids.len() == USERS_NAMED {
            " (and maybe more)"
        } else {
            ""
        };
        match ids.len() {
            0 => None,
            1 => Some(format!("{noun} {}", ids[0])),
            _ => Some(format!("{noun}s {}{more}", ids.join(", "))),
        }
    };
    [group("run", &users.runs), group("study", &users.studies)]
        .into_iter()
        .flatten()
        .collect::<Vec<_>>()
        .join(" and ")
}

/// Removes those of `bundles` that no stored run or study names any more; returns them. A
/// bundle that cannot be checked or removed stays (logged): the sweep when the coordinator
/// next opens removes it.
fn prune(coordinator: &Coordinator, bundles: BTreeSet<String>, removal: &Removal) -> Vec<String> {
    let mut removed = Vec::new();
    for hash in bundles {
        let outcome = match coordinator.store.bundle_in_use(&hash) {
            Ok(true) => continue,
            Ok(false) => coordinator
                .bundles
                .remove(&hash, removal)
                .map_err(|e| e.to_string()),
            Err(e) => Err(e.to_string()),
        };
        match outcome {
            Ok(()) => {
                tracing::info!(bundle = %hash, "bundle removed: no run uses it");
                removed.push(hash);
            }
            Err(e) => tracing::warn!(bundle = %hash, "an unused bundle stays for now: {e}"),
        }
    }
    removed
}
