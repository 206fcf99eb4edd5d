//! `trot.v1.WorkerService`: each worker's bidirectional stream, and bundles by hash.
//!
//! The first message on a stream must be Hello, within [`HELLO_TIMEOUT`] (else
//! DEADLINE_EXCEEDED); a worker of another protocol version is refused (FAILED_PRECONDITION,
//! naming both versions), one announcing slots outside `1..=MAX_SLOTS`, a malformed
//! determinism fingerprint, or no capabilities or a malformed one (`trot_proto::capabilities`)
//! INVALID_ARGUMENT naming it, and neither registers anything. A well-formed fingerprint other
//! than the coordinator's is accepted: the scheduler gives that worker only the runs its kind
//! serves (a rapier worker of another build: the runs pinned to its fingerprint). After Welcome, the session lives until the stream ends, and
//! then its leased tasks are issued again. A stopping worker's HandBack re-queues the tasks it
//! will not finish. A coordinator that is stopping turns new streams away (UNAVAILABLE: the
//! worker dials again later). FetchBundle serves a bundle from memory or, once it has left
//! the coordinator's bundle cache, from the data folder; a hash never accepted is NOT_FOUND.
//! Results come one per message or several in one `Results` with the slots they free, taken
//! under one lock of the scheduler.

use crate::coordinator::Coordinator;
use crate::dispatch::worker_kinds::Kind;
use std::pin::Pin;
use std::sync::Arc;
use tokio::sync::mpsc;
use tokio_stream::wrappers::UnboundedReceiverStream;
use tokio_stream::{Stream, StreamExt};
use tonic::{Request, Response, Status, Streaming};
use trot_proto::capabilities::{Capabilities, RAPIER};
use trot_proto::limits::{HELLO_TIMEOUT, MAX_SLOTS};
use trot_proto::limits::{MAX_WORKER_NAME_BYTES, MAX_WORKER_VERSION_BYTES};
use trot_proto::worker_service_server::WorkerService;
use trot_proto::{self as proto, coordinator_message, worker_message};
use trot_worker::Fingerprint;

pub struct Workers {
    pub coordinator: Arc<Coordinator>,
}

type Outgoing = Pin<Box<dyn Stream<Item = Result<proto::CoordinatorMessage, Status>> + Send>>;

#[tonic::async_trait]
impl WorkerService for Workers {
    type AttachStream = Outgoing;

    async fn attach(
        &self,
        request: Request<Streaming<proto::WorkerMessage>>,
    ) -> Result<Response<Self::AttachStream>, Status> {
        let mut incoming = request.into_inner();
        let first = tokio::time::timeout(HELLO_TIMEOUT, incoming.next())
            .await
            .map_err(|_| {
                Status::deadline_exceeded(format!(
                    "no Hello within {} s: the first message on a worker stream must be Hello",
                    HELLO_TIMEOUT.as_secs()
                ))
            })?;
        let hello = match first {
            Some(Ok(proto::WorkerMessage {
                kind: Some(worker_message::Kind::Hello(hello)),
            })) => hello,
            Some(Err(status)) => return Err(status),
            _ => return Err(Status::invalid_argument("the first message must be Hello")),
        };
        for (field, value, most) in [
            ("hello.name", &hello.name, MAX_WORKER_NAME_BYTES),
            ("hello.version", &hello.version, MAX_WORKER_VERSION_BYTES),
        ] {
            if value.len() > most {
                return Err(Status::invalid_argument(format!(
                    "{field}: {} bytes, at most {most}",
                    value.len()
                )));
            }
        }
        if hello.protocol_version != trot_proto::PROTOCOL_VERSION {
            return Err(Status::failed_precondition(format!(
                "worker '{}' speaks protocol version {}, this coordinator speaks version {}",
                hello.name,
                hello.protocol_version,
                trot_proto::PROTOCOL_VERSION
            )));
        }
        if !(1..=MAX_SLOTS).contains(&hello.slots) {
            return Err(Status::invalid_argument(format!(
                "hello.slots = {}: must be in 1..={MAX_SLOTS}",
                hello.slots
            )));
        }
        let fingerprint = Fingerprint::parse(&hello.fingerprint)
            .map_err(|e| Status::invalid_argument(format!("hello.fingerprint: {e}")))?;
        let capabilities = Capabilities::parse(&hello.capabilities)
            .map_err(|e| Status::invalid_argument(format!("hello.capabilities: {e}")))?;
        if capabilities.is_empty() {
            return Err(Status::invalid_argument(format!(
                "hello.capabilities: none given: a worker offers at least one, as trot's own \
                 offers {RAPIER}"
            )));
        }
        let kind = Kind {
            fingerprint: fingerprint.to_string(),
            capabilities,
        };
        let (outbox, outgoing) = mpsc::unbounded_channel();
        let scheduler = self.coordinator.scheduler.clone();
        let offered = kind.capabilities.to_string();
        let (key, id) = scheduler.join(
            &hello.name,
            &hello.version,
            kind,
            hello.slots,
            outbox.clone(),
        );
        if scheduler.is_stopping() {
            scheduler.leave(key);
            return Err(Status::unavailable("the coordinator is stopping"));
        }
        tracing::info!(worker = %id, slots = hello.slots, %fingerprint, %offered, "worker joined");
        outbox
            .send(Box::new(proto::CoordinatorMessage {
                kind: Some(coordinator_message::Kind::Welcome(proto::Welcome {
                    worker_id: id.clone(),
                    protocol_version: trot_proto::PROTOCOL_VERSION,
                    heartbeat_interval_ms: scheduler.heartbeat_interval().as_millis() as u32,
                })),
            }))
            .ok();
        tokio::spawn(async move {
            while let Some(message) = incoming.next().await {
                if message.is_ok() {
                    scheduler.touch(key);
                }
                match message.map(|m| m.kind) {
                    Ok(Some(worker_message::Kind::WorkRequest(request))) => {
                        scheduler.grant(key, request.slots)
                    }
                    Ok(Some(worker_message::Kind::Result(result))) => {
                        scheduler.complete(key, result)
                    }
                    Ok(Some(worker_message::Kind::Results(batch))) => {
                        scheduler.finish(key, batch.results, batch.slots)
                    }
                    Ok(Some(worker_message::Kind::HandBack(back))) => {
                        scheduler.hand_back(key, &back.task_ids)
                    }
                    Ok(Some(worker_message::Kind::Heartbeat(_))) => {}
                    Ok(Some(worker_message::Kind::Hello(_)) | None) => {
                        tracing::warn!(worker = %id, "ignored an unexpected message");
                    }
                    Err(status) => {
                        tracing::info!(worker = %id, "stream lost: {status}");
                        break;
                    }
                }
            }
            tracing::info!(worker = %id, "worker left");
            scheduler.leave(key);
        });
        Ok(Response::new(Box::pin(
            UnboundedReceiverStream::new(outgoing).map(|message| Ok(*message)),
        )))
    }

    async fn fetch_bundle(
        &self,
        request: Request<proto::FetchBundleRequest>,
    ) -> Result<Response<proto::Bundle>, Status> {
        let hash = request.into_inner().hash;
        let accepted = self.coordinator.fetch_bundle(hash).await?;
        Ok(Response::new(proto::Bundle::from(accepted.packed.as_ref())))
    }
}
