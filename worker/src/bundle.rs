//! Robot bundles: a robot as found on disk, loaded and checked.
//!
//! A bundle is a folder holding `robot.toml`, a URDF and its meshes. `trot` also accepts a
//! `robot.toml` path, a folder holding exactly one URDF and no manifest, or a bare URDF file;
//! the last two get inferred defaults ([`Manifest::infer`]) so that any robot found in the wild
//! can be tried at once. The bundle folder (the manifest's, or else the URDF's) bounds where
//! meshes may be read from. [`RobotBundle::builtin`] is trotbot, the project's own quadruped,
//! compiled into the binary so that `trot` runs with no files at all.

use crate::bundle_error::BundleError;
use crate::envelope::Envelope;
use crate::manifest::Manifest;
use crate::urdf::{self, CheckedUrdf, MeshFile};
use std::path::{Path, PathBuf};

/// The manifest's file name inside a bundle folder.
pub const MANIFEST_FILE: &str = "robot.toml";
/// A bundle folder's notes for people, named when its URDF is missing (it may say where to
/// get it, as robots/urdf-assembly's does).
const README_FILE: &str = "README.md";

const BUILTIN_MANIFEST: &str = include_str!("../../robots/trotbot/robot.toml");
pub(crate) const BUILTIN_URDF: &str = include_str!("../../robots/trotbot/trotbot.urdf");
/// The name `--robot` takes for the built-in robot.
pub const BUILTIN_NAME: &str = "builtin:trotbot";

/// Where a bundle's manifest came from.
#[derive(Debug, Clone, PartialEq)]
pub enum ManifestSource {
    File(PathBuf),
    /// Inferred from the URDF alone.
    Inferred,
    /// Compiled into the binary.
    Builtin,
}

/// A loaded, checked robot bundle.
#[derive(Debug, Clone)]
pub struct RobotBundle {
    pub name: String,
    pub manifest: Manifest,
    pub manifest_source: ManifestSource,
    /// The URDF file (for the built-in robot, a name only).
    pub urdf_path: PathBuf,
    pub urdf: CheckedUrdf,
    /// The bundle folder that bounds its files; `None` for the built-in robot.
    pub root: Option<PathBuf>,
    /// The safety envelope its manifest's `[safety]` sets; `None` without one.
    pub envelope: Option<Envelope>,
}

impl RobotBundle {
    /// Loads the bundle at `path` (see the module docs for what `path` may be), or the built-in
    /// robot for [`BUILTIN_NAME`].
    pub fn load(path: &Path) -> Result<RobotBundle, BundleError> {
        if path == Path::new(BUILTIN_NAME) {
            return Self::builtin();
        }
        let metadata = std::fs::metadata(path).map_err(BundleError::io(path))?;
        if metadata.is_dir() {
            let manifest = path.join(MANIFEST_FILE);
            if manifest.exists() {
                Self::from_manifest(&manifest)
            } else {
                Self::from_urdf(&single_urdf_in(path)?, path)
            }
        } else if path.extension().is_some_and(|e| e == "toml") {
            Self::from_manifest(path)
        } else {
            Self::from_urdf(path, path.parent().unwrap_or(Path::new(".")))
        }
    }

    /// trotbot, the project's own quadruped (`robots/trotbot`), compiled into the binary.
    pub fn builtin() -> Result<RobotBundle, BundleError> {
        let origin = PathBuf::from(BUILTIN_NAME);
        let manifest =
            Manifest::parse(BUILTIN_MANIFEST).map_err(|problem| BundleError::Manifest {
                path: origin.clone(),
                problem,
            })?;
        let robot = rapier3d_urdf::urdf_rs::read_from_string(BUILTIN_URDF).map_err(|e| {
            BundleError::Urdf {
                path: origin.clone(),
                message: e.to_string(),
            }
        })?;
        let urdf = urdf::check(robot, &origin, None)?;
        Self::assemble(manifest, ManifestSource::Builtin, origin, urdf, None)
    }

    fn from_manifest(manifest_path: &Path) -> Result<RobotBundle, BundleError> {
        let text =
            std::fs::read_to_string(manifest_path).map_err(BundleError::io(manifest_path))?;
        let manifest = Manifest::parse(&text).map_err(|problem| BundleError::Manifest {
            path: manifest_path.to_path_buf(),
            problem,
        })?;
        let folder = canonical(manifest_path.parent().unwrap_or(Path::new(".")))?;
        let urdf_path = urdf_of(manifest_path, &folder, &manifest)?;
        // A manifest may name a URDF elsewhere (the paper's robot is read in place); its
        // meshes are then bounded by the URDF's own folder.
        let root = if urdf_path.starts_with(&folder) {
            folder
        } else {
            urdf_path.parent().unwrap_or(Path::new("/")).to_path_buf()
        };
        let urdf = urdf::read(&urdf_path, &root)?;
        Self::assemble(
            manifest,
            ManifestSource::File(manifest_path.to_path_buf()),
            urdf_path,
            urdf,
            Some(root),
        )
    }

