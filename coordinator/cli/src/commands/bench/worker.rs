//! `trot bench worker`: how well one worker process turns its cores into episodes, and what
//! memory it needs, for each slot count (issue 13, item 4), on real processes: a coordinator
//! and one worker of this binary, started by the cluster harness, for each `--slots` count.
//!
//! Each worker first runs a warm-up run (one round, so that its bundle is fetched and its
//! robot built), then a measured run of `--evaluations` episodes in rounds of four candidates
//! per slot (so that a slot freed near a round's end finds work). Reported per slot count:
//! episodes per second of wall time (from the run's creation to its end), the cores the worker
//! kept busy (its user + system CPU time from /proc over that wall time), episodes per second
//! per busy core, and the worker's resident memory at the end (VmRSS) and its peak (VmHWM)
//! beside the [`MEMORY_TARGET_BYTES`] target.

use super::cluster::{spec, timed_run, verdict};
use super::process_stats::{cpu_seconds, memory_kib};
use crate::cli::BenchWorkerArgs;
use crate::exit::InvalidInput;
use anyhow::Context;
use std::fmt::Write;
use trot_harness::{Cluster, CoordinatorConfig, WorkerConfig};

/// A worker's peak resident memory with the paper's robot, at most (issue 13: 50 MB).
const MEMORY_TARGET_BYTES: f64 = 50e6;
/// Candidates per round, per slot.
const CANDIDATES_PER_SLOT: u32 = 4;

pub async fn run(args: &BenchWorkerArgs) -> anyhow::Result<()> {
    let max_slots = trot_proto::limits::MAX_SLOTS;
    if args.slots.is_empty() || args.slots.iter().any(|s| !(1..=max_slots).contains(s)) {
        return Err(InvalidInput(format!("--slots: give counts in 1..={max_slots}")).into());
    }
    if args.evaluations == 0 {
        return Err(InvalidInput("--evaluations 0: run at least one".into()).into());
    }
    let binary = std::env::current_exe().context("locating the trot binary")?;
    let mut out = String::new();
    writeln!(
        out,
        "one worker process of {}: {} episodes of {} s (+{} s settling) at {} Hz per slot count, \
         on a machine of {} cores",
        args.robot.robot.display(),
        args.evaluations,
        args.episode.duration,
        args.episode.settle,
        args.episode.step_hz,
        std::thread::available_parallelism().map_or(0, |n| n.get()),
    )?;
    crate::commands::print(&out)?;
    for &slots in &args.slots {
        let m = measure(args, &binary, slots).await?;
        let mib = |kib: u64| kib as f64 / 1024.0;
        let out = format!(
            "{slots} slot(s): {} episodes in {:.1} s: {:.1} episodes/s; worker {:.2} cores busy, \
             {:.1} episodes/s per busy core; worker resident {:.1} MiB (peak {:.1} MiB)   \
             target <= {:.0} MB: {}\n",
            m.episodes,
            m.wall_s,
            m.episodes as f64 / m.wall_s,
            m.cpu_s / m.wall_s,
            m.episodes as f64 / m.cpu_s,
            mib(m.resident_kib),
            mib(m.peak_kib),
            MEMORY_TARGET_BYTES / 1e6,
            verdict(m.peak_kib as f64 * 1024.0 <= MEMORY_TARGET_BYTES),
        );
        crate::commands::print(&out)?;
    }
    Ok(())
}

/// What one worker of `slots` slots did in its measured run.
struct Measured {
    episodes: u64,
    wall_s: f64,
    /// The worker's CPU seconds (user + system) over the measured run.
    cpu_s: f64,
    resident_kib: u64,
    peak_kib: u64,
}

async fn measure(
    args: &BenchWorkerArgs,
    binary: &std::path::Path,
    slots: u32,
) -> anyhow::Result<Measured> {
    let mut cluster = Cluster::start(CoordinatorConfig::new(binary)).await?;
    // The worker's bundle cache in the cluster's temporary folder, not the user's.
    let cache = cluster.data_folder().join("worker-cache");
    let worker = WorkerConfig::new(format!("bench-{slots}"), slots)
        .args(["--cache".to_string(), cache.display().to_string()]);
    let index = cluster.add_worker(&worker)?;
    let pid = cluster.workers()[index].pid().context("the worker's pid")?;
    let episode = args.episode;
    let candidates = slots * CANDIDATES_PER_SLOT;
    let warm_up = spec(&args.robot, u64::from(candidates), candidates, 1, episode);
    timed_run(cluster.url(), &warm_up).await?;
    let episodes = args.evaluations.div_ceil(u64::from(candidates)) * u64::from(candidates);
    let measured = spec(&args.robot, episodes, candidates, 2, episode);
    let cpu_before = cpu_seconds(pid)?;
    let (_, wall_s) = timed_run(cluster.url(), &measured).await?;
    let cpu_s = cpu_seconds(pid)? - cpu_before;
    let (resident_kib, peak_kib) = memory_kib(pid)?;
    cluster.stop().await?;
    Ok(Measured {
        episodes,
        wall_s,
        cpu_s,
        resident_kib,
        peak_kib,
    })
}
