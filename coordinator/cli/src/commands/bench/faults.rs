//! `trot bench faults`: what faults cost, measured on real processes (a coordinator process,
//! worker processes, started by the cluster harness) on this machine, and printed.
//!
//! - re-issue: the worker simulating a run's only candidate is SIGKILLed mid-episode; the time
//!   until the coordinator hands that task to the idle worker (its stream's loss is noticed at
//!   once);
//! - hang: the same worker SIGSTOPped instead, with a 1 s lease: the time until its lease
//!   expires and the task moves;
//! - memory: the coordinator's resident memory once it holds 100 finished runs and over
//!   100,000 stored evaluations;
//! - resume: that coordinator SIGKILLed with a run in progress and started again on the same
//!   folder: the time until it is ready (its health service says SERVING, once its store is
//!   loaded and its runs resumed) and until the run commits its next round (workers reconnect
//!   with their own back-off);
//! - stops: the coordinator SIGTERMed while two workers are busy, and a busy worker SIGTERMed
//!   with its default grace (it finishes its episode) and with none (it hands it back): the
//!   time from the signal to the process's exit, beside the target (its grace).

use super::cluster::run_spec;
use super::process_stats::coordinator_memory;
use crate::cli::{BenchFaultsArgs, CoordinatorUrl};
use crate::commands::client::{Client, connect};
use anyhow::Context;
use std::fmt::Write;
use std::time::{Duration, Instant};
use trot_harness::{Cluster, CoordinatorConfig, Signal, WorkerConfig};
use trot_proto::{self as proto, RunState};

/// How often the bench polls the coordinator while it waits for something to happen.
const POLL: Duration = Duration::from_millis(2);
const MEMORY_RUNS: usize = 100;
const MEMORY_EVALUATIONS_PER_RUN: u64 = 1000;

pub async fn run(args: &BenchFaultsArgs) -> anyhow::Result<()> {
    if args.trials == 0 {
        return Err(
            crate::exit::InvalidInput("--trials 0: inject at least one fault".into()).into(),
        );
    }
    let mut out = String::new();
    reissue(args.trials, Fault::Kill, &mut out).await?;
    reissue(args.trials, Fault::Hang, &mut out).await?;
    memory_and_resume(&mut out).await?;
    coordinator_stop(args.trials, &mut out).await?;
    worker_stop(args.trials, None, &mut out).await?;
    worker_stop(args.trials, Some(0.0), &mut out).await?;
    crate::commands::print(&out)
}

/// A coordinator process of this binary with a lease of `lease` seconds and a temporary data
/// folder, ready; no workers yet.
async fn start_cluster(lease: f64) -> anyhow::Result<Cluster> {
    let binary = std::env::current_exe().context("locating the trot binary")?;
    let config = CoordinatorConfig::new(binary).args(["--lease-timeout", &lease.to_string()]);
    Ok(Cluster::start(config).await?)
}

/// Starts worker `bench-N` (N: how many the cluster has had) of `slots` slots.
fn add_worker(cluster: &mut Cluster, slots: u32) -> anyhow::Result<()> {
    cluster.add_worker(&WorkerConfig::new(worker_name(cluster), slots))?;
    Ok(())
}

/// The name of the next worker started on `cluster`: `bench-N`, N how many it has had.
fn worker_name(cluster: &Cluster) -> String {
    format!("bench-{}", cluster.workers().len())
}

async fn client_of(cluster: &Cluster) -> anyhow::Result<Client> {
    connect(&CoordinatorUrl::local(cluster.url())).await
}

#[derive(Clone, Copy, PartialEq)]
enum Fault {
    Kill,
    Hang,
}

/// The names of the workers holding tasks now.
async fn busy_workers(client: &mut Client) -> anyhow::Result<Vec<String>> {
    Ok(client
        .list_workers(proto::ListWorkersRequest {})
        .await?
        .into_inner()
        .workers
        .into_iter()
        .filter(|w| w.busy > 0)
        .map(|w| w.name)
        .collect())
}

