//! Robust fitness: one task evaluated under K conditions, one episode each, reported as one
//! outcome (docs/physics.md, "Terrains and robust fitness").
//!
//! The episodes run in condition order, each within the wall-clock limit on its own; the
//! first that fails fails the task with its error. The outcome aggregates them: fitness,
//! sideways drift and final height are their means; `fell` whether any fell; the tracking RMS
//! is over every joint and step of them all (each has as many samples, so the root of the mean
//! of their mean squares), its maximum the largest; steps and wall time are summed (so the
//! coordinator expects K times the episode's steps). With no conditions the task is the one
//! episode from the usual start on its terrain, exactly [`crate::run_episode`] on the flat
//! plane.

use crate::episode::{EpisodeError, EpisodeOutcome, EpisodeSettings, run_episode_in};
use crate::gait::Gait;
use crate::model::RobotModel;
use crate::terrain::{Condition, Scene, Terrain};
use std::time::Duration;

/// Most conditions a task may carry.
pub const MAX_CONDITIONS: usize = 16;

/// `gait` on `model` on `terrain`, under each of `conditions` (none: the usual start), as one
/// outcome; each episode within `limit` if one is given.
pub fn run_conditions(
    model: &RobotModel,
    gait: &Gait,
    settings: &EpisodeSettings,
    terrain: Terrain,
    conditions: &[Condition],
    limit: Option<Duration>,
) -> Result<EpisodeOutcome, EpisodeError> {
    let scene = |condition| Scene { terrain, condition };
    if conditions.is_empty() {
        return run_episode_in(model, gait, settings, &scene(Condition::default()), limit);
    }
    let outcomes = conditions
        .iter()
        .map(|&condition| run_episode_in(model, gait, settings, &scene(condition), limit))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(aggregate(&outcomes))
}

/// The outcomes of one task's episodes (at least one) as one (module docs).
pub fn aggregate(outcomes: &[EpisodeOutcome]) -> EpisodeOutcome {
    let k = outcomes.len().max(1) as f64;
    let mean = |field: fn(&EpisodeOutcome) -> f64| outcomes.iter().map(field).sum::<f64>() / k;
    EpisodeOutcome {
        fitness: mean(|o| o.fitness),
        lateral_drift: mean(|o| o.lateral_drift),
        final_height: mean(|o| o.final_height),
        fell: outcomes.iter().any(|o| o.fell),
        tracking_rms_deg: mean(|o| o.tracking_rms_deg * o.tracking_rms_deg).sqrt(),
        tracking_max_deg: outcomes
            .iter()
            .map(|o| o.tracking_max_deg)
            .fold(0.0, f64::max),
        steps: outcomes.iter().map(|o| o.steps).sum(),
        wall_time_s: outcomes.iter().map(|o| o.wall_time_s).sum(),
    }
}
