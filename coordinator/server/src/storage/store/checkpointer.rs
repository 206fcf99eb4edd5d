//! Folds the store's write-ahead log into its file off the commit path.
//!
//! In WAL mode with `synchronous = NORMAL` a commit appends to the log and syncs nothing; the
//! syncs happen when the log is checkpointed into the file. SQLite's automatic checkpoint runs
//! inside whichever commit crosses its threshold, so one round in a hundred or so waited for
//! two syncs (the 99th percentile of the round overhead, issue 13; docs/performance.md). Here a
//! thread of its own, on a connection of its own, checkpoints passively every [`INTERVAL`]:
//! a passive checkpoint neither waits for nor blocks the committing connection. The
//! automatic checkpoint stays as a backstop at [`BACKSTOP_PAGES`], should this thread fall
//! behind.

use super::StoreError;
use rusqlite::Connection;
use std::path::Path;
use std::sync::mpsc::{self, RecvTimeoutError};
use std::thread::JoinHandle;
use std::time::Duration;

/// How often the log is folded into the file.
pub(super) const INTERVAL: Duration = Duration::from_millis(500);

/// Log pages (4 KiB each) past which a commit checkpoints by itself.
pub(super) const BACKSTOP_PAGES: u32 = 20_000;

/// The checkpointing thread; dropping it stops the thread and waits for it.
pub(super) struct Checkpointer {
    stop: Option<mpsc::Sender<()>>,
    thread: Option<JoinHandle<()>>,
}

impl Checkpointer {
    /// Starts checkpointing the store at `path` every `interval`.
    pub(super) fn start(path: &Path, interval: Duration) -> Result<Checkpointer, StoreError> {
        let connection = Connection::open(path)?;
        let (stop, stopped) = mpsc::channel::<()>();
        let thread = std::thread::Builder::new()
            .name("store-checkpoint".into())
            .spawn(move || {
                while let Err(RecvTimeoutError::Timeout) = stopped.recv_timeout(interval) {
                    let folded =
                        connection.query_row("PRAGMA wal_checkpoint(PASSIVE)", [], |_| Ok(()));
                    if let Err(error) = folded {
                        tracing::warn!(%error, "checkpointing the store's write-ahead log");
                    }
                }
            })
            .map_err(StoreError::Thread)?;
        Ok(Checkpointer {
            stop: Some(stop),
            thread: Some(thread),
        })
    }
}

impl Drop for Checkpointer {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::storage::store::{Store, commit_test_round};
    use std::time::Instant;
    use trot_proto::{self as proto, RunState};

    #[test]
    fn committed_rounds_reach_the_store_file_without_a_checkpoint_in_any_commit() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("trot.sqlite");
        let store = Store::open(&path).unwrap();
        store
            .lock()
            .pragma_update(None, "wal_autocheckpoint", 0)
            .unwrap();
        store
            .insert_run(&proto::Run {
                id: "r1".into(),
                state: RunState::Queued as i32,
                ..Default::default()
            })
            .unwrap();
        let size_before = std::fs::metadata(&path).unwrap().len();
        for round in 0..50 {
            commit_test_round(&store, "r1", round, 32);
        }
        // With the commits' own checkpoint off, only the checkpointing thread can grow the file.
        let deadline = Instant::now() + Duration::from_secs(10);
        while std::fs::metadata(&path).unwrap().len() == size_before {
            assert!(
                Instant::now() < deadline,
                "no checkpoint folded the log into the store file within 10 s"
            );
            std::thread::sleep(INTERVAL / 5);
        }
    }
}
