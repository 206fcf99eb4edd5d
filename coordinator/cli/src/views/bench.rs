//! A robot's simulator benchmark, as `trot bench sim` prints it (`--json` or a table beside
//! the targets).

use serde::Serialize;
use std::fmt::Write;
use trot_worker::EpisodeSettings;

/// One robot's figures: seconds per evaluation, tracking error, the stance check.
#[derive(Debug, Serialize)]
pub struct RobotBench {
    pub robot: String,
    pub evaluations: usize,
    pub median_s: f64,
    pub min_s: f64,
    pub max_s: f64,
    pub target_s: Option<f64>,
    pub tracking_rms_median_deg: f64,
    pub tracking_rms_max_deg: f64,
    pub tracking_target_deg: f64,
    pub median_fitness_m: f64,
    pub stance_stays_standing: bool,
    pub stance_final_height_m: f64,
}

fn verdict(ok: bool) -> &'static str {
    if ok { "meets" } else { "MISSES" }
}

pub fn table(
    results: &[RobotBench],
    settings: &EpisodeSettings,
) -> Result<String, std::fmt::Error> {
    let mut out = String::new();
    writeln!(
        out,
        "seconds per evaluation: {} s window, {} s settle, {} Hz, seeded random gaits, one thread",
        settings.duration, settings.settle, settings.step_hz
    )?;
    for r in results {
        writeln!(out, "\n{} ({} evaluations)", r.robot, r.evaluations)?;
        let target = match r.target_s {
            Some(t) => format!("target <= {t:.3} s: {}", verdict(r.median_s <= t)),
            None => "no target for this robot".into(),
        };
        writeln!(
            out,
            "  time per evaluation  median {:.4} s (min {:.4}, max {:.4})   {target}",
            r.median_s, r.min_s, r.max_s
        )?;
        writeln!(
            out,
            "  tracking error RMS   median {:.2} deg, worst {:.2} deg   target <= {:.1} deg: {}",
            r.tracking_rms_median_deg,
            r.tracking_rms_max_deg,
            r.tracking_target_deg,
            verdict(r.tracking_rms_max_deg <= r.tracking_target_deg)
        )?;
        writeln!(
            out,
            "  stance held          {} (base at {:.3} m after the window)   target: stays standing: {}",
            if r.stance_stays_standing {
                "standing"
            } else {
                "fell"
            },
            r.stance_final_height_m,
            verdict(r.stance_stays_standing)
        )?;
        writeln!(
            out,
            "  median distance      {:.3} m (random gaits)",
            r.median_fitness_m
        )?;
    }
    Ok(out)
}
