//! `trot bench fingerprint`: what the determinism fingerprint costs every `trot worker` and
//! `trot coordinator` at start-up (the built-in robot built, then its reference episodes
//! simulated), printed beside its target.

use crate::cli::BenchFingerprintArgs;
use std::fmt::Write;
use std::time::Instant;
use trot_worker::Fingerprint;
use trot_worker::fingerprint::{GROUND_SETTINGS, REFERENCE_GROUNDS, REFERENCE_SETTINGS, identity};

/// Start-up time the fingerprint may take: well under a worker's first round trip.
const TARGET_S: f64 = 0.1;

pub fn run(args: &BenchFingerprintArgs) -> anyhow::Result<()> {
    if args.trials == 0 {
        return Err(
            crate::exit::InvalidInput("--trials 0: compute it at least once".into()).into(),
        );
    }
    let mut times = Vec::new();
    let mut fingerprint = None;
    for _ in 0..args.trials {
        let started = Instant::now();
        fingerprint = Some(Fingerprint::of_this_build()?);
        times.push(started.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    let mut out = String::new();
    writeln!(
        out,
        "fingerprint {} of {}",
        fingerprint.expect("at least one trial"),
        identity()
    )?;
    writeln!(
        out,
        "computed in {:.1} ms (median of {}; {:.1}-{:.1} ms; target: under {:.0} ms): trotbot built, \
         then {} s settled and {} s walked at {} Hz on the flat plane, and {} s settled and {} s \
         walked on each of {} other grounds",
        median * 1e3,
        times.len(),
        times[0] * 1e3,
        times[times.len() - 1] * 1e3,
        TARGET_S * 1e3,
        REFERENCE_SETTINGS.settle,
        REFERENCE_SETTINGS.duration,
        REFERENCE_SETTINGS.step_hz,
        GROUND_SETTINGS.settle,
        GROUND_SETTINGS.duration,
        REFERENCE_GROUNDS.len()
    )?;
    crate::commands::print(&out)
}
