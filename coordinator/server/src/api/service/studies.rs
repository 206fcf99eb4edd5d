//! The study calls of `trot.v1.TrotService`: create a study (all its runs at once, or none),
//! get, list, watch and cancel it.
//!
//! A study's status has one short entry per run and no rounds, so its size is bounded by its
//! run count (at most `--max-runs`, since all its runs are created at once), not by how long
//! it has run. A watch sends it when it changed, at most every [`WATCH_INTERVAL`] (and at once
//! when the study ends), so that a study of many runs is not resent after every round of each.

use crate::coordinator::Coordinator;
use crate::runs::handle;
use crate::runs::study;
use crate::spec;
use crate::storage::store::{Member, StudyRecord};
use std::pin::Pin;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::mpsc;
use tokio::time::Instant;
use tokio_stream::Stream;
use tokio_stream::wrappers::ReceiverStream;
use tonic::Status;
use trot_proto as proto;
use trot_proto::states::has_ended;

pub type StudyStream = Pin<Box<dyn Stream<Item = Result<proto::Study, Status>> + Send>>;

/// The shortest time between two messages of a study's watch (but its last).
pub const WATCH_INTERVAL: Duration = Duration::from_millis(250);

fn find(coordinator: &Coordinator, id: &str) -> Result<Arc<StudyRecord>, Status> {
    coordinator
        .studies
        .get(id)
        .ok_or_else(|| Status::not_found(format!("no study with id '{id}'")))
}

/// Checks the whole study before anything changes, then records the study and every run in
/// one transaction, then starts the runs.
pub async fn create(
    coordinator: &Arc<Coordinator>,
    request: proto::CreateStudyRequest,
) -> Result<proto::Study, Status> {
    let spec = request
        .spec
        .ok_or_else(|| Status::invalid_argument("spec: missing"))?;
    let (spec, plans) = study::plan(spec)?;
    let reservation = coordinator.reserve(plans.len())?;
    let searches = plans
        .iter()
        .map(|plan| spec::check(&plan.spec))
        .collect::<Result<Vec<_>, _>>()?;
    let bundle = coordinator
        .robot_bundle(request.bundle, request.robot)
        .await?;
    spec::check_initial_gait(&plans[0].spec, &bundle.accepted.bounds)?;
    let mut spec = spec;
    if let Some(base) = spec.base.as_mut() {
        spec::name_robot(base, &bundle.accepted.robot);
    }
    let runs: Vec<_> = plans
        .iter()
        .map(|plan| {
            let mut run = plan.spec.clone();
            spec::name_robot(&mut run, &bundle.accepted.robot);
            Coordinator::new_run(run, &bundle.hash)
        })
        .collect();
    let record = StudyRecord {
        id: uuid::Uuid::new_v4().simple().to_string()[..12].to_string(),
        spec,
        bundle_hash: bundle.hash.clone(),
        runs: plans
            .iter()
            .zip(&runs)
            .map(|(plan, run)| Member {
                run_id: run.id.clone(),
                config: plan.config,
                seed_index: plan.seed_index,
            })
            .collect(),
    };
    let statuses: Vec<proto::Run> = runs.iter().map(|r| r.status()).collect();
    coordinator
        .store
        .insert_study(&record, &statuses)
        .map_err(|e| Status::internal(format!("the store could not record the study: {e}")))?;
    let record = Arc::new(record);
    coordinator.studies.insert(&record.id, record.clone());
    let runs = runs.into_iter().zip(searches).collect();
    coordinator.launch(reservation, runs, &bundle.accepted);
    tracing::info!(study = %record.id, runs = record.runs.len(), "study created");
    Ok(record.status(&coordinator.runs))
}

pub fn get(coordinator: &Coordinator, id: &str) -> Result<proto::Study, Status> {
    Ok(find(coordinator, id)?.status(&coordinator.runs))
}

pub fn list(coordinator: &Coordinator) -> proto::ListStudiesResponse {
    proto::ListStudiesResponse {
        studies: coordinator
            .studies
            .list()
            .iter()
            .map(|s| s.status(&coordinator.runs))
            .collect(),
    }
}

/// Sends the study's status now and whenever one of its runs changed, at most every
/// [`WATCH_INTERVAL`] but at once when it ends, until all its runs have ended.
pub fn watch(coordinator: &Arc<Coordinator>, id: &str) -> Result<StudyStream, Status> {
    let record = find(coordinator, id)?;
    let runs: Vec<_> = record
        .runs
        .iter()
        .filter_map(|member| coordinator.runs.get(&member.run_id))
        .collect();
    let mut changes = handle::changes(runs);
    let coordinator = coordinator.clone();
    let (events, stream) = mpsc::channel(16);
    tokio::spawn(async move {
        let mut sent: Option<proto::Study> = None;
        let mut sent_at = Instant::now();
        let mut last = false;
        loop {
            let mut study = record.status(&coordinator.runs);
            if sent.is_some() && !has_ended(study.state()) && !last {
                tokio::time::sleep_until(sent_at + WATCH_INTERVAL).await;
                study = record.status(&coordinator.runs);
            }
            let finished = has_ended(study.state());
            if sent.as_ref() != Some(&study) {
                if events.send(Ok(study.clone())).await.is_err() {
                    return;
                }
                (sent, sent_at) = (Some(study), Instant::now());
            }
            if finished || last {
                return;
            }
            // None: every run has ended (or is gone); one last status, then the end.
            last = changes.recv().await.is_none();
        }
    });
    Ok(Box::pin(ReceiverStream::new(stream)))
}

pub async fn cancel(coordinator: &Coordinator, id: &str) -> Result<proto::Study, Status> {
    let record = find(coordinator, id)?;
    let runs: Vec<_> = record
        .runs
        .iter()
        .filter_map(|m| coordinator.runs.get(&m.run_id))
        .filter(|run| run.cancel())
        .collect();
    for run in runs {
        run.ended().await;
    }
    Ok(record.status(&coordinator.runs))
}
