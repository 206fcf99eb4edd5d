//! The outcome a simulated worker reports for a task: derived from the task alone (its run,
//! round and candidate), so that any answer can be checked by computing it again, and always
//! one the coordinator's outcome check accepts (a distance within the top speed's reach over
//! the episode's window, the episode's exact step count).

use std::time::Duration;
use trot_proto as proto;
use trot_worker::episode::TOP_SPEED;
use trot_worker::wire::window;

/// The outcome of `task`, as evaluated in `took`.
pub fn of(task: &proto::Task, took: Duration) -> proto::Outcome {
    // A simulated worker walks on no ground: only the window counts.
    let settings = window(&task.settings.unwrap_or_default());
    proto::Outcome {
        fitness: fitness(&task.run_id, task.round, task.candidate, settings.duration),
        lateral_drift: 0.0,
        final_height: 0.3,
        fell: false,
        tracking_rms_deg: 0.0,
        tracking_max_deg: 0.0,
        steps: settings.total_steps(),
        wall_time_s: took.as_secs_f64(),
        invalid: String::new(),
    }
}

/// The distance candidate `candidate` of round `round` of run `run` walks: a hash of the
/// three mapped onto a tenth of the farthest an honest episode of `window` s can go.
pub fn fitness(run: &str, round: u32, candidate: u32, window: f64) -> f64 {
    let key = [
        run.as_bytes(),
        &round.to_le_bytes(),
        &candidate.to_le_bytes(),
    ];
    let unit = fnv1a(&key) as f64 / u64::MAX as f64;
    unit * 0.1 * f64::from(TOP_SPEED) * window
}

/// The 64-bit FNV-1a hash of `parts` in order: small, fast and the same on every build.
fn fnv1a(parts: &[&[u8]]) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in parts.iter().flat_map(|p| p.iter()) {
        hash ^= u64::from(*byte);
        hash = hash.wrapping_mul(0x0100_0000_01b3);
    }
    hash
}

#[cfg(test)]
mod tests {
    use super::*;
    use trot_coordinator::dispatch::outcome_check;

    #[test]
    fn every_outcome_passes_the_coordinators_check_and_depends_on_the_task_alone() {
        let settings = proto::EpisodeSettings {
            duration: 0.01,
            settle: 0.0,
            step_hz: 240.0,
            terrain: None,
        };
        let task = |candidate| proto::Task {
            run_id: "run".into(),
            round: 3,
            candidate,
            settings: Some(settings),
            ..Default::default()
        };
        for k in 0..100 {
            let outcome = of(&task(k), Duration::from_millis(1));
            outcome_check::check(&outcome, &window(&settings), 1).unwrap();
            assert_eq!(outcome, of(&task(k), Duration::from_millis(1)));
        }
        assert_ne!(of(&task(0), Duration::ZERO), of(&task(1), Duration::ZERO));
    }
}
