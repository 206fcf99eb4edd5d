//! `trot bench faults`: what faults cost, measured on real processes (a coordinator process,
//! worker processes) on this machine, and printed.
//!
//! - re-issue: the worker simulating a run's only candidate is SIGKILLed mid-episode; the time
//!   until the coordinator hands that task to the idle worker (its stream's loss is noticed at
//!   once);
//! - hang: the same worker SIGSTOPped instead, with a 1 s lease: the time until its lease
//!   expires and the task moves;
//! - memory: the coordinator's resident memory once it holds 100 finished runs and over
//!   100,000 stored evaluations;
//! - resume: that coordinator SIGKILLed with a run in progress and started again on the same
//!   folder: the time until it answers (store loaded, runs resumed) and until the run commits
//!   its next round (workers reconnect with their own back-off).

use super::bench_cluster;
use super::client::{self, Client, connect};
use crate::cli::{BenchFaultsArgs, CoordinatorUrl, EpisodeArgs, RobotArg};
use anyhow::Context;
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::process::{Child, Command};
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
    let root = std::env::temp_dir().join(format!("trot-bench-faults-{}", std::process::id()));
    let mut out = String::new();
    let outcome = async {
        reissue(&root.join("kill"), args.trials, Fault::Kill, &mut out).await?;
        reissue(&root.join("hang"), args.trials, Fault::Hang, &mut out).await?;
        memory_and_resume(&root.join("memory"), &mut out).await
    }
    .await;
    std::fs::remove_dir_all(&root).ok();
    outcome?;
    super::print(&out)
}

/// A coordinator process and the worker processes dialling it, all killed on drop.
struct Processes {
    data: PathBuf,
    lease: f64,
    url: String,
    coordinator: Child,
    workers: Vec<(String, Child)>,
    spawned: usize,
}

impl Processes {
    async fn start(data: &Path, lease: f64, listen: &str) -> anyhow::Result<Processes> {
        let (coordinator, url) = spawn_coordinator(data, lease, listen).await?;
        Ok(Processes {
            data: data.to_path_buf(),
            lease,
            url,
            coordinator,
            workers: Vec::new(),
            spawned: 0,
        })
    }

    async fn client(&self) -> anyhow::Result<Client> {
        connect(&CoordinatorUrl::local(&self.url)).await
    }

    fn add_worker(&mut self, slots: u32) -> anyhow::Result<()> {
        let name = format!("bench-{}", self.spawned);
        self.spawned += 1;
        let child = Command::new(std::env::current_exe()?)
            .args(["worker", "--coordinator", &self.url, "--name", &name])
            .args(["--slots", &slots.to_string()])
            .stderr(Stdio::null())
            .kill_on_drop(true)
            .spawn()
            .context("starting a worker")?;
        self.workers.push((name, child));
        Ok(())
    }

    /// SIGKILLs the coordinator and starts it again on the same address and folder; returns
    /// how long the new one took to answer.
    async fn restart_coordinator(&mut self) -> anyhow::Result<Duration> {
        self.coordinator.kill().await?;
        let address = self.url.trim_start_matches("http://").to_string();
        let started = Instant::now();
        let (coordinator, _) = spawn_coordinator(&self.data, self.lease, &address).await?;
        self.coordinator = coordinator;
        Ok(started.elapsed())
    }

    fn coordinator_memory(&self) -> anyhow::Result<(u64, u64)> {
        let pid = self.coordinator.id().context("the coordinator's pid")?;
        let status = std::fs::read_to_string(format!("/proc/{pid}/status"))?;
        let field = |name: &str| {
            status
                .lines()
                .find_map(|l| l.strip_prefix(name))
                .and_then(|v| v.split_whitespace().next()?.parse::<u64>().ok())
                .unwrap_or(0)
        };
        Ok((field("VmRSS:"), field("VmHWM:")))
    }
}

