//! Packed bundles on disk: one folder per content hash, holding exactly the files received.
//!
//! The coordinator keeps every bundle it accepted in `DATA/bundles/HASH` and a worker keeps
//! those it fetched in `CACHE/HASH`; both read the folder back later (after a restart). What is
//! written is the received files, byte for byte, and nothing else, so the folder reads back as
//! the same packed bundle with the same hash whoever wrote its manifest and however (comments,
//! a `./` path, an extra file): the reader re-hashes exactly what it holds. A folder that does
//! not hash as its name says, or that holds a symbolic link or anything but files and folders,
//! is refused as damaged, and unpacking the bundle again replaces it.

use crate::bundle_error::BundleError;
use crate::pack::{PackedBundle, check_hash};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use trot_proto::limits::MAX_BUNDLE_BYTES;

impl PackedBundle {
    /// Writes the checked files into `parent/<hash>` and returns that folder. A folder there
    /// that holds exactly this bundle is reused; any other (damaged, a link) is replaced.
    pub fn unpack(&self, parent: &Path) -> Result<PathBuf, BundleError> {
        self.check(None)?;
        let hash = self.hash();
        let folder = parent.join(&hash);
        if PackedBundle::read_unpacked(parent, &hash).is_ok() {
            return Ok(folder);
        }
        // Written beside, then renamed: a folder named by its hash is always complete. The
        // staging name is this unpacking's alone, even beside another thread of this process.
        static UNPACKINGS: AtomicU64 = AtomicU64::new(0);
        let unpacking = UNPACKINGS.fetch_add(1, Ordering::Relaxed);
        let staging = parent.join(format!(".{hash}.{}.{unpacking}", std::process::id()));
        remove(&staging)?;
        if let Err(error) = self.write_into(&staging) {
            remove(&staging).ok();
            return Err(error);
        }
        let placed = match std::fs::rename(&staging, &folder) {
            Ok(()) => Ok(()),
            // Another process unpacked the same bundle first.
            Err(_) if PackedBundle::read_unpacked(parent, &hash).is_ok() => Ok(()),
            // What is there is damaged, or a link: replaced. (Only now, so that a process
            // unpacking the same bundle never removes another's good folder.)
            Err(_) => remove(&folder).and_then(|()| {
                std::fs::rename(&staging, &folder).map_err(BundleError::io(&folder))
            }),
        };
        remove(&staging).ok();
        placed.map(|()| folder)
    }

    /// The bundle unpacked in `parent/<hash>`, read back exactly and checked against `hash`.
    pub fn read_unpacked(parent: &Path, hash: &str) -> Result<PackedBundle, BundleError> {
        check_hash(hash)?;
        let folder = parent.join(hash);
        let metadata = std::fs::symlink_metadata(&folder).map_err(BundleError::io(&folder))?;
        if !metadata.is_dir() {
            return Err(not_a_plain(&folder));
        }
        let mut files = Vec::new();
        read_files(&folder, &folder, &mut files, &mut 0)?;
        files.sort();
        let packed = PackedBundle { files };
        packed.check(Some(hash))?;
        Ok(packed)
    }

    fn write_into(&self, staging: &Path) -> Result<(), BundleError> {
        std::fs::create_dir(staging).map_err(BundleError::io(staging))?;
        for (path, content) in &self.files {
            let target = staging.join(path);
            if let Some(parent) = target.parent() {
                std::fs::create_dir_all(parent).map_err(BundleError::io(parent))?;
            }
            std::fs::write(&target, content).map_err(BundleError::io(&target))?;
        }
        Ok(())
    }
}

/// Removes what is at `path` (a folder with its contents, a file, or a link but not what it
/// points to), if anything.
pub fn remove(path: &Path) -> Result<(), BundleError> {
    let removed = match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => Err(e),
        Ok(metadata) if metadata.is_dir() => std::fs::remove_dir_all(path),
        Ok(_) => std::fs::remove_file(path),
    };
    removed.map_err(BundleError::io(path))
}

/// Adds every file under `folder` to `files`, by its `/`-separated path relative to `root`;
/// refuses links and special files, and stops once more than the bundle limit was seen.
fn read_files(
    root: &Path,
    folder: &Path,
    files: &mut Vec<(String, Vec<u8>)>,
    bytes: &mut u64,
) -> Result<(), BundleError> {
    for entry in std::fs::read_dir(folder).map_err(BundleError::io(folder))? {
        let path = entry.map_err(BundleError::io(folder))?.path();
        let metadata = std::fs::symlink_metadata(&path).map_err(BundleError::io(&path))?;
        if metadata.is_dir() {
            read_files(root, &path, files, bytes)?;
            continue;
        }
        if !metadata.is_file() {
            return Err(not_a_plain(&path));
        }
        *bytes += metadata.len();
        if *bytes > MAX_BUNDLE_BYTES as u64 {
            return Err(BundleError::NotARobot {
                path: root.to_path_buf(),
                problem: format!("holds more than the {MAX_BUNDLE_BYTES} bytes a bundle may"),
            });
        }
        let relative = path
            .strip_prefix(root)
            .ok()
            .and_then(|p| p.to_str())
            .ok_or_else(|| BundleError::NotARobot {
                path: path.clone(),
                problem: "has a name that is not UTF-8".into(),
            })?
            .to_string();
        let content = std::fs::read(&path).map_err(BundleError::io(&path))?;
        files.push((relative, content));
    }
    Ok(())
}