async fn reissue(trials: u32, fault: Fault, out: &mut String) -> anyhow::Result<()> {
    let lease = if fault == Fault::Hang { 1.0 } else { 10.0 };
    let mut cluster = start_cluster(lease).await?;
    add_worker(&mut cluster, 1)?;
    add_worker(&mut cluster, 1)?;
    let mut client = client_of(&cluster).await?;
    // One candidate per round, each a 60 s episode (a few tenths of a second to simulate).
    let run = client
        .create_run(run_spec(10_000, 1, 60.0, 0.5)?)
        .await?
        .into_inner();
    let mut times = Vec::new();
    for _ in 0..trials {
        let victim = loop {
            let busy = busy_workers(&mut client).await?;
            if let [only] = busy.as_slice() {
                break only.clone();
            }
            tokio::time::sleep(POLL).await;
        };
        // Mid-episode, not at its very start.
        tokio::time::sleep(Duration::from_millis(50)).await;
        let index = cluster
            .workers()
            .iter()
            .position(|worker| worker.name() == victim)
            .context("the busy worker")?;
        let started = Instant::now();
        let signal = if fault == Fault::Kill {
            Signal::Kill
        } else {
            Signal::Stop
        };
        cluster.signal_worker(index, signal).await?;
        loop {
            let busy = busy_workers(&mut client).await?;
            if busy.iter().any(|name| *name != victim) {
                break;
            }
            tokio::time::sleep(POLL).await;
        }
        times.push(started.elapsed().as_secs_f64());
        if fault == Fault::Hang {
            cluster.signal_worker(index, Signal::Kill).await?;
        }
        add_worker(&mut cluster, 1)?;
    }
    client
        .cancel_run(proto::GetRunRequest { id: run.id })
        .await?;
    let what = match fault {
        Fault::Kill => "worker SIGKILLed mid-episode -> its task re-issued",
        Fault::Hang => "worker SIGSTOPped (lease 1 s) -> its task re-issued",
    };
    writeln!(out, "{what}: {}", spread(times))?;
    Ok(())
}

/// The median of `times` (s, at least one) in ms, with how many and their range.
fn spread(mut times: Vec<f64>) -> String {
    times.sort_by(f64::total_cmp);
    format!(
        "median {:.1} ms over {} trials (min {:.1}, max {:.1})",
        times[times.len() / 2] * 1e3,
        times.len(),
        times[0] * 1e3,
        times[times.len() - 1] * 1e3
    )
}

/// Waits until `count` workers hold tasks.
async fn until_busy(client: &mut Client, count: usize) -> anyhow::Result<()> {
    while busy_workers(client).await?.len() < count {
        tokio::time::sleep(POLL).await;
    }
    Ok(())
}

/// The coordinator SIGTERMed while two workers simulate 60 s episodes: the time to its exit
/// (its default grace bounds it), then restarted on its folder for the next trial.
async fn coordinator_stop(trials: u32, out: &mut String) -> anyhow::Result<()> {
    let mut cluster = start_cluster(10.0).await?;
    add_worker(&mut cluster, 1)?;
    add_worker(&mut cluster, 1)?;
    let mut client = client_of(&cluster).await?;
    client.create_run(run_spec(10_000, 2, 60.0, 0.5)?).await?;
    let mut times = Vec::new();
    for _ in 0..trials {
        until_busy(&mut client, 2).await?;
        let started = Instant::now();
        let status = cluster.terminate_coordinator().await?;
        times.push(started.elapsed().as_secs_f64());
        anyhow::ensure!(
            status.success(),
            "the coordinator exited {status} after SIGTERM"
        );
        cluster.restart_coordinator().await?;
        client = client_of(&cluster).await?;
    }
    writeln!(
        out,
        "coordinator SIGTERMed with 2 busy workers -> exited: {} (target <= 5 s, its grace)",
        spread(times)
    )?;
    Ok(())
}

