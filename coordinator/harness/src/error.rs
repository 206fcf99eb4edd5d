//! What can go wrong starting and driving a cluster's processes.

use std::process::ExitStatus;
use std::time::Duration;

#[derive(Debug, thiserror::Error)]
pub enum HarnessError {
    #[error("creating a temporary folder for the cluster: {0}")]
    TemporaryFolder(#[source] std::io::Error),
    #[error("creating the log file {path}: {source}")]
    LogFile {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("starting {what}: {source}")]
    Spawn {
        what: String,
        #[source]
        source: std::io::Error,
    },
    /// The coordinator process ended before it was ready; `log` is the end of what it printed
    /// (empty when its log is not captured).
    #[error(
        "the coordinator exited ({status}) before it was ready{}",
        log_suffix(log)
    )]
    CoordinatorExited { status: ExitStatus, log: String },
    #[error(
        "the coordinator was not ready {waited:?} after it started: {waiting_for}{}",
        log_suffix(log)
    )]
    NotReady {
        waited: Duration,
        waiting_for: String,
        log: String,
    },
    #[error("the coordinator's listen file {path}: {reason}")]
    ListenFile { path: String, reason: String },
    /// The URL or TLS files given for dialling the coordinator are wrong.
    #[error("dialling the coordinator: {0}")]
    Dial(#[from] trot_proto::dial::DialError),
    #[error("sending {signal} to {what}: {source}")]
    Signal {
        signal: crate::Signal,
        what: String,
        #[source]
        source: std::io::Error,
    },
    #[error("waiting for {what} to exit: {source}")]
    Wait {
        what: String,
        #[source]
        source: std::io::Error,
    },
    #[error("no worker {0} in this cluster")]
    NoSuchWorker(usize),
    /// A worker asked to serve metrics did not say where ([`crate::WorkerConfig::metrics`]).
    #[error("worker {worker}'s metrics address: {reason}")]
    WorkerMetrics { worker: String, reason: String },
}

fn log_suffix(log: &str) -> String {
    if log.is_empty() {
        String::new()
    } else {
        format!("; it printed:\n{log}")
    }
}
