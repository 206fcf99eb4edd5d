//! A worker that is not trot's: a raw client of the worker protocol (Hello, work requests,
//! heartbeats, results) that answers each task as the test says. It stands for a broken or
//! lying peer, which trot's own worker will not be, or for an evaluator of another kind (it
//! may offer other capabilities than `simulator=rapier`, e.g. `simulator=pybullet`), and
//! speaks the real protocol to a real coordinator process.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;
use tokio::sync::{mpsc, oneshot};
use tokio_stream::wrappers::UnboundedReceiverStream;
use trot_proto::worker_service_client::WorkerServiceClient;
use trot_proto::{self as proto, coordinator_message, worker_message};

/// How a raw worker answers a task: the result it sends back.
pub type Answer = Box<dyn Fn(&proto::Task) -> proto::TaskResult + Send>;

/// A lie no check of a single result can tell: an outcome of `task`'s step count, its metrics
/// in range, walking 5 m (within the top speed over a window of 0.1 s or more), which would
/// win its round.
pub fn plausible_outcome(task: &proto::Task) -> proto::Outcome {
    let settings = task.settings.unwrap_or_default();
    let steps = (settings.settle * settings.step_hz).round() as u64
        + (settings.duration * settings.step_hz).round() as u64;
    proto::Outcome {
        fitness: 5.0,
        final_height: 0.2,
        tracking_rms_deg: 1.0,
        tracking_max_deg: 2.0,
        steps,
        wall_time_s: 0.01,
        ..Default::default()
    }
}

/// A raw worker of one slot, answering on a thread of its own until dropped.
pub struct RawWorker {
    answered: Arc<AtomicUsize>,
    /// Ends the worker's stream when dropped.
    _stop: oneshot::Sender<()>,
}

impl RawWorker {
    /// Joins the coordinator at `url` as `name` (no token), offering `simulator=rapier`, and
    /// answers every task it is given with `answer`, asking for the next after each.
    pub fn start(url: &str, name: &str, answer: Answer) -> RawWorker {
        RawWorker::offering(url, name, &[trot_proto::capabilities::RAPIER], answer)
    }

    /// As [`RawWorker::start`], offering `capabilities` instead.
    pub fn offering(url: &str, name: &str, capabilities: &[&str], answer: Answer) -> RawWorker {
        let answered = Arc::new(AtomicUsize::new(0));
        let (stop, stopped) = oneshot::channel();
        let (url, name, count) = (url.to_string(), name.to_string(), answered.clone());
        let capabilities: Vec<String> = capabilities.iter().map(|c| c.to_string()).collect();
        std::thread::spawn(move || {
            let runtime = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .expect("a runtime for the raw worker");
            runtime.block_on(async {
                tokio::select! {
                    _ = stopped => {}
                    ended = serve(&url, &name, capabilities, answer, &count) => {
                        if let Err(status) = ended {
                            eprintln!("raw worker {name}: {status}");
                        }
                    }
                }
            });
        });
        RawWorker {
            answered,
            _stop: stop,
        }
    }

    /// Tasks answered so far.
    pub fn answered(&self) -> usize {
        self.answered.load(Ordering::SeqCst)
    }
}

/// One stream: Hello, one work request, then an answer and a new request for each task, and
/// heartbeats in between.
async fn serve(
    url: &str,
    name: &str,
    capabilities: Vec<String>,
    answer: Answer,
    answered: &AtomicUsize,
) -> Result<(), tonic::Status> {
    let mut client = WorkerServiceClient::connect(url.to_string())
        .await
        .map_err(|e| tonic::Status::unavailable(e.to_string()))?;
    let (outbox, outgoing) = mpsc::unbounded_channel();
    let send = |kind| {
        outbox
            .send(proto::WorkerMessage { kind: Some(kind) })
            .map_err(|_| tonic::Status::cancelled("the stream is gone"))
    };
    send(worker_message::Kind::Hello(proto::Hello {
        name: name.to_string(),
        slots: 1,
        protocol_version: trot_proto::PROTOCOL_VERSION,
        version: "raw".into(),
        // Of this build, as the coordinator's own, so that it is given tasks.
        fingerprint: trot_worker::Fingerprint::of_this_build()
            .expect("this build's fingerprint")
            .to_string(),
        capabilities,
    }))?;
    let mut inbox = client
        .attach(UnboundedReceiverStream::new(outgoing))
        .await?
        .into_inner();
    send(worker_message::Kind::WorkRequest(proto::WorkRequest {
        slots: 1,
    }))?;
    let mut heartbeat = tokio::time::interval(Duration::from_millis(100));
    loop {
        tokio::select! {
            message = inbox.message() => {
                let Some(message) = message? else { return Ok(()) };
                if let Some(coordinator_message::Kind::Task(task)) = message.kind {
                    send(worker_message::Kind::Result(answer(&task)))?;
                    answered.fetch_add(1, Ordering::SeqCst);
                    send(worker_message::Kind::WorkRequest(proto::WorkRequest { slots: 1 }))?;
                }
            }
            _ = heartbeat.tick() => send(worker_message::Kind::Heartbeat(proto::Heartbeat {}))?,
        }
    }
}
