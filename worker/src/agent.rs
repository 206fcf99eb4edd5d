//! The worker's session with the coordinator: dial, take candidates, send distances back.
//!
//! One bidirectional stream per connection: Hello (name, slots, protocol version, the build's
//! determinism fingerprint, and its one capability, `simulator=rapier`), then a work request for every free slot; each task's result frees
//! its slot and asks for the next (results finished together go in one `Results` message,
//! with the slots they free), and heartbeats go out in between. Each task is readied off the message loop (`prepare`:
//! its robot from the bundle cache, fetched by hash over this connection the first time) and
//! its episode runs on the simulation threads (`pool`). When the coordinator goes away, or
//! says Goodbye because it is stopping, the worker reconnects with capped exponential backoff;
//! only a refusal that retrying cannot mend ends it ([`AgentError`]).
//!
//! Told to stop, the worker asks for no more tasks and hands back at once any that still
//! arrive; it finishes the tasks it holds within its grace ([`WorkerConfig::grace`]), sending
//! their results, hands back those still unfinished then (HandBack: the coordinator issues
//! them again, no fault and no attempt counted), closes its stream and returns.

use crate::bundle_cache::BundleCache;
pub use crate::bundle_cache::CacheFolderError;
use crate::fingerprint::Fingerprint;
use crate::metrics::WorkerMetrics;
use crate::pool::{Session, SimulationPool};
use crate::prepare::{Client, Preparer};
use std::collections::HashSet;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::{mpsc as async_mpsc, watch};
use tokio_stream::wrappers::UnboundedReceiverStream;
use tracing::Instrument;
use trot_proto::auth::PresentToken;
use trot_proto::dial::DialError;
use trot_proto::worker_service_client::WorkerServiceClient;
use trot_proto::{self as proto, coordinator_message, worker_message};

/// Time between heartbeats when the coordinator does not say.
const HEARTBEAT: Duration = Duration::from_secs(2);
const FIRST_RETRY: Duration = Duration::from_millis(100);
const LAST_RETRY: Duration = Duration::from_secs(5);
/// How long a stopping worker waits for the coordinator to close the stream after its last
/// message (the sign that everything sent was read).
const CLOSE_WAIT: Duration = Duration::from_secs(1);

#[derive(Debug, Clone)]
pub struct WorkerConfig {
    /// The coordinator's URL, e.g. `http://127.0.0.1:50051`.
    pub coordinator: String,
    pub name: String,
    pub slots: u32,
    /// The determinism fingerprint announced in Hello: the coordinator gives this worker only
    /// the tasks of runs with the same fingerprint.
    pub fingerprint: Fingerprint,
    /// Where fetched bundles are unpacked (made private to this user: mode 0700).
    pub cache: PathBuf,
    /// The bearer token the coordinator requires of workers, if any.
    pub token: Option<String>,
    /// TLS files, for an `https://` coordinator.
    pub tls: trot_proto::dial::ClientTls,
    /// Most wall time one episode may take; past it the task fails as this worker's fault.
    pub episode_timeout: Duration,
    /// Once told to stop, how long to go on with the tasks in progress before handing them back.
    pub grace: Duration,
    /// Where its simulation threads count their episodes.
    pub metrics: Arc<WorkerMetrics>,
}

/// The default of [`WorkerConfig::episode_timeout`]: ten minutes, about 30 times what the
/// longest episode a spec allows (660 simulated seconds at 2000 Hz) takes trotbot or the
/// paper's robot on one core of the development machine (about 21 s).
pub const DEFAULT_EPISODE_TIMEOUT: Duration = Duration::from_secs(600);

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

/// Runs the worker until `shutdown` resolves, then stops as the module says; reconnects
/// whenever the stream is lost. Fails only on an [`AgentError`], which retrying cannot mend.
pub async fn run(
    config: WorkerConfig,
    shutdown: impl std::future::Future<Output = ()>,
) -> Result<(), AgentError> {
    let (stop, stopping) = watch::channel(false);
    // Every line the worker logs carries its name; a task's lines its run, round and id too.
    let span = tracing::info_span!("worker", worker = %config.name);
    let agent = serve(config, stopping).instrument(span);
    tokio::pin!(agent, shutdown);
    tokio::select! {
        outcome = &mut agent => return outcome,
        () = &mut shutdown => stop.send_replace(true),
    };
    agent.await
}

