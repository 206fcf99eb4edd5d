//! Packed bundles: a robot bundle as a content-addressed set of files, to ship to workers.
//!
//! A packed bundle holds `robot.toml` (the loaded manifest, written out with its `urdf` path
//! relative to the bundle folder), the URDF's bytes and every collision mesh's bytes, each at
//! its path relative to the bundle folder. Its hash is SHA-256 over the sorted paths and
//! contents, so the same robot packs to the same hash on any machine (the built-in robot and
//! `robots/trotbot` pack alike), and a receiver checks what it got before using it. Unpacked,
//! it is an ordinary bundle folder that [`RobotBundle::load`] reads.

use crate::bundle::{BUILTIN_URDF, MANIFEST_FILE, RobotBundle};
use crate::bundle_error::BundleError;
use sha2::{Digest, Sha256};
use std::path::{Component, Path, PathBuf};

/// Largest packed bundle accepted (bytes): the wire's limit, defined in trot-proto.
use trot_proto::limits::MAX_BUNDLE_BYTES;

/// A bundle's files, sorted by path.
#[derive(Debug, Clone, PartialEq)]
pub struct PackedBundle {
    pub files: Vec<(String, Vec<u8>)>,
}

impl PackedBundle {
    /// Packs a loaded bundle.
    pub fn pack(bundle: &RobotBundle) -> Result<PackedBundle, BundleError> {
        let relative = |path: &Path| -> Result<String, BundleError> {
            let root = bundle.root.as_deref().unwrap_or(Path::new(""));
            let rel = path
                .strip_prefix(root)
                .map_err(|_| BundleError::NotARobot {
                    path: path.to_path_buf(),
                    problem: format!("lies outside the bundle folder {}", root.display()),
                })?;
            Ok(rel.to_string_lossy().replace('\\', "/"))
        };
        let (urdf_name, urdf_bytes) = match &bundle.root {
            None => ("trotbot.urdf".to_string(), BUILTIN_URDF.as_bytes().to_vec()),
            Some(_) => (
                relative(&bundle.urdf_path)?,
                std::fs::read(&bundle.urdf_path).map_err(BundleError::io(&bundle.urdf_path))?,
            ),
        };
        let mut manifest = bundle.manifest.clone();
        manifest.urdf = PathBuf::from(&urdf_name);
        let manifest_text = toml::to_string(&manifest)
            .map_err(|e| BundleError::Robot(format!("the manifest cannot be written: {e}")))?;
        let mut files = vec![
            (MANIFEST_FILE.to_string(), manifest_text.into_bytes()),
            (urdf_name, urdf_bytes),
        ];
        for mesh in bundle.meshes() {
            let bytes = std::fs::read(&mesh.path).map_err(BundleError::io(&mesh.path))?;
            files.push((relative(&mesh.path)?, bytes));
        }
        files.sort();
        files.dedup_by(|a, b| a.0 == b.0);
        Ok(PackedBundle { files })
    }

    /// The content hash: hex SHA-256 over every (path, length, content), in path order.
    pub fn hash(&self) -> String {
        let mut hasher = Sha256::new();
        for (path, content) in &self.files {
            hasher.update((path.len() as u64).to_le_bytes());
            hasher.update(path.as_bytes());
            hasher.update((content.len() as u64).to_le_bytes());
            hasher.update(content);
        }
        hex::encode(hasher.finalize())
    }

    pub fn size(&self) -> usize {
        self.files.iter().map(|(p, c)| p.len() + c.len()).sum()
    }

    /// Checks a received bundle: its size, its paths (relative, inside the folder) and, when
    /// `expected` is given, its hash.
    pub fn check(&self, expected: Option<&str>) -> Result<(), BundleError> {
        let refuse = |problem: String| Err(BundleError::Robot(format!("bundle: {problem}")));
        if self.size() > MAX_BUNDLE_BYTES {
            return refuse(format!(
                "{} bytes, more than the {MAX_BUNDLE_BYTES} allowed",
                self.size()
            ));
        }
        if !self.files.iter().any(|(p, _)| p == MANIFEST_FILE) {
            return refuse(format!("no {MANIFEST_FILE}"));
        }
        for (path, _) in &self.files {
            let inside = Path::new(path)
                .components()
                .all(|c| matches!(c, Component::Normal(_)));
            if path.is_empty() || !inside {
                return refuse(format!(
                    "file path '{path}' is not relative to the bundle folder"
                ));
            }
        }
        if let Some(expected) = expected {
            let actual = self.hash();
            if actual != expected {
                return refuse(format!("content hash {actual} does not match {expected}"));
            }
        }
        Ok(())
    }

    /// Writes the checked files into `cache/<hash>` (once: an existing folder is reused) and
    /// returns that folder.
    pub fn unpack(&self, cache: &Path) -> Result<PathBuf, BundleError> {
        self.check(None)?;
        let hash = self.hash();
        let folder = cache.join(&hash);
        if folder.join(MANIFEST_FILE).exists() {
            return Ok(folder);
        }
        // Written beside, then renamed: a folder named by its hash is always complete.
        let staging = cache.join(format!(".{hash}.{}", std::process::id()));
        for (path, content) in &self.files {
            let target = staging.join(path);
            if let Some(parent) = target.parent() {
                std::fs::create_dir_all(parent).map_err(BundleError::io(parent))?;
            }
            std::fs::write(&target, content).map_err(BundleError::io(&target))?;
        }
        match std::fs::rename(&staging, &folder) {
            Ok(()) => Ok(folder),
            // Another process unpacked the same bundle first.
            Err(_) if folder.join(MANIFEST_FILE).exists() => {
                std::fs::remove_dir_all(&staging).ok();
                Ok(folder)
            }
            Err(source) => Err(BundleError::Io {
                path: folder,
                source,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_builtin_robot_and_its_folder_pack_alike() {
        let builtin = PackedBundle::pack(&RobotBundle::builtin().unwrap()).unwrap();
        let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/trotbot");
        let on_disk = PackedBundle::pack(&RobotBundle::load(&folder).unwrap()).unwrap();
        assert_eq!(builtin.hash(), on_disk.hash());
    }

    #[test]
    fn an_unpacked_bundle_loads_and_repacks_to_the_same_hash() {
        let packed = PackedBundle::pack(&RobotBundle::builtin().unwrap()).unwrap();
        let cache = tempfile::tempdir().unwrap();
        let folder = packed.unpack(cache.path()).unwrap();
        assert!(folder.ends_with(packed.hash()));
        let again = PackedBundle::pack(&RobotBundle::load(&folder).unwrap()).unwrap();
        assert_eq!(again.hash(), packed.hash());
        assert_eq!(packed.unpack(cache.path()).unwrap(), folder);
    }

    #[test]
    fn tampered_or_escaping_bundles_are_refused() {
        let mut packed = PackedBundle::pack(&RobotBundle::builtin().unwrap()).unwrap();
        let hash = packed.hash();
        packed.files[0].1.push(b' ');
        let error = packed.check(Some(&hash)).unwrap_err().to_string();
        assert!(error.contains("does not match"), "{error}");
        packed.files.push(("../evil.stl".into(), vec![]));
        let error = packed.check(None).unwrap_err().to_string();
        assert!(error.contains("'../evil.stl'"), "{error}");
    }
}
