//! One load: a coordinator process (started by the cluster harness) with runs of M candidates
//! queued, then N simulated sessions dialling it at once; measured are the time until all are
//! welcomed and all have work, then, over a window, the evaluations stored per second, the
//! coordinator's CPU seconds per evaluation and its resident memory.

use super::session::{Tally, Worker};
use crate::cli::CoordinatorUrl;
use crate::commands::bench::cluster::run_spec;
use crate::commands::bench::process_stats::coordinator_memory;
use crate::commands::bench::process_stats::cpu_seconds;
use crate::commands::client::{Client, connect};
use anyhow::Context;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};
use tokio::sync::Semaphore;
use tokio::task::JoinSet;
use trot_harness::{Cluster, CoordinatorConfig, Log};
use trot_proto as proto;
use trot_report::scaling::Row;

/// Sessions dialling at once: within the coordinator's listen backlog.
const DIALLING: usize = 256;
/// How long every session may take to connect and to get work.
const CONNECT_PATIENCE: Duration = Duration::from_secs(120);
const POLL: Duration = Duration::from_millis(5);
/// Time between the last session getting work and the window, for the load to settle.
const WARM_UP: Duration = Duration::from_secs(2);
/// The episodes of the bench's runs: 0.01 s, so that any fitness is quickly in reach.
const EPISODE_S: f64 = 0.01;

/// What one load is made of.
#[derive(Debug, Clone, Copy)]
pub struct Load<'a> {
    pub sessions: u32,
    pub slots: u32,
    pub candidates: u32,
    pub delay: Duration,
    pub window: Duration,
    /// The coordinator's program.
    pub binary: &'a Path,
}

impl Load<'_> {
    /// Runs enough to keep every slot busy while one of them commits its round.
    pub fn runs(&self) -> u32 {
        (self.sessions * self.slots).div_ceil(self.candidates) + 1
    }

    pub async fn measure(&self, fingerprint: &str) -> anyhow::Result<Row> {
        let runs = self.runs();
        let config = CoordinatorConfig::new(self.binary)
            .args(["--max-runs", &(runs + 1).to_string()])
            .log(Log::Captured);
        let cluster = Cluster::start(config).await?;
        let pid = cluster.coordinator_pid().context("the coordinator's pid")?;
        let mut client = connect(&CoordinatorUrl::local(cluster.url())).await?;
        let rounds = trot_coordinator::spec::limits::MAX_EVALUATIONS / u64::from(self.candidates);
        let mut ids = Vec::new();
        for _ in 0..runs {
            let request = run_spec(
                rounds * u64::from(self.candidates),
                self.candidates,
                EPISODE_S,
                0.0,
            )?;
            ids.push(client.create_run(request).await?.into_inner().id);
        }

        let tally = Arc::new(Tally::new());
        let dialling = Arc::new(Semaphore::new(DIALLING));
        let mut sessions = JoinSet::new();
        for i in 0..self.sessions {
            let worker = Worker {
                url: cluster.url().to_string(),
                name: format!("load-{i}"),
                slots: self.slots,
                fingerprint: fingerprint.to_string(),
                delay: self.delay,
            };
            sessions.spawn(worker.serve(dialling.clone(), tally.clone()));
        }
        let all = u64::from(self.sessions);
        wait_for(&mut sessions, "every session to be welcomed", || {
            (tally.welcomed.load(Ordering::Relaxed), all)
        })
        .await?;
        wait_for(&mut sessions, "every session to receive a task", || {
            (tally.working.load(Ordering::Relaxed), all)
        })
        .await?;
        tokio::time::sleep(WARM_UP).await;

        let own = std::process::id();
        let (stored_before, answered_before, cpu_before, own_before) = (
            stored(&mut client, &ids).await?,
            tally.answered.load(Ordering::Relaxed),
            cpu_seconds(pid)?,
            cpu_seconds(own)?,
        );
        let started = Instant::now();
        tokio::time::sleep(self.window).await;
        let (stored_after, answered_after, cpu_after, own_after) = (
            stored(&mut client, &ids).await?,
            tally.answered.load(Ordering::Relaxed),
            cpu_seconds(pid)?,
            cpu_seconds(own)?,
        );
        let elapsed = started.elapsed().as_secs_f64();
        let (resident, peak) = coordinator_memory(&cluster)?;
        let reconnects = tally.reconnects.load(Ordering::Relaxed);
        if reconnects > 0 {
            eprintln!("warning: {reconnects} connections were lost and dialled again");
        }
        sessions.abort_all();
        cluster.stop().await?;

        let evaluations = (stored_after - stored_before) as f64;
        anyhow::ensure!(
            evaluations > 0.0,
            "no evaluation was stored in {elapsed:.1} s"
        );
        Ok(Row {
            sessions: self.sessions,
            slots: self.slots,
            candidates: self.candidates,
            runs,
            connect_s: tally.all_welcomed_s(),
            working_s: tally.all_working_s(),
            stored_per_s: evaluations / elapsed,
            answered_per_s: (answered_after - answered_before) as f64 / elapsed,
            cpu_us_per_evaluation: (cpu_after - cpu_before) / evaluations * 1e6,
            coordinator_cores: (cpu_after - cpu_before) / elapsed,
            generator_cores: (own_after - own_before) / elapsed,
            resident_mib: resident as f64 / 1024.0,
            peak_mib: peak as f64 / 1024.0,
        })
    }
}

/// Waits until `progress` says (done, all) are equal, failing with the first session that
/// ended, or after [`CONNECT_PATIENCE`].
async fn wait_for(
    sessions: &mut JoinSet<Result<(), super::session::SessionError>>,
    what: &str,
    progress: impl Fn() -> (u64, u64),
) -> anyhow::Result<()> {
    let deadline = Instant::now() + CONNECT_PATIENCE;
    loop {
        let (done, all) = progress();
        if done == all {
            return Ok(());
        }
        if let Some(ended) = sessions.try_join_next() {
            ended
                .context("a session panicked")?
                .context("a session ended")?;
            anyhow::bail!("a session ended while waiting for {what}");
        }
        anyhow::ensure!(
            Instant::now() < deadline,
            "timed out after {CONNECT_PATIENCE:?} waiting for {what}: {done} of {all}"
        );
        tokio::time::sleep(POLL).await;
    }
}

/// The evaluations the coordinator has stored (committed with their rounds) for runs `ids`.
async fn stored(client: &mut Client, ids: &[String]) -> anyhow::Result<u64> {
    let mut total = 0;
    for id in ids {
        let request = proto::GetRunRequest { id: id.clone() };
        total += client.get_run(request).await?.into_inner().evaluations_done;
    }
    Ok(total)
}