/// Serves coordinator after coordinator, dialling again whenever a connection ends, until
/// `stopping` says stop.
async fn serve(
    config: WorkerConfig,
    mut stopping: watch::Receiver<bool>,
) -> Result<(), AgentError> {
    let pool = SimulationPool::start(
        config.slots.max(1) as usize,
        config.episode_timeout,
        config.metrics.clone(),
    )
    .map_err(AgentError::Threads)?;
    let pool = Arc::new(pool);
    let bundles = Arc::new(BundleCache::open(config.cache.clone()).map_err(AgentError::Cache)?);
    let mut retry = FIRST_RETRY;
    loop {
        match serve_one_connection(&config, &pool, &bundles, stopping.clone()).await {
            Ok(Ended::Stopped) => return Ok(()),
            Ok(Ended::Closed) => {
                tracing::warn!("the coordinator closed the stream; reconnecting");
                retry = FIRST_RETRY;
            }
            Err(SessionError::Fatal(error)) => return Err(error),
            Err(SessionError::Lost(lost)) => {
                tracing::warn!(coordinator = %config.coordinator, "{lost}; retrying in {retry:?}");
            }
        }
        tokio::select! {
            () = stop_requested(&mut stopping) => return Ok(()),
            () = tokio::time::sleep(retry) => {}
        }
        retry = (retry * 2).min(LAST_RETRY);
    }
}

/// Resolves once the worker is told to stop.
async fn stop_requested(stopping: &mut watch::Receiver<bool>) {
    // An error means the sender is gone, which happens only once the worker is done.
    stopping.wait_for(|stop| *stop).await.ok();
}

