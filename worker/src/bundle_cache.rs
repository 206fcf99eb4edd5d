//! The worker's robot models, by bundle hash.
//!
//! A task names its robot by the hash of its packed bundle. The first task of a robot fetches
//! the bundle from the coordinator, checks it against that hash and unpacks it into the cache
//! folder (where a restarted worker finds it again); its model is then built once and kept in
//! memory for every later task of the same robot. A bundle refused for what it holds (it does
//! not match its hash, its manifest or URDF is wrong, it builds no robot) is refused the same
//! way every time, so that refusal is kept too, and later tasks of it fail at once without
//! another fetch or build; a failed fetch or a file that could not be read or written is
//! tried again by the next task. Fetching is handed in by the caller, so this module knows
//! nothing of the connection.

use crate::bundle::{MANIFEST_FILE, RobotBundle};
use crate::bundle_error::BundleError;
use crate::model::RobotModel;
use crate::pack::PackedBundle;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

/// Why a task's robot model could not be had. Its message is the task's error on the wire,
/// reported as this worker's fault (another worker may do better).
#[derive(Debug, thiserror::Error)]
pub enum BundleFetchError {
    /// The coordinator did not hand over the bundle.
    #[error("fetching bundle {hash}: {}", .status.message())]
    Fetch { hash: String, status: tonic::Status },
    /// The cache folder could not be created.
    #[error(transparent)]
    CacheFolder(std::io::Error),
    /// The bundle received, or the one found in the cache folder, was refused.
    #[error(transparent)]
    Bundle(Arc<BundleError>),
    /// Building the model panicked.
    #[error(transparent)]
    Build(tokio::task::JoinError),
}

impl From<BundleError> for BundleFetchError {
    fn from(error: BundleError) -> BundleFetchError {
        BundleFetchError::Bundle(Arc::new(error))
    }
}

/// A bundle's model, or why what it holds makes none: the same whenever it is tried again.
type Built = Result<Arc<RobotModel>, Arc<BundleError>>;

/// Robot models by bundle hash: fetched, checked, unpacked and built once.
pub(crate) struct BundleCache {
    /// Where bundles are unpacked, one folder per hash.
    folder: PathBuf,
    models: Mutex<HashMap<String, Built>>,
}

impl BundleCache {
    pub(crate) fn new(folder: PathBuf) -> BundleCache {
        BundleCache {
            folder,
            models: Mutex::new(HashMap::new()),
        }
    }

    /// The model of bundle `hash` (or why its bundle makes none): kept from an earlier task,
    /// or built from the cache folder, calling `fetch` for the bundle first if the folder does
    /// not hold it.
    pub(crate) async fn model(
        &self,
        hash: &str,
        fetch: impl AsyncFnOnce() -> Result<PackedBundle, tonic::Status>,
    ) -> Result<Arc<RobotModel>, BundleFetchError> {
        if let Some(built) = self.models.lock().expect("model cache").get(hash) {
            return built.clone().map_err(BundleFetchError::Bundle);
        }
        let built = match self.build(hash, fetch).await {
            Ok(model) => Ok(Arc::new(model)),
            Err(BundleFetchError::Bundle(refused))
                if !matches!(*refused, BundleError::Io { .. }) =>
            {
                Err(refused)
            }
            Err(other) => return Err(other),
        };
        self.models
            .lock()
            .expect("model cache")
            .insert(hash.to_string(), built.clone());
        built.map_err(BundleFetchError::Bundle)
    }

