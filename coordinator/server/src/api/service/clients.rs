//! `trot.v1.TrotService`: create, get, list, watch, cancel, extend and delete runs; upload,
//! list and delete robot bundles; list workers and clear their fences. Its study calls are in
//! [`super::studies`], its Backup in [`super::backups`], its trial calls in [`super::trials`];
//! deletions are [`crate::coordinator::deletion`]'s.
//!
//! A create's unset spec fields take their defaults ([`spec::resolve`]) before anything is
//! checked. Every request is checked before anything changes: a bad spec or bundle, or a
//! ListRuns or ListBundles page size or token, is INVALID_ARGUMENT naming the field, an
//! unknown run NOT_FOUND, and so is a bundle hash the coordinator does not hold and a worker
//! name that holds no fence. ListRuns answers a page of summaries ([`crate::runs::listing`]);
//! WatchRun sends the run whole, then only what changed ([`crate::runs::updates`]).

use super::{backups, studies, trials};
use crate::coordinator::Coordinator;
use crate::coordinator::deletion::{self, Deleted};
use crate::coordinator::extension;
use crate::dispatch::fences::Unfence;
use crate::runs::handle::RunHandle;
use crate::runs::{history, listing, updates};
use crate::spec;
use crate::storage::store::StoreError;
use std::pin::Pin;
use std::sync::Arc;
use tokio_stream::wrappers::ReceiverStream;
use tokio_stream::{Stream, StreamExt};
use tonic::{Request, Response, Status};
use trot_proto as proto;
use trot_proto::trot_service_server::TrotService;

pub struct Clients {
    pub coordinator: Arc<Coordinator>,
}

impl Clients {
    fn run(&self, id: &str) -> Result<Arc<RunHandle>, Status> {
        self.coordinator
            .runs
            .get(id)
            .ok_or_else(|| Status::not_found(format!("no run with id '{id}'")))
    }

    /// The run whole, its rounds read from the store if it has ended.
    fn whole(&self, run: &RunHandle) -> Result<proto::Run, Status> {
        history::whole(run, &self.coordinator.store).map_err(unreadable)
    }
}

/// A run's rounds that the store could not read.
fn unreadable(error: StoreError) -> Status {
    Status::internal(format!(
        "the store could not read the run's rounds: {error}"
    ))
}

fn deleted(deleted: Deleted) -> proto::DeleteResponse {
    proto::DeleteResponse {
        run_ids: deleted.runs,
        study_id: deleted.study.unwrap_or_default(),
        bundles_removed: deleted.bundles,
    }
}

type RunUpdateStream = Pin<Box<dyn Stream<Item = Result<proto::RunUpdate, Status>> + Send>>;

#[tonic::async_trait]
impl TrotService for Clients {
    async fn create_run(
        &self,
        request: Request<proto::CreateRunRequest>,
    ) -> Result<Response<proto::Run>, Status> {
        let request = request.into_inner();
        let mut spec = spec::resolve(request.spec.unwrap_or_default());
        let search = spec::check(&spec)?;
        let reservation = self.coordinator.reserve(1)?;
        let bundle = self
            .coordinator
            .robot_bundle(request.bundle, request.robot)
            .await?;
        spec::check_initial_gait(&spec, &bundle.accepted.bounds)?;
        spec::name_robot(&mut spec, &bundle.accepted.robot);
        let run = Coordinator::new_run(spec, &bundle.hash);
        self.coordinator
            .store
            .insert_run(&run.status())
            .map_err(|e| Status::internal(format!("the store could not record the run: {e}")))?;
        self.coordinator
            .launch(reservation, vec![(run.clone(), search)], &bundle.accepted);
        let id = &run.id;
        tracing::info!(run = %id, "run created");
        Ok(Response::new(run.status()))
    }

    async fn get_run(
        &self,
        request: Request<proto::GetRunRequest>,
    ) -> Result<Response<proto::Run>, Status> {
        let run = self.run(&request.into_inner().id)?;
        Ok(Response::new(self.whole(&run)?))
    }

    async fn list_runs(
        &self,
        request: Request<proto::ListRunsRequest>,
    ) -> Result<Response<proto::ListRunsResponse>, Status> {
        let page = listing::page(&self.coordinator.runs, request.get_ref())?;
        Ok(Response::new(page))
    }

    type WatchRunStream = RunUpdateStream;

    async fn watch_run(
        &self,
        request: Request<proto::GetRunRequest>,
    ) -> Result<Response<Self::WatchRunStream>, Status> {
        let run = self.run(&request.into_inner().id)?;
        let updates = updates::watch(run, self.coordinator.store.clone());
        let stream = ReceiverStream::new(updates).map(|update| update.map_err(unreadable));
        Ok(Response::new(Box::pin(stream)))
    }

    async fn cancel_run(
        &self,
        request: Request<proto::GetRunRequest>,
    ) -> Result<Response<proto::Run>, Status> {
        let run = self.run(&request.into_inner().id)?;
        if run.cancel() {
            run.ended().await;
        }
        Ok(Response::new(self.whole(&run)?))
    }