fn not_a_plain(path: &Path) -> BundleError {
    BundleError::NotARobot {
        path: path.to_path_buf(),
        problem: "is a symbolic link or a special file: an unpacked bundle holds only plain files \
                  and folders"
            .into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bundle::{MANIFEST_FILE, RobotBundle};

    fn trotbot() -> PackedBundle {
        PackedBundle::pack(&RobotBundle::builtin().unwrap()).unwrap()
    }

    #[test]
    fn an_unpacked_bundle_reads_back_exactly_and_loads() {
        let mut packed = trotbot();
        packed
            .files
            .push(("notes/README".into(), b"by hand".to_vec()));
        packed.files.sort();
        let cache = tempfile::tempdir().unwrap();
        let folder = packed.unpack(cache.path()).unwrap();
        assert!(folder.ends_with(packed.hash()));
        let read = PackedBundle::read_unpacked(cache.path(), &packed.hash()).unwrap();
        assert_eq!(read, packed);
        assert!(RobotBundle::load(&folder).is_ok());
        assert_eq!(packed.unpack(cache.path()).unwrap(), folder);
    }

    #[test]
    fn a_damaged_folder_is_refused_and_unpacking_again_replaces_it() {
        let packed = trotbot();
        let hash = packed.hash();
        let cache = tempfile::tempdir().unwrap();
        let folder = packed.unpack(cache.path()).unwrap();
        std::fs::write(folder.join(MANIFEST_FILE), "name = \"other\"\n").unwrap();
        let error = PackedBundle::read_unpacked(cache.path(), &hash).unwrap_err();
        assert!(error.to_string().contains("does not match"), "{error}");
        packed.unpack(cache.path()).unwrap();
        assert_eq!(
            PackedBundle::read_unpacked(cache.path(), &hash).unwrap(),
            packed
        );
    }

    #[test]
    fn a_link_in_or_as_the_folder_is_refused_and_replaced_without_touching_its_target() {
        let packed = trotbot();
        let hash = packed.hash();
        let elsewhere = tempfile::tempdir().unwrap();
        let target = packed.unpack(elsewhere.path()).unwrap();
        let cache = tempfile::tempdir().unwrap();
        std::os::unix::fs::symlink(&target, cache.path().join(&hash)).unwrap();
        let error = PackedBundle::read_unpacked(cache.path(), &hash).unwrap_err();
        assert!(error.to_string().contains("symbolic link"), "{error}");
        packed.unpack(cache.path()).unwrap();
        assert!(!cache.path().join(&hash).is_symlink());
        assert!(
            target.join(MANIFEST_FILE).exists(),
            "the link's target was removed"
        );

        let folder = cache.path().join(&hash);
        std::fs::remove_file(folder.join("trotbot.urdf")).unwrap();
        std::os::unix::fs::symlink(target.join("trotbot.urdf"), folder.join("trotbot.urdf"))
            .unwrap();
        let error = PackedBundle::read_unpacked(cache.path(), &hash).unwrap_err();
        assert!(error.to_string().contains("symbolic link"), "{error}");
    }

    #[test]
    fn threads_unpacking_the_same_bundle_at_once_all_succeed() {
        let packed = trotbot();
        let cache = tempfile::tempdir().unwrap();
        std::thread::scope(|scope| {
            let unpackings: Vec<_> = (0..4)
                .map(|_| scope.spawn(|| packed.unpack(cache.path())))
                .collect();
            for unpacking in unpackings {
                unpacking.join().unwrap().unwrap();
            }
        });
        let read = PackedBundle::read_unpacked(cache.path(), &packed.hash()).unwrap();
        assert_eq!(read, packed);
        assert_eq!(
            std::fs::read_dir(cache.path()).unwrap().count(),
            1,
            "staging left"
        );
    }

    #[test]
    fn a_hash_that_is_not_hex_names_no_folder() {
        let cache = tempfile::tempdir().unwrap();
        let error = PackedBundle::read_unpacked(cache.path(), "../../etc").unwrap_err();
        assert!(error.to_string().contains("not a bundle hash"), "{error}");
    }
}
