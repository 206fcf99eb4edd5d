//! `trot bench coordinator`: the coordinator alone under load, as wrk loads a web server. One
//! process simulates N worker sessions of S slots each, every one its own HTTP/2 connection
//! speaking the real worker protocol ([`session`]) and answering every task after a fixed
//! delay with an outcome derived from the task ([`outcome`]); the coordinator is a real
//! `trot coordinator` process with its SQLite store, started by the cluster harness.
//!
//! For each `--sessions` count ([`load`]): sessions connected and the time until all are welcomed
//! and all have work, evaluations stored per second, the coordinator's CPU seconds per evaluation
//! and its resident memory; then ([`overhead`]) the round overhead at M = 32 on 32 slots (4
//! sessions of 8, then 32 of 1), median and 99th percentile. Each figure is printed beside its
//! target (issue 13); `--csv` writes the loads' figures, `--plot` draws CPU per evaluation and
//! memory against sessions from them (`trot_report::scaling`).
//!
//! Both this process and the coordinator need a socket per session: the bench raises its own
//! open-file limit to its hard limit ([`crate::fd_limit`]) before it starts the coordinator,
//! which inherits it (and raises its own soft limit likewise at start, as any deployment's
//! coordinator does).

mod load;
mod outcome;
mod overhead;
mod session;

use super::cluster::verdict;
use crate::cli::BenchCoordinatorArgs;
use crate::exit::InvalidInput;
use anyhow::Context;
use load::Load;
use std::fmt::Write;
use std::time::Duration;
use trot_report::scaling::{self, Row};

const SESSIONS_TARGET: u32 = 10_000;
const THROUGHPUT_TARGET: f64 = 50_000.0;
const MEMORY_TARGET_MIB: f64 = 300.0;
const OVERHEAD_MEDIAN_TARGET_S: f64 = 0.001;
const OVERHEAD_P99_TARGET_S: f64 = 0.005;

pub async fn run(args: &BenchCoordinatorArgs) -> anyhow::Result<()> {
    check(args)?;
    let limit = crate::fd_limit::raise_to_hard()?;
    let needed = u64::from(*args.sessions.iter().max().unwrap_or(&0)) + 64;
    if limit.now < needed {
        return Err(InvalidInput(format!(
            "the open-file limit is {} (hard limit), below the {needed} sockets {} sessions need: \
             raise it (ulimit -Hn, or LimitNOFILE= in a unit)",
            limit.now,
            needed - 64
        ))
        .into());
    }
    let fingerprint = trot_worker::Fingerprint::of_this_build()?.to_string();
    let binary = match &args.coordinator_binary {
        Some(binary) => binary.clone(),
        None => std::env::current_exe().context("locating the trot binary")?,
    };
    let delay = Duration::from_secs_f64(args.delay_ms / 1e3);
    let mut out = String::new();
    writeln!(
        out,
        "coordinator under load: {} slot(s) per session, runs of {} candidates, answers after {} ms, \
         {} s windows (open-file limit {})",
        args.slots, args.candidates, args.delay_ms, args.seconds, limit.now
    )?;
    let mut measured = Vec::new();
    for &sessions in &args.sessions {
        let load = Load {
            sessions,
            slots: args.slots,
            candidates: args.candidates,
            delay,
            window: Duration::from_secs_f64(args.seconds),
            binary: &binary,
        };
        let m = load.measure(&fingerprint).await?;
        report(&mut out, &m)?;
        // Each load's figures as soon as measured: a large load takes a while.
        crate::commands::print(&out)?;
        out.clear();
        measured.push(m);
    }
    if let Some(path) = &args.csv {
        scaling::write_csv(path, &measured)?;
        if let Some(dir) = &args.plot {
            scaling::plot(path, dir)?;
        }
    }
    if !args.skip_overhead {
        for shape in overhead::SHAPES {
            let o = overhead::measure(&binary, &fingerprint, delay, shape, args.overhead_rounds)
                .await?;
            writeln!(
                out,
                "round overhead: M = {} on {} sessions of {} slot(s), {} rounds (round wall time minus its slowest answer)",
                overhead::CANDIDATES,
                shape.0,
                shape.1,
                o.rounds
            )?;
            writeln!(
                out,
                "  median {:.2} ms   target <= {:.0} ms: {}",
                o.median * 1e3,
                OVERHEAD_MEDIAN_TARGET_S * 1e3,
                verdict(o.median <= OVERHEAD_MEDIAN_TARGET_S)
            )?;
            writeln!(
                out,
                "  99th percentile {:.2} ms   target <= {:.0} ms: {}",
                o.p99 * 1e3,
                OVERHEAD_P99_TARGET_S * 1e3,
                verdict(o.p99 <= OVERHEAD_P99_TARGET_S)
            )?;
        }
    }
    crate::commands::print(&out)
}