/// How a connection ended, when not by an error.
enum Ended {
    /// The worker was told to stop (and handed back what it did not finish).
    Stopped,
    /// The coordinator closed the stream.
    Closed,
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
    #[error("the coordinator is stopping")]
    Goodbye,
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

/// Dials the coordinator and serves it until the connection ends or the worker has stopped.
async fn serve_one_connection(
    config: &WorkerConfig,
    pool: &Arc<SimulationPool>,
    bundles: &Arc<BundleCache>,
    mut stopping: watch::Receiver<bool>,
) -> Result<Ended, SessionError> {
    let connection = tokio::select! {
        connection = connect(config) => connection?,
        () = stop_requested(&mut stopping) => return Ok(Ended::Stopped),
    };
    let (results, results_rx) = async_mpsc::unbounded_channel();
    // This connection's tasks and cancellations; a new connection starts afresh.
    let session = Session::new(results);
    let preparer = Preparer::start(
        connection.client.clone(),
        bundles.clone(),
        pool.clone(),
        session.clone(),
    );
    connection
        .serve(config, &session, &preparer, results_rx, stopping)
        .await
}

/// A stream the coordinator has welcomed.
struct Connection {
    client: Client,
    outbox: async_mpsc::UnboundedSender<proto::WorkerMessage>,
    inbox: tonic::Streaming<proto::CoordinatorMessage>,
    heartbeat: Duration,
}

/// Dials, says Hello and waits for Welcome.
async fn connect(config: &WorkerConfig) -> Result<Connection, SessionError> {
    let channel = trot_proto::dial::dial(&config.coordinator, &config.tls).await?;
    let mut client =
        WorkerServiceClient::with_interceptor(channel, PresentToken(config.token.clone()))
            .max_decoding_message_size(trot_proto::limits::MAX_MESSAGE_BYTES);
    let (outbox, outbox_rx) = async_mpsc::unbounded_channel();
    let hello = worker_message::Kind::Hello(proto::Hello {
        name: config.name.clone(),
        slots: config.slots,
        protocol_version: trot_proto::PROTOCOL_VERSION,
        version: env!("CARGO_PKG_VERSION").into(),
        fingerprint: config.fingerprint.to_string(),
        capabilities: trot_proto::capabilities::Capabilities::rapier().to_vec(),
    });
    send(&outbox, hello)?;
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
    Ok(Connection {
        client,
        outbox,
        inbox,
        heartbeat,
    })
}

fn send(
    outbox: &async_mpsc::UnboundedSender<proto::WorkerMessage>,
    kind: worker_message::Kind,
) -> Result<(), ConnectionLost> {
    outbox
        .send(proto::WorkerMessage { kind: Some(kind) })
        .map_err(|_| ConnectionLost::Closed)
}

fn hand_back(task_ids: Vec<u64>) -> worker_message::Kind {
    worker_message::Kind::HandBack(proto::HandBack { task_ids })
}

impl Connection {
    /// Takes tasks, readied by `preparer`, and sends their `results` until the stream ends, or
    /// until the worker, told to stop, has finished or handed back every task it holds.
    async fn serve(
        mut self,
        config: &WorkerConfig,
        session: &Session,
        preparer: &Preparer,
        mut results: async_mpsc::UnboundedReceiver<proto::TaskResult>,
        mut stopping: watch::Receiver<bool>,
    ) -> Result<Ended, SessionError> {
        let outbox = &self.outbox;
        send(
            outbox,
            worker_message::Kind::WorkRequest(proto::WorkRequest {
                slots: config.slots,
            }),
        )?;
        let mut heartbeat = tokio::time::interval(self.heartbeat);
        // Tasks received whose result has not been sent.
        let mut held: HashSet<u64> = HashSet::new();
        // Once told to stop: when the tasks still held are handed back.
        let mut hand_back_at: Option<tokio::time::Instant> = None;
        while hand_back_at.is_none() || !held.is_empty() {
            tokio::select! {
                message = self.inbox.message() => {
                    let Some(message) = message? else { return Ok(Ended::Closed) };
                    match message.kind {
                        Some(coordinator_message::Kind::Task(task)) if hand_back_at.is_some() => {
                            send(outbox, hand_back(vec![task.task_id]))?;
                        }
                        Some(coordinator_message::Kind::Task(task)) => {
                            held.insert(task.task_id);
                            preparer.prepare(task);
                        }
                        Some(coordinator_message::Kind::Cancel(cancel)) => session.cancel(&cancel.task_ids),
                        Some(coordinator_message::Kind::Goodbye(_)) => {
                            return Err(ConnectionLost::Goodbye.into());
                        }
                        _ => {}
                    }
                }
                Some(result) = results.recv() => {
                    // Every result already finished goes in one message, with the slots it frees.
                    let mut batch = vec![result];
                    while let Ok(result) = results.try_recv() {
                        batch.push(result);
                    }
                    for result in &batch {
                        held.remove(&result.task_id);
                    }
                    let slots = if hand_back_at.is_none() { batch.len() as u32 } else { 0 };
                    send(outbox, worker_message::Kind::Results(proto::Results { results: batch, slots }))?;
                }
                _ = heartbeat.tick() => send(outbox, worker_message::Kind::Heartbeat(proto::Heartbeat {}))?,
                () = stop_requested(&mut stopping), if hand_back_at.is_none() => {
                    tracing::info!(tasks = held.len(), "stopping: finishing the tasks held within {:?}", config.grace);
                    hand_back_at = Some(tokio::time::Instant::now() + config.grace);
                }
                () = tokio::time::sleep_until(hand_back_at.unwrap_or_else(tokio::time::Instant::now)),
                    if hand_back_at.is_some() => {
                    tracing::info!(tasks = held.len(), "grace over: handing back the tasks unfinished");
                    send(outbox, hand_back(held.drain().collect()))?;
                }
            }
        }
        self.close().await;
        Ok(Ended::Stopped)
    }

    /// Ends the stream and waits (briefly) for the coordinator to end its side, the sign that
    /// it has read everything sent.
    async fn close(self) {
        let Connection {
            outbox, mut inbox, ..
        } = self;
        drop(outbox);
        let closed = async { while let Ok(Some(_)) = inbox.message().await {} };
        tokio::time::timeout(CLOSE_WAIT, closed).await.ok();
    }
}
