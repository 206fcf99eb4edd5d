//! The work a coordinator has for workers of one kind, as an autoscaler reads it (KEDA, through
//! the external scaler on the probe port): the tasks each unfinished run's round holds for that
//! kind, and the worker's share of it, its slots.
//!
//! Each ScaledObject names the kind of worker it scales in its trigger metadata, as the
//! capabilities those workers offer (`simulator: rapier`, the default; `simulator: pybullet`;
//! `robot: physical:rig-1`), and counts only the runs whose requirements that kind meets. Each
//! such unfinished run (queued or running) counts the size of its round: M candidates, each
//! evaluated by `replicas` workers in a verified run, plus the champion's re-evaluations. A round
//! ends only once all its tasks are in, and the next are queued at once, so this count does not
//! fall to zero at every round boundary, as the tasks queued or in flight do (the reason to
//! count a round's size and not the queue): it changes only when a run starts or ends, or starts
//! or stops waiting on an operator. A physical run waiting on its operator (a trial awaiting
//! approval or fitness) counts 0: workers kept up meanwhile would have nothing to do. A round is
//! the most tasks a run can have out at once, so the sum over runs is the slots the cluster can
//! use now, and the workers it wants are that sum over the slots of one worker.

use crate::runs::handle::Runs;
use crate::spec::limits::DEFAULT_REQUIRES;
use std::collections::HashMap;
use trot_proto::Run;
use trot_proto::capabilities::{Capabilities, CapabilityError};
use trot_proto::limits::MAX_SLOTS;
use trot_proto::states::is_finished;

/// The metric's name, as the external scaler reports it.
pub const METRIC: &str = "trot-outstanding-candidates";

/// The key of the trigger metadata that gives the slots of one worker (its `--slots`).
pub const SLOTS_PER_WORKER: &str = "slotsPerWorker";

/// The work outstanding now for one kind of worker.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Demand {
    /// The tasks of the rounds of the unfinished runs that kind serves.
    pub outstanding_candidates: u64,
}

impl Demand {
    /// The demand of the runs in `runs` that have not ended, on workers offering `kind`.
    pub fn of(runs: &Runs, kind: &Capabilities) -> Demand {
        let outstanding_candidates = runs
            .list()
            .iter()
            .map(|run| run.peek(|r| round_size_for(r, kind)))
            .sum();
        Demand {
            outstanding_candidates,
        }
    }

    /// Whether there is anything for a worker to do: workers may scale to zero when not.
    pub fn is_active(&self) -> bool {
        self.outstanding_candidates > 0
    }
}

/// The tasks of `run`'s round for workers offering `kind`: 0 if it has ended, requires what
/// they lack, or waits on its operator.
fn round_size_for(run: &Run, kind: &Capabilities) -> u64 {
    let Some(spec) = run.spec.as_ref().filter(|_| !is_finished(run)) else {
        return 0;
    };
    let requires = match spec.requires.as_slice() {
        [] => Capabilities::parse(&[DEFAULT_REQUIRES]),
        given => Capabilities::parse(given),
    };
    let served = requires.is_ok_and(|requires| kind.includes(&requires));
    let waiting_on_operator = run.trials_awaiting_approval + run.trials_awaiting_fitness > 0;
    if !served || waiting_on_operator {
        return 0;
    }
    u64::from(spec.candidates) * u64::from(spec.replicas.max(1))
        + u64::from(spec.champion_reevaluations)
}

/// The trigger metadata keys that name the kind of worker a ScaledObject scales: a capability
/// each (`simulator: rapier` is `simulator=rapier`), and `capabilities` for any others,
/// comma-separated. The rest of the metadata (KEDA's `scalerAddress`, `slotsPerWorker`) is not.
pub const KIND_KEYS: [&str; 2] = ["simulator", "robot"];

/// The kind of worker a ScaledObject scales: the capabilities its trigger metadata names
/// ([`KIND_KEYS`] and `capabilities`), or trot's own simulator if it names none.
pub fn worker_kind(metadata: &HashMap<String, String>) -> Result<Capabilities, KindError> {
    let mut named: Vec<String> = KIND_KEYS
        .iter()
        .filter_map(|key| {
            metadata
                .get(*key)
                .map(|value| format!("{key}={}", value.trim()))
        })
        .collect();
    if let Some(more) = metadata.get("capabilities") {
        named.extend(more.split(',').map(|c| c.trim().to_string()));
    }
    if named.is_empty() {
        named.push(DEFAULT_REQUIRES.to_string());
    }
    Capabilities::parse(&named).map_err(KindError)
}

