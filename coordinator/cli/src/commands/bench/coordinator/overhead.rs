//! Round overhead: one run of M = 32 candidates on 32 simulated slots, whose answers take no
//! time, so that a round's wall time beyond its slowest answer is what the coordinator spends
//! issuing, collecting, selecting and committing it. The slots are measured in two shapes
//! ([`SHAPES`]): 4 sessions of 8 slots, the shape of `trot bench cluster`'s 4 workers x 8
//! slots in which issue 13 measured its baseline, where a session's tasks and answers travel
//! together; and 32 sessions of one slot, the worst case, where every task and every answer is
//! a message of its own on a connection of its own.

use super::session::{Tally, Worker};
use crate::cli::CoordinatorUrl;
use crate::commands::bench::cluster::run_spec;
use crate::commands::client::connect;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::Semaphore;
use tokio::task::JoinSet;
use trot_harness::{Cluster, CoordinatorConfig, Log};
use trot_proto::{self as proto, RunState};

pub const CANDIDATES: u32 = 32;
/// The 32 slots as (sessions, slots per session).
pub const SHAPES: [(u32, u32); 2] = [(4, 8), (32, 1)];

/// Round overheads (s) at their median and 99th percentile, and the rounds measured.
pub struct Overhead {
    pub median: f64,
    pub p99: f64,
    pub rounds: usize,
}

pub async fn measure(
    binary: &Path,
    fingerprint: &str,
    delay: Duration,
    (count, slots): (u32, u32),
    rounds: u32,
) -> anyhow::Result<Overhead> {
    let cluster = Cluster::start(CoordinatorConfig::new(binary).log(Log::Captured)).await?;
    let url = cluster.url().to_string();
    let tally = Arc::new(Tally::new());
    let dialling = Arc::new(Semaphore::new(count as usize));
    let mut sessions = JoinSet::new();
    for i in 0..count {
        let worker = Worker {
            url: url.clone(),
            name: format!("overhead-{i}"),
            slots,
            fingerprint: fingerprint.to_string(),
            delay,
        };
        sessions.spawn(worker.serve(dialling.clone(), tally.clone()));
    }
    let request = run_spec(
        u64::from(rounds) * u64::from(CANDIDATES),
        CANDIDATES,
        0.01,
        0.0,
    )?;
    let coordinator = CoordinatorUrl::local(&url);
    let id = connect(&coordinator)
        .await?
        .create_run(request)
        .await?
        .into_inner()
        .id;
    let run: proto::Run = crate::commands::follow::watch(&coordinator, &id).await?;
    sessions.abort_all();
    cluster.stop().await?;
    anyhow::ensure!(
        run.state() == RunState::Succeeded,
        "the overhead run ended {:?}: {}",
        run.state(),
        run.error
    );
    let overheads = crate::commands::bench::cluster::round_overheads(&run);
    anyhow::ensure!(!overheads.is_empty(), "the overhead run timed no round");
    let at = |q: f64| overheads[((overheads.len() - 1) as f64 * q).round() as usize];
    Ok(Overhead {
        median: at(0.5),
        p99: at(0.99),
        rounds: overheads.len(),
    })
}
