//! Studies: named sets of runs (configurations x seeds) created in one call and scheduled
//! together on the shared worker pool, which serves every run fairly.
//!
//! A study holds no state of its own beyond its spec and the ids of its runs: its status
//! (state, progress, waiting for workers) is computed from its runs' statuses whenever it is
//! read, so it can never disagree with them, and it survives restarts with them.
//!
//! The seed rule gives common random numbers: the run for seed index `i` has seed
//! `first_seed + i` in every configuration, and since the climber draws the initial gait from
//! the seed alone, paired runs start from the same gait. A configuration may name its own
//! strategy (a strategies study compares them so, paired seed by seed); one that names none
//! runs the base spec's.

use crate::runs::handle::Runs;
use crate::runs::registry::Registry;
use crate::spec::limits::{MAX_CONFIGS, MAX_SEEDS};
use crate::spec::{self, SpecError};
use crate::storage::store::StudyRecord;
use std::collections::BTreeSet;
use std::sync::Arc;
use trot_proto::states::{has_ended, is_finished};
use trot_proto::{self as proto, RunSpec, RunState, Strategy, StudyKind};
use trot_worker::episode::DURATION_RANGE;

/// A study refused, naming the field (and, for a configuration, its index and label).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StudyError {
    #[error("kind: missing (split, iterations, duration or strategies)")]
    MissingKind,
    #[error("name: empty")]
    EmptyName,
    #[error("configs: empty; a study needs at least one configuration")]
    NoConfigs,
    #[error("configs: {0} given, at most {MAX_CONFIGS}")]
    TooManyConfigs(usize),
    #[error("seeds = {0}: must be in 1..={MAX_SEEDS}")]
    Seeds(u32),
    #[error("first_seed = {0}: first_seed + seeds overflows")]
    SeedOverflow(u64),
    /// A configuration whose run spec is refused.
    #[error("configs[{index}] ({label}): {error}")]
    Config {
        index: usize,
        label: String,
        error: SpecError,
    },
    #[error("configs[{index}] ({label}): a duplicate of an earlier configuration")]
    Duplicate { index: usize, label: String },
    #[error("assessment: only a duration study has one")]
    AssessmentKind,
    #[error("assessment.duration = {0}: must be in [{min}, {max}] s", min = DURATION_RANGE[0], max = DURATION_RANGE[1])]
    AssessmentDuration(f64),
    /// Perturbed starts the assessment runs would be refused with.
    #[error("assessment.starts: {0}")]
    AssessmentStarts(SpecError),
}

/// Checks `spec` field by field and completes it: the base spec's unset fields take their
/// defaults ([`spec::resolve`]; an unset base, every default), a configuration's zero
/// evaluations, candidates or duration mean the base spec's, and each configuration gets its
/// label.
/// Returns the completed spec and the run spec of every (configuration, seed index).
pub fn plan(mut spec: proto::StudySpec) -> Result<(proto::StudySpec, Vec<RunPlan>), StudyError> {
    if spec.kind() == StudyKind::Unspecified {
        return Err(StudyError::MissingKind);
    }
    if spec.name.trim().is_empty() {
        return Err(StudyError::EmptyName);
    }
    if spec.configs.is_empty() {
        return Err(StudyError::NoConfigs);
    }
    if spec.configs.len() > MAX_CONFIGS {
        return Err(StudyError::TooManyConfigs(spec.configs.len()));
    }
    if !(1..=MAX_SEEDS).contains(&spec.seeds) {
        return Err(StudyError::Seeds(spec.seeds));
    }
    if spec.first_seed.checked_add(u64::from(spec.seeds)).is_none() {
        return Err(StudyError::SeedOverflow(spec.first_seed));
    }
    let base = spec::resolve(spec.base.clone().unwrap_or_default());
    check_assessment(&spec, &base)?;
    spec.base = Some(base.clone());
    let kind = spec.kind();
    let mut seen = BTreeSet::new();
    let mut plans = Vec::new();
    for (i, config) in spec.configs.iter_mut().enumerate() {
        let mut run = base.clone();
        if config.evaluations > 0 {
            run.evaluations = config.evaluations;
        }
        if config.candidates > 0 {
            run.candidates = config.candidates;
        }
        let mut settings = base.settings.unwrap_or_default();
        if config.duration > 0.0 {
            settings.duration = config.duration;
        }
        run.settings = Some(settings);
        if config.strategy != Strategy::Unspecified as i32 {
            if config.strategy != run.strategy {
                run.restart_after = 0;
            }
            run.strategy = config.strategy;
        }
        if config.restart_after > 0 {
            run.restart_after = config.restart_after;
        }
        let run = spec::resolve(run);
        config.evaluations = run.evaluations;
        config.candidates = run.candidates;
        config.duration = settings.duration;
        config.strategy = run.strategy;
        config.restart_after = run.restart_after;
        config.label = label(kind, config);
        spec::check(&run).map_err(|error| StudyError::Config {
            index: i,
            label: config.label.clone(),
            error,
        })?;
        let key = (
            config.evaluations,
            config.candidates,
            config.duration.to_bits(),
            config.strategy,
            config.restart_after,
        );
        if !seen.insert(key) {
            return Err(StudyError::Duplicate {
                index: i,
                label: config.label.clone(),
            });
        }
        for seed_index in 0..spec.seeds {
            let mut run = run.clone();
            run.seed = Some(spec.first_seed + u64::from(seed_index));
            plans.push(RunPlan {
                config: i as u32,
                seed_index,
                spec: run,
            });
        }
    }
    Ok((spec, plans))
}

