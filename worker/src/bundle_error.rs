//! [`BundleError`]: why a robot bundle was refused, whichever step refused it.
//!
//! Reading the URDF ([`crate::urdf`]), assembling the bundle ([`crate::bundle`]), building its
//! rapier model ([`crate::model`]) and packing or unpacking it ([`crate::pack`]) all refuse a
//! robot for the same kinds of reasons, and callers (the CLI's exit codes, the coordinator's
//! statuses) treat them alike, so they share one error type. It lives in a module of its own
//! so that each of those modules depends on it, and none on another just for its error.

use crate::manifest::ManifestError;
use std::path::{Path, PathBuf};

/// A robot bundle refused: every message names the file, link or joint at fault.
#[derive(Debug, thiserror::Error)]
pub enum BundleError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {problem}", path.display())]
    Manifest {
        path: PathBuf,
        problem: ManifestError,
    },
    #[error("{}: {message}", path.display())]
    Urdf { path: PathBuf, message: String },
    /// The URDF a manifest names is not there: a bundle copied without it, or the paper's
    /// robot on a clone without `../shared` beside it.
    #[error(
        "{}: the URDF it names is missing: put the URDF (and the meshes it names) at {}, or \
         point `urdf` in it at where they are{}",
        manifest.display(),
        urdf.display(),
        readme.as_ref().map_or(String::new(), |readme| format!(" ({} says where to get them)", readme.display()))
    )]
    MissingUrdf {
        manifest: PathBuf,
        urdf: PathBuf,
        /// The bundle folder's README, if it has one.
        readme: Option<PathBuf>,
    },
    #[error("mesh '{file}' of link '{link}': {problem}")]
    Mesh {
        link: String,
        file: String,
        problem: String,
    },
    #[error("{}: {problem}", path.display())]
    NotARobot { path: PathBuf, problem: String },
    #[error("joint '{joint}': {problem}")]
    Joint { joint: String, problem: String },
    #[error("{0}")]
    Robot(String),
}

impl BundleError {
    /// Turns an I/O error on `path` into a [`BundleError::Io`] naming it, for `map_err`.
    pub(crate) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> BundleError + '_ {
        move |source| BundleError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
