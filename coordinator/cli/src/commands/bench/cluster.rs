//! `trot bench cluster`: the cluster's targets, measured on local clusters (each with a
//! temporary data folder) and printed beside them.
//!
//! - speed-up: a 125 x 8 run (1000 evaluations, 8 candidates) with 1 worker and with 2
//!   workers of one slot; the 2-worker wall time should be at most 0.6x, with the same result;
//! - overhead: episodes so short that simulating costs nearly nothing, on 32 worker slots:
//!   at least 5,000 evaluations per second, and per round at most 2 ms beyond its slowest
//!   candidate;
//! - verification: a 50 x 4 run (200 evaluations) unverified and with `--replicas 2` on one
//!   cluster of 2 workers of one slot; verifying doubles the episodes, and its wall time
//!   should be at most 2.2x, with the same result;
//! - learning (`--learning`): 1000-evaluation runs with 1, 2, 4 and 8 candidates on the
//!   robot, `--seeds` seeds each; the median final distance should reach 1 m.

use crate::cli::{
    BenchClusterArgs, CoordinatorUrl, DEFAULT_MUTATION_SCALE, EpisodeArgs, MutationArgs,
    MutationRuleArg, RobotArg, RunSpecArgs, ServingArgs, StrategyArgs, TrialArgs, VerificationArgs,
};
use crate::commands::client::{self, connect};
use crate::commands::local_cluster::LocalCluster;
use std::fmt::Write;
use std::time::Instant;
use trot_proto as proto;

const SPEEDUP_TARGET: f64 = 0.6;
const THROUGHPUT_TARGET: f64 = 5000.0;
const OVERHEAD_TARGET_S: f64 = 0.002;
const VERIFICATION_TARGET: f64 = 2.2;
const LEARNING_TARGET_M: f64 = 1.0;

pub async fn run(args: &BenchClusterArgs) -> anyhow::Result<()> {
    let mut out = String::new();
    if !args.skip_speedup {
        speedup(args, &mut out).await?;
    }
    if !args.skip_overhead {
        overhead(&mut out).await?;
    }
    if !args.skip_verification {
        verification(args, &mut out).await?;
    }
    if args.learning {
        learning(args, &mut out).await?;
    }
    crate::commands::print(&out)
}

/// A run spec with the paper's mutation rule at the command line's default scale.
pub(super) fn spec(
    robot: &RobotArg,
    evaluations: u64,
    candidates: u32,
    seed: u64,
    episode: EpisodeArgs,
) -> RunSpecArgs {
    RunSpecArgs {
        robot: RobotArg {
            robot: robot.robot.clone(),
        },
        evaluations,
        candidates,
        seed,
        mutation: MutationArgs {
            mutation_scale: DEFAULT_MUTATION_SCALE,
            mutation_rule: MutationRuleArg::Paper,
            mutation_rate: crate::cli::DEFAULT_MUTATION_RATE,
        },
        strategy: StrategyArgs::default(),
        initial_gait: None,
        episode,
        terrain: Default::default(),
        robustness: Default::default(),
        verification: VerificationArgs { replicas: 1 },
        serving: ServingArgs::default(),
    }
}

fn full_episode() -> EpisodeArgs {
    EpisodeArgs {
        duration: 10.0,
        settle: 0.5,
        step_hz: 240.0,
    }
}

/// A run of the built-in robot with episodes of `duration` s after `settle` s.
pub(super) fn run_spec(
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
    client::create_request(
        &spec(&robot, evaluations, candidates, 1, episode),
        &TrialArgs::default(),
    )
}

