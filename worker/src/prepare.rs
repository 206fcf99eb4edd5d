//! Readies each task for the simulation threads off the worker's message loop: its robot model
//! comes from the bundle cache (fetched over the connection the first time, then built), and
//! the task goes to the pool with it. Tasks are readied one at a time, in the order they came,
//! so that a bundle is fetched and unpacked once; meanwhile the message loop keeps sending
//! heartbeats, so a large bundle or a slow build costs the worker none of its leases.

use crate::bundle_cache::BundleCache;
use crate::pack::PackedBundle;
use crate::pool::{Session, SimulationPool};
use std::sync::Arc;
use tokio::sync::mpsc;
use tonic::transport::Channel;
use tracing::{Instrument, Span};
use trot_proto as proto;
use trot_proto::auth::PresentToken;
use trot_proto::worker_service_client::WorkerServiceClient;

/// The client a worker fetches bundles with: its connection, with its token.
pub(crate) type Client =
    WorkerServiceClient<tonic::service::interceptor::InterceptedService<Channel, PresentToken>>;

/// One connection's task readier; dropping it stops readying (a fetch in progress is dropped).
pub(crate) struct Preparer {
    tasks: mpsc::UnboundedSender<(proto::Task, Span)>,
    readying: tokio::task::JoinHandle<()>,
}

impl Preparer {
    /// Starts readying the tasks passed to [`Preparer::prepare`]; their results go to `session`.
    pub(crate) fn start(
        client: Client,
        bundles: Arc<BundleCache>,
        pool: Arc<SimulationPool>,
        session: Session,
    ) -> Preparer {
        let (tasks, mut queue) = mpsc::unbounded_channel::<(proto::Task, Span)>();
        let readying = tokio::spawn(async move {
            while let Some((task, span)) = queue.recv().await {
                let hash = task.bundle_hash.clone();
                let fetch = async || {
                    let request = proto::FetchBundleRequest { hash: hash.clone() };
                    let bundle = client.clone().fetch_bundle(request).await?.into_inner();
                    Ok(PackedBundle::from(bundle))
                };
                let model = bundles.model(&hash, fetch).instrument(span.clone()).await;
                pool.submit(task, model, &session, span);
            }
        });
        Preparer { tasks, readying }
    }

    /// Queues `task` to be readied and simulated. What is logged about it, here and on its
    /// simulation thread, is in a span of its own (run, round, candidate, task id) inside the
    /// current one (the worker's).
    pub(crate) fn prepare(&self, task: proto::Task) {
        let span = tracing::info_span!(
            "task",
            run = %task.run_id,
            round = task.round,
            candidate = task.candidate,
            // A string: JSON numbers past 2^53 lose digits in many readers.
            task = %task.task_id
        );
        self.tasks.send((task, span)).ok();
    }
}

impl Drop for Preparer {
    fn drop(&mut self) {
        self.readying.abort();
    }
}
