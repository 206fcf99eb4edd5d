//! The worker process: dial the coordinator, take candidates, simulate them, send distances.
//!
//! One bidirectional stream per connection: Hello (name, slots, protocol version), then a
//! work request for every free slot; each task's result frees its slot and asks for the next.
//! Episodes run on `slots` dedicated OS threads, never on the async runtime, so the stream
//! (and its heartbeats) stays responsive while every core simulates. Bundles are fetched by
//! hash once, checked, unpacked into the cache folder, and their models kept in memory. When
//! the coordinator goes away the worker reconnects with capped exponential backoff.

use crate::episode::run_episode;
use crate::model::RobotModel;
use crate::pack::PackedBundle;
use crate::{Gait, RobotBundle};
use std::collections::{HashMap, HashSet};
use std::path::PathBuf;
use std::sync::{Arc, Mutex, mpsc};
use std::time::Duration;
use tokio::sync::mpsc as async_mpsc;
use tokio_stream::wrappers::UnboundedReceiverStream;
use tonic::service::interceptor::InterceptedService;
use tonic::transport::Channel;
use trot_proto::auth::PresentToken;
use trot_proto::worker_service_client::WorkerServiceClient;

type Client = WorkerServiceClient<InterceptedService<Channel, PresentToken>>;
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
    /// Where fetched bundles are unpacked.
    pub cache: PathBuf,
    /// The bearer token the coordinator requires of workers, if any.
    pub token: Option<String>,
    /// TLS files, for an `https://` coordinator.
    pub tls: trot_proto::dial::ClientTls,
}