/// Runs `spec` to the end on the coordinator at `url`; returns the final status and the wall
/// time.
pub(super) async fn timed_run(url: &str, spec: &RunSpecArgs) -> anyhow::Result<(proto::Run, f64)> {
    let request = client::create_request(spec, &TrialArgs::default())?;
    let started = Instant::now();
    let coordinator = CoordinatorUrl::local(url);
    let run = connect(&coordinator)
        .await?
        .create_run(request)
        .await?
        .into_inner();
    let run: proto::Run = crate::commands::follow::watch(&coordinator, &run.id).await?;
    anyhow::ensure!(
        run.state() == proto::RunState::Succeeded,
        "run {} ended {:?}: {}",
        run.id,
        run.state(),
        run.error
    );
    Ok((run, started.elapsed().as_secs_f64()))
}

/// Each round's overhead after round 0 (its wall time beyond its slowest episode), in seconds,
/// smallest first.
pub(super) fn round_overheads(run: &proto::Run) -> Vec<f64> {
    let mut overheads: Vec<f64> = run
        .rounds
        .iter()
        .skip(1)
        .filter_map(|r| r.times.map(|t| t.wall - t.slowest_candidate))
        .collect();
    overheads.sort_by(f64::total_cmp);
    overheads
}

pub(super) fn verdict(ok: bool) -> &'static str {
    if ok { "meets" } else { "MISSES" }
}

async fn speedup(args: &BenchClusterArgs, out: &mut String) -> anyhow::Result<()> {
    let spec = spec(&args.robot, 1000, 8, 1, full_episode());
    let mut runs = Vec::new();
    for workers in [1, 2] {
        let cluster = LocalCluster::start_temporary(workers, 1).await?;
        runs.push(timed_run(&cluster.url, &spec).await?);
        cluster.stop().await;
    }
    let ratio = runs[1].1 / runs[0].1;
    writeln!(
        out,
        "speed-up: 125 x 8 run (1000 evaluations, 10 s episodes) on {}",
        runs[0].0.spec.as_ref().map_or("", |s| s.robot.as_str())
    )?;
    writeln!(out, "  1 worker   {:.1} s", runs[0].1)?;
    writeln!(
        out,
        "  2 workers  {:.1} s   ratio {:.2}   target <= {SPEEDUP_TARGET}: {}",
        runs[1].1,
        ratio,
        verdict(ratio <= SPEEDUP_TARGET)
    )?;
    same_results(out, &runs[0].0, &runs[1].0)
}

/// Prints whether two runs have the same history and best gait: everything but the timings.
fn same_results(out: &mut String, a: &proto::Run, b: &proto::Run) -> anyhow::Result<()> {
    let results = |run: &proto::Run| -> Vec<(f64, f64, bool)> {
        run.rounds
            .iter()
            .map(|r| (r.best_fitness, r.round_best, r.improved))
            .collect()
    };
    let same = results(a) == results(b) && a.best_gait == b.best_gait;
    writeln!(
        out,
        "  same history and best gait: {}",
        if same { "yes" } else { "NO" }
    )?;
    Ok(())
}

async fn verification(args: &BenchClusterArgs, out: &mut String) -> anyhow::Result<()> {
    let unverified = spec(&args.robot, 200, 4, 1, full_episode());
    let verified = RunSpecArgs {
        verification: VerificationArgs { replicas: 2 },
        ..unverified.clone()
    };
    let cluster = LocalCluster::start_temporary(2, 1).await?;
    let (plain, plain_s) = timed_run(&cluster.url, &unverified).await?;
    let (checked, checked_s) = timed_run(&cluster.url, &verified).await?;
    cluster.stop().await;
    let ratio = checked_s / plain_s;
    writeln!(
        out,
        "verification: 50 x 4 run (200 evaluations, 10 s episodes), 2 workers of one slot"
    )?;
    writeln!(out, "  unverified         {plain_s:.1} s")?;
    writeln!(
        out,
        "  --replicas 2       {checked_s:.1} s   ratio {ratio:.2} (twice the episodes)   target <= {VERIFICATION_TARGET}: {}",
        verdict(ratio <= VERIFICATION_TARGET)
    )?;
    same_results(out, &plain, &checked)
}

