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

use crate::byte_lru::ByteLru;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use trot_worker::pack::check_hash;
use trot_worker::{BundleError, GaitBounds, PackedBundle, RobotBundle, RobotModel, unpacked};

/// The default cap of the bundles held in memory (bytes): twice the largest bundle.
pub const DEFAULT_CACHE_BYTES: usize = 2 * trot_proto::limits::MAX_BUNDLE_BYTES;

/// A bundle the coordinator accepted: its files and the gait bounds its manifest sets.
pub struct Accepted {
    pub packed: Arc<PackedBundle>,
    pub bounds: GaitBounds,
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
}

impl BundleStore {
    /// The bundles kept in `folder`, at most `cache_bytes` of them held in memory.
    pub fn new(folder: PathBuf, cache_bytes: usize) -> BundleStore {
        BundleStore {
            folder,
            cache: Mutex::new(ByteLru::new(cache_bytes)),
        }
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
        let model = RobotModel::build(&RobotBundle::load(&self.folder.join(hash))?)?;
        let bytes = packed.size();
        let accepted = Arc::new(Accepted {
            packed: Arc::new(packed),
            bounds: model.bounds,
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
}
