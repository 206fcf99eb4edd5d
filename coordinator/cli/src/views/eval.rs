//! One evaluation, as `trot eval` prints it (`--json` or text).

use serde::Serialize;
use std::fmt::Write;
use trot_worker::{EpisodeOutcome, EpisodeSettings, Gait};

/// What was simulated and what came of it.
#[derive(Debug, Serialize)]
pub struct EvalView<'a> {
    pub robot: &'a str,
    pub gait: &'a Gait,
    pub settings: &'a EpisodeSettings,
    pub outcome: &'a EpisodeOutcome,
    /// The robot's driven joints, for the text.
    #[serde(skip)]
    pub driven_joints: usize,
    /// Where the gait came from (a file, or a seed), for the text.
    #[serde(skip)]
    pub origin: String,
}

impl EvalView<'_> {
    pub fn text(&self) -> Result<String, std::fmt::Error> {
        let (settings, outcome) = (self.settings, self.outcome);
        let mut out = String::new();
        writeln!(
            out,
            "robot         {} ({} driven joints)",
            self.robot, self.driven_joints
        )?;
        writeln!(out, "gait          {}", self.origin)?;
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
        Ok(out)
    }
}