/// The coordinator's cost per round, measured on a cluster of 4 workers x 8 slots.
pub(super) struct Overhead {
    pub evaluations: u64,
    /// Evaluations per second.
    pub rate: f64,
    /// A round's wall time minus its slowest episode: median and 90th percentile (seconds).
    pub median: f64,
    pub p90: f64,
}

async fn overhead(out: &mut String) -> anyhow::Result<()> {
    let cluster = LocalCluster::start_temporary(4, 8).await?;
    let measured = round_overhead(&cluster.url).await;
    cluster.stop().await;
    let Overhead {
        evaluations,
        rate,
        median,
        p90,
    } = measured?;
    writeln!(
        out,
        "overhead: {evaluations} evaluations of 0.01 s episodes, 32 candidates per round, 4 workers x 8 slots",
    )?;
    writeln!(
        out,
        "  throughput          {rate:.0} evaluations/s   target >= {THROUGHPUT_TARGET:.0}: {}",
        verdict(rate >= THROUGHPUT_TARGET)
    )?;
    writeln!(
        out,
        "  round overhead      median {:.2} ms, 90th percentile {:.2} ms (round wall time minus its slowest episode)   target <= {:.0} ms: {}",
        median * 1e3,
        p90 * 1e3,
        OVERHEAD_TARGET_S * 1e3,
        verdict(median <= OVERHEAD_TARGET_S)
    )?;
    Ok(())
}

/// The round overhead of the coordinator at `url`, whose workers have 32 slots in all:
/// 16,000 evaluations of 0.01 s episodes, 32 candidates a round, after a warm-up run.
pub(super) async fn round_overhead(url: &str) -> anyhow::Result<Overhead> {
    let tiny = EpisodeArgs {
        duration: 0.01,
        settle: 0.0,
        step_hz: 240.0,
    };
    let spec = spec(
        &RobotArg {
            robot: trot_worker::bundle::BUILTIN_NAME.into(),
        },
        16_000,
        32,
        1,
        tiny,
    );
    // A first run warms the workers (bundle fetch, model build) so the second measures the
    // coordinator.
    timed_run(
        url,
        &RunSpecArgs {
            evaluations: 64,
            ..spec.clone()
        },
    )
    .await?;
    let (run, wall) = timed_run(url, &spec).await?;
    let rate = run.evaluations_done as f64 / wall;
    let overheads = round_overheads(&run);
    let median = overheads
        .get(overheads.len() / 2)
        .copied()
        .unwrap_or(f64::NAN);
    let p90 = overheads
        .get(overheads.len() * 9 / 10)
        .copied()
        .unwrap_or(f64::NAN);
    Ok(Overhead {
        evaluations: run.evaluations_done,
        rate,
        median,
        p90,
    })
}

async fn learning(args: &BenchClusterArgs, out: &mut String) -> anyhow::Result<()> {
    let cluster = LocalCluster::start_temporary(2, 1).await?;
    writeln!(
        out,
        "learning: 1000 evaluations, 10 s episodes, {} seeds per configuration, 2 workers",
        args.seeds
    )?;
    for candidates in [1u32, 2, 4, 8] {
        let mut finals = Vec::new();
        for seed in 1..=u64::from(args.seeds) {
            let (run, _) = timed_run(
                &cluster.url,
                &spec(&args.robot, 1000, candidates, seed, full_episode()),
            )
            .await?;
            finals.push(run.best_fitness);
        }
        let mut sorted = finals.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        let all: Vec<String> = finals.iter().map(|f| format!("{f:.2}")).collect();
        writeln!(
            out,
            "  {}x{candidates:<2} median {median:.2} m (seeds: {})   target >= {LEARNING_TARGET_M} m: {}",
            1000 / candidates,
            all.join(", "),
            verdict(median >= LEARNING_TARGET_M)
        )?;
    }
    cluster.stop().await;
    Ok(())
}