/// Starts `trot coordinator` and waits for it to say it is listening (which it does once its
/// store is open and its runs resumed); returns it and its URL.
async fn spawn_coordinator(
    data: &Path,
    lease: f64,
    listen: &str,
) -> anyhow::Result<(Child, String)> {
    let mut child = Command::new(std::env::current_exe()?)
        .args(["coordinator", "--listen", listen, "--data"])
        .arg(data)
        .args(["--lease-timeout", &lease.to_string()])
        .stderr(Stdio::piped())
        .kill_on_drop(true)
        .spawn()
        .context("starting the coordinator")?;
    let mut lines = BufReader::new(child.stderr.take().context("its stderr")?).lines();
    while let Some(line) = lines.next_line().await? {
        if let Some(rest) = line.strip_prefix("trot coordinator listening on ") {
            let address = rest
                .split_whitespace()
                .next()
                .unwrap_or_default()
                .to_string();
            tokio::spawn(async move { while let Ok(Some(_)) = lines.next_line().await {} });
            return Ok((child, format!("http://{address}")));
        }
    }
    anyhow::bail!("the coordinator exited before listening")
}

#[derive(Clone, Copy, PartialEq)]
enum Fault {
    Kill,
    Hang,
}

/// A run of the built-in robot with episodes of `duration` s after `settle` s.
fn run_spec(
    evaluations: u64,
    candidates: u32,
    duration: f64,
    settle: f64,
) -> anyhow::Result<proto::CreateRunRequest> {
    let robot = RobotArg {
        robot: trot_worker::bundle::BUILTIN_NAME.into(),
    };
    let episode = EpisodeArgs {
        duration,
        settle,
        step_hz: 240.0,
    };
    client::create_request(&bench_cluster::spec(
        &robot,
        evaluations,
        candidates,
        1,
        episode,
    ))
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

async fn reissue(data: &Path, trials: u32, fault: Fault, out: &mut String) -> anyhow::Result<()> {
    let lease = if fault == Fault::Hang { 1.0 } else { 10.0 };
    let mut cluster = Processes::start(data, lease, "127.0.0.1:0").await?;
    cluster.add_worker(1)?;
    cluster.add_worker(1)?;
    let mut client = cluster.client().await?;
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
            .workers
            .iter()
            .position(|(name, _)| *name == victim)
            .context("the busy worker")?;
        let pid = cluster.workers[index].1.id().context("the worker's pid")?;
        let started = Instant::now();
        let signal = if fault == Fault::Kill { "KILL" } else { "STOP" };
        std::process::Command::new("kill")
            .args([&format!("-{signal}"), &pid.to_string()])
            .status()?;
        loop {
            let busy = busy_workers(&mut client).await?;
            if busy.iter().any(|name| *name != victim) {
                break;
            }
            tokio::time::sleep(POLL).await;
        }
        times.push(started.elapsed().as_secs_f64());
        let (_, mut child) = cluster.workers.remove(index);
        child.kill().await.ok();
        cluster.add_worker(1)?;
    }
    client
        .cancel_run(proto::GetRunRequest { id: run.id })
        .await?;
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    let what = match fault {
        Fault::Kill => "worker SIGKILLed mid-episode -> its task re-issued",
        Fault::Hang => "worker SIGSTOPped (lease 1 s) -> its task re-issued",
    };
    writeln!(
        out,
        "{what}: median {:.1} ms over {trials} trials (min {:.1}, max {:.1})",
        median * 1e3,
        times[0] * 1e3,
        times[times.len() - 1] * 1e3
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

async fn memory_and_resume(data: &Path, out: &mut String) -> anyhow::Result<()> {
    let mut cluster = Processes::start(data, 10.0, "127.0.0.1:0").await?;
    cluster.add_worker(8)?;
    cluster.add_worker(8)?;
    let mut client = cluster.client().await?;
    let started = Instant::now();
    let mut ids = Vec::new();
    for _ in 0..MEMORY_RUNS {
        let request = run_spec(MEMORY_EVALUATIONS_PER_RUN, 8, 0.01, 0.0)?;
        ids.push(client.create_run(request).await?.into_inner().id);
    }
    wait_until_ended(&mut client, &ids).await?;
    let filled = started.elapsed().as_secs_f64();
    let stored: i64 = rusqlite::Connection::open(data.join("trot.sqlite"))?.query_row(
        "SELECT COUNT(*) FROM evaluations",
        [],
        |r| r.get(0),
    )?;
    let (rss, peak) = cluster.coordinator_memory()?;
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
    let answered = cluster.restart_coordinator().await?;
    let restarted = Instant::now() - answered;
    let mut client = cluster.client().await?;
    let committed = round_of(&mut client, &id).await?;
    while round_of(&mut client, &id).await? <= committed {
        tokio::time::sleep(POLL).await;
    }
    let next_round = restarted.elapsed();
    let (rss, _) = cluster.coordinator_memory()?;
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
