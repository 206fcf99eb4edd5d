//! The worker's session with the coordinator: dial, take candidates, send distances back.
//!
//! One bidirectional stream per connection: Hello (name, slots, protocol version), then a
//! work request for every free slot; each task's result frees its slot and asks for the next,
//! and heartbeats go out in between. Each task's robot comes from the bundle cache
//! (`bundle_cache`: fetched by hash over this connection the first time) and its episode runs
//! on the simulation threads (`pool`). When the coordinator goes away the worker reconnects with capped
//! exponential backoff; only a refusal that retrying cannot mend ends it ([`AgentError`]).

use crate::bundle_cache::BundleCache;
pub use crate::bundle_cache::CacheFolderError;
use crate::pack::PackedBundle;
use crate::pool::SimulationPool;
use std::path::PathBuf;
use std::time::Duration;
use tokio::sync::mpsc as async_mpsc;
use tokio_stream::wrappers::UnboundedReceiverStream;
use trot_proto::auth::PresentToken;
use trot_proto::dial::DialError;
use trot_proto::worker_service_client::WorkerServiceClient;
use trot_proto::{self as proto, coordinator_message, worker_message};

/// Time between heartbeats when the coordinator does not say.
const HEARTBEAT: Duration = Duration::from_secs(2);
const FIRST_RETRY: Duration = Duration::from_millis(100);
const LAST_RETRY: Duration = Duration::from_secs(5);

#[derive(Debug, Clone)]
pub struct WorkerConfig {
    /// The coordinator's URL, e.g. `http://127.0.0.1:50051`.
    pub coordinator: String,
    pub name: String,
    pub slots: u32,
    /// Where fetched bundles are unpacked (made private to this user: mode 0700).
    pub cache: PathBuf,
    /// The bearer token the coordinator requires of workers, if any.
    pub token: Option<String>,
    /// TLS files, for an `https://` coordinator.
    pub tls: trot_proto::dial::ClientTls,
}