    fn from_urdf(urdf_path: &Path, root: &Path) -> Result<RobotBundle, BundleError> {
        let urdf_path = canonical(urdf_path)?;
        let root = canonical(root)?;
        let urdf = urdf::read(&urdf_path, &root)?;
        let name = urdf_path.file_name().map(PathBuf::from).unwrap_or_default();
        let manifest = Manifest::infer(name, &urdf::movable_joints(&urdf.robot));
        Self::assemble(
            manifest,
            ManifestSource::Inferred,
            urdf_path,
            urdf,
            Some(root),
        )
    }

    fn assemble(
        manifest: Manifest,
        manifest_source: ManifestSource,
        urdf_path: PathBuf,
        urdf: CheckedUrdf,
        root: Option<PathBuf>,
    ) -> Result<RobotBundle, BundleError> {
        check_driven_joints(&manifest, &urdf)?;
        let envelope =
            Envelope::of(&manifest, &urdf::movable_joints(&urdf.robot)).map_err(|problem| {
                BundleError::Manifest {
                    path: match &manifest_source {
                        ManifestSource::File(path) => path.clone(),
                        ManifestSource::Inferred | ManifestSource::Builtin => urdf_path.clone(),
                    },
                    problem,
                }
            })?;
        let name = manifest
            .name
            .clone()
            .unwrap_or_else(|| urdf.robot.name.clone());
        Ok(RobotBundle {
            name,
            manifest,
            manifest_source,
            urdf_path,
            urdf,
            root,
            envelope,
        })
    }

    /// The collision meshes the robot reads.
    pub fn meshes(&self) -> &[MeshFile] {
        &self.urdf.meshes
    }
}

/// Every driven joint must exist, be revolute or continuous, and appear once.
fn check_driven_joints(manifest: &Manifest, urdf: &CheckedUrdf) -> Result<(), BundleError> {
    use rapier3d_urdf::urdf_rs::JointType;
    if manifest.joints.is_empty() {
        return Err(BundleError::Robot(
            "the robot has no driven joint: a gait needs at least one revolute or continuous \
             joint (list them as [[joint]] in robot.toml)"
                .into(),
        ));
    }
    for (i, driven) in manifest.joints.iter().enumerate() {
        let problem = |problem: String| BundleError::Joint {
            joint: driven.name.clone(),
            problem,
        };
        if manifest.joints[..i].iter().any(|j| j.name == driven.name) {
            return Err(problem("is listed twice in the manifest".into()));
        }
        let Some(joint) = urdf.robot.joints.iter().find(|j| j.name == driven.name) else {
            let known: Vec<_> = urdf::movable_joints(&urdf.robot)
                .into_iter()
                .map(|j| j.name)
                .collect();
            return Err(problem(format!(
                "the URDF has no such joint (its revolute and continuous joints: {})",
                known.join(", ")
            )));
        };
        if !matches!(
            joint.joint_type,
            JointType::Revolute | JointType::Continuous
        ) {
            return Err(problem(format!(
                "is a {:?} joint; only revolute and continuous joints can be driven",
                joint.joint_type
            )));
        }
    }
    Ok(())
}

/// The canonical path of the URDF that the manifest at `manifest_path` (in `folder`) names;
/// [`BundleError::MissingUrdf`], saying where it belongs, if it is not there.
fn urdf_of(
    manifest_path: &Path,
    folder: &Path,
    manifest: &Manifest,
) -> Result<PathBuf, BundleError> {
    let named = folder.join(&manifest.urdf);
    if !named.exists() {
        let readme = folder.join(README_FILE);
        return Err(BundleError::MissingUrdf {
            manifest: manifest_path.to_path_buf(),
            urdf: urdf::folded(&named),
            readme: readme
                .is_file()
                .then(|| manifest_path.with_file_name(README_FILE)),
        });
    }
    canonical(&named)
}

fn single_urdf_in(folder: &Path) -> Result<PathBuf, BundleError> {
    let entries = std::fs::read_dir(folder).map_err(BundleError::io(folder))?;
    let mut urdfs: Vec<PathBuf> = entries
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "urdf"))
        .collect();
    urdfs.sort();
    match urdfs.len() {
        1 => Ok(urdfs.remove(0)),
        0 => Err(BundleError::NotARobot {
            path: folder.to_path_buf(),
            problem: format!("holds neither {MANIFEST_FILE} nor a .urdf file"),
        }),
        n => Err(BundleError::NotARobot {
            path: folder.to_path_buf(),
            problem: format!("holds {n} .urdf files and no {MANIFEST_FILE} saying which to use"),
        }),
    }
}

fn canonical(path: &Path) -> Result<PathBuf, BundleError> {
    path.canonicalize().map_err(BundleError::io(path))
}
