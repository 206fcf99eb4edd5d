//! `trot.v1.TrotService`: create, get, list, watch and cancel runs; list workers.
//!
//! Every request is checked before anything changes: a bad spec or bundle is
//! INVALID_ARGUMENT naming the field, an unknown run NOT_FOUND.

use super::Coordinator;
use crate::run::{RunHandle, is_finished};
use crate::spec;
use std::pin::Pin;
use std::sync::Arc;
use tokio::sync::mpsc;
use tokio_stream::Stream;
use tokio_stream::wrappers::ReceiverStream;
use tonic::{Request, Response, Status};
use trot_proto::trot_service_server::TrotService;
use trot_proto::{self as proto, RunState};
use trot_worker::PackedBundle;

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
}

type RunStream = Pin<Box<dyn Stream<Item = Result<proto::Run, Status>> + Send>>;

#[tonic::async_trait]
impl TrotService for Clients {
    async fn create_run(
        &self,
        request: Request<proto::CreateRunRequest>,
    ) -> Result<Response<proto::Run>, Status> {
        let request = request.into_inner();
        let spec = request
            .spec
            .ok_or_else(|| Status::invalid_argument("spec: missing"))?;
        let mutation = spec::check(&spec)?;
        let unfinished = self
            .coordinator
            .runs
            .list()
            .iter()
            .filter(|r| !is_finished(&r.status()))
            .count();
        if unfinished >= self.coordinator.max_runs {
            return Err(Status::resource_exhausted(format!(
                "{unfinished} runs are unfinished, the most this coordinator takes \
                 (--max-runs {}): wait for some to end or cancel them",
                self.coordinator.max_runs
            )));
        }
        let bundle = request
            .bundle
            .ok_or_else(|| Status::invalid_argument("bundle: missing (the robot's files)"))?;
        let packed = PackedBundle::from(bundle);
        packed
            .check(None)
            .map_err(|e| Status::invalid_argument(e.to_string()))?;
        let coordinator = self.coordinator.clone();
        let (hash, accepted) =
            tokio::task::spawn_blocking(move || coordinator.bundles.accept(packed))
                .await
                .map_err(|e| Status::internal(e.to_string()))?
                .map_err(|e| Status::invalid_argument(format!("bundle: {e}")))?;

        let rounds = spec::rounds(&spec);
        let id = uuid::Uuid::new_v4().simple().to_string()[..12].to_string();
        let run = RunHandle::new(proto::Run {
            id: id.clone(),
            spec: Some(spec.clone()),
            bundle_hash: hash.clone(),
            state: RunState::Queued as i32,
            total_rounds: rounds,
            best_fitness: f64::NEG_INFINITY,
            ..Default::default()
        });
        self.coordinator
            .store
            .insert_run(&run.status())
            .map_err(|e| Status::internal(format!("the store could not record the run: {e}")))?;
        self.coordinator.runs.insert(run.clone());
        self.coordinator
            .start(run.clone(), accepted.bounds.clone(), mutation);
        tracing::info!(run = %id, "run created");
        Ok(Response::new(run.status()))
    }

    async fn get_run(
        &self,
        request: Request<proto::GetRunRequest>,
    ) -> Result<Response<proto::Run>, Status> {
        Ok(Response::new(self.run(&request.into_inner().id)?.status()))
    }

    async fn list_runs(
        &self,
        _request: Request<proto::ListRunsRequest>,
    ) -> Result<Response<proto::ListRunsResponse>, Status> {
        let runs = self
            .coordinator
            .runs
            .list()
            .iter()
            .map(|r| r.status())
            .collect();
        Ok(Response::new(proto::ListRunsResponse { runs }))
    }

    type WatchRunStream = RunStream;

    async fn watch_run(
        &self,
        request: Request<proto::GetRunRequest>,
    ) -> Result<Response<Self::WatchRunStream>, Status> {
        let mut status = self.run(&request.into_inner().id)?.subscribe();
        let (events, stream) = mpsc::channel(16);
        tokio::spawn(async move {
            loop {
                let run = status.borrow_and_update().clone();
                let finished = is_finished(&run);
                if events.send(Ok(run)).await.is_err() || finished {
                    return;
                }
                if status.changed().await.is_err() {
                    return;
                }
            }
        });
        Ok(Response::new(Box::pin(ReceiverStream::new(stream))))
    }

    async fn cancel_run(
        &self,
        request: Request<proto::GetRunRequest>,
    ) -> Result<Response<proto::Run>, Status> {
        let run = self.run(&request.into_inner().id)?;
        if run.cancel() {
            let mut status = run.subscribe();
            status
                .wait_for(is_finished)
                .await
                .map_err(|e| Status::internal(e.to_string()))?;
        }
        Ok(Response::new(run.status()))
    }

    async fn list_workers(
        &self,
        _request: Request<proto::ListWorkersRequest>,
    ) -> Result<Response<proto::ListWorkersResponse>, Status> {
        Ok(Response::new(proto::ListWorkersResponse {
            workers: self.coordinator.scheduler.workers(),
        }))
    }
}