    /// Fetches bundle `hash` unless the cache folder holds it, and builds its model.
    async fn build(
        &self,
        hash: &str,
        fetch: impl AsyncFnOnce() -> Result<PackedBundle, tonic::Status>,
    ) -> Result<RobotModel, BundleFetchError> {
        let folder = self.folder.join(hash);
        if !folder.join(MANIFEST_FILE).exists() {
            let packed = fetch().await.map_err(|status| BundleFetchError::Fetch {
                hash: hash.to_string(),
                status,
            })?;
            packed.check(Some(hash))?;
            std::fs::create_dir_all(&self.folder).map_err(BundleFetchError::CacheFolder)?;
            packed.unpack(&self.folder)?;
        }
        let build = move || RobotModel::build(&RobotBundle::load(&folder)?);
        let model = tokio::task::spawn_blocking(build)
            .await
            .map_err(BundleFetchError::Build)??;
        Ok(model)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    fn trotbot() -> PackedBundle {
        PackedBundle::pack(&RobotBundle::builtin().unwrap()).unwrap()
    }

    #[tokio::test]
    async fn a_bundle_is_fetched_and_built_once_then_kept() {
        let cache_folder = tempfile::tempdir().unwrap();
        let cache = BundleCache::new(cache_folder.path().to_path_buf());
        let packed = trotbot();
        let hash = packed.hash();
        let fetches = AtomicUsize::new(0);
        let fetch = async || {
            fetches.fetch_add(1, Ordering::SeqCst);
            Ok(packed.clone())
        };
        let first = cache.model(&hash, fetch).await.unwrap();
        let second = cache.model(&hash, fetch).await.unwrap();
        assert_eq!(fetches.load(Ordering::SeqCst), 1);
        assert!(Arc::ptr_eq(&first, &second), "the model was built twice");
        assert!(cache_folder.path().join(&hash).join(MANIFEST_FILE).exists());
    }

    #[tokio::test]
    async fn a_bundle_that_makes_no_robot_is_refused_from_memory_the_next_time() {
        let cache_folder = tempfile::tempdir().unwrap();
        let cache = BundleCache::new(cache_folder.path().to_path_buf());
        let broken = PackedBundle {
            files: vec![(MANIFEST_FILE.to_string(), b"not = [toml".to_vec())],
        };
        let hash = broken.hash();
        let fetches = AtomicUsize::new(0);
        let fetch = async || {
            fetches.fetch_add(1, Ordering::SeqCst);
            Ok(broken.clone())
        };
        let first = cache.model(&hash, fetch).await.unwrap_err().to_string();
        // Without the unpacked folder, trying again would fetch it again.
        std::fs::remove_dir_all(cache_folder.path().join(&hash)).unwrap();
        let second = cache.model(&hash, fetch).await.unwrap_err().to_string();
        assert_eq!(first, second);
        assert!(first.contains(MANIFEST_FILE), "{first}");
        assert_eq!(fetches.load(Ordering::SeqCst), 1, "fetched again");
    }

    #[tokio::test]
    async fn a_failed_fetch_is_tried_again_by_the_next_task() {
        let cache_folder = tempfile::tempdir().unwrap();
        let cache = BundleCache::new(cache_folder.path().to_path_buf());
        let packed = trotbot();
        let refuse = async || Err(tonic::Status::unavailable("no coordinator"));
        assert!(cache.model(&packed.hash(), refuse).await.is_err());
        let fetch = async || Ok(packed.clone());
        assert!(cache.model(&packed.hash(), fetch).await.is_ok());
    }

    #[tokio::test]
    async fn a_bundle_unpacked_by_an_earlier_worker_is_not_fetched() {
        let cache_folder = tempfile::tempdir().unwrap();
        let packed = trotbot();
        packed.unpack(cache_folder.path()).unwrap();
        let cache = BundleCache::new(cache_folder.path().to_path_buf());
        let refuse = async || Err(tonic::Status::unavailable("no coordinator"));
        assert!(cache.model(&packed.hash(), refuse).await.is_ok());
    }

    #[tokio::test]
    async fn a_refused_fetch_or_a_bundle_of_another_hash_says_why() {
        let cache_folder = tempfile::tempdir().unwrap();
        let cache = BundleCache::new(cache_folder.path().to_path_buf());
        let refuse = async || Err(tonic::Status::not_found("no such bundle"));
        let error = cache.model("abc", refuse).await.unwrap_err().to_string();
        assert_eq!(error, "fetching bundle abc: no such bundle");
        let other = async || Ok(trotbot());
        let error = cache.model("abc", other).await.unwrap_err();
        assert!(matches!(error, BundleFetchError::Bundle(_)), "{error}");
        assert!(error.to_string().contains("does not match abc"), "{error}");
    }
}
