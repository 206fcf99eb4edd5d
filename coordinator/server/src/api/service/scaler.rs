//! `externalscaler.ExternalScaler`, KEDA's external scaler interface, over the coordinator's
//! [`Demand`]: whether any run is unfinished (IsActive, and StreamIsActive, which pushes each
//! change), the metric and its target per worker (GetMetricSpec), and the metric's value
//! (GetMetrics). Served on the plaintext probe port only, without a token: KEDA sends none, and
//! all it learns is the two counts.
//!
//! A missing or bad `slotsPerWorker` is INVALID_ARGUMENT, an unknown metric NOT_FOUND
//! ([`super::refusals`]).

use crate::coordinator::Coordinator;
use crate::runs::demand::{self, Demand};
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::{Semaphore, mpsc, watch};
use tokio_stream::wrappers::ReceiverStream;
use tonic::{Request, Response, Status};
use trot_proto::externalscaler::external_scaler_server::ExternalScaler;
use trot_proto::externalscaler::{
    GetMetricSpecResponse, GetMetricsRequest, GetMetricsResponse, IsActiveResponse, MetricSpec,
    MetricValue, ScaledObjectRef,
};

/// How often a StreamIsActive stream checks whether the answer changed: the longest a change
/// waits before it is pushed.
pub const ACTIVITY_CHECK: Duration = Duration::from_secs(1);

/// Most StreamIsActive streams open at once: KEDA holds one per ScaledObject, and the probe port
/// takes no token, so that anyone reaching it could otherwise open streams without end.
pub const MAX_ACTIVITY_STREAMS: usize = 64;

pub struct Scaler {
    coordinator: Arc<Coordinator>,
    /// Turns true when the coordinator stops: StreamIsActive streams then end, so that they do
    /// not hold the server open for its whole grace.
    stopping: watch::Receiver<bool>,
    /// A permit per open StreamIsActive stream.
    streams: Arc<Semaphore>,
}

impl Scaler {
    /// The demand for the kind of worker `object` scales.
    fn demand_of(&self, object: &ScaledObjectRef) -> Result<Demand, Status> {
        let kind = demand::worker_kind(&object.scaler_metadata)?;
        Ok(Demand::of(&self.coordinator.runs, &kind))
    }

    pub fn new(coordinator: Arc<Coordinator>, stopping: watch::Receiver<bool>) -> Scaler {
        Scaler {
            coordinator,
            stopping,
            streams: Arc::new(Semaphore::new(MAX_ACTIVITY_STREAMS)),
        }
    }
}

#[tonic::async_trait]
impl ExternalScaler for Scaler {
    async fn is_active(
        &self,
        request: Request<ScaledObjectRef>,
    ) -> Result<Response<IsActiveResponse>, Status> {
        Ok(Response::new(IsActiveResponse {
            result: self.demand_of(request.get_ref())?.is_active(),
        }))
    }

    type StreamIsActiveStream = ReceiverStream<Result<IsActiveResponse, Status>>;

    /// The current answer at once, then each change, checked every [`ACTIVITY_CHECK`], until
    /// the client goes away or the coordinator stops.
    async fn stream_is_active(
        &self,
        request: Request<ScaledObjectRef>,
    ) -> Result<Response<Self::StreamIsActiveStream>, Status> {
        let kind = demand::worker_kind(&request.get_ref().scaler_metadata)?;
        let permit = self.streams.clone().try_acquire_owned().map_err(|_| {
            Status::resource_exhausted(format!(
                "{MAX_ACTIVITY_STREAMS} StreamIsActive streams are open, the most at once: \
                 close one, or ask IsActive"
            ))
        })?;
        let (answers, stream) = mpsc::channel(1);
        let coordinator = self.coordinator.clone();
        let mut stopping = self.stopping.clone();
        tokio::spawn(async move {
            let _permit = permit;
            let mut told = None;
            loop {
                let active = Demand::of(&coordinator.runs, &kind).is_active();
                if told != Some(active) {
                    let answer = IsActiveResponse { result: active };
                    if answers.send(Ok(answer)).await.is_err() {
                        return;
                    }
                    told = Some(active);
                }
                tokio::select! {
                    () = tokio::time::sleep(ACTIVITY_CHECK) => {}
                    () = answers.closed() => return,
                    _ = stopping.wait_for(|stopping| *stopping) => return,
                }
            }
        });
        Ok(Response::new(ReceiverStream::new(stream)))
    }

    async fn get_metric_spec(
        &self,
        request: Request<ScaledObjectRef>,
    ) -> Result<Response<GetMetricSpecResponse>, Status> {
        let slots = demand::slots_per_worker(&request.into_inner().scaler_metadata)?;
        Ok(Response::new(GetMetricSpecResponse {
            metric_specs: vec![MetricSpec {
                metric_name: demand::METRIC.into(),
                target_size: slots.into(),
                target_size_float: slots.into(),
            }],
        }))
    }

    async fn get_metrics(
        &self,
        request: Request<GetMetricsRequest>,
    ) -> Result<Response<GetMetricsResponse>, Status> {
        let request = request.into_inner();
        demand::check_metric(&request.metric_name)?;
        let object = request.scaled_object_ref.unwrap_or_default();
        let outstanding = self.demand_of(&object)?.outstanding_candidates;
        Ok(Response::new(GetMetricsResponse {
            metric_values: vec![MetricValue {
                metric_name: demand::METRIC.into(),
                metric_value: i64::try_from(outstanding).unwrap_or(i64::MAX),
                metric_value_float: outstanding as f64,
            }],
        }))
    }
}
