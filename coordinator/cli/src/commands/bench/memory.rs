//! `trot bench memory`: what the coordinator's memory grows by as it is sent many distinct
//! robot bundles, measured on real processes (a coordinator and one worker, started by the
//! cluster harness) and printed beside the target.
//!
//! `--runs` runs (default 1000) are created one after another, each with a bundle of its own:
//! the built-in robot with a comment line naming the run added to its robot.toml (bundles are
//! kept exactly as received, so that line alone gives it a hash of its own) and, with
//! `--padding-kib`, an extra file of that size (default 256, so that the bundles add up to
//! more than the coordinator's bundle cache). Each run is as small as a run can be: one
//! candidate, two 0.01 s episodes. Once every run has ended, the coordinator's resident
//! memory (VmRSS) and its peak (VmHWM) are read from /proc and compared with its resident
//! memory before the first run. The coordinator holds at most its bundle cache of bundles
//! (`--bundle-cache-mib`, default 128) and a summary of each finished run, so its growth
//! should stay within that cap and [`PER_RUN_TARGET_KIB`] per run, however many bundles
//! were sent.
//!
//! `--binary` measures another build's coordinator (and worker) under the same load, such as
//! one from before the bundle cache, for comparison; it is started with its defaults.

use super::cluster::run_spec;
use super::process_stats::coordinator_memory;
use crate::cli::{BenchMemoryArgs, CoordinatorUrl};
use crate::commands::client::connect;
use crate::commands::run::list_all;
use crate::exit::InvalidInput;
use anyhow::Context;
use std::fmt::Write;
use std::time::{Duration, Instant};
use trot_coordinator::storage::bundles::DEFAULT_CACHE_BYTES;
use trot_harness::{Cluster, CoordinatorConfig, WorkerConfig};
use trot_proto::states::has_ended;
use trot_proto::{self as proto, RunState};
use trot_worker::bundle::MANIFEST_FILE;

/// How often the bench asks whether every run has ended.
const POLL: Duration = Duration::from_millis(500);
/// What the coordinator may grow by per finished run beyond its bundle cache (KiB): its
/// summary, and what the allocator keeps of building its robot and storing its rounds (about
/// 26 KiB measured, before and after the bundle cache alike, with bundles that all fit it).
const PER_RUN_TARGET_KIB: u64 = 32;

pub async fn run(args: &BenchMemoryArgs) -> anyhow::Result<()> {
    if args.runs == 0 {
        return Err(InvalidInput("--runs 0: create at least one run".into()).into());
    }
    let binary = match &args.binary {
        Some(binary) => binary.clone(),
        None => std::env::current_exe().context("locating the trot binary")?,
    };
    let mut cluster = Cluster::start(CoordinatorConfig::new(&binary)).await?;
    // The worker's cache in the cluster's temporary folder, not the user's.
    let cache = cluster.data_folder().join("worker-cache");
    let worker =
        WorkerConfig::new("bench-0", 2).args(["--cache".to_string(), cache.display().to_string()]);
    cluster.add_worker(&worker)?;
    let mut client = connect(&CoordinatorUrl::local(cluster.url())).await?;
    let (before, _) = coordinator_memory(&cluster)?;
    let started = Instant::now();
    let mut sent = 0;
    for n in 0..args.runs {
        let request = distinct_request(n, args.padding_kib)?;
        sent += bundle_bytes(&request);
        client.create_run(request).await?;
    }
    let ended = loop {
        let runs = list_all(&mut client).await?;
        if let Some(failed) = runs.iter().find(|r| r.state() == RunState::Failed) {
            anyhow::bail!("run {} failed: {}", failed.id, failed.error);
        }
        if runs.len() == args.runs && runs.iter().all(|r| has_ended(r.state())) {
            break runs.len();
        }
        tokio::time::sleep(POLL).await;
    };
    let took = started.elapsed().as_secs_f64();
    let (after, peak) = coordinator_memory(&cluster)?;
    cluster.stop().await?;
    let mib = |kib: u64| kib as f64 / 1024.0;
    let grown = after.saturating_sub(before);
    let per_run = grown as f64 / ended as f64;
    let cap_kib = (DEFAULT_CACHE_BYTES >> 10) as u64;
    let target = cap_kib + PER_RUN_TARGET_KIB * ended as u64;
    let mut out = String::new();
    writeln!(
        out,
        "coordinator of {}: {ended} runs of distinct bundles ({:.1} MiB sent in all) created \
         and finished in {took:.0} s",
        binary.display(),
        sent as f64 / f64::from(1 << 20),
    )?;
    writeln!(
        out,
        "resident {:.1} MiB before, {:.1} MiB after (grew {:.1} MiB, {per_run:.1} KiB per run), \
         peak {:.1} MiB (target: growth <= {:.1} MiB, the {} MiB bundle cache and {} KiB per \
         run: {})",
        mib(before),
        mib(after),
        mib(grown),
        mib(peak),
        mib(target),
        cap_kib >> 10,
        PER_RUN_TARGET_KIB,
        if grown <= target { "meets" } else { "MISSES" },
    )?;
    crate::commands::print(&out)
}

/// The request for run `n`: one candidate, two 0.01 s episodes, of the built-in robot with a
/// comment naming `n` in its robot.toml and `padding_kib` KiB of padding in a file of its own.
fn distinct_request(n: usize, padding_kib: usize) -> anyhow::Result<proto::CreateRunRequest> {
    let mut request = run_spec(1, 1, 0.01, 0.0)?;
    let bundle = request.bundle.as_mut().context("a packed bundle")?;
    let manifest = bundle
        .files
        .iter_mut()
        .find(|f| f.path == MANIFEST_FILE)
        .context("the bundle's robot.toml")?;
    manifest
        .content
        .extend(format!("# trot bench memory: the bundle of run {n}\n").bytes());
    if padding_kib > 0 {
        bundle.files.push(proto::BundleFile {
            path: "padding.bin".into(),
            content: vec![0; padding_kib << 10],
        });
    }
    Ok(request)
}

fn bundle_bytes(request: &proto::CreateRunRequest) -> usize {
    request
        .bundle
        .iter()
        .flat_map(|b| &b.files)
        .map(|f| f.path.len() + f.content.len())
        .sum()
}
