//! One simulated worker session: its own HTTP/2 connection (a tonic channel of its own, never
//! shared), the worker protocol as `trot worker` speaks it (Hello, Welcome, a work request for
//! every slot, the results of tasks answered together in one Results message with the slots
//! they free, heartbeats at the interval the coordinator
//! names, each bundle fetched once by hash), but every task answered after a fixed delay with
//! the outcome [`super::outcome`] derives from it instead of a simulation.

use super::outcome;
use std::collections::HashSet;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use tokio::sync::{Semaphore, mpsc};
use tokio_stream::wrappers::UnboundedReceiverStream;
use tonic::transport::Channel;
use trot_proto::dial::ClientTls;
use trot_proto::worker_service_client::WorkerServiceClient;
use trot_proto::{self as proto, coordinator_message, worker_message};

/// How long a session keeps dialling a coordinator that refuses or drops its connection.
const DIAL_PATIENCE: Duration = Duration::from_secs(60);
const DIAL_RETRY: Duration = Duration::from_millis(50);

/// What the sessions of one load have done, counted as they go: the bench's clock.
pub struct Tally {
    started: Instant,
    pub welcomed: AtomicU64,
    pub working: AtomicU64,
    pub answered: AtomicU64,
    /// Connections lost and dialled again.
    pub reconnects: AtomicU64,
    /// Microseconds from the start to the last Welcome and to the last first task.
    last_welcome_us: AtomicU64,
    last_first_task_us: AtomicU64,
}

impl Tally {
    pub fn new() -> Tally {
        Tally {
            started: Instant::now(),
            welcomed: AtomicU64::new(0),
            working: AtomicU64::new(0),
            answered: AtomicU64::new(0),
            reconnects: AtomicU64::new(0),
            last_welcome_us: AtomicU64::new(0),
            last_first_task_us: AtomicU64::new(0),
        }
    }

    fn mark(&self, count: &AtomicU64, last: &AtomicU64) {
        count.fetch_add(1, Ordering::Relaxed);
        let elapsed = self.started.elapsed().as_micros() as u64;
        last.fetch_max(elapsed, Ordering::Relaxed);
    }

    /// Seconds from the start until the last session was welcomed.
    pub fn all_welcomed_s(&self) -> f64 {
        self.last_welcome_us.load(Ordering::Relaxed) as f64 / 1e6
    }

    /// Seconds from the start until the last session received its first task.
    pub fn all_working_s(&self) -> f64 {
        self.last_first_task_us.load(Ordering::Relaxed) as f64 / 1e6
    }
}

