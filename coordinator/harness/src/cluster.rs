//! A cluster on this machine: one coordinator process, the worker processes dialling it, and
//! its data folder (given, or temporary and removed with the cluster). Workers keep their index
//! for the cluster's life, also once killed, so that faults can name them.

use crate::coordinator::{CoordinatorConfig, CoordinatorProcess};
use crate::worker::{WorkerConfig, WorkerProcess};
use crate::{HarnessError, Signal};
use std::path::{Path, PathBuf};
use std::process::ExitStatus;
use std::time::Duration;

/// How long [`Cluster::stop`] lets the coordinator stop by itself before it is killed.
const STOP_PATIENCE: Duration = Duration::from_secs(10);

/// A coordinator and its workers; every process is killed when the cluster is dropped.
#[derive(Debug)]
pub struct Cluster {
    url: String,
    config: CoordinatorConfig,
    coordinator: CoordinatorProcess,
    workers: Vec<WorkerProcess>,
    data: DataFolder,
}

#[derive(Debug)]
enum DataFolder {
    Given(PathBuf),
    Temporary(tempfile::TempDir),
}

impl DataFolder {
    fn path(&self) -> &Path {
        match self {
            DataFolder::Given(path) => path,
            DataFolder::Temporary(folder) => folder.path(),
        }
    }
}

impl Cluster {
    /// Starts a coordinator of `config` and waits until it is ready; no workers yet.
    pub async fn start(config: CoordinatorConfig) -> Result<Cluster, HarnessError> {
        let data = match &config.data {
            Some(path) => DataFolder::Given(path.clone()),
            None => DataFolder::Temporary(
                tempfile::Builder::new()
                    .prefix("trot-cluster-")
                    .tempdir()
                    .map_err(HarnessError::TemporaryFolder)?,
            ),
        };
        let coordinator = CoordinatorProcess::start(&config, &config.listen, data.path()).await?;
        Ok(Cluster {
            url: config.url(coordinator.address()),
            config,
            coordinator,
            workers: Vec::new(),
            data,
        })
    }

    /// The coordinator's URL (`https://` when it serves TLS).
    pub fn url(&self) -> &str {
        &self.url
    }

    /// The address of the coordinator's HTTP port, if it serves one
    /// ([`CoordinatorConfig::http`]).
    pub fn http_address(&self) -> Option<std::net::SocketAddr> {
        self.coordinator.http_address()
    }

    /// The URL of the coordinator's HTTP port (metrics, dashboard), if it serves one
    /// ([`CoordinatorConfig::http`]); it changes when the coordinator restarts.
    pub fn http_url(&self) -> Option<String> {
        let scheme = if self.config.tls.is_some() {
            "https"
        } else {
            "http"
        };
        self.coordinator
            .http_address()
            .map(|address| format!("{scheme}://{address}"))
    }

    /// The coordinator's data folder.
    pub fn data_folder(&self) -> &Path {
        self.data.path()
    }

    /// The coordinator's process id, while it runs.
    pub fn coordinator_pid(&self) -> Option<u32> {
        self.coordinator.pid()
    }

    /// SIGKILLs the coordinator, then starts a new one of the same configuration on the same
    /// address and folder and waits until it is ready.
    pub async fn restart_coordinator(&mut self) -> Result<(), HarnessError> {
        self.coordinator.kill().await?;
        let address = self.coordinator.address().to_string();
        self.coordinator =
            CoordinatorProcess::start(&self.config, &address, self.data.path()).await?;
        Ok(())
    }

    /// Sends the coordinator SIGTERM and waits for it to exit.
    pub async fn terminate_coordinator(&mut self) -> Result<ExitStatus, HarnessError> {
        self.coordinator.terminate().await
    }

    /// Starts a worker of `config` (of the cluster's `trot` binary) dialling the coordinator;
    /// returns its index.
    pub fn add_worker(&mut self, config: &WorkerConfig) -> Result<usize, HarnessError> {
        let worker = WorkerProcess::start(&self.config.binary, &self.url, config)?;
        self.workers.push(worker);
        Ok(self.workers.len() - 1)
    }

    /// The workers started so far, also those since killed, in the order they were started.
    pub fn workers(&self) -> &[WorkerProcess] {
        &self.workers
    }

    /// The address of worker `index`'s metrics port ([`WorkerConfig::metrics`]), once it
    /// listens.
    pub async fn worker_metrics_address(
        &mut self,
        index: usize,
    ) -> Result<std::net::SocketAddr, HarnessError> {
        self.worker_mut(index)?.metrics_address().await
    }

    /// Sends `signal` to worker `index` (after SIGKILL, waits until it is gone).
    pub async fn signal_worker(
        &mut self,
        index: usize,
        signal: Signal,
    ) -> Result<(), HarnessError> {
        self.worker_mut(index)?.signal(signal).await
    }

    /// Waits for worker `index` to exit.
    pub async fn wait_for_worker(&mut self, index: usize) -> Result<ExitStatus, HarnessError> {
        self.worker_mut(index)?.wait().await
    }

    /// Stops the workers (SIGKILL), then the coordinator (SIGTERM, or SIGKILL if it has not
    /// stopped within [`STOP_PATIENCE`]), so that its folder is free when this returns.
    pub async fn stop(mut self) -> Result<(), HarnessError> {
        self.kill_workers().await?;
        match tokio::time::timeout(STOP_PATIENCE, self.coordinator.terminate()).await {
            Ok(stopped) => stopped.map(|_| ()),
            Err(_) => self.coordinator.kill().await,
        }
    }

    /// SIGKILLs every process of the cluster and waits until they are gone (dropping the
    /// cluster kills them without waiting).
    pub async fn kill(&mut self) -> Result<(), HarnessError> {
        self.kill_workers().await?;
        self.coordinator.kill().await
    }

    /// SIGKILLs the workers (those that have exited already stay as they are).
    async fn kill_workers(&mut self) -> Result<(), HarnessError> {
        for worker in &mut self.workers {
            worker.kill().await?;
        }
        Ok(())
    }

    fn worker_mut(&mut self, index: usize) -> Result<&mut WorkerProcess, HarnessError> {
        self.workers
            .get_mut(index)
            .ok_or(HarnessError::NoSuchWorker(index))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_coordinator_that_exits_before_it_is_ready_is_an_error_with_its_log() {
        // A binary that is no coordinator: `sh coordinator ...` exits at once, complaining
        // that there is no script `coordinator`.
        let error = Cluster::start(CoordinatorConfig::new("sh"))
            .await
            .unwrap_err();
        let HarnessError::CoordinatorExited { log, .. } = &error else {
            panic!("not an exit: {error}");
        };
        assert!(log.contains("coordinator"), "{error}");
    }

    #[tokio::test]
    async fn a_missing_binary_is_an_error_naming_it() {
        let error = Cluster::start(CoordinatorConfig::new("/no/such/trot"))
            .await
            .unwrap_err();
        assert!(error.to_string().contains("/no/such/trot"), "{error}");
    }
}
