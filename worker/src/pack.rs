//! Packed bundles: a robot bundle as a content-addressed set of files, to ship to workers.
//!
//! A packed bundle holds `robot.toml` (the loaded manifest, written out with its `urdf` path
//! relative to the bundle folder), the URDF's bytes and every collision mesh's bytes, each at
//! its path relative to the bundle folder. Its hash is SHA-256 over the sorted paths and
//! contents, so the same robot packs to the same hash on any machine (the built-in robot and
//! `robots/trotbot` pack alike), and a receiver checks what it got before using it: its paths,
//! and a manifest that names its URDF inside the bundle (a local manifest may point elsewhere;
//! packing brings that file in). Unpacked ([`crate::unpacked`]), it is an ordinary bundle
//! folder that [`RobotBundle::load`] reads.

use crate::bundle::{BUILTIN_URDF, MANIFEST_FILE, RobotBundle};
use crate::bundle_error::BundleError;
use crate::manifest::Manifest;
use sha2::{Digest, Sha256};
use std::path::{Component, Path, PathBuf};

/// Largest packed bundle accepted (bytes) and most files in it: the wire's limits, defined in
/// trot-proto.
use trot_proto::limits::{MAX_BUNDLE_BYTES, MAX_BUNDLE_FILES};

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

    /// Checks a received bundle: its file count and size, its paths (relative, inside the
    /// folder, each once), when `expected` is given its hash, and its manifest (naming a URDF
    /// among its files). Its cost grows as n log n in its n files, at most
    /// [`MAX_BUNDLE_FILES`]: the count is checked first.
    pub fn check(&self, expected: Option<&str>) -> Result<(), BundleError> {
        if self.files.len() > MAX_BUNDLE_FILES {
            return refuse(format!(
                "{} files, more than the {MAX_BUNDLE_FILES} allowed",
                self.files.len()
            ));
        }
        if self.size() > MAX_BUNDLE_BYTES {
            return refuse(format!(
                "{} bytes, more than the {MAX_BUNDLE_BYTES} allowed",
                self.size()
            ));
        }
        self.check_paths()?;
        if let Some(expected) = expected {
            let actual = self.hash();
            if actual != expected {
                return refuse(format!("content hash {actual} does not match {expected}"));
            }
        }
        self.check_manifest()
    }

    /// Every path plain and relative ([`is_plain_relative`]), and none twice: the paths
    /// sorted, each compared with the next.
    fn check_paths(&self) -> Result<(), BundleError> {
        if let Some((path, _)) = self.files.iter().find(|(path, _)| !is_plain_relative(path)) {
            return refuse(format!(
                "file path '{path}' is not relative to the bundle folder"
            ));
        }
        let mut paths: Vec<&str> = self.files.iter().map(|(path, _)| path.as_str()).collect();
        paths.sort_unstable();
        match paths.windows(2).find(|pair| pair[0] == pair[1]) {
            Some(pair) => refuse(format!("file path '{}' appears twice", pair[0])),
            None => Ok(()),
        }
    }

    /// A received manifest must parse and name its URDF inside the bundle, among its files:
    /// a path out of it would have the receiver read a file of its own, which the hash does
    /// not fix (a local manifest may point elsewhere: [`PackedBundle::pack`] brings the file in).
    fn check_manifest(&self) -> Result<(), BundleError> {
        let Some((_, text)) = self.files.iter().find(|(p, _)| p == MANIFEST_FILE) else {
            return refuse(format!("no {MANIFEST_FILE}"));
        };
        let manifest = std::str::from_utf8(text)
            .map_err(|e| e.to_string())
            .and_then(|text| Manifest::parse(text).map_err(|e| e.to_string()))
            .map_err(|problem| BundleError::Robot(format!("bundle: {MANIFEST_FILE}: {problem}")))?;
        let urdf = &manifest.urdf;
        let named = |problem: &str| {
            refuse(format!(
                "{MANIFEST_FILE}: urdf = \"{}\" {problem}",
                urdf.display()
            ))
        };
        let inside: Option<Vec<&str>> = urdf
            .components()
            .filter(|c| *c != Component::CurDir)
            .map(|c| match c {
                Component::Normal(name) => name.to_str(),
                _ => None,
            })
            .collect();
        match inside {
            None => named(
                "points outside the bundle: a received bundle's manifest must name a file in it",
            ),
            Some(parts) if !self.files.iter().any(|(p, _)| *p == parts.join("/")) => {
                named("is not among the bundle's files")
            }
            Some(_) => Ok(()),
        }
    }
}