fn check(args: &BenchCoordinatorArgs) -> Result<(), InvalidInput> {
    if args.sessions.is_empty() || args.sessions.contains(&0) {
        return Err(InvalidInput("--sessions: give counts of at least 1".into()));
    }
    let max_candidates = trot_coordinator::spec::limits::MAX_CANDIDATES;
    if !(1..=max_candidates).contains(&args.candidates) {
        return Err(InvalidInput(format!(
            "--candidates {}: must be in 1..={max_candidates}",
            args.candidates
        )));
    }
    let max_slots = trot_proto::limits::MAX_SLOTS;
    if !(1..=max_slots).contains(&args.slots) {
        return Err(InvalidInput(format!(
            "--slots {}: must be in 1..={max_slots}",
            args.slots
        )));
    }
    if !(0.0..=60_000.0).contains(&args.delay_ms) {
        return Err(InvalidInput(format!(
            "--delay-ms {}: must be in [0, 60000]",
            args.delay_ms
        )));
    }
    if !(0.1..=3600.0).contains(&args.seconds) {
        return Err(InvalidInput(format!(
            "--seconds {}: must be in [0.1, 3600]",
            args.seconds
        )));
    }
    // The overhead run's evaluations (32 a round) stay within a run spec's bound.
    let max_rounds =
        trot_coordinator::spec::limits::MAX_EVALUATIONS / u64::from(overhead::CANDIDATES);
    if !(1..=max_rounds).contains(&u64::from(args.overhead_rounds)) {
        return Err(InvalidInput(format!(
            "--overhead-rounds {}: must be in 1..={max_rounds}",
            args.overhead_rounds
        )));
    }
    Ok(())
}

fn report(out: &mut String, m: &Row) -> anyhow::Result<()> {
    writeln!(
        out,
        "{} sessions x {} slot(s), {} runs:",
        m.sessions, m.slots, m.runs
    )?;
    writeln!(
        out,
        "  connected      {} sessions, all welcomed after {:.2} s, all with work after {:.2} s   target: {} sessions: {}",
        m.sessions,
        m.connect_s,
        m.working_s,
        SESSIONS_TARGET,
        verdict(m.sessions >= SESSIONS_TARGET)
    )?;
    writeln!(
        out,
        "  throughput     {:.0} evaluations/s stored ({:.0} answered)   target >= {:.0}: {}",
        m.stored_per_s,
        m.answered_per_s,
        THROUGHPUT_TARGET,
        verdict(m.stored_per_s >= THROUGHPUT_TARGET)
    )?;
    writeln!(
        out,
        "  memory         {:.0} MiB resident (peak {:.0} MiB)   target <= {:.0} MB with {} sessions: {}",
        m.resident_mib,
        m.peak_mib,
        MEMORY_TARGET_MIB,
        SESSIONS_TARGET,
        verdict(m.resident_mib * 1.048_576 <= MEMORY_TARGET_MIB)
    )?;
    writeln!(
        out,
        "  CPU            {:.1} us of coordinator CPU per evaluation   target: reported, to compare across session counts",
        m.cpu_us_per_evaluation
    )?;
    writeln!(
        out,
        "  cores busy     coordinator {:.2}, load generator {:.2} (of {} on this machine, shared)",
        m.coordinator_cores,
        m.generator_cores,
        std::thread::available_parallelism().map_or(0, |n| n.get())
    )?;
    Ok(())
}
