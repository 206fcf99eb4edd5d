//! Online backups for clients (`trot backup`): a consistent copy of the running coordinator's
//! store, taken with [`store::backup::copy_store`](crate::storage::store::backup::copy_store) (SQLite's
//! online backup API: one moment's committed rounds, never part of one) into a temporary
//! folder under the data folder's `snapshots/`, to be read out in chunks and removed once
//! sent. Staged on the data folder's own disk, not in /tmp, which may be smaller; what a
//! coordinator killed mid-send leaves there is [cleared](clear_leftovers) when it next opens.

use crate::storage::store::backup::{BackupError, copy_store};
use std::path::{Path, PathBuf};

/// A copy of the store, removed with its folder when dropped.
pub struct Snapshot {
    _folder: tempfile::TempDir,
    pub path: PathBuf,
    /// Runs in the copy.
    pub runs: u64,
}

/// Why no copy could be taken.
#[derive(Debug, thiserror::Error)]
pub enum SnapshotError {
    #[error("making a folder for the copy in {}: {source}", folder.display())]
    Staging {
        folder: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Copy(#[from] BackupError),
    /// The task taking it was lost (the coordinator is shutting down).
    #[error("taking the copy was interrupted")]
    Interrupted,
}

/// Copies the store `store` into a new folder under `snapshots` (blocking).
pub fn take(store: &Path, snapshots: &Path) -> Result<Snapshot, SnapshotError> {
    let staging = |source| SnapshotError::Staging {
        folder: snapshots.to_path_buf(),
        source,
    };
    std::fs::create_dir_all(snapshots).map_err(staging)?;
    let folder = tempfile::Builder::new()
        .prefix("backup-")
        .tempdir_in(snapshots)
        .map_err(staging)?;
    let path = folder.path().join("trot.sqlite");
    let runs = copy_store(store, &path)?;
    Ok(Snapshot {
        _folder: folder,
        path,
        runs,
    })
}

/// Removes the copies a coordinator that stopped while sending them left under `snapshots`.
pub fn clear_leftovers(snapshots: &Path) -> std::io::Result<()> {
    match std::fs::remove_dir_all(snapshots) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        removed => removed,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::storage::store::Store;
    use trot_proto::{self as proto, RunState};

    #[test]
    fn a_snapshot_holds_the_runs_and_its_folder_goes_with_it() {
        let data = tempfile::tempdir().unwrap();
        let store_path = data.path().join("trot.sqlite");
        let store = Store::open(&store_path).unwrap();
        store
            .insert_run(&proto::Run {
                id: "r".into(),
                spec: Some(proto::RunSpec::default()),
                state: RunState::Succeeded as i32,
                ..Default::default()
            })
            .unwrap();
        let snapshots = data.path().join("snapshots");
        let snapshot = take(&store_path, &snapshots).unwrap();
        assert_eq!(snapshot.runs, 1);
        let copy = Store::open(&snapshot.path).unwrap().load_runs().unwrap();
        assert_eq!(copy[0].id, "r");
        let folder = snapshot.path.parent().unwrap().to_path_buf();
        drop(snapshot);
        assert!(!folder.exists(), "the copy's folder stayed");
        take(&store_path, &snapshots).map(std::mem::forget).unwrap();
        clear_leftovers(&snapshots).unwrap();
        assert!(!snapshots.exists());
        clear_leftovers(&snapshots).unwrap();
    }
}