    async fn extend_run(
        &self,
        request: Request<proto::ExtendRunRequest>,
    ) -> Result<Response<proto::Run>, Status> {
        let request = request.into_inner();
        let run = extension::extend(&self.coordinator, &request.id, request.evaluations).await?;
        Ok(Response::new(run))
    }

    async fn upload_bundle(
        &self,
        request: Request<proto::Bundle>,
    ) -> Result<Response<proto::UploadBundleResponse>, Status> {
        let uploaded = self.coordinator.upload_bundle(request.into_inner()).await?;
        Ok(Response::new(uploaded))
    }

    async fn list_bundles(
        &self,
        request: Request<proto::ListBundlesRequest>,
    ) -> Result<Response<proto::ListBundlesResponse>, Status> {
        let page = listing::bundles_page(&self.coordinator.store, request.get_ref())?;
        Ok(Response::new(page))
    }

    async fn delete_bundle(
        &self,
        request: Request<proto::DeleteBundleRequest>,
    ) -> Result<Response<proto::DeleteResponse>, Status> {
        let done = deletion::delete_bundle(&self.coordinator, &request.into_inner().hash).await?;
        Ok(Response::new(deleted(done)))
    }

    async fn create_study(
        &self,
        request: Request<proto::CreateStudyRequest>,
    ) -> Result<Response<proto::Study>, Status> {
        studies::create(&self.coordinator, request.into_inner())
            .await
            .map(Response::new)
    }

    async fn get_study(
        &self,
        request: Request<proto::GetStudyRequest>,
    ) -> Result<Response<proto::Study>, Status> {
        studies::get(&self.coordinator, &request.into_inner().id).map(Response::new)
    }

    async fn list_studies(
        &self,
        _request: Request<proto::ListStudiesRequest>,
    ) -> Result<Response<proto::ListStudiesResponse>, Status> {
        Ok(Response::new(studies::list(&self.coordinator)))
    }

    type WatchStudyStream = studies::StudyStream;

    async fn watch_study(
        &self,
        request: Request<proto::GetStudyRequest>,
    ) -> Result<Response<Self::WatchStudyStream>, Status> {
        studies::watch(&self.coordinator, &request.into_inner().id).map(Response::new)
    }

    async fn cancel_study(
        &self,
        request: Request<proto::GetStudyRequest>,
    ) -> Result<Response<proto::Study>, Status> {
        studies::cancel(&self.coordinator, &request.into_inner().id)
            .await
            .map(Response::new)
    }

    async fn list_workers(
        &self,
        _request: Request<proto::ListWorkersRequest>,
    ) -> Result<Response<proto::ListWorkersResponse>, Status> {
        Ok(Response::new(proto::ListWorkersResponse {
            workers: self.coordinator.workers(),
        }))
    }

    async fn list_trials(
        &self,
        request: Request<proto::ListTrialsRequest>,
    ) -> Result<Response<proto::ListTrialsResponse>, Status> {
        trials::list(&self.coordinator, request.into_inner()).map(Response::new)
    }

    async fn approve_trial(
        &self,
        request: Request<proto::TrialRequest>,
    ) -> Result<Response<proto::Trial>, Status> {
        trials::approve(&self.coordinator, request.into_inner()).map(Response::new)
    }

    async fn reject_trial(
        &self,
        request: Request<proto::RejectTrialRequest>,
    ) -> Result<Response<proto::Trial>, Status> {
        trials::reject(&self.coordinator, request.into_inner()).map(Response::new)
    }

    async fn set_trial_fitness(
        &self,
        request: Request<proto::SetTrialFitnessRequest>,
    ) -> Result<Response<proto::Trial>, Status> {
        trials::set_fitness(&self.coordinator, request.into_inner()).map(Response::new)
    }

    async fn clear_fences(
        &self,
        request: Request<proto::ClearFencesRequest>,
    ) -> Result<Response<proto::ClearFencesResponse>, Status> {
        let request = request.into_inner();
        let which = Unfence::of(&request.name, request.all)?;
        let cleared = self.coordinator.scheduler.unfence(&which)?;
        tracing::info!(fences = cleared.len(), "fences cleared by a client");
        let cleared = cleared
            .into_iter()
            .map(|c| proto::clear_fences_response::Cleared {
                name: c.key.name,
                fingerprint: c.key.fingerprint,
                reason: c.reason,
            })
            .collect();
        Ok(Response::new(proto::ClearFencesResponse { cleared }))
    }

    async fn delete_run(
        &self,
        request: Request<proto::DeleteRunRequest>,
    ) -> Result<Response<proto::DeleteResponse>, Status> {
        let done = deletion::delete_run(&self.coordinator, &request.into_inner().id).await?;
        Ok(Response::new(deleted(done)))
    }

    async fn delete_study(
        &self,
        request: Request<proto::DeleteStudyRequest>,
    ) -> Result<Response<proto::DeleteResponse>, Status> {
        let done = deletion::delete_study(&self.coordinator, &request.into_inner().id).await?;
        Ok(Response::new(deleted(done)))
    }

    type BackupStream = backups::BackupStream;

    async fn backup(
        &self,
        _request: Request<proto::BackupRequest>,
    ) -> Result<Response<Self::BackupStream>, Status> {
        backups::start(&self.coordinator).await.map(Response::new)
    }
}
