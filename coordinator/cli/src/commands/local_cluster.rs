//! A cluster on this machine for `trot up`, `trot study` without `--coordinator` and
//! `trot bench cluster`: a coordinator process on a free loopback port and worker processes
//! dialling it, all of this same binary, started by the cluster harness (trot-harness). The
//! coordinator's log goes to this process's stderr, as if it ran here. It serves its HTTP port
//! (the dashboard) on a free loopback port too, without a token like the rest of the local
//! cluster, so its dashboard is read-only (docs/operations.md).

use anyhow::Context;
use std::path::Path;
use trot_harness::{Cluster, CoordinatorConfig, Log, WorkerConfig};

/// Local workers are processes on this machine; 10 s of silence means one is stuck.
const LEASE_TIMEOUT_S: &str = "10";

/// Runs a local cluster may hold unfinished at once.
const MAX_RUNS: &str = "1000";

pub struct LocalCluster {
    pub url: String,
    /// The dashboard's URL.
    pub dashboard: String,
    cluster: Cluster,
}

impl LocalCluster {
    /// Starts a coordinator keeping its files in `data`, and `workers` worker processes of
    /// `slots` slots each.
    pub async fn start(data: &Path, workers: u32, slots: u32) -> anyhow::Result<LocalCluster> {
        LocalCluster::start_from(coordinator()?.data(data), workers, slots).await
    }

    /// The same, with its files in a temporary folder removed when it stops.
    pub async fn start_temporary(workers: u32, slots: u32) -> anyhow::Result<LocalCluster> {
        LocalCluster::start_from(coordinator()?, workers, slots).await
    }

    async fn start_from(
        config: CoordinatorConfig,
        workers: u32,
        slots: u32,
    ) -> anyhow::Result<LocalCluster> {
        let mut cluster = Cluster::start(config).await?;
        for i in 0..workers {
            cluster.add_worker(&WorkerConfig::new(format!("local-{i}"), slots))?;
        }
        Ok(LocalCluster {
            url: cluster.url().to_string(),
            dashboard: format!("{}/", cluster.http_url().unwrap_or_default()),
            cluster,
        })
    }

    pub fn worker_count(&self) -> usize {
        self.cluster.workers().len()
    }

    /// Stops the workers, then the coordinator.
    pub async fn stop(self) {
        if let Err(error) = self.cluster.stop().await {
            eprintln!("warning: stopping the local cluster: {error}");
        }
    }
}

/// A coordinator of this binary, its log on this process's stderr.
fn coordinator() -> anyhow::Result<CoordinatorConfig> {
    let binary = std::env::current_exe().context("locating the trot binary")?;
    Ok(CoordinatorConfig::new(binary)
        .args(["--lease-timeout", LEASE_TIMEOUT_S, "--max-runs", MAX_RUNS])
        .log(Log::Inherited)
        .http())
}
