//! The coordinator's data folder (`--data`): made if missing, refused if this user cannot
//! write to it, and locked for as long as the coordinator lives.
//!
//! The lock (`DATA/lock`, an OS file lock) refuses a folder another coordinator holds: two
//! would resume the same runs and commit their rounds twice. The operating system drops it
//! when the process ends, however it ends, so a killed coordinator leaves nothing to clean up.

use std::fs::File;
use std::io;
use std::path::{Path, PathBuf};

/// A data folder this coordinator may write to and holds the lock of.
pub struct DataFolder {
    path: PathBuf,
    /// Held while the folder is claimed.
    _lock: File,
}

/// Why a data folder cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum FolderError {
    #[error("creating {}", path.display())]
    Create { path: PathBuf, source: io::Error },
    #[error(
        "the data folder {} is not writable by this user (the coordinator keeps its store and \
         robot bundles there)",
        path.display()
    )]
    NotWritable { path: PathBuf, source: io::Error },
    #[error("opening the lock file {}", lock.display())]
    OpenLock { lock: PathBuf, source: io::Error },
    #[error(
        "another coordinator is using the data folder {} (it holds {}): stop it, or give this \
         one another --data",
        folder.display(),
        lock.display()
    )]
    Busy { folder: PathBuf, lock: PathBuf },
    #[error("locking {}", lock.display())]
    Lock { lock: PathBuf, source: io::Error },
}

impl DataFolder {
    /// Makes `path` if missing, checks that it is writable and takes its lock.
    pub fn claim(path: &Path) -> Result<DataFolder, FolderError> {
        std::fs::create_dir_all(path).map_err(|source| FolderError::Create {
            path: path.to_path_buf(),
            source,
        })?;
        check_writable(path)?;
        let lock = lock(path)?;
        Ok(DataFolder {
            path: path.to_path_buf(),
            _lock: lock,
        })
    }

    /// The store's SQLite file.
    pub fn store(&self) -> PathBuf {
        store_in(&self.path)
    }

    /// The folder of unpacked robot bundles.
    pub fn bundles(&self) -> PathBuf {
        bundles_in(&self.path)
    }

    /// The folder where online backups stage their copies of the store while they are sent.
    pub fn snapshots(&self) -> PathBuf {
        self.path.join("snapshots")
    }
}

/// The store's SQLite file in the data folder `folder`, claimed or not (a copy reads it from
/// the folder of a running coordinator).
pub fn store_in(folder: &Path) -> PathBuf {
    folder.join("trot.sqlite")
}

/// The folder of unpacked robot bundles in the data folder `folder`, claimed or not.
pub fn bundles_in(folder: &Path) -> PathBuf {
    folder.join("bundles")
}

/// Refuses a folder this process cannot write to, before anything is opened in it: SQLite
/// would otherwise open the store read-only and fail at the first commit.
fn check_writable(folder: &Path) -> Result<(), FolderError> {
    let probe = folder.join(format!(".trot-write-check-{}", std::process::id()));
    std::fs::write(&probe, b"")
        .and_then(|()| std::fs::remove_file(&probe))
        .map_err(|source| FolderError::NotWritable {
            path: folder.to_path_buf(),
            source,
        })
}

/// Takes the folder's lock, refusing a folder another coordinator holds.
fn lock(folder: &Path) -> Result<File, FolderError> {
    let lock = folder.join("lock");
    // Opened for reading when it exists: a lock needs no write access to the file.
    let file = match File::open(&lock) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => File::create(&lock),
        opened => opened,
    }
    .map_err(|source| FolderError::OpenLock {
        lock: lock.clone(),
        source,
    })?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => Err(FolderError::Busy {
            folder: folder.to_path_buf(),
            lock,
        }),
        Err(std::fs::TryLockError::Error(source)) => Err(FolderError::Lock { lock, source }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_claimed_folder_is_refused_to_a_second_claim_naming_it_and_freed_when_dropped() {
        let folder = tempfile::tempdir().unwrap();
        let first = DataFolder::claim(folder.path()).unwrap();
        let refusal = DataFolder::claim(folder.path()).err().expect("a refusal");
        assert!(matches!(refusal, FolderError::Busy { .. }), "{refusal}");
        let message = refusal.to_string();
        assert!(
            message.contains("another coordinator")
                && message.contains(&folder.path().display().to_string()),
            "{message}"
        );
        drop(first);
        DataFolder::claim(folder.path()).expect("the lock went with the first claim");
    }
}