/// A study's assessment: a duration study's only, its window within an episode's range, and
/// its perturbed starts ones the base spec's runs could be given.
fn check_assessment(spec: &proto::StudySpec, base: &RunSpec) -> Result<(), StudyError> {
    let Some(assessment) = &spec.assessment else {
        return Ok(());
    };
    if spec.kind() != StudyKind::Duration {
        return Err(StudyError::AssessmentKind);
    }
    let [min, max] = DURATION_RANGE;
    if !(min..=max).contains(&assessment.duration) {
        return Err(StudyError::AssessmentDuration(assessment.duration));
    }
    if let Some(starts) = assessment.starts {
        let assessed = RunSpec {
            robustness: Some(starts),
            ..base.clone()
        };
        spec::check(&spec::resolve(assessed)).map_err(StudyError::AssessmentStarts)?;
    }
    Ok(())
}

/// One run a study asks for.
pub struct RunPlan {
    pub config: u32,
    pub seed_index: u32,
    pub spec: RunSpec,
}

/// What tells the configurations of a study of this kind apart.
fn label(kind: StudyKind, config: &proto::StudyConfig) -> String {
    let iterations = config.evaluations / u64::from(config.candidates.max(1));
    match kind {
        StudyKind::Iterations if config.candidates == 1 => {
            format!("{} evaluations", config.evaluations)
        }
        StudyKind::Iterations => format!(
            "{} evaluations ({iterations}x{})",
            config.evaluations, config.candidates
        ),
        StudyKind::Duration => format!("{} s", config.duration),
        StudyKind::Strategies => strategy_label(config),
        StudyKind::Split | StudyKind::Unspecified => {
            format!("{iterations}x{}", config.candidates)
        }
    }
}

/// A strategy as the command line names it ("hill-climber", "restarts (R = 10)", ...).
fn strategy_label(config: &proto::StudyConfig) -> String {
    match Strategy::try_from(config.strategy) {
        Ok(Strategy::Unspecified | Strategy::HillClimber) => "hill-climber".into(),
        Ok(Strategy::Adaptive) => "adaptive".into(),
        Ok(Strategy::Restarts) => format!("restarts (R = {})", config.restart_after),
        Ok(Strategy::CmaEs) => "cma-es".into(),
        Err(_) => format!("strategy {}", config.strategy),
    }
}

impl StudyRecord {
    /// The study's status from its runs' statuses now.
    pub fn status(&self, runs: &Runs) -> proto::Study {
        let mut study = proto::Study {
            id: self.id.clone(),
            spec: Some(self.spec.clone()),
            bundle_hash: self.bundle_hash.clone(),
            ..Default::default()
        };
        for member in &self.runs {
            let Some(handle) = runs.get(&member.run_id) else {
                continue;
            };
            let (entry, total, waiting) = handle.peek(|run| {
                let candidates = u64::from(run.spec.as_ref().map_or(1, |s| s.candidates));
                let total = u64::from(run.total_rounds) * candidates + 1;
                let waiting = run.waiting_for_workers && !is_finished(run);
                let entry = proto::StudyRun {
                    run_id: member.run_id.clone(),
                    config: member.config,
                    seed_index: member.seed_index,
                    state: run.state,
                    evaluations_done: run.evaluations_done,
                    best_fitness: run.best_fitness,
                };
                (entry, total, waiting)
            });
            study.evaluations_done += entry.evaluations_done;
            study.evaluations_total += total;
            study.waiting_for_workers |= waiting;
            study.runs.push(entry);
        }
        study.set_state(overall_state(&study.runs));
        study
    }
}

