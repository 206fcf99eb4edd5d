//! Where log lines go: stderr, as text or (`--log-format json`) one JSON object per line with
//! the spans the line is in (run, round, task, worker), filtered by RUST_LOG (default: warnings,
//! and in JSON also the coordinator's and worker's own announcements). Those announcements (the
//! address listened on, the worker's name and fingerprint, a warning about `--insecure`) are
//! [`say`]: plain lines in text, log records in JSON, so that a JSON log holds nothing else.

use crate::cli::LogFormat;
use std::sync::OnceLock;
use tracing_subscriber::EnvFilter;

static FORMAT: OnceLock<LogFormat> = OnceLock::new();

/// Installs the subscriber; call once, first.
pub fn init(format: LogFormat) {
    FORMAT.set(format).ok();
    let default = match format {
        LogFormat::Text => "warn",
        LogFormat::Json => "warn,trot=info",
    };
    let logs = tracing_subscriber::fmt()
        .with_env_filter(
            EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(default)),
        )
        .with_writer(std::io::stderr);
    match format {
        LogFormat::Text => logs.init(),
        LogFormat::Json => logs.json().init(),
    }
}

/// An announcement of a coordinator or worker: a line on stderr (prefixed `warning: ` if
/// `warning`), or in JSON a log record of target `trot`.
pub fn say(warning: bool, message: &str) {
    match (FORMAT.get(), warning) {
        (Some(LogFormat::Json), false) => tracing::info!(target: "trot", "{message}"),
        (Some(LogFormat::Json), true) => tracing::warn!(target: "trot", "{message}"),
        (_, false) => eprintln!("{message}"),
        (_, true) => eprintln!("warning: {message}"),
    }
}