/// Trigger metadata that does not name a kind of worker.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "scalerMetadata: {0} (simulator, robot and capabilities name what the scaled workers offer, \
     as simulator: rapier)"
)]
pub struct KindError(pub CapabilityError);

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

    fn rapier() -> Capabilities {
        worker_kind(&HashMap::new()).unwrap()
    }

    #[test]
    fn unfinished_runs_count_their_candidates_per_round_and_ended_runs_nothing() {
        let runs = Runs::default();
        assert_eq!(Demand::of(&runs, &rapier()), Demand::default());
        assert!(!Demand::of(&runs, &rapier()).is_active());
        for (id, candidates, state) in [
            ("a", 8, RunState::Running),
            ("b", 2, RunState::Queued),
            ("c", 4, RunState::Succeeded),
            ("d", 16, RunState::Failed),
            ("e", 32, RunState::Cancelled),
        ] {
            runs.insert(id, run(id, candidates, state));
        }
        let demand = Demand::of(&runs, &rapier());
        assert_eq!(demand.outstanding_candidates, 10);
        assert!(demand.is_active());
        // A run keeps its count from round to round, and loses it when it ends.
        let a = runs.get("a").unwrap();
        a.update(|r| r.round = 5);
        assert_eq!(Demand::of(&runs, &rapier()).outstanding_candidates, 10);
        a.update(|r| r.set_state(RunState::Succeeded));
        assert_eq!(Demand::of(&runs, &rapier()).outstanding_candidates, 2);
    }

    #[test]
    fn a_run_counts_its_whole_round_for_the_kind_that_serves_it_and_nothing_while_its_operator_is_awaited()
     {
        let runs = Runs::default();
        let verified = run("verified", 4, RunState::Running);
        verified.update(|r| {
            let spec = r.spec.as_mut().unwrap();
            spec.replicas = 2;
            spec.champion_reevaluations = 3;
        });
        runs.insert("verified", verified);
        let bullet = run("bullet", 8, RunState::Running);
        bullet.update(|r| r.spec.as_mut().unwrap().requires = vec!["simulator=pybullet".into()]);
        runs.insert("bullet", bullet);
        let rig = run("rig", 2, RunState::Running);
        rig.update(|r| r.spec.as_mut().unwrap().requires = vec!["robot=physical:rig-1".into()]);
        runs.insert("rig", rig.clone());
        assert_eq!(
            Demand::of(&runs, &rapier()).outstanding_candidates,
            4 * 2 + 3
        );
        let pybullet = worker_kind(&HashMap::from([("simulator".into(), "pybullet".into())]));
        assert_eq!(
            Demand::of(&runs, &pybullet.unwrap()).outstanding_candidates,
            8
        );
        let physical = worker_kind(&HashMap::from([
            ("robot".into(), "physical:rig-1".into()),
            (SLOTS_PER_WORKER.into(), "1".into()),
        ]))
        .unwrap();
        assert_eq!(Demand::of(&runs, &physical).outstanding_candidates, 2);
        rig.update(|r| r.trials_awaiting_approval = 1);
        assert_eq!(Demand::of(&runs, &physical).outstanding_candidates, 0);
        rig.update(|r| r.trials_awaiting_approval = 0);
        assert_eq!(Demand::of(&runs, &physical).outstanding_candidates, 2);
    }

    #[test]
    fn a_kind_that_is_no_capability_is_refused_naming_it() {
        let bad = worker_kind(&HashMap::from([("simulator".into(), "Rapier 2".into())]));
        let message = bad.unwrap_err().to_string();
        assert!(message.starts_with("scalerMetadata: "), "{message}");
        assert!(message.contains("simulator=Rapier 2"), "{message}");
        let keda = HashMap::from([("scalerAddress".into(), "trot:50052".into())]);
        assert_eq!(
            worker_kind(&keda),
            Ok(rapier()),
            "KEDA's own keys name no kind"
        );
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
