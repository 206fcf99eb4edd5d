//! The worker's robot models, by bundle hash.
//!
//! A task names its robot by the hash of its packed bundle (refused unless it is one: it names
//! a folder). The first task of a robot fetches the bundle from the coordinator, checks it
//! against that hash and unpacks it into the cache folder, where a restarted worker finds it
//! again; a bundle found there is read back and re-hashed first, and one that does not match,
//! or holds a link, is fetched again and replaced. Its model is then built once and kept in
//! memory for every later task of the same robot. A bundle refused for what it holds (it does
//! not match its hash, its manifest or URDF is wrong, it builds no robot) is refused the same
//! way every time, so that refusal is kept too, and later tasks of it fail at once without
//! another fetch or build; a failed fetch or a file that could not be read or written is
//! tried again by the next task. Fetching is handed in by the caller, so this module knows
//! nothing of the connection.
//!
//! The cache folder is this user's alone: made with mode 0700, and refused if it is a link,
//! belongs to another user, or is open to others and cannot be closed.

use crate::bundle::RobotBundle;
use crate::bundle_error::BundleError;
use crate::model::RobotModel;
use crate::pack::{PackedBundle, check_hash};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// Why a task's robot model could not be had. Its message is the task's error on the wire,
/// reported as this worker's fault (another worker may do better).
#[derive(Debug, thiserror::Error)]
pub enum BundleFetchError {
    /// The coordinator did not hand over the bundle.
    #[error("fetching bundle {hash}: {}", .status.message())]
    Fetch { hash: String, status: tonic::Status },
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

/// The cache folder cannot be this user's alone.
#[derive(Debug, thiserror::Error)]
#[error("the bundle cache {}: {problem}", folder.display())]
pub struct CacheFolderError {
    pub folder: PathBuf,
    pub problem: String,
}

/// Robot models by bundle hash: fetched, checked, unpacked and built once.
pub(crate) struct BundleCache {
    /// Where bundles are unpacked, one folder per hash.
    folder: PathBuf,
    models: Mutex<HashMap<String, Built>>,
}

impl BundleCache {
    /// The cache in `folder`, made (mode 0700) if missing and checked to be this user's alone.
    pub(crate) fn open(folder: PathBuf) -> Result<BundleCache, CacheFolderError> {
        make_private(&folder).map_err(|problem| CacheFolderError {
            folder: folder.clone(),
            problem,
        })?;
        Ok(BundleCache {
            folder,
            models: Mutex::new(HashMap::new()),
        })
    }