/// Why the worker stopped: what retrying cannot mend.
#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    /// The coordinator's URL or the TLS files are unusable ([`DialError::Invalid`]).
    #[error(transparent)]
    Dial(DialError),
    /// The coordinator turned the worker away: a wrong or missing token, another protocol
    /// version, a malformed hello.
    #[error("the coordinator refused this worker")]
    Refused(#[source] tonic::Status),
    /// The simulation threads could not be started.
    #[error("starting the simulation threads")]
    Threads(#[source] std::io::Error),
    /// The bundle cache folder cannot be this user's alone.
    #[error(transparent)]
    Cache(CacheFolderError),
}

/// Runs the worker until `shutdown` resolves; reconnects whenever the stream is lost. Fails
/// only on an [`AgentError`], which retrying cannot mend.
pub async fn run(
    config: WorkerConfig,
    shutdown: impl std::future::Future<Output = ()>,
) -> Result<(), AgentError> {
    let pool = SimulationPool::start(config.slots.max(1) as usize).map_err(AgentError::Threads)?;
    let bundles = BundleCache::open(config.cache.clone()).map_err(AgentError::Cache)?;
    tokio::pin!(shutdown);
    let mut retry = FIRST_RETRY;
    loop {
        let session = serve_one_connection(&config, &pool, &bundles);
        tokio::select! {
            _ = &mut shutdown => return Ok(()),
            outcome = session => match outcome {
                Ok(()) => {
                    tracing::warn!("the coordinator closed the stream; reconnecting");
                    retry = FIRST_RETRY;
                }
                Err(SessionError::Fatal(error)) => return Err(error),
                Err(SessionError::Lost(lost)) => {
                    tracing::warn!(coordinator = %config.coordinator, "{lost}; retrying in {retry:?}");
                }
            },
        }
        tokio::select! {
            _ = &mut shutdown => return Ok(()),
            _ = tokio::time::sleep(retry) => {}
        }
        retry = (retry * 2).min(LAST_RETRY);
    }
}

/// How one connection ended, if not by the coordinator closing the stream.
enum SessionError {
    /// Retrying cannot help: the worker stops.
    Fatal(AgentError),
    /// The connection failed or dropped: dial again.
    Lost(ConnectionLost),
}

/// Why a connection to the coordinator was lost (logged, then dialled again).
#[derive(Debug, thiserror::Error)]
enum ConnectionLost {
    #[error(transparent)]
    Unreachable(DialError),
    #[error("the stream broke: {0}")]
    Stream(tonic::Status),
    #[error("no welcome from the coordinator")]
    NoWelcome,
    #[error("the stream closed")]
    Closed,
}

impl From<ConnectionLost> for SessionError {
    fn from(lost: ConnectionLost) -> SessionError {
        SessionError::Lost(lost)
    }
}

/// A status from the stream: a refusal ends the worker, anything else is a lost connection.
impl From<tonic::Status> for SessionError {
    fn from(status: tonic::Status) -> SessionError {
        match status.code() {
            tonic::Code::FailedPrecondition
            | tonic::Code::InvalidArgument
            | tonic::Code::Unauthenticated => SessionError::Fatal(AgentError::Refused(status)),
            _ => SessionError::Lost(ConnectionLost::Stream(status)),
        }
    }
}

impl From<DialError> for SessionError {
    fn from(error: DialError) -> SessionError {
        match error {
            DialError::Invalid(_) => SessionError::Fatal(AgentError::Dial(error)),
            DialError::Unreachable(_) => SessionError::Lost(ConnectionLost::Unreachable(error)),
        }
    }
}

async fn serve_one_connection(
    config: &WorkerConfig,
    pool: &SimulationPool,
    bundles: &BundleCache,
) -> Result<(), SessionError> {
    let channel = trot_proto::dial::dial(&config.coordinator, &config.tls).await?;
    let mut client =
        WorkerServiceClient::with_interceptor(channel, PresentToken(config.token.clone()))
            .max_decoding_message_size(trot_proto::limits::MAX_MESSAGE_BYTES);
    let (outbox, outbox_rx) = async_mpsc::unbounded_channel();
    let send = |kind| {
        outbox
            .send(proto::WorkerMessage { kind: Some(kind) })
            .map_err(|_| ConnectionLost::Closed)
    };
    send(worker_message::Kind::Hello(proto::Hello {
        name: config.name.clone(),
        slots: config.slots,
        protocol_version: trot_proto::PROTOCOL_VERSION,
        version: env!("CARGO_PKG_VERSION").into(),
    }))?;
    let mut inbox = client
        .attach(UnboundedReceiverStream::new(outbox_rx))
        .await?
        .into_inner();
    let heartbeat = match inbox.message().await? {
        Some(proto::CoordinatorMessage {
            kind: Some(coordinator_message::Kind::Welcome(welcome)),
        }) => {
            tracing::info!("joined as {}", welcome.worker_id);
            match welcome.heartbeat_interval_ms {
                0 => HEARTBEAT,
                ms => Duration::from_millis(u64::from(ms)),
            }
        }
        _ => return Err(ConnectionLost::NoWelcome.into()),
    };
    send(worker_message::Kind::WorkRequest(proto::WorkRequest {
        slots: config.slots,
    }))?;

    let (results, mut results_rx) = async_mpsc::unbounded_channel::<proto::TaskResult>();
    let mut heartbeat = tokio::time::interval(heartbeat);
    loop {
        tokio::select! {
            message = inbox.message() => {
                let Some(message) = message? else { return Ok(()) };
                match message.kind {
                    Some(coordinator_message::Kind::Task(task)) => {
                        let hash = &task.bundle_hash;
                        let fetch = async || {
                            let request = proto::FetchBundleRequest { hash: hash.clone() };
                            let bundle = client.fetch_bundle(request).await?.into_inner();
                            Ok(PackedBundle::from(bundle))
                        };
                        let model = bundles.model(hash, fetch).await;
                        pool.submit(task, model, results.clone());
                    }
                    Some(coordinator_message::Kind::Cancel(cancel)) => pool.cancel(&cancel.task_ids),
                    _ => {}
                }
            }
            Some(result) = results_rx.recv() => {
                send(worker_message::Kind::Result(result))?;
                send(worker_message::Kind::WorkRequest(proto::WorkRequest { slots: 1 }))?;
            }
            _ = heartbeat.tick() => send(worker_message::Kind::Heartbeat(proto::Heartbeat {}))?,
        }
    }
}
