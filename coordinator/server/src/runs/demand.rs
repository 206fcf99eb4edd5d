//! The work a coordinator has for workers, as an autoscaler reads it (KEDA, through the
//! external scaler on the probe port): the candidates outstanding in unfinished runs, and the
//! worker's share of it, its slots.
//!
//! Each unfinished run (queued or running) counts its candidates per round, M: the candidates
//! of the round it is evaluating or about to start, evaluated or not yet. A round ends only
//! once all M are in, and the next M are queued at once, so this count does not fall to zero
//! at every round boundary, as the tasks queued or in flight do: it changes only when a run is
//! created or ends. M is also the most slots a run can keep busy, so the sum over runs is the
//! slots the cluster can use now, and the workers it wants are that sum over the slots of one
//! worker. A run's round 0 (its initial gait, alone) counts M too: M follow it at once.

use crate::runs::handle::Runs;
use std::collections::HashMap;
use trot_proto::limits::MAX_SLOTS;
use trot_proto::states::is_finished;

/// The metric's name, as the external scaler reports it.
pub const METRIC: &str = "trot-outstanding-candidates";

/// The key of the trigger metadata that gives the slots of one worker (its `--slots`).
pub const SLOTS_PER_WORKER: &str = "slotsPerWorker";

/// The work outstanding now.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Demand {
    /// Runs queued or running.
    pub unfinished_runs: u64,
    /// The candidates outstanding in them: each counts its candidates per round.
    pub outstanding_candidates: u64,
}

impl Demand {
    /// The demand of the runs in `runs` that have not ended.
    pub fn of(runs: &Runs) -> Demand {
        runs.list()
            .iter()
            .filter_map(|run| {
                run.peek(|r| (!is_finished(r)).then(|| r.spec.as_ref().map_or(0, |s| s.candidates)))
            })
            .fold(Demand::default(), |demand, candidates| Demand {
                unfinished_runs: demand.unfinished_runs + 1,
                outstanding_candidates: demand.outstanding_candidates + u64::from(candidates),
            })
    }

    /// Whether there is anything for a worker to do: workers may scale to zero when not.
    pub fn is_active(&self) -> bool {
        self.outstanding_candidates > 0
    }
}

/// The trigger metadata an autoscaler sends does not say how many slots one worker has.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TargetError {
    #[error(
        "scalerMetadata.slotsPerWorker: missing (the slots of one worker, its --slots, in \
         1..={MAX_SLOTS})"
    )]
    Missing,
    #[error(
        "scalerMetadata.slotsPerWorker = {0:?}: must be a whole number in 1..={MAX_SLOTS} (the \
         slots of one worker, its --slots)"
    )]
    Invalid(String),
}

/// The slots of one worker, the metric's target per worker, from an autoscaler's trigger
/// metadata (`slotsPerWorker`).
pub fn slots_per_worker(metadata: &HashMap<String, String>) -> Result<u32, TargetError> {
    let value = metadata.get(SLOTS_PER_WORKER).ok_or(TargetError::Missing)?;
    value
        .trim()
        .parse()
        .ok()
        .filter(|slots| (1..=MAX_SLOTS).contains(slots))
        .ok_or_else(|| TargetError::Invalid(value.clone()))
}

/// A metric asked for by a name other than [`METRIC`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("no metric named '{0}': this coordinator reports only {METRIC}")]
pub struct UnknownMetric(pub String);

/// Checks that `name` is [`METRIC`], bare or with the trigger index KEDA puts before metric
/// names in the autoscaler (`s0-`, `s1-`, ...), which some KEDA versions send back.
pub fn check_metric(name: &str) -> Result<(), UnknownMetric> {
    let bare = name
        .strip_prefix('s')
        .and_then(|rest| rest.split_once('-'))
        .filter(|(index, _)| !index.is_empty() && index.bytes().all(|b| b.is_ascii_digit()))
        .map_or(name, |(_, bare)| bare);
    if bare == METRIC {
        Ok(())
    } else {
        Err(UnknownMetric(name.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runs::handle::RunHandle;
    use trot_proto::{Run, RunSpec, RunState};

    fn run(id: &str, candidates: u32, state: RunState) -> std::sync::Arc<RunHandle> {
        RunHandle::new(Run {
            id: id.into(),
            spec: Some(RunSpec {
                candidates,
                ..Default::default()
            }),
            state: state as i32,
            ..Default::default()
        })
    }

    #[test]
    fn unfinished_runs_count_their_candidates_per_round_and_ended_runs_nothing() {
        let runs = Runs::default();
        assert_eq!(Demand::of(&runs), Demand::default());
        assert!(!Demand::of(&runs).is_active());
        for (id, candidates, state) in [
            ("a", 8, RunState::Running),
            ("b", 2, RunState::Queued),
            ("c", 4, RunState::Succeeded),
            ("d", 16, RunState::Failed),
            ("e", 32, RunState::Cancelled),
        ] {
            runs.insert(id, run(id, candidates, state));
        }
        let demand = Demand::of(&runs);
        assert_eq!(
            demand,
            Demand {
                unfinished_runs: 2,
                outstanding_candidates: 10,
            }
        );
        assert!(demand.is_active());
        // A run keeps its count from round to round, and loses it when it ends.
        let a = runs.get("a").unwrap();
        a.update(|r| r.round = 5);
        assert_eq!(Demand::of(&runs).outstanding_candidates, 10);
        a.update(|r| r.set_state(RunState::Succeeded));
        assert_eq!(Demand::of(&runs).outstanding_candidates, 2);
    }

    #[test]
    fn slots_per_worker_is_read_from_the_metadata_and_a_bad_value_is_named() {
        let metadata = |value: &str| HashMap::from([(SLOTS_PER_WORKER.into(), value.into())]);
        assert_eq!(slots_per_worker(&metadata("4")), Ok(4));
        assert_eq!(slots_per_worker(&metadata(" 1024 ")), Ok(1024));
        assert_eq!(slots_per_worker(&HashMap::new()), Err(TargetError::Missing));
        for bad in ["0", "1025", "-1", "two", "2.5", ""] {
            assert_eq!(
                slots_per_worker(&metadata(bad)),
                Err(TargetError::Invalid(bad.into()))
            );
        }
        assert_eq!(
            TargetError::Invalid("two".into()).to_string(),
            "scalerMetadata.slotsPerWorker = \"two\": must be a whole number in 1..=1024 (the \
             slots of one worker, its --slots)"
        );
    }

    #[test]
    fn the_metric_is_known_bare_or_with_a_trigger_index_and_others_are_refused() {
        assert_eq!(check_metric(METRIC), Ok(()));
        assert_eq!(check_metric(&format!("s0-{METRIC}")), Ok(()));
        assert_eq!(check_metric(&format!("s12-{METRIC}")), Ok(()));
        for other in [
            "",
            "queue-length",
            &format!("sx-{METRIC}"),
            &format!("s-{METRIC}"),
        ] {
            assert_eq!(check_metric(other), Err(UnknownMetric(other.to_string())));
        }
    }
}
