//! A cluster on this machine: a coordinator in this process on a free loopback port, and
//! worker processes (this same binary) dialling it. Used by `trot up` and `trot bench cluster`.

use anyhow::Context;
use std::path::Path;
use tokio::process::{Child, Command};
use trot_coordinator::coordinator::Coordinator;

/// Local workers are processes on this machine; 10 s of silence means one is stuck.
const LEASE_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(10);

/// Runs a local cluster may hold unfinished at once.
const MAX_RUNS: usize = 1000;

pub struct LocalCluster {
    pub url: String,
    stop: tokio::sync::oneshot::Sender<()>,
    server: tokio::task::JoinHandle<anyhow::Result<()>>,
    workers: Vec<Child>,
}

impl LocalCluster {
    /// Starts a coordinator keeping its files in `data`, and `workers` worker processes of
    /// `slots` slots each.
    pub async fn start(data: &Path, workers: u32, slots: u32) -> anyhow::Result<LocalCluster> {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await?;
        let url = format!("http://{}", listener.local_addr()?);
        let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
        let coordinator = Coordinator::open(data, LEASE_TIMEOUT, MAX_RUNS)?;
        let server = tokio::spawn(trot_coordinator::server::serve(
            listener,
            coordinator,
            trot_coordinator::server::Security::default(),
            async {
                stopped.await.ok();
            },
        ));
        let exe = std::env::current_exe().context("locating the trot binary")?;
        let workers = (0..workers)
            .map(|i| {
                Command::new(&exe)
                    .args(["worker", "--coordinator", &url])
                    .args([
                        "--slots",
                        &slots.to_string(),
                        "--name",
                        &format!("local-{i}"),
                    ])
                    .stderr(std::process::Stdio::null())
                    .kill_on_drop(true)
                    .spawn()
                    .context("starting a worker process")
            })
            .collect::<anyhow::Result<_>>()?;
        Ok(LocalCluster {
            url,
            stop,
            server,
            workers,
        })
    }

    pub fn worker_count(&self) -> usize {
        self.workers.len()
    }

    /// Stops the workers, then the coordinator.
    pub async fn stop(mut self) {
        for worker in &mut self.workers {
            worker.kill().await.ok();
        }
        self.stop.send(()).ok();
        self.server.await.ok();
    }
}
