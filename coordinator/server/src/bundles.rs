//! Robot bundles the coordinator holds, by content hash: kept in the data folder exactly as
//! received (`bundles/HASH`), checked by building the robot, and served to workers that ask
//! for them. A restarted coordinator reads a run's bundle back from that folder and re-hashes
//! exactly what is there, so any client's bundle (a hand-written manifest, extra files) comes
//! back as it was sent; a bundle refused on arrival leaves nothing behind.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use trot_worker::{BundleError, GaitBounds, PackedBundle, RobotBundle, RobotModel, unpacked};

/// A bundle the coordinator accepted: its files and the gait bounds its manifest sets.
pub struct Accepted {
    pub packed: Arc<PackedBundle>,
    pub bounds: GaitBounds,
}

pub struct BundleStore {
    folder: PathBuf,
    accepted: Mutex<HashMap<String, Arc<Accepted>>>,
}

impl BundleStore {
    pub fn new(folder: PathBuf) -> BundleStore {
        BundleStore {
            folder,
            accepted: Mutex::new(HashMap::new()),
        }
    }

    /// Checks, unpacks and loads `packed` (blocking: building a robot reads its meshes).
    /// Returns its hash. A bundle that does not build is removed from the data folder.
    pub fn accept(&self, packed: PackedBundle) -> Result<(String, Arc<Accepted>), BundleError> {
        let hash = packed.hash();
        if let Some(accepted) = self.get(&hash) {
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

    /// A bundle kept by an earlier coordinator on this data folder, by hash: read back as it
    /// was received, and refused if it is missing or does not hash as it did.
    pub fn reopen(&self, hash: &str) -> Result<Arc<Accepted>, BundleError> {
        if let Some(accepted) = self.get(hash) {
            return Ok(accepted);
        }
        let packed = PackedBundle::read_unpacked(&self.folder, hash)?;
        self.load(hash, packed)
    }

    /// Builds the robot unpacked under `hash` and holds the bundle as accepted.
    fn load(&self, hash: &str, packed: PackedBundle) -> Result<Arc<Accepted>, BundleError> {
        let model = RobotModel::build(&RobotBundle::load(&self.folder.join(hash))?)?;
        let accepted = Arc::new(Accepted {
            packed: Arc::new(packed),
            bounds: model.bounds,
        });
        self.accepted
            .lock()
            .expect("bundle store")
            .insert(hash.to_string(), accepted.clone());
        Ok(accepted)
    }

    pub fn get(&self, hash: &str) -> Option<Arc<Accepted>> {
        self.accepted
            .lock()
            .expect("bundle store")
            .get(hash)
            .cloned()
    }
}