/// Runs the worker until `shutdown` resolves; reconnects whenever the stream is lost. Fails
/// only if the coordinator refuses the worker (a protocol mismatch), which retrying cannot mend.
pub async fn run(
    config: WorkerConfig,
    shutdown: impl std::future::Future<Output = ()>,
) -> Result<(), String> {
    let pool = SimulationPool::start(config.slots.max(1) as usize);
    let models = Models::new(config.cache.clone());
    tokio::pin!(shutdown);
    let mut retry = FIRST_RETRY;
    loop {
        let session = serve_one_connection(&config, &pool, &models);
        tokio::select! {
            _ = &mut shutdown => return Ok(()),
            outcome = session => match outcome {
                Ok(()) => {
                    tracing::warn!("the coordinator closed the stream; reconnecting");
                    retry = FIRST_RETRY;
                }
                Err(Refused(message)) => {
                    return Err(format!("the coordinator refused this worker: {message}"));
                }
                Err(Lost(message)) => {
                    tracing::warn!("no coordinator at {}: {message}; retrying in {retry:?}", config.coordinator);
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

enum SessionError {
    /// The coordinator said no (a protocol mismatch): retrying cannot help.
    Refused(String),
    /// The connection failed or dropped: retry.
    Lost(String),
}
use SessionError::{Lost, Refused};

async fn serve_one_connection(
    config: &WorkerConfig,
    pool: &SimulationPool,
    models: &Models,
) -> Result<(), SessionError> {
    let channel = trot_proto::dial::dial(&config.coordinator, &config.tls)
        .await
        .map_err(|e| match e {
            trot_proto::dial::DialError::Invalid(message) => Refused(message),
            trot_proto::dial::DialError::Unreachable(message) => Lost(message),
        })?;
    let mut client =
        WorkerServiceClient::with_interceptor(channel, PresentToken(config.token.clone()))
            .max_decoding_message_size(crate::pack::MAX_BUNDLE_BYTES + (1 << 20));
    let (outbox, outbox_rx) = async_mpsc::unbounded_channel();
    let send = |kind| {
        outbox
            .send(proto::WorkerMessage { kind: Some(kind) })
            .map_err(|_| Lost("stream closed".into()))
    };
    send(worker_message::Kind::Hello(proto::Hello {
        name: config.name.clone(),
        slots: config.slots,
        protocol_version: trot_proto::PROTOCOL_VERSION,
        version: env!("CARGO_PKG_VERSION").into(),
    }))?;
    let mut inbox = client
        .attach(UnboundedReceiverStream::new(outbox_rx))
        .await
        .map_err(classify)?
        .into_inner();
    let heartbeat = match inbox.message().await.map_err(classify)? {
        Some(proto::CoordinatorMessage {
            kind: Some(coordinator_message::Kind::Welcome(welcome)),
        }) => {
            tracing::info!("joined as {}", welcome.worker_id);
            match welcome.heartbeat_interval_ms {
                0 => HEARTBEAT,
                ms => Duration::from_millis(u64::from(ms)),
            }
        }
        _ => return Err(Lost("no welcome from the coordinator".into())),
    };
    send(worker_message::Kind::WorkRequest(proto::WorkRequest {
        slots: config.slots,
    }))?;

    let (results, mut results_rx) = async_mpsc::unbounded_channel::<proto::TaskResult>();
    let mut heartbeat = tokio::time::interval(heartbeat);
    loop {
        tokio::select! {
            message = inbox.message() => {
                let Some(message) = message.map_err(classify)? else { return Ok(()) };
                match message.kind {
                    Some(coordinator_message::Kind::Task(task)) => {
                        let model = models.get(&mut client, &task.bundle_hash).await;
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

fn classify(status: tonic::Status) -> SessionError {
    match status.code() {
        tonic::Code::FailedPrecondition
        | tonic::Code::InvalidArgument
        | tonic::Code::Unauthenticated => Refused(status.message().to_string()),
        _ => Lost(status.to_string()),
    }
}

/// Robot models by bundle hash: fetched, checked and built once.
struct Models {
    cache: PathBuf,
    loaded: Mutex<HashMap<String, Arc<RobotModel>>>,
}

impl Models {
    fn new(cache: PathBuf) -> Models {
        Models {
            cache,
            loaded: Mutex::new(HashMap::new()),
        }
    }

    /// The model of bundle `hash`, or why it could not be had (sent back as the task's error).
    async fn get(&self, client: &mut Client, hash: &str) -> Result<Arc<RobotModel>, String> {
        if let Some(model) = self.loaded.lock().expect("model cache").get(hash) {
            return Ok(model.clone());
        }
        let folder = self.cache.join(hash);
        if !folder.join(crate::bundle::MANIFEST_FILE).exists() {
            let bundle = client
                .fetch_bundle(proto::FetchBundleRequest { hash: hash.into() })
                .await
                .map_err(|e| format!("fetching bundle {hash}: {}", e.message()))?
                .into_inner();
            let packed = PackedBundle::from(bundle);
            packed.check(Some(hash)).map_err(|e| e.to_string())?;
            std::fs::create_dir_all(&self.cache).map_err(|e| e.to_string())?;
            packed.unpack(&self.cache).map_err(|e| e.to_string())?;
        }
        let model = tokio::task::spawn_blocking(move || {
            let bundle = RobotBundle::load(&folder)?;
            RobotModel::build(&bundle)
        })
        .await
        .map_err(|e| e.to_string())?
        .map_err(|e| e.to_string())?;
        let model = Arc::new(model);
        self.loaded
            .lock()
            .expect("model cache")
            .insert(hash.to_string(), model.clone());
        Ok(model)
    }
}

struct Job {
    task: proto::Task,
    model: Result<Arc<RobotModel>, String>,
    reply: async_mpsc::UnboundedSender<proto::TaskResult>,
}

/// `slots` OS threads taking episodes from one queue.
struct SimulationPool {
    jobs: mpsc::Sender<Job>,
    /// Tasks whose run was cancelled: skipped if they have not started.
    cancelled: Arc<Mutex<HashSet<u64>>>,
}

impl SimulationPool {
    fn start(threads: usize) -> SimulationPool {
        let (jobs, queue) = mpsc::channel::<Job>();
        let queue = Arc::new(Mutex::new(queue));
        let cancelled = Arc::new(Mutex::new(HashSet::new()));
        for i in 0..threads {
            let queue = queue.clone();
            let cancelled = cancelled.clone();
            std::thread::Builder::new()
                .name(format!("trot-sim-{i}"))
                .spawn(move || {
                    loop {
                        let job = match queue.lock().expect("job queue").recv() {
                            Ok(job) => job,
                            Err(_) => return,
                        };
                        let skip = cancelled
                            .lock()
                            .expect("cancelled set")
                            .remove(&job.task.task_id);
                        let result = if skip {
                            failure(job.task.task_id, "cancelled".into(), false)
                        } else {
                            let run = std::panic::AssertUnwindSafe(|| simulate(&job));
                            std::panic::catch_unwind(run).unwrap_or_else(|_| {
                                failure(job.task.task_id, "the simulation panicked".into(), true)
                            })
                        };
                        job.reply.send(result).ok();
                    }
                })
                .expect("spawning a simulation thread");
        }
        SimulationPool { jobs, cancelled }
    }

    fn cancel(&self, task_ids: &[u64]) {
        self.cancelled
            .lock()
            .expect("cancelled set")
            .extend(task_ids.iter().copied());
    }

    fn submit(
        &self,
        task: proto::Task,
        model: Result<Arc<RobotModel>, String>,
        reply: async_mpsc::UnboundedSender<proto::TaskResult>,
    ) {
        self.jobs.send(Job { task, model, reply }).ok();
    }
}

/// Simulates one task; a failure of any kind becomes the task's error, never a fitness.
fn simulate(job: &Job) -> proto::TaskResult {
    let task = &job.task;
    let model = match &job.model {
        Err(error) => return failure(task.task_id, error.clone(), true),
        Ok(model) => model,
    };
    let gait: Gait = task.gait.clone().unwrap_or_default().into();
    let settings = task.settings.unwrap_or_default().into();
    match run_episode(model, &gait, &settings) {
        Ok(outcome) if outcome.fitness.is_finite() => proto::TaskResult {
            task_id: task.task_id,
            result: Some(proto::task_result::Result::Outcome(outcome.into())),
            worker_fault: false,
        },
        Ok(outcome) => failure(
            task.task_id,
            format!("non-finite fitness {}", outcome.fitness),
            false,
        ),
        Err(error) => failure(task.task_id, error.to_string(), false),
    }
}

/// A failed task: the candidate's fault (it diverged) or, if `worker_fault`, this worker's.
fn failure(task_id: u64, error: String, worker_fault: bool) -> proto::TaskResult {
    proto::TaskResult {
        task_id,
        result: Some(proto::task_result::Result::Error(error)),
        worker_fault,
    }
}
