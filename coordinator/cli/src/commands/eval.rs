//! `trot eval`: simulate one gait and print the fitness and the metrics.

use crate::cli::EvalArgs;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::json;
use std::fmt::Write;
use trot_worker::run_episode;

pub fn run(args: &EvalArgs) -> anyhow::Result<()> {
    let (_, model) = super::load_model(&args.robot.robot)?;
    let (gait, origin) = match &args.gait {
        Some(path) => (super::read_gait(path)?, format!("{}", path.display())),
        None => (
            model
                .bounds
                .sample(&mut ChaCha8Rng::seed_from_u64(args.seed)),
            format!("random, seed {}", args.seed),
        ),
    };
    let settings = args.episode.settings();
    let outcome = run_episode(&model, &gait, &settings)?;
    if args.json {
        let report = json!({
            "robot": model.name,
            "gait": gait,
            "settings": settings,
            "outcome": outcome,
        });
        return super::print(&format!("{}\n", serde_json::to_string_pretty(&report)?));
    }
    let mut out = String::new();
    writeln!(
        out,
        "robot         {} ({} driven joints)",
        model.name,
        model.motors.len()
    )?;
    writeln!(out, "gait          {origin}")?;
    writeln!(
        out,
        "fitness       {:.4} m forward over {} s ({:.3} m/s)",
        outcome.fitness,
        settings.duration,
        outcome.fitness / settings.duration
    )?;
    writeln!(out, "lateral drift {:+.4} m", outcome.lateral_drift)?;
    writeln!(out, "final height  {:.3} m", outcome.final_height)?;
    writeln!(
        out,
        "fell          {}",
        if outcome.fell { "yes" } else { "no" }
    )?;
    writeln!(
        out,
        "tracking      {:.2} deg RMS, {:.2} deg max",
        outcome.tracking_rms_deg, outcome.tracking_max_deg
    )?;
    writeln!(
        out,
        "steps         {} in {:.3} s wall time",
        outcome.steps, outcome.wall_time_s
    )?;
    super::print(&out)
}
