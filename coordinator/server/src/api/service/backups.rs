//! The Backup call of `trot.v1.TrotService`: a copy of the store ([`crate::storage::snapshot`]) sent in
//! chunks of [`CHUNK_BYTES`], far below the wire's message limit, then its size, SHA-256 and
//! count of runs, and removed once sent (or once the client has gone).

use crate::coordinator::Coordinator;
use sha2::{Digest, Sha256};
use std::pin::Pin;
use std::sync::Arc;
use tokio::io::AsyncReadExt;
use tokio::sync::mpsc;
use tokio_stream::Stream;
use tokio_stream::wrappers::ReceiverStream;
use tonic::Status;
use trot_proto::{self as proto, backup_chunk::Part};

pub type BackupStream = Pin<Box<dyn Stream<Item = Result<proto::BackupChunk, Status>> + Send>>;

/// Bytes of the file in one message.
pub const CHUNK_BYTES: usize = 1 << 20;

const _: () = assert!(CHUNK_BYTES < trot_proto::limits::MAX_MESSAGE_BYTES);

/// Takes the copy, then streams it.
pub async fn start(coordinator: &Arc<Coordinator>) -> Result<BackupStream, Status> {
    let snapshot = coordinator.snapshot().await?;
    let mut file = tokio::fs::File::open(&snapshot.path)
        .await
        .map_err(|e| Status::internal(format!("opening the copy of the store: {e}")))?;
    tracing::info!(runs = snapshot.runs, "sending a backup of the store");
    let (chunks, stream) = mpsc::channel(4);
    tokio::spawn(async move {
        let (mut digest, mut size) = (Sha256::new(), 0u64);
        loop {
            let mut data = Vec::with_capacity(CHUNK_BYTES);
            let read = (&mut file)
                .take(CHUNK_BYTES as u64)
                .read_to_end(&mut data)
                .await;
            let part = match read {
                Ok(0) => break,
                Ok(n) => {
                    digest.update(&data);
                    size += n as u64;
                    Ok(Part::Data(data))
                }
                Err(e) => Err(Status::internal(format!(
                    "reading the copy of the store: {e}"
                ))),
            };
            let failed = part.is_err();
            let chunk = part.map(|part| proto::BackupChunk { part: Some(part) });
            if chunks.send(chunk).await.is_err() || failed {
                return;
            }
        }
        let summary = proto::BackupSummary {
            size,
            sha256: hex::encode(digest.finalize()),
            runs: snapshot.runs,
        };
        let last = proto::BackupChunk {
            part: Some(Part::Summary(summary)),
        };
        chunks.send(Ok(last)).await.ok();
        // The copy and its folder go here, once sent.
        drop(snapshot);
    });
    Ok(Box::pin(ReceiverStream::new(stream)))
}