/// A worker SIGTERMed while it simulates a 60 s episode, with `grace` seconds (None: the
/// default, which the episode fits in) to finish it: the time to its exit.
async fn worker_stop(trials: u32, grace: Option<f64>, out: &mut String) -> anyhow::Result<()> {
    let mut cluster = start_cluster(10.0).await?;
    let mut client = client_of(&cluster).await?;
    client.create_run(run_spec(10_000, 1, 60.0, 0.5)?).await?;
    let mut times = Vec::new();
    for _ in 0..trials {
        let mut config = WorkerConfig::new(worker_name(&cluster), 1);
        if let Some(grace) = grace {
            config = config.args(["--grace".to_string(), grace.to_string()]);
        }
        let index = cluster.add_worker(&config)?;
        until_busy(&mut client, 1).await?;
        // Mid-episode, not at its very start.
        tokio::time::sleep(Duration::from_millis(50)).await;
        let started = Instant::now();
        cluster.signal_worker(index, Signal::Term).await?;
        let status = cluster.wait_for_worker(index).await?;
        times.push(started.elapsed().as_secs_f64());
        anyhow::ensure!(status.success(), "the worker exited {status} after SIGTERM");
    }
    let (what, target) = match grace {
        None => (
            "grace 10 s: its episode finished".to_string(),
            "<= 10 s, its grace",
        ),
        Some(grace) => (
            format!("grace {grace} s: its episode handed back"),
            "<= 100 ms: nothing to wait for",
        ),
    };
    writeln!(
        out,
        "busy worker SIGTERMed ({what}) -> exited: {} (target {target})",
        spread(times)
    )?;
    Ok(())
}

async fn wait_until_ended(client: &mut Client, ids: &[String]) -> anyhow::Result<()> {
    for id in ids {
        loop {
            let run = client
                .get_run(proto::GetRunRequest { id: id.clone() })
                .await?
                .into_inner();
            match run.state() {
                RunState::Succeeded => break,
                RunState::Failed | RunState::Cancelled => {
                    anyhow::bail!("run {id} ended {:?}: {}", run.state(), run.error)
                }
                _ => tokio::time::sleep(Duration::from_millis(50)).await,
            }
        }
    }
    Ok(())
}

async fn round_of(client: &mut Client, id: &str) -> anyhow::Result<u32> {
    Ok(client
        .get_run(proto::GetRunRequest { id: id.to_string() })
        .await?
        .into_inner()
        .rounds
        .last()
        .map_or(0, |r| r.round))
}

async fn memory_and_resume(out: &mut String) -> anyhow::Result<()> {
    let mut cluster = start_cluster(10.0).await?;
    add_worker(&mut cluster, 8)?;
    add_worker(&mut cluster, 8)?;
    let mut client = client_of(&cluster).await?;
    let started = Instant::now();
    let mut ids = Vec::new();
    for _ in 0..MEMORY_RUNS {
        let request = run_spec(MEMORY_EVALUATIONS_PER_RUN, 8, 0.01, 0.0)?;
        ids.push(client.create_run(request).await?.into_inner().id);
    }
    wait_until_ended(&mut client, &ids).await?;
    let filled = started.elapsed().as_secs_f64();
    let stored: i64 = rusqlite::Connection::open(cluster.data_folder().join("trot.sqlite"))?
        .query_row("SELECT COUNT(*) FROM evaluations", [], |r| r.get(0))?;
    let (rss, peak) = coordinator_memory(&cluster)?;
    writeln!(
        out,
        "coordinator memory with {MEMORY_RUNS} runs and {stored} stored evaluations (filled in {filled:.0} s): resident {:.1} MiB, peak {:.1} MiB",
        rss as f64 / 1024.0,
        peak as f64 / 1024.0
    )?;

    // A run in progress, then the kill.
    let id = client
        .create_run(run_spec(400, 4, 10.0, 0.5)?)
        .await?
        .into_inner()
        .id;
    while round_of(&mut client, &id).await? < 5 {
        tokio::time::sleep(POLL).await;
    }
    let restarted = Instant::now();
    cluster.restart_coordinator().await?;
    let answered = restarted.elapsed();
    let mut client = client_of(&cluster).await?;
    let committed = round_of(&mut client, &id).await?;
    while round_of(&mut client, &id).await? <= committed {
        tokio::time::sleep(POLL).await;
    }
    let next_round = restarted.elapsed();
    let (rss, _) = coordinator_memory(&cluster)?;
    writeln!(
        out,
        "coordinator SIGKILLed mid-run and restarted on its folder ({} runs, {stored}+ evaluations): answering after {:.0} ms, the run's next round committed after {:.0} ms; resident then {:.1} MiB",
        MEMORY_RUNS + 1,
        answered.as_secs_f64() * 1e3,
        next_round.as_secs_f64() * 1e3,
        rss as f64 / 1024.0
    )?;
    Ok(())
}
