//! Robot bundles the coordinator holds, by content hash: unpacked once into the data folder,
//! checked by building the robot, and served to workers that ask for them.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use trot_worker::{BundleError, GaitBounds, PackedBundle, RobotBundle, RobotModel};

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
    /// Returns its hash.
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
        let model = RobotModel::build(&RobotBundle::load(&folder)?)?;
        let accepted = Arc::new(Accepted {
            packed: Arc::new(packed),
            bounds: model.bounds,
        });
        self.accepted
            .lock()
            .expect("bundle store")
            .insert(hash.clone(), accepted.clone());
        Ok((hash, accepted))
    }

    /// A bundle unpacked by an earlier coordinator on this data folder, by hash.
    pub fn reopen(&self, hash: &str) -> Result<Arc<Accepted>, BundleError> {
        if let Some(accepted) = self.get(hash) {
            return Ok(accepted);
        }
        let packed = PackedBundle::pack(&RobotBundle::load(&self.folder.join(hash))?)?;
        packed.check(Some(hash))?;
        self.accept(packed).map(|(_, accepted)| accepted)
    }

    pub fn get(&self, hash: &str) -> Option<Arc<Accepted>> {
        self.accepted
            .lock()
            .expect("bundle store")
            .get(hash)
            .cloned()
    }
}