/// Queued until a run starts; running until all have ended; then failed if any failed,
/// else cancelled if any was, else succeeded.
fn overall_state(runs: &[proto::StudyRun]) -> RunState {
    let states: Vec<RunState> = runs.iter().map(|r| r.state()).collect();
    if states.iter().all(|s| *s == RunState::Queued) {
        RunState::Queued
    } else if !states.iter().copied().all(has_ended) {
        RunState::Running
    } else if states.contains(&RunState::Failed) {
        RunState::Failed
    } else if states.contains(&RunState::Cancelled) {
        RunState::Cancelled
    } else {
        RunState::Succeeded
    }
}

/// Every study of this coordinator, by id, listed in creation order.
pub type Studies = Registry<StudyRecord>;

/// The study that holds run `id`, if any: the one place this is asked (a run of a study is
/// deleted and extended with its study only).
pub fn holding(studies: &Studies, id: &str) -> Option<Arc<StudyRecord>> {
    studies
        .list()
        .into_iter()
        .find(|s| s.runs.iter().any(|m| m.run_id == id))
}

#[cfg(test)]
mod tests {
    use super::*;
    use trot_proto::{EpisodeSettings, StudyConfig};

    fn split(candidates: &[u32]) -> proto::StudySpec {
        let mut spec = proto::StudySpec {
            name: "split".into(),
            base: Some(RunSpec {
                robot: "trotbot".into(),
                evaluations: 40,
                candidates: 1,
                mutation_scale: 0.1,
                settings: Some(EpisodeSettings {
                    duration: 1.0,
                    settle: 0.5,
                    step_hz: 240.0,
                    terrain: None,
                }),
                ..Default::default()
            }),
            configs: candidates
                .iter()
                .map(|&candidates| StudyConfig {
                    candidates,
                    ..Default::default()
                })
                .collect(),
            seeds: 3,
            first_seed: 10,
            ..Default::default()
        };
        spec.set_kind(StudyKind::Split);
        spec
    }

    #[test]
    fn a_plan_pairs_seeds_across_configurations_and_labels_them() {
        let (spec, plans) = plan(split(&[1, 2, 4, 8])).unwrap();
        let labels: Vec<&str> = spec.configs.iter().map(|c| c.label.as_str()).collect();
        assert_eq!(labels, ["40x1", "20x2", "10x4", "5x8"]);
        assert_eq!(plans.len(), 12);
        for plan in &plans {
            assert_eq!(plan.spec.seed, Some(10 + u64::from(plan.seed_index)));
            assert_eq!(plan.spec.evaluations, 40);
        }
        assert_eq!(plans[11].spec.candidates, 8);

        let mut iterations = split(&[1, 4]);
        iterations.set_kind(StudyKind::Iterations);
        let (spec, _) = plan(iterations).unwrap();
        let labels: Vec<&str> = spec.configs.iter().map(|c| c.label.as_str()).collect();
        assert_eq!(labels, ["40 evaluations", "40 evaluations (10x4)"]);
        let mut durations = split(&[1]);
        durations.set_kind(StudyKind::Duration);
        durations.configs[0].duration = 2.5;
        assert_eq!(plan(durations).unwrap().0.configs[0].label, "2.5 s");
    }

    #[test]
    fn bad_studies_are_refused_naming_the_field() {
        let refusal = |spec| plan(spec).err().expect("a refusal").to_string();
        assert!(refusal(split(&[])).contains("configs: empty"));
        assert!(refusal(split(&[2, 2])).contains("configs[1] (20x2): a duplicate"));
        assert_eq!(
            refusal(split(&[1, 3])),
            "configs[1] (13x3): evaluations = 40 is not a multiple of candidates = 3: a run has \
             evaluations / candidates whole rounds (try 39 or 42)"
        );
        let mut spec = split(&[1]);
        spec.seeds = 0;
        assert!(refusal(spec).contains("seeds = 0"));
        let mut spec = split(&[1]);
        spec.set_kind(StudyKind::Unspecified);
        assert!(refusal(spec).contains("kind"));
        let mut spec = split(&[1]);
        spec.base.as_mut().unwrap().replicas = 9;
        assert!(refusal(spec).starts_with("configs[0] (40x1): replicas = 9: must be in 0..=3"));
    }

