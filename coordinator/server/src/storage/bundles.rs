//! Robot bundles the coordinator holds, by content hash: kept in the data folder exactly as
//! received (`bundles/HASH`), checked by building the robot, and served to workers that ask
//! for them. A restarted coordinator reads a run's bundle back from that folder and re-hashes
//! exactly what is there, so any client's bundle (a hand-written manifest, extra files) comes
//! back as it was sent; a bundle refused on arrival leaves nothing behind.
//!
//! In memory, accepted bundles are cached up to a cap of bytes (`--bundle-cache-mib`), the
//! least recently used evicted first, so that a coordinator's memory does not grow with every
//! bundle it was ever sent. A bundle not in the cache is read back from the data folder
//! (re-hashed and built again) when a worker fetches it or a run of it resumes.
//!
//! A bundle no run names any more (its last run was deleted) is [removed](BundleStore::remove)
//! from memory and from the folder; on opening, the coordinator [sweeps](BundleStore::sweep)
//! away the folders of bundles no stored run names (left by a deletion interrupted before its
//! bundle went). Creates [claim](BundleStore::claim) the bundles while they accept one and
//! record its run, and a removal waits for the claims, so that it never takes away a bundle
//! that a run being created is about to name.

use crate::storage::byte_lru::ByteLru;
use std::collections::BTreeSet;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use tokio::sync::{OwnedRwLockReadGuard, OwnedRwLockWriteGuard, RwLock};
use trot_worker::pack::check_hash;
use trot_worker::{
    BundleError, Envelope, GaitBounds, PackedBundle, RobotBundle, RobotModel, unpacked,
};

/// The default cap of the bundles held in memory (bytes): twice the largest bundle.
pub const DEFAULT_CACHE_BYTES: usize = 2 * trot_proto::limits::MAX_BUNDLE_BYTES;

/// A bundle the coordinator accepted: its files, its robot's name, the gait bounds its
/// manifest sets and its safety envelope (`[safety]`), which every candidate of its runs is
/// clamped into before dispatch.
pub struct Accepted {
    pub packed: Arc<PackedBundle>,
    pub robot: String,
    pub bounds: GaitBounds,
    pub envelope: Option<Envelope>,
}

/// Why a bundle a worker asked for cannot be served.
#[derive(Debug, thiserror::Error)]
pub enum Unavailable {
    /// The coordinator never accepted a bundle of this hash (or it is not a hash).
    #[error("no bundle with hash {0}")]
    Unknown(String),
    /// Its folder is there but no longer reads back as the bundle (damaged on disk).
    #[error("the bundle {hash} in the data folder cannot be read back: {source}")]
    Damaged {
        hash: String,
        source: Box<BundleError>,
    },
    /// The task reading it was lost (the coordinator is shutting down).
    #[error("reading the bundle {0} was interrupted")]
    Interrupted(String),
}

pub struct BundleStore {
    folder: PathBuf,
    cache: Mutex<ByteLru<Arc<Accepted>>>,
    /// Read by creates from accepting a bundle to recording its run; written by removals.
    claims: Arc<RwLock<()>>,
}

/// Held by a create from accepting its bundle until its run is recorded: no bundle is removed
/// meanwhile.
pub struct BundleClaim {
    _held: OwnedRwLockReadGuard<()>,
}

/// Held while bundles are removed: no create holds a claim meanwhile.
pub struct Removal {
    _held: OwnedRwLockWriteGuard<()>,
}

impl BundleStore {
    /// The bundles kept in `folder`, at most `cache_bytes` of them held in memory.
    pub fn new(folder: PathBuf, cache_bytes: usize) -> BundleStore {
        BundleStore {
            folder,
            cache: Mutex::new(ByteLru::new(cache_bytes)),
            claims: Arc::new(RwLock::new(())),
        }
    }

    /// A claim for a create, taken before it accepts its bundle and dropped once its run is
    /// recorded in the store.
    pub async fn claim(&self) -> BundleClaim {
        BundleClaim {
            _held: self.claims.clone().read_owned().await,
        }
    }

    /// Waits for the creates in progress to record their runs, and holds off new ones while
    /// the returned guard lives: what [`BundleStore::remove`] needs to find unused bundles.
    pub async fn removal(&self) -> Removal {
        Removal {
            _held: self.claims.clone().write_owned().await,
        }
    }