/// A bundle refused for `problem`.
fn refuse(problem: String) -> Result<(), BundleError> {
    Err(BundleError::Robot(format!("bundle: {problem}")))
}

/// A path of a bundle's file as it is written, unpacked and read back alike: folder names and a
/// file name joined by `/`, none empty, `.` or `..`, nor holding a backslash.
fn is_plain_relative(path: &str) -> bool {
    path.split('/')
        .all(|part| !matches!(part, "" | "." | "..") && !part.contains(['\\', '\0']))
}

/// Whether `hash` is a bundle hash (64 lowercase hex digits), as it must be before it names a
/// folder.
pub fn check_hash(hash: &str) -> Result<(), BundleError> {
    let hex = hash.len() == 64 && hash.bytes().all(|b| matches!(b, b'0'..=b'9' | b'a'..=b'f'));
    if hex {
        Ok(())
    } else {
        refuse(format!("'{hash}' is not a bundle hash (64 hex digits)"))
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

    /// trotbot with its manifest's `urdf` line replaced by `urdf`.
    fn trotbot_pointing_at(urdf: &str) -> PackedBundle {
        let mut packed = PackedBundle::pack(&RobotBundle::builtin().unwrap()).unwrap();
        let manifest = &mut packed
            .files
            .iter_mut()
            .find(|(p, _)| p == MANIFEST_FILE)
            .unwrap()
            .1;
        let text = String::from_utf8(manifest.clone()).unwrap();
        *manifest = text
            .replace("urdf = \"trotbot.urdf\"", &format!("urdf = \"{urdf}\""))
            .into_bytes();
        packed
    }

    #[test]
    fn a_received_manifest_names_a_urdf_among_its_files() {
        assert!(trotbot_pointing_at("./trotbot.urdf").check(None).is_ok());
        for outside in ["../x.urdf", "/etc/passwd", "a/../../x.urdf"] {
            let error = trotbot_pointing_at(outside)
                .check(None)
                .unwrap_err()
                .to_string();
            assert!(
                error.contains(&format!("urdf = \"{outside}\" points outside the bundle")),
                "{error}"
            );
        }
        let error = trotbot_pointing_at("other.urdf")
            .check(None)
            .unwrap_err()
            .to_string();
        assert!(error.contains("is not among the bundle's files"), "{error}");
    }

    #[test]
    fn a_million_files_are_refused_by_their_count_before_any_path_is_checked() {
        // Every path is empty, which a path check would refuse: the count must speak first.
        let files = vec![(String::new(), Vec::new()); 1_000_000];
        let error = PackedBundle { files }.check(None).unwrap_err().to_string();
        assert!(
            error.contains("1000000 files, more than the 10000 allowed"),
            "{error}"
        );
    }

    /// trotbot with empty files added, `padding/0` on, up to `count` files in all.
    fn trotbot_of(count: usize) -> PackedBundle {
        let mut packed = PackedBundle::pack(&RobotBundle::builtin().unwrap()).unwrap();
        let padding = (0..count - packed.files.len()).map(|k| (format!("padding/{k}"), vec![]));
        packed.files.extend(padding);
        packed
    }

    #[test]
    fn a_bundle_of_as_many_files_as_allowed_passes_and_one_more_is_refused() {
        trotbot_of(MAX_BUNDLE_FILES).check(None).unwrap();
        let error = trotbot_of(MAX_BUNDLE_FILES + 1)
            .check(None)
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("10001 files, more than the 10000 allowed"),
            "{error}"
        );
    }

    #[test]
    fn a_path_given_twice_is_refused() {
        let mut packed = PackedBundle::pack(&RobotBundle::builtin().unwrap()).unwrap();
        packed.files.push(packed.files[0].clone());
        let error = packed.check(None).unwrap_err().to_string();
        assert!(error.contains("appears twice"), "{error}");
    }
}