/// Why a session ended before it was dropped.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    #[error("dialling the coordinator: {0}")]
    Dial(#[from] trot_proto::dial::DialError),
    #[error("the coordinator refused the session or broke its stream: {0}")]
    Refused(#[from] tonic::Status),
    #[error("the coordinator sent no Welcome")]
    NoWelcome,
    #[error("fetching bundle {hash}: {status}")]
    Bundle { hash: String, status: tonic::Status },
}

/// What a session has done, across its connections: each is counted once.
#[derive(Default)]
struct Marks {
    welcomed: bool,
    working: bool,
    /// The bundles fetched: a worker's cache.
    bundles: HashSet<String>,
}

/// An open stream: its connection, what goes out on it and what comes in.
type Attached = (
    Channel,
    mpsc::UnboundedSender<proto::WorkerMessage>,
    tonic::Streaming<proto::CoordinatorMessage>,
);

/// A simulated worker as the coordinator sees it.
#[derive(Clone)]
pub struct Worker {
    pub url: String,
    pub name: String,
    pub slots: u32,
    pub fingerprint: String,
    /// How long each task takes to answer.
    pub delay: Duration,
}

impl Worker {
    /// Serves the coordinator until it says Goodbye or closes the stream, dialling again (as
    /// `trot worker` does) when the connection is lost; at most `dialling` sessions dial at
    /// once, so that the coordinator's listen backlog does not overflow.
    pub async fn serve(
        self,
        dialling: Arc<Semaphore>,
        tally: Arc<Tally>,
    ) -> Result<(), SessionError> {
        let mut marks = Marks::default();
        loop {
            match self
                .serve_one_connection(&dialling, &tally, &mut marks)
                .await
            {
                // What `trot worker` takes for a refusal that retrying cannot mend.
                Err(SessionError::Refused(status))
                    if matches!(
                        status.code(),
                        tonic::Code::FailedPrecondition
                            | tonic::Code::InvalidArgument
                            | tonic::Code::Unauthenticated
                    ) =>
                {
                    return Err(SessionError::Refused(status));
                }
                Err(error) => {
                    tracing::debug!(worker = %self.name, "{error}; dialling again");
                    tally.reconnects.fetch_add(1, Ordering::Relaxed);
                    tokio::time::sleep(DIAL_RETRY).await;
                }
                ended => return ended,
            }
        }
    }

    async fn serve_one_connection(
        &self,
        dialling: &Semaphore,
        tally: &Arc<Tally>,
        marks: &mut Marks,
    ) -> Result<(), SessionError> {
        let (channel, outbox, mut inbox) = {
            let _permit = dialling.acquire().await.ok();
            self.attach().await?
        };
        let welcome = match inbox.message().await? {
            Some(proto::CoordinatorMessage {
                kind: Some(coordinator_message::Kind::Welcome(welcome)),
            }) => welcome,
            _ => return Err(SessionError::NoWelcome),
        };
        if !std::mem::replace(&mut marks.welcomed, true) {
            tally.mark(&tally.welcomed, &tally.last_welcome_us);
        }
        send(&outbox, work_request(self.slots));
        let period = Duration::from_millis(u64::from(welcome.heartbeat_interval_ms.max(1)));
        let mut heartbeat = tokio::time::interval(period);
        let mut client = WorkerServiceClient::new(channel)
            .max_decoding_message_size(trot_proto::limits::MAX_MESSAGE_BYTES);
        // Answers due, and those gathered for the next Results message.
        let (done, mut answers) = mpsc::unbounded_channel();
        let mut batch = Vec::new();
        loop {
            tokio::select! {
                // Everything already received is answered before the batch goes out.
                biased;
                message = inbox.message() => {
                    let Some(message) = message? else { return Ok(()) };
                    match message.kind {
                        Some(coordinator_message::Kind::Task(task)) => {
                            if !std::mem::replace(&mut marks.working, true) {
                                tally.mark(&tally.working, &tally.last_first_task_us);
                            }
                            if !marks.bundles.contains(&task.bundle_hash) {
                                fetch(&mut client, &task.bundle_hash).await?;
                                marks.bundles.insert(task.bundle_hash.clone());
                            }
                            self.answer(task, &done);
                        }
                        Some(coordinator_message::Kind::Goodbye(_)) => return Ok(()),
                        // Cancelled tasks are answered already or soon: their results are
                        // ignored, as a real worker's late ones are.
                        _ => {}
                    }
                }
                Some(result) = answers.recv() => {
                    batch.push(result);
                    while let Ok(result) = answers.try_recv() {
                        batch.push(result);
                    }
                }
                _ = heartbeat.tick() => {
                    send(&outbox, worker_message::Kind::Heartbeat(proto::Heartbeat {}));
                }
                () = std::future::ready(()), if !batch.is_empty() => {
                    let results = std::mem::take(&mut batch);
                    let slots = results.len() as u32;
                    tally.answered.fetch_add(u64::from(slots), Ordering::Relaxed);
                    send(&outbox, worker_message::Kind::Results(proto::Results { results, slots }));
                }
            }
        }
    }

    /// Dials a connection of its own, says Hello and opens the stream, retrying while the
    /// coordinator is unreachable.
    async fn attach(&self) -> Result<Attached, SessionError> {
        let deadline = Instant::now() + DIAL_PATIENCE;
        loop {
            match self.try_attach().await {
                Err(SessionError::Dial(_)) if Instant::now() < deadline => {
                    tokio::time::sleep(DIAL_RETRY).await;
                }
                Err(SessionError::Refused(status))
                    if status.code() == tonic::Code::Unavailable && Instant::now() < deadline =>
                {
                    tokio::time::sleep(DIAL_RETRY).await;
                }
                outcome => return outcome,
            }
        }
    }

    async fn try_attach(&self) -> Result<Attached, SessionError> {
        let channel = trot_proto::dial::dial(&self.url, &ClientTls::default()).await?;
        let (outbox, outgoing) = mpsc::unbounded_channel();
        send(
            &outbox,
            worker_message::Kind::Hello(proto::Hello {
                name: self.name.clone(),
                slots: self.slots,
                protocol_version: trot_proto::PROTOCOL_VERSION,
                version: env!("CARGO_PKG_VERSION").into(),
                fingerprint: self.fingerprint.clone(),
                capabilities: trot_proto::capabilities::Capabilities::rapier().to_vec(),
            }),
        );
        let inbox = WorkerServiceClient::new(channel.clone())
            .attach(UnboundedReceiverStream::new(outgoing))
            .await?
            .into_inner();
        Ok((channel, outbox, inbox))
    }

    /// Answers `task` after the delay, onto `done`: the session sends what is done in one
    /// Results message, with as many free slots, as a worker does.
    fn answer(&self, task: proto::Task, done: &mpsc::UnboundedSender<proto::TaskResult>) {
        let received = Instant::now();
        let reply = move |done: &mpsc::UnboundedSender<proto::TaskResult>| {
            let outcome = outcome::of(&task, received.elapsed());
            let result = proto::TaskResult {
                task_id: task.task_id,
                result: Some(proto::task_result::Result::Outcome(outcome)),
                worker_fault: false,
            };
            done.send(result).ok();
        };
        if self.delay.is_zero() {
            reply(done);
            return;
        }
        let (done, delay) = (done.clone(), self.delay);
        tokio::spawn(async move {
            tokio::time::sleep(delay).await;
            reply(&done);
        });
    }
}

/// Fetches bundle `hash` once, as a worker lacking it does (the files themselves are unused).
async fn fetch(client: &mut WorkerServiceClient<Channel>, hash: &str) -> Result<(), SessionError> {
    let request = proto::FetchBundleRequest { hash: hash.into() };
    client
        .fetch_bundle(request)
        .await
        .map(drop)
        .map_err(|status| SessionError::Bundle {
            hash: hash.into(),
            status,
        })
}

fn work_request(slots: u32) -> worker_message::Kind {
    worker_message::Kind::WorkRequest(proto::WorkRequest { slots })
}

/// Sends on the session's stream; a closed stream shows as the inbox ending.
fn send(outbox: &mpsc::UnboundedSender<proto::WorkerMessage>, kind: worker_message::Kind) {
    outbox.send(proto::WorkerMessage { kind: Some(kind) }).ok();
}
