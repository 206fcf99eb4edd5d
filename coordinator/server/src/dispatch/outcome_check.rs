//! The coordinator's check of every outcome a worker reports, before it may count.
//!
//! Any client can speak the worker protocol, and one outcome of +inf would win its run for
//! ever, so a result is believed only if it could be an honest episode of its task: a finite
//! fitness and sideways drift no larger than the top speed of an episode
//! ([`trot_worker::episode::TOP_SPEED`], past which a worker reports divergence) times the
//! measured window; exactly the episode's step count (times the task's conditions, each one
//! episode: [`trot_worker::robust`]); finite metrics, the tracking errors and
//! the wall time not negative. An outcome that fails is refused as the worker's fault, so the
//! scheduler gives the task to another worker.

use trot_proto::{self as proto, task_result};
use trot_worker::EpisodeSettings;
use trot_worker::episode::TOP_SPEED;

/// Why an outcome cannot be an honest episode of its task.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Implausible {
    #[error("{field} = {value} is not finite")]
    NotFinite { field: &'static str, value: f64 },
    #[error("{field} = {value} m, more than {TOP_SPEED} m/s over the {window} s window")]
    TooFar {
        field: &'static str,
        value: f64,
        window: f64,
    },
    #[error("{field} = {value} is negative")]
    Negative { field: &'static str, value: f64 },
    #[error("{steps} steps simulated, where the episode has {expected}")]
    Steps { steps: u64, expected: u64 },
}

/// `result` as the scheduler should take it: unchanged, unless it is an outcome that cannot
/// be an honest episode of `task`, which becomes the worker's fault, saying why.
pub fn vetted(result: proto::TaskResult, task: &proto::Task) -> proto::TaskResult {
    let Some(task_result::Result::Outcome(outcome)) = &result.result else {
        return result;
    };
    let settings = trot_worker::wire::window(&task.settings.unwrap_or_default());
    let episodes = task.conditions.len().max(1) as u64;
    match check(outcome, &settings, episodes) {
        Ok(()) => result,
        Err(implausible) => proto::TaskResult {
            task_id: result.task_id,
            result: Some(task_result::Result::Error(format!(
                "its result was refused: {implausible}"
            ))),
            worker_fault: true,
        },
    }
}

/// Whether `outcome` could be honest for `episodes` episodes of `settings` (their fitness and
/// drift means, their steps summed).
pub fn check(
    outcome: &proto::Outcome,
    settings: &EpisodeSettings,
    episodes: u64,
) -> Result<(), Implausible> {
    let window = settings.duration;
    let reach = f64::from(TOP_SPEED) * window;
    for (field, value) in [
        ("fitness", outcome.fitness),
        ("lateral_drift", outcome.lateral_drift),
    ] {
        finite(field, value)?;
        if value.abs() > reach {
            return Err(Implausible::TooFar {
                field,
                value,
                window,
            });
        }
    }
    finite("final_height", outcome.final_height)?;
    for (field, value) in [
        ("tracking_rms_deg", outcome.tracking_rms_deg),
        ("tracking_max_deg", outcome.tracking_max_deg),
        ("wall_time_s", outcome.wall_time_s),
    ] {
        finite(field, value)?;
        if value < 0.0 {
            return Err(Implausible::Negative { field, value });
        }
    }
    let expected = settings.total_steps() * episodes;
    if outcome.steps != expected {
        return Err(Implausible::Steps {
            steps: outcome.steps,
            expected,
        });
    }
    Ok(())
}

fn finite(field: &'static str, value: f64) -> Result<(), Implausible> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Implausible::NotFinite { field, value })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use trot_worker::{RobotBundle, RobotModel, run_episode};

    /// An honest outcome: a random gait of the built-in robot, simulated.
    fn honest(settings: &EpisodeSettings) -> proto::Outcome {
        let model = RobotModel::build(&RobotBundle::builtin().unwrap()).unwrap();
        let gait = model
            .bounds
            .sample(&mut rand_chacha::ChaCha8Rng::seed_from_u64(1));
        run_episode(&model, &gait, settings).unwrap().into()
    }

    #[test]
    fn an_honest_outcome_passes_and_each_lie_is_refused_naming_its_field() {
        let settings = EpisodeSettings {
            duration: 0.5,
            ..EpisodeSettings::default()
        };
        let outcome = honest(&settings);
        assert_eq!(check(&outcome, &settings, 1), Ok(()));
        let lies = [
            (f64::INFINITY, "fitness = inf is not finite"),
            (f64::NAN, "fitness = NaN is not finite"),
            (
                25.5,
                "fitness = 25.5 m, more than 50 m/s over the 0.5 s window",
            ),
        ];
        for (fitness, message) in lies {
            let lie = proto::Outcome {
                fitness,
                ..outcome.clone()
            };
            assert_eq!(check(&lie, &settings, 1).unwrap_err().to_string(), message);
        }
        let steps = proto::Outcome {
            steps: outcome.steps + 1,
            ..outcome.clone()
        };
        assert!(matches!(
            check(&steps, &settings, 1),
            Err(Implausible::Steps { .. })
        ));
        let negative = proto::Outcome {
            tracking_max_deg: -0.5,
            ..outcome.clone()
        };
        assert_eq!(
            check(&negative, &settings, 1).unwrap_err().to_string(),
            "tracking_max_deg = -0.5 is negative"
        );
    }
}