    #[test]
    fn a_strategies_study_runs_each_configuration_s_strategy_with_paired_seeds() {
        let mut spec = split(&[2, 2, 2, 2]);
        spec.set_kind(StudyKind::Strategies);
        for (config, strategy) in spec.configs.iter_mut().zip([
            Strategy::HillClimber,
            Strategy::Adaptive,
            Strategy::Restarts,
            Strategy::CmaEs,
        ]) {
            config.set_strategy(strategy);
        }
        spec.configs[2].restart_after = 4;
        let (spec, plans) = plan(spec).unwrap();
        let labels: Vec<&str> = spec.configs.iter().map(|c| c.label.as_str()).collect();
        assert_eq!(
            labels,
            ["hill-climber", "adaptive", "restarts (R = 4)", "cma-es"]
        );
        let of = |config: u32| plans.iter().filter(move |p| p.config == config);
        assert!(of(2).all(|p| p.spec.restart_after == 4));
        assert!(of(3).all(|p| p.spec.strategy() == Strategy::CmaEs));
        for seed_index in 0..3 {
            let seeds: Vec<_> = plans
                .iter()
                .filter(|p| p.seed_index == seed_index)
                .map(|p| p.spec.seed)
                .collect();
            assert_eq!(seeds, [Some(10 + u64::from(seed_index)); 4], "paired seeds");
        }
        // Restarts without R take the default; the same strategy twice is a duplicate; CMA-ES
        // with one candidate is refused naming the configuration.
        let mut spec = split(&[2, 2]);
        spec.set_kind(StudyKind::Strategies);
        spec.configs[0].set_strategy(Strategy::Restarts);
        spec.configs[1].set_strategy(Strategy::Restarts);
        let refusal = plan(spec).err().expect("a duplicate").to_string();
        assert_eq!(
            refusal,
            "configs[1] (restarts (R = 10)): a duplicate of an earlier configuration"
        );
        let mut spec = split(&[1]);
        spec.set_kind(StudyKind::Strategies);
        spec.configs[0].set_strategy(Strategy::CmaEs);
        let refusal = plan(spec).err().expect("refused").to_string();
        assert!(
            refusal.starts_with("configs[0] (cma-es): candidates = 1"),
            "{refusal}"
        );
    }

    #[test]
    fn only_a_duration_study_is_assessed_and_within_an_episode_s_range() {
        let assessed_from = |kind: StudyKind, duration: f64, starts| {
            let mut spec = split(&[1]);
            spec.set_kind(kind);
            spec.assessment = Some(proto::Assessment { duration, starts });
            plan(spec).err().map(|e| e.to_string())
        };
        let assessed = |kind: StudyKind, duration: f64| assessed_from(kind, duration, None);
        assert_eq!(assessed(StudyKind::Duration, 60.0), None);
        assert_eq!(
            assessed(StudyKind::Split, 60.0).as_deref(),
            Some("assessment: only a duration study has one")
        );
        assert_eq!(
            assessed(StudyKind::Duration, 0.0).as_deref(),
            Some("assessment.duration = 0: must be in [0.01, 600] s")
        );
        assert!(assessed(StudyKind::Duration, f64::NAN).is_some());
        let starts = |conditions: u32| {
            Some(proto::Robustness {
                conditions,
                yaw_deg: 10.0,
                offset_m: 0.05,
            })
        };
        assert_eq!(assessed_from(StudyKind::Duration, 60.0, starts(4)), None);
        let refusal = assessed_from(StudyKind::Duration, 60.0, starts(17)).unwrap_or_default();
        assert!(
            refusal.starts_with("assessment.starts: robustness.conditions = 17: must be in 1..=16"),
            "{refusal}"
        );
    }

    #[test]
    fn a_verified_study_verifies_every_run() {
        let mut spec = split(&[1, 2]);
        spec.base.as_mut().unwrap().replicas = 2;
        let (_, plans) = plan(spec).unwrap();
        assert!(plans.iter().all(|p| p.spec.replicas == 2));
    }

    #[test]
    fn a_study_is_done_only_when_every_run_is() {
        let run = |state: RunState| proto::StudyRun {
            state: state as i32,
            ..Default::default()
        };
        use RunState::*;
        assert_eq!(overall_state(&[run(Queued), run(Queued)]), Queued);
        assert_eq!(overall_state(&[run(Succeeded), run(Queued)]), Running);
        assert_eq!(overall_state(&[run(Failed), run(Running)]), Running);
        assert_eq!(overall_state(&[run(Succeeded), run(Cancelled)]), Cancelled);
        assert_eq!(overall_state(&[run(Cancelled), run(Failed)]), Failed);
        assert_eq!(overall_state(&[run(Succeeded), run(Succeeded)]), Succeeded);
    }
}