    /// The model of bundle `hash` (or why its bundle makes none): kept from an earlier task,
    /// or built from the cache folder, calling `fetch` for the bundle first if the folder does
    /// not hold it.
    pub(crate) async fn model(
        &self,
        hash: &str,
        fetch: impl AsyncFnOnce() -> Result<PackedBundle, tonic::Status>,
    ) -> Result<Arc<RobotModel>, BundleFetchError> {
        check_hash(hash)?;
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
        if let Err(damage) = PackedBundle::read_unpacked(&self.folder, hash) {
            if std::fs::symlink_metadata(&folder).is_ok() {
                tracing::warn!("cached bundle refused ({damage}); fetching it again");
            }
            let packed = fetch().await.map_err(|status| BundleFetchError::Fetch {
                hash: hash.to_string(),
                status,
            })?;
            packed.check(Some(hash))?;
            packed.unpack(&self.folder)?;
        }
        let build = move || RobotModel::build(&RobotBundle::load(&folder)?);
        let model = tokio::task::spawn_blocking(build)
            .await
            .map_err(BundleFetchError::Build)??;
        Ok(model)
    }
}

/// Makes `folder` (and missing parents) with mode 0700, or checks the one there: a folder, not
/// a link, owned by this user, and closed to others (closed now if it was open).
fn make_private(folder: &Path) -> Result<(), String> {
    use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
    std::fs::DirBuilder::new()
        .recursive(true)
        .mode(0o700)
        .create(folder)
        .map_err(|e| e.to_string())?;
    let metadata = std::fs::symlink_metadata(folder).map_err(|e| e.to_string())?;
    if metadata.file_type().is_symlink() {
        return Err("is a symbolic link: give the folder itself".into());
    }
    if !metadata.is_dir() {
        return Err("is not a folder".into());
    }
    let me = rustix::process::getuid().as_raw();
    if metadata.uid() != me {
        return Err(format!(
            "belongs to user {}, not to this one ({me})",
            metadata.uid()
        ));
    }
    if metadata.mode() & 0o077 != 0 {
        std::fs::set_permissions(folder, std::fs::Permissions::from_mode(0o700))
            .map_err(|e| format!("is open to other users and cannot be closed: {e}"))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bundle::MANIFEST_FILE;
    use std::sync::atomic::{AtomicUsize, Ordering};

    fn trotbot() -> PackedBundle {
        PackedBundle::pack(&RobotBundle::builtin().unwrap()).unwrap()
    }

    #[tokio::test]
    async fn a_bundle_is_fetched_and_built_once_then_kept() {
        let cache_folder = tempfile::tempdir().unwrap();
        let cache = BundleCache::open(cache_folder.path().to_path_buf()).unwrap();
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
        let cache = BundleCache::open(cache_folder.path().to_path_buf()).unwrap();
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
        // A bundle that builds nothing is not kept unpacked, so only the refusal kept in memory
        // spares the next task a fetch.
        assert!(!cache_folder.path().join(&hash).exists());
        let second = cache.model(&hash, fetch).await.unwrap_err().to_string();
        assert_eq!(first, second);
        assert!(first.contains(MANIFEST_FILE), "{first}");
        assert_eq!(fetches.load(Ordering::SeqCst), 1, "fetched again");
    }

    #[tokio::test]
    async fn a_failed_fetch_is_tried_again_by_the_next_task() {
        let cache_folder = tempfile::tempdir().unwrap();
        let cache = BundleCache::open(cache_folder.path().to_path_buf()).unwrap();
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
        let cache = BundleCache::open(cache_folder.path().to_path_buf()).unwrap();
        let refuse = async || Err(tonic::Status::unavailable("no coordinator"));
        assert!(cache.model(&packed.hash(), refuse).await.is_ok());
    }

    #[tokio::test]
    async fn a_refused_fetch_or_a_bundle_of_another_hash_says_why() {
        let cache_folder = tempfile::tempdir().unwrap();
        let cache = BundleCache::open(cache_folder.path().to_path_buf()).unwrap();
        let absent = "ab".repeat(32);
        let refuse = async || Err(tonic::Status::not_found("no such bundle"));
        let error = cache.model(&absent, refuse).await.unwrap_err().to_string();
        assert_eq!(error, format!("fetching bundle {absent}: no such bundle"));
        let other = async || Ok(trotbot());
        let error = cache.model(&absent, other).await.unwrap_err();
        assert!(matches!(error, BundleFetchError::Bundle(_)), "{error}");
        assert!(
            error
                .to_string()
                .contains(&format!("does not match {absent}")),
            "{error}"
        );
    }

    #[tokio::test]
    async fn a_tampered_cached_bundle_is_fetched_again_and_replaced() {
        let cache_folder = tempfile::tempdir().unwrap();
        let packed = trotbot();
        let hash = packed.hash();
        let folder = packed.unpack(cache_folder.path()).unwrap();
        std::fs::write(folder.join("extra"), "planted").unwrap();
        let cache = BundleCache::open(cache_folder.path().to_path_buf()).unwrap();
        let fetches = AtomicUsize::new(0);
        let fetch = async || {
            fetches.fetch_add(1, Ordering::SeqCst);
            Ok(packed.clone())
        };
        cache.model(&hash, fetch).await.unwrap();
        assert_eq!(fetches.load(Ordering::SeqCst), 1);
        assert!(
            !folder.join("extra").exists(),
            "the tampered folder was kept"
        );
    }

    #[test]
    fn the_cache_folder_is_made_private_and_a_link_is_refused() {
        use std::os::unix::fs::PermissionsExt;
        let parent = tempfile::tempdir().unwrap();
        let folder = parent.path().join("cache");
        BundleCache::open(folder.clone()).unwrap();
        let mode = std::fs::metadata(&folder).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o700);
        std::fs::set_permissions(&folder, std::fs::Permissions::from_mode(0o777)).unwrap();
        BundleCache::open(folder.clone()).unwrap();
        let mode = std::fs::metadata(&folder).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o700, "an open cache folder was left open");
        let link = parent.path().join("link");
        std::os::unix::fs::symlink(&folder, &link).unwrap();
        let error = BundleCache::open(link).err().unwrap().to_string();
        assert!(error.contains("symbolic link"), "{error}");
    }

    #[tokio::test]
    async fn a_task_hash_that_is_not_hex_is_refused_before_any_fetch() {
        let cache_folder = tempfile::tempdir().unwrap();
        let cache = BundleCache::open(cache_folder.path().to_path_buf()).unwrap();
        let fetch = async || -> Result<PackedBundle, tonic::Status> { panic!("fetched") };
        let error = cache.model("../../x", fetch).await.unwrap_err().to_string();
        assert!(error.contains("not a bundle hash"), "{error}");
    }
}
