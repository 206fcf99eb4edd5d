//! Waiting for a starting coordinator to be ready: first the address in its listen file, then
//! SERVING from its standard health service (grpc.health.v1) for the client service. Each wait
//! is bounded by [`READY_TIMEOUT`] and ends at once, with the end of its log, if the process
//! exits.

use crate::HarnessError;
use crate::listen_file;
use crate::log_tail::LogTail;
use std::net::SocketAddr;
use std::path::Path;
use std::time::{Duration, Instant};
use tokio::process::Child;
use trot_proto::dial::{ClientTls, DialError};
use trot_proto::health::{HealthError, ServingStatus, check};

/// How long a coordinator may take to open its store, resume its runs and answer.
pub const READY_TIMEOUT: Duration = Duration::from_secs(60);

/// How often the waits look again: short, since `trot bench faults` times a restart with it.
const POLL: Duration = Duration::from_millis(2);

/// Waits until the coordinator has written its listen file; returns the address in it.
pub(crate) async fn listen_address(
    child: &mut Child,
    file: &Path,
    log: &LogTail,
) -> Result<SocketAddr, HarnessError> {
    let started = Instant::now();
    loop {
        fail_if_exited(child, log).await?;
        match listen_file::read(file) {
            Ok(Some(address)) => return Ok(address),
            Ok(None) => {}
            Err(error) => {
                return Err(HarnessError::ListenFile {
                    path: file.display().to_string(),
                    reason: error.to_string(),
                });
            }
        }
        fail_if_late(started, || format!("no address in {}", file.display()), log)?;
        tokio::time::sleep(POLL).await;
    }
}

/// Waits until the coordinator at `url` says SERVING.
pub(crate) async fn serving(
    child: &mut Child,
    url: &str,
    tls: Option<&ClientTls>,
    log: &LogTail,
) -> Result<(), HarnessError> {
    let tls = tls.cloned().unwrap_or_default();
    let started = Instant::now();
    loop {
        fail_if_exited(child, log).await?;
        let remaining = READY_TIMEOUT.saturating_sub(started.elapsed());
        let answer = match tokio::time::timeout(remaining, check(url, &tls)).await {
            Ok(Ok(ServingStatus::Serving)) => return Ok(()),
            Ok(Ok(status)) => format!("its health service says {}", status.as_str_name()),
            Ok(Err(HealthError::Dial(DialError::Invalid(reason)))) => {
                return Err(DialError::Invalid(reason).into());
            }
            Ok(Err(error)) => error.to_string(),
            Err(_) => "no answer from its health service".into(),
        };
        fail_if_late(started, || format!("not SERVING at {url}: {answer}"), log)?;
        tokio::time::sleep(POLL).await;
    }
}

async fn fail_if_exited(child: &mut Child, log: &LogTail) -> Result<(), HarnessError> {
    match child.try_wait() {
        Ok(None) => Ok(()),
        Ok(Some(status)) => Err(HarnessError::CoordinatorExited {
            status,
            log: log.final_text().await,
        }),
        Err(source) => Err(HarnessError::Wait {
            what: "the coordinator".into(),
            source,
        }),
    }
}

fn fail_if_late(
    started: Instant,
    waiting_for: impl FnOnce() -> String,
    log: &LogTail,
) -> Result<(), HarnessError> {
    if started.elapsed() < READY_TIMEOUT {
        return Ok(());
    }
    Err(HarnessError::NotReady {
        waited: READY_TIMEOUT,
        waiting_for: waiting_for(),
        log: log.text(),
    })
}
