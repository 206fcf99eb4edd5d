//! Why a report (or a rendering) could not be written. Refusals of the input come first: they
//! leave everything as it was.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{} already exists (pass --force to replace it)", .0.display())]
    Exists(PathBuf),
    #[error("study {0} has no configurations: nothing to report")]
    NoConfigs(String),
    #[error("configuration {config} of study {study} has no runs: nothing to report")]
    NoRuns { study: String, config: String },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {source}", path.display())]
    Csv { path: PathBuf, source: csv::Error },
    #[error("summary.json: {0}")]
    Json(#[from] serde_json::Error),
    #[error("drawing {name}: {message}")]
    Plot { name: String, message: String },
}

impl ReportError {
    /// Whether the input was refused (nothing was written), as opposed to a failure midway.
    pub fn is_refusal(&self) -> bool {
        matches!(
            self,
            ReportError::Exists(_) | ReportError::NoConfigs(_) | ReportError::NoRuns { .. }
        )
    }
}

/// Tags an I/O error with the path it concerns.
pub fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> ReportError {
    let path = path.into();
    move |source| ReportError::Io { path, source }
}