    /// Removes the bundle `hash` from memory and from the data folder (blocking); the caller
    /// holds a [`Removal`] and has found that no run names it.
    pub fn remove(&self, hash: &str, _removal: &Removal) -> Result<(), BundleError> {
        check_hash(hash)?;
        self.cache.lock().expect("bundle cache").remove(hash);
        unpacked::remove(&self.folder.join(hash))
    }

    /// Removes from the data folder every bundle not in `in_use` (blocking, on opening, before
    /// any create); returns their hashes. Hidden entries (unpackings) and names that are not
    /// bundle hashes are left alone.
    pub fn sweep(&self, in_use: &BTreeSet<String>) -> Result<Vec<String>, BundleError> {
        let unreadable = |source| BundleError::Io {
            path: self.folder.clone(),
            source,
        };
        let entries = match std::fs::read_dir(&self.folder) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
            listed => listed.map_err(unreadable)?,
        };
        let mut removed = Vec::new();
        for entry in entries {
            let name = entry.map_err(unreadable)?.file_name();
            let Some(name) = name.to_str() else { continue };
            if check_hash(name).is_ok() && !in_use.contains(name) {
                unpacked::remove(&self.folder.join(name))?;
                removed.push(name.to_string());
            }
        }
        removed.sort();
        Ok(removed)
    }

    /// Checks, unpacks and loads `packed` (blocking: building a robot reads its meshes).
    /// Returns its hash. A bundle that does not build is removed from the data folder.
    pub fn accept(&self, packed: PackedBundle) -> Result<(String, Arc<Accepted>), BundleError> {
        let hash = packed.hash();
        if let Some(accepted) = self.cached(&hash) {
            return Ok((hash, accepted));
        }
        std::fs::create_dir_all(&self.folder).map_err(|source| BundleError::Io {
            path: self.folder.clone(),
            source,
        })?;
        let folder = packed.unpack(&self.folder)?;
        let accepted = self.load(&hash, packed).inspect_err(|_| {
            if let Err(e) = unpacked::remove(&folder) {
                tracing::warn!("removing the refused bundle: {e}");
            }
        })?;
        Ok((hash, accepted))
    }

    /// A bundle kept in the data folder (by this coordinator or an earlier one), by hash:
    /// from memory, or read back as it was received, and refused if it is missing or does
    /// not hash as it did (blocking).
    pub fn reopen(&self, hash: &str) -> Result<Arc<Accepted>, BundleError> {
        if let Some(accepted) = self.cached(hash) {
            return Ok(accepted);
        }
        let packed = PackedBundle::read_unpacked(&self.folder, hash)?;
        tracing::info!(bundle = %hash, "read back from the data folder");
        self.load(hash, packed)
    }

    /// The bundle a worker asks for (blocking if it is not in memory).
    pub fn fetch(&self, hash: &str) -> Result<Arc<Accepted>, Unavailable> {
        if let Some(accepted) = self.cached(hash) {
            return Ok(accepted);
        }
        if check_hash(hash).is_err() || !self.folder.join(hash).exists() {
            return Err(Unavailable::Unknown(hash.to_string()));
        }
        self.reopen(hash).map_err(|source| Unavailable::Damaged {
            hash: hash.to_string(),
            source: Box::new(source),
        })
    }

    /// Builds the robot unpacked under `hash` and caches the bundle as accepted.
    fn load(&self, hash: &str, packed: PackedBundle) -> Result<Arc<Accepted>, BundleError> {
        let robot = RobotBundle::load(&self.folder.join(hash))?;
        let model = RobotModel::build(&robot)?;
        let bytes = packed.size();
        let accepted = Arc::new(Accepted {
            packed: Arc::new(packed),
            robot: robot.name,
            bounds: model.bounds,
            envelope: model.envelope,
        });
        let evicted =
            self.cache
                .lock()
                .expect("bundle cache")
                .insert(hash, accepted.clone(), bytes);
        for hash in evicted {
            tracing::debug!(bundle = %hash, "evicted from memory");
        }
        Ok(accepted)
    }

    /// The robot of a bundle the coordinator holds, built anew from the data folder (blocking):
    /// for the coordinator's own recordings of a run's gait (the dashboard's replay).
    pub fn model(&self, hash: &str) -> Result<RobotModel, Unavailable> {
        self.fetch(hash)?;
        RobotBundle::load(&self.folder.join(hash))
            .and_then(|bundle| RobotModel::build(&bundle))
            .map_err(|source| Unavailable::Damaged {
                hash: hash.to_string(),
                source: Box::new(source),
            })
    }

    fn cached(&self, hash: &str) -> Option<Arc<Accepted>> {
        self.cache.lock().expect("bundle cache").get(hash)
    }

    /// The bytes of the bundles held in memory now.
    pub fn cached_bytes(&self) -> usize {
        self.cache.lock().expect("bundle cache").used()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The built-in robot with an extra file of `padding` bytes, so that `tag` makes its hash
    /// its own.
    fn padded(tag: u8, padding: usize) -> PackedBundle {
        let mut packed = PackedBundle::pack(&RobotBundle::builtin().unwrap()).unwrap();
        packed
            .files
            .push(("padding.bin".into(), vec![tag; padding]));
        packed.files.sort();
        packed
    }

    #[test]
    fn bundles_past_the_cap_leave_memory_and_are_read_back_from_the_folder() {
        let folder = tempfile::tempdir().unwrap();
        let a = padded(1, 60_000);
        let b = padded(2, 60_000);
        let store = BundleStore::new(folder.path().to_path_buf(), 100_000);
        let (hash_a, _) = store.accept(a.clone()).unwrap();
        let (hash_b, _) = store.accept(b).unwrap();
        assert!(store.cached_bytes() <= 100_000, "{}", store.cached_bytes());
        assert!(
            store.cached(&hash_a).is_none(),
            "the older bundle is still held"
        );
        assert!(store.cached(&hash_b).is_some());
        // Served all the same, read back exactly, and held again (evicting the other).
        let fetched = store.fetch(&hash_a).unwrap();
        assert_eq!(*fetched.packed, a);
        assert!(store.cached(&hash_a).is_some() && store.cached(&hash_b).is_none());
        let unknown = "0".repeat(64);
        assert!(matches!(
            store.fetch(&unknown),
            Err(Unavailable::Unknown(_))
        ));
        assert!(matches!(
            store.fetch("../etc"),
            Err(Unavailable::Unknown(_))
        ));
        // A bundle damaged on disk while out of memory is refused, naming it.
        std::fs::write(folder.path().join(&hash_b).join("padding.bin"), b"x").unwrap();
        let damaged = store.fetch(&hash_b).err().expect("a refusal").to_string();
        assert!(
            damaged.contains(&hash_b) && damaged.contains("does not match"),
            "{damaged}"
        );
    }

    #[tokio::test]
    async fn a_removed_bundle_leaves_memory_and_folder_and_the_sweep_keeps_those_in_use() {
        let folder = tempfile::tempdir().unwrap();
        let store = BundleStore::new(folder.path().to_path_buf(), 1 << 30);
        let (used, _) = store.accept(padded(1, 10)).unwrap();
        let (unused, _) = store.accept(padded(2, 10)).unwrap();
        let (removed, _) = store.accept(padded(3, 10)).unwrap();
        std::fs::create_dir(folder.path().join(".unpacking")).unwrap();
        {
            let removal = store.removal().await;
            store.remove(&removed, &removal).unwrap();
            assert!(store.remove("../x", &removal).is_err());
        }
        assert!(!folder.path().join(&removed).exists());
        assert!(matches!(
            store.fetch(&removed),
            Err(Unavailable::Unknown(_))
        ));
        let swept = store.sweep(&BTreeSet::from([used.clone()])).unwrap();
        assert_eq!(swept, std::slice::from_ref(&unused));
        assert!(folder.path().join(&used).is_dir());
        assert!(!folder.path().join(&unused).exists());
        assert!(
            folder.path().join(".unpacking").is_dir(),
            "a hidden entry was swept"
        );
        // A claim held by a create keeps removals waiting.
        let claim = store.claim().await;
        let waiting = tokio::time::timeout(std::time::Duration::from_millis(50), store.removal());
        assert!(waiting.await.is_err(), "a removal went ahead of a claim");
        drop(claim);
        drop(store.removal().await);
    }
}
