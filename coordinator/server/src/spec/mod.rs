//! Run specifications: unset fields filled in with their defaults ([`resolve`]), then every
//! field checked before a run is created ([`check`]).
//!
//! The defaults are owned here (and the episode's by [`EpisodeSettings::default`]); the `trot`
//! command line takes its own from the same constants, so that a client in any language that
//! leaves a field unset gets what `trot run create` gives without the flag. A run is stored
//! resolved, so that a restart (or a later trot with other defaults) reads the same spec.
//!
//! A refused spec is a [`SpecError`] naming the field and its allowed range (the service
//! answers it with INVALID_ARGUMENT), and nothing is created. The budget rule: `evaluations`
//! counts the candidates after the initial gait, so a run has `evaluations / candidates`
//! rounds of `candidates` each, and `evaluations` must be a multiple of `candidates` (no
//! silent rounding). `replicas` (verified evaluation, [`crate::dispatch::verification`]) is 0 or 1 for
//! unverified runs and at most [`MAX_REPLICAS`]. A `worker_fingerprint` pin, when given, must
//! be a fingerprint as workers announce it (it is not checked against the workers connected: a
//! run may wait for its fleet). The `strategy` ([`crate::search::strategy`]) must be one this
//! coordinator knows; `restart_after` is for the restarts strategy alone, in
//! 1..=[`MAX_RESTART_AFTER`]; CMA-ES needs at least 2 candidates a round. A warm start's
//! `initial_gait` is checked against the robot once it is known ([`check_initial_gait`]).
//! `champion_reevaluations` (noisy fitness: the champion evaluated again each round,
//! [`crate::coordinator::runner`]) is at most [`MAX_CHAMPION_REEVALUATIONS`], for the hill-climber and the
//! restarts strategy only.
//!
//! What a run requires of its workers (`requires`, capabilities as workers offer them:
//! `trot_proto::capabilities`) defaults to [`DEFAULT_REQUIRES`], trot's own worker; a run that
//! requires it is inside the bit-identical contract ([`bit_identical`]), any other is not. A
//! spec stored before runs stated requirements reads as requiring the default
//! ([`requirements`]), which is what every run then was.
//!
//! Robust fitness: `settings.terrain` (flat unless set) must be a terrain trot's worker can
//! build ([`Terrain::from_proto`], naming the field and its range), and `robustness`, when set,
//! takes 1..=[`MAX_CONDITIONS`] conditions (0 resolves to 1), a yaw offset of at most 180
//! degrees and a position offset of at most [`MAX_START_OFFSET`] m. Either needs a run that
//! requires `simulator=rapier`: only trot's own worker simulates them, and a run on another
//! simulator (the Python SDK's evaluators) is refused rather than have its conditions ignored.
//!
//! A run that requires a `robot=physical:NAME` capability is physical ([`physical`]): each of
//! its tasks is a trial on the robot ([`crate::physical::trials`]). Its `trials` are resolved to their
//! defaults if unset (it is a trial run either way); `trials` on any other run is refused, and
//! so is verified evaluation (`replicas` > 1: a robot is not a fleet of replicas).

pub mod limits;

use limits::*;
use trot_proto::capabilities::{Capabilities, CapabilityError};
use trot_proto::{MutationRule, RunSpec, Strategy};
use trot_worker::episode::OutOfRange;
use trot_worker::fingerprint::{Fingerprint, MalformedFingerprint};
use trot_worker::robust::MAX_CONDITIONS;
use trot_worker::terrain::{DEFAULT_CELL, Terrain, TerrainError};
use trot_worker::{EpisodeSettings, GaitBounds, GaitError};

/// The mutation rule a run's candidates are drawn with (the proto's `MutationRule`;
/// [`crate::search::climb`] says what each does).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mutation {
    Paper,
    SeedCode { rate: f64 },
}

/// The strategy a run's spec names, with its parameters ([`crate::search::strategy`] builds it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StrategyChoice {
    HillClimber,
    Adaptive,
    /// Restart after `after` rounds in a row without improvement.
    Restarts {
        after: u32,
    },
    CmaEs,
}

/// What a checked spec asks of the search: its mutation rule and its strategy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Search {
    pub mutation: Mutation,
    pub strategy: StrategyChoice,
}

/// `spec` with every unset field (0 or absent: RunSpec's comments in trot.proto) given its
/// default, but the robot's name, which [`name_robot`] fills in once the robot is known. Set
/// fields are left as they are, for [`check`] to judge.
pub fn resolve(mut spec: RunSpec) -> RunSpec {
    if spec.evaluations == 0 {
        spec.evaluations = DEFAULT_EVALUATIONS;
    }
    if spec.candidates == 0 {
        spec.candidates = DEFAULT_CANDIDATES;
    }
    spec.seed = Some(spec.seed.unwrap_or(DEFAULT_SEED));
    if spec.mutation_scale == 0.0 {
        spec.mutation_scale = DEFAULT_MUTATION_SCALE;
    }
    match spec.mutation_rule() {
        MutationRule::Unspecified => spec.set_mutation_rule(MutationRule::Paper),
        MutationRule::SeedCode if spec.mutation_rate == 0.0 => {
            spec.mutation_rate = DEFAULT_MUTATION_RATE
        }
        MutationRule::Paper | MutationRule::SeedCode => {}
    }
    match Strategy::try_from(spec.strategy) {
        Ok(Strategy::Unspecified) => spec.set_strategy(Strategy::HillClimber),
        Ok(Strategy::Restarts) if spec.restart_after == 0 => {
            spec.restart_after = DEFAULT_RESTART_AFTER
        }
        _ => {}
    }
    let defaults = trot_proto::EpisodeSettings::from(EpisodeSettings::default());
    let settings = spec.settings.get_or_insert(defaults);
    if settings.duration == 0.0 {
        settings.duration = defaults.duration;
    }
    if settings.step_hz == 0.0 {
        settings.step_hz = defaults.step_hz;
    }
    if spec.requires.is_empty() {
        spec.requires = vec![DEFAULT_REQUIRES.to_string()];
    }
    if let Some(robustness) = spec.robustness.as_mut()
        && robustness.conditions == 0
    {
        robustness.conditions = 1;
    }
    if let Some(terrain) = settings_terrain(&mut spec)
        && terrain.kind() == trot_proto::TerrainKind::Rough
        && terrain.cell_m == 0.0
    {
        terrain.cell_m = DEFAULT_CELL;
    }
    if physical(&spec) {
        spec.trials.get_or_insert_default();
    }
    if let Some(trials) = spec.trials.as_mut()
        && trials.max_attempts == 0
    {
        trials.max_attempts = DEFAULT_MAX_ATTEMPTS;
    }
    spec
}

fn settings_terrain(spec: &mut RunSpec) -> Option<&mut trot_proto::Terrain> {
    spec.settings.as_mut()?.terrain.as_mut()
}

/// Whether a run of `spec` drives a real robot: it requires a `robot=physical:NAME`
/// capability, and each of its tasks is a trial ([`crate::physical::trials`]).
pub fn physical(spec: &RunSpec) -> bool {
    requirements(spec).physical()
}

/// What a run of `spec` (checked) requires of its workers: its `requires`, or, if empty (a
/// spec stored before runs stated requirements, or not yet resolved), [`DEFAULT_REQUIRES`].
pub fn requirements(spec: &RunSpec) -> Capabilities {
    match spec.requires.as_slice() {
        [] => Capabilities::from_iter([DEFAULT_REQUIRES]),
        given => Capabilities::from_iter(given.iter().cloned()),
    }
}

/// Whether a run of `spec` is inside the bit-identical contract: it requires
/// `simulator=rapier` (its workers are then of one build). Runs requiring another simulator or
/// a physical robot are not.
pub fn bit_identical(spec: &RunSpec) -> bool {
    requirements(spec).bit_identical()
}

/// Names the run's robot `robot` (its bundle's name) if the spec names none.
pub fn name_robot(spec: &mut RunSpec, robot: &str) {
    if spec.robot.is_empty() {
        spec.robot = robot.to_string();
    }
}

/// A spec field outside its allowed range, named with the range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpecError {
    #[error("candidates = {0}: must be in 1..={MAX_CANDIDATES}")]
    Candidates(u32),
    #[error(
        "evaluations = {evaluations}: must be in {candidates}..={MAX_EVALUATIONS} (at least one \
         round of {candidates} candidates)"
    )]
    Evaluations { evaluations: u64, candidates: u64 },
    #[error(
        "evaluations = {evaluations} is not a multiple of candidates = {candidates}: a run has \
         evaluations / candidates whole rounds (try {below} or {above})"
    )]
    NotWholeRounds {
        evaluations: u64,
        candidates: u64,
        /// The nearest budgets that are whole rounds.
        below: u64,
        above: u64,
    },
    #[error("mutation_scale = {0}: must be a number in (0, {MAX_MUTATION_SCALE}]")]
    MutationScale(f64),
    #[error("mutation_rate = {0}: the seed code's rule needs a probability in (0, 1]")]
    MutationRate(f64),
    #[error("settings: missing (duration, settle, step_hz)")]
    MissingSettings,
    #[error("settings.{} = {}: must be in [{}, {}]", .0.field, .0.value, .0.min, .0.max)]
    Setting(OutOfRange),
    #[error(
        "replicas = {0}: must be in 0..={MAX_REPLICAS} (0 or 1: each candidate evaluated once; \
         2 or more: by that many workers that must agree)"
    )]
    Replicas(u32),
    #[error("worker_fingerprint: {0} (or empty, for the coordinator's own)")]
    WorkerFingerprint(MalformedFingerprint),
    #[error("requires: {0}")]
    Requires(CapabilityError),
    #[error(
        "strategy = {0}: not a strategy this coordinator knows (STRATEGY_HILL_CLIMBER = 1, \
         STRATEGY_ADAPTIVE = 2, STRATEGY_RESTARTS = 3, STRATEGY_CMA_ES = 4)"
    )]
    UnknownStrategy(i32),
    #[error(
        "candidates = {0}: STRATEGY_CMA_ES needs at least 2 candidates a round (with one it has \
         nothing to select from)"
    )]
    CmaCandidates(u32),
    #[error(
        "restart_after = {0}: the restarts strategy needs 1..={MAX_RESTART_AFTER} rounds \
         without improvement before a restart"
    )]
    RestartAfter(u32),
    #[error("restart_after = {after}: only the restarts strategy takes it, not {strategy}")]
    RestartAfterUnused { after: u32, strategy: &'static str },
    #[error(
        "trials: only a physical run takes them (one whose requires holds \
         robot=physical:NAME); this one requires {0}"
    )]
    TrialsNotPhysical(String),
    #[error("trials.max_attempts = {0}: must be in 1..={MAX_ATTEMPTS} (0: {DEFAULT_MAX_ATTEMPTS})")]
    MaxAttempts(u32),
    #[error(
        "replicas = {0}: a physical run's trials are performed once each on its robot (0 or 1)"
    )]
    PhysicalReplicas(u32),
    #[error("{0}")]
    Terrain(TerrainError),
    #[error("robustness.conditions = {0}: must be in 1..={MAX_CONDITIONS} (0: 1)")]
    Conditions(u32),
    #[error("robustness.yaw_deg = {0}: must be in [0, {MAX_START_YAW}] degrees")]
    StartYaw(f64),
    #[error("robustness.offset_m = {0}: must be in [0, {MAX_START_OFFSET}] m")]
    StartOffset(f64),
    #[error(
        "{field}: only trot's rapier worker simulates terrains and robust fitness, and this run          requires {requires} (require simulator=rapier, or leave {field} unset)"
    )]
    RobustSimulator {
        field: &'static str,
        requires: String,
    },
    #[error("initial_gait: {0}")]
    InitialGait(GaitError),
    #[error("champion_reevaluations = {0}: must be in 0..={MAX_CHAMPION_REEVALUATIONS}")]
    ChampionReevaluations(u32),
    #[error(
        "champion_reevaluations = {reevaluations}: only STRATEGY_HILL_CLIMBER and \
         STRATEGY_RESTARTS re-evaluate their champion, not {strategy} (whose selection does not \
         compare challengers with one champion's fitness)"
    )]
    ChampionReevaluationsUnsupported {
        reevaluations: u32,
        strategy: &'static str,
    },
}

/// Checks `spec` and returns the mutation and the strategy it asks for.
pub fn check(spec: &RunSpec) -> Result<Search, SpecError> {
    if !(1..=MAX_CANDIDATES).contains(&spec.candidates) {
        return Err(SpecError::Candidates(spec.candidates));
    }
    let candidates = u64::from(spec.candidates);
    let evaluations = spec.evaluations;
    if !(candidates..=MAX_EVALUATIONS).contains(&evaluations) {
        return Err(SpecError::Evaluations {
            evaluations,
            candidates,
        });
    }
    if !evaluations.is_multiple_of(candidates) {
        let below = evaluations / candidates * candidates;
        return Err(SpecError::NotWholeRounds {
            evaluations,
            candidates,
            below,
            above: below + candidates,
        });
    }
    let scale = spec.mutation_scale;
    if !(scale.is_finite() && scale > 0.0 && scale <= MAX_MUTATION_SCALE) {
        return Err(SpecError::MutationScale(scale));
    }
    let mutation = match spec.mutation_rule() {
        MutationRule::Unspecified | MutationRule::Paper => Mutation::Paper,
        MutationRule::SeedCode => {
            let rate = spec.mutation_rate;
            if !(rate.is_finite() && rate > 0.0 && rate <= 1.0) {
                return Err(SpecError::MutationRate(rate));
            }
            Mutation::SeedCode { rate }
        }
    };
    let settings = trot_worker::wire::window(&spec.settings.ok_or(SpecError::MissingSettings)?);
    if let Some(setting) = settings.out_of_range() {
        return Err(SpecError::Setting(setting));
    }
    if spec.replicas > MAX_REPLICAS {
        return Err(SpecError::Replicas(spec.replicas));
    }
    if !spec.worker_fingerprint.is_empty() {
        Fingerprint::parse(&spec.worker_fingerprint).map_err(SpecError::WorkerFingerprint)?;
    }
    Capabilities::parse(&spec.requires).map_err(SpecError::Requires)?;
    check_robustness(spec)?;
    check_trials(spec, &requirements(spec))?;
    let strategy = strategy(spec)?;
    let reevaluations = spec.champion_reevaluations;
    if reevaluations > MAX_CHAMPION_REEVALUATIONS {
        return Err(SpecError::ChampionReevaluations(reevaluations));
    }
    if reevaluations > 0
        && !matches!(
            strategy,
            StrategyChoice::HillClimber | StrategyChoice::Restarts { .. }
        )
    {
        return Err(SpecError::ChampionReevaluationsUnsupported {
            reevaluations,
            strategy: spec.strategy().as_str_name(),
        });
    }
    Ok(Search { mutation, strategy })
}

/// The run's terrain and robustness, each in its ranges and only on trot's own simulator.
fn check_robustness(spec: &RunSpec) -> Result<(), SpecError> {
    let terrain = spec.settings.and_then(|s| s.terrain);
    let flat = Terrain::from_proto(terrain.as_ref()).map_err(SpecError::Terrain)? == Terrain::Flat;
    if let Some(robustness) = spec.robustness {
        let conditions = robustness.conditions;
        if !(1..=MAX_CONDITIONS as u32).contains(&conditions) {
            return Err(SpecError::Conditions(conditions));
        }
        let yaw = robustness.yaw_deg;
        if !(yaw.is_finite() && (0.0..=MAX_START_YAW).contains(&yaw)) {
            return Err(SpecError::StartYaw(yaw));
        }
        let offset = robustness.offset_m;
        if !(offset.is_finite() && (0.0..=MAX_START_OFFSET).contains(&offset)) {
            return Err(SpecError::StartOffset(offset));
        }
    }
    let requires = requirements(spec);
    if requires.bit_identical() {
        return Ok(());
    }
    let field = match (flat, spec.robustness.is_some()) {
        (false, _) => "settings.terrain",
        (true, true) => "robustness",
        (true, false) => return Ok(()),
    };
    Err(SpecError::RobustSimulator {
        field,
        requires: requires.to_string(),
    })
}

/// A physical run's trials and replicas; `trials` on a run that is not physical.
fn check_trials(spec: &RunSpec, requires: &Capabilities) -> Result<(), SpecError> {
    if !requires.physical() {
        return match spec.trials {
            Some(_) => Err(SpecError::TrialsNotPhysical(requires.to_string())),
            None => Ok(()),
        };
    }
    if spec.replicas > 1 {
        return Err(SpecError::PhysicalReplicas(spec.replicas));
    }
    let attempts = spec.trials.map_or(DEFAULT_MAX_ATTEMPTS, |t| t.max_attempts);
    if !(1..=MAX_ATTEMPTS).contains(&attempts) {
        return Err(SpecError::MaxAttempts(attempts));
    }
    Ok(())
}

/// The strategy `spec` names, with its parameters.
fn strategy(spec: &RunSpec) -> Result<StrategyChoice, SpecError> {
    let after = spec.restart_after;
    let strategy =
        Strategy::try_from(spec.strategy).map_err(|_| SpecError::UnknownStrategy(spec.strategy))?;
    let choice = match strategy {
        Strategy::Unspecified | Strategy::HillClimber => StrategyChoice::HillClimber,
        Strategy::Adaptive => StrategyChoice::Adaptive,
        Strategy::CmaEs if spec.candidates < 2 => {
            return Err(SpecError::CmaCandidates(spec.candidates));
        }
        Strategy::CmaEs => StrategyChoice::CmaEs,
        Strategy::Restarts if (1..=MAX_RESTART_AFTER).contains(&after) => {
            return Ok(StrategyChoice::Restarts { after });
        }
        Strategy::Restarts => return Err(SpecError::RestartAfter(after)),
    };
    if after != 0 {
        return Err(SpecError::RestartAfterUnused {
            after,
            strategy: strategy.as_str_name(),
        });
    }
    Ok(choice)
}

/// Checks the warm start's gait, if `spec` gives one, against the robot's `bounds`: one
/// value per driven joint in each field, each finite and within its bounds.
pub fn check_initial_gait(spec: &RunSpec, bounds: &GaitBounds) -> Result<(), SpecError> {
    match &spec.initial_gait {
        Some(gait) => bounds
            .check(&gait.clone().into())
            .map_err(SpecError::InitialGait),
        None => Ok(()),
    }
}

/// Rounds after the initial gait.
pub fn rounds(spec: &RunSpec) -> u32 {
    (spec.evaluations / u64::from(spec.candidates.max(1))) as u32
}

#[cfg(test)]
mod tests {
    use super::*;
    use trot_proto::EpisodeSettings;
    use trot_proto::capabilities::RAPIER;

    fn good() -> RunSpec {
        RunSpec {
            robot: "trotbot".into(),
            evaluations: 100,
            candidates: 4,
            seed: Some(1),
            mutation_scale: 0.1,
            mutation_rule: MutationRule::Paper as i32,
            mutation_rate: 0.0,
            settings: Some(EpisodeSettings {
                duration: 10.0,
                settle: 0.5,
                step_hz: 240.0,
                terrain: None,
            }),
            replicas: 0,
            worker_fingerprint: String::new(),
            requires: vec![RAPIER.into()],
            strategy: Strategy::HillClimber as i32,
            restart_after: 0,
            trials: None,
            initial_gait: None,
            champion_reevaluations: 0,
            robustness: None,
        }
    }

    /// The good spec with one change.
    fn good_but(change: impl FnOnce(&mut RunSpec)) -> RunSpec {
        let mut spec = good();
        change(&mut spec);
        spec
    }

    fn refused(spec: RunSpec) -> String {
        check(&spec).unwrap_err().to_string()
    }

    #[test]
    fn an_empty_spec_resolves_to_the_command_lines_defaults_and_passes() {
        let mut resolved = resolve(RunSpec::default());
        name_robot(&mut resolved, "trotbot");
        // The good spec is the command line's defaults but for its budget.
        assert_eq!(resolved, good_but(|s| s.evaluations = 400));
        assert_eq!(check(&resolved).unwrap().mutation, Mutation::Paper);
        assert_eq!(resolve(resolved.clone()), resolved, "not idempotent");
        name_robot(&mut resolved, "other");
        assert_eq!(resolved.robot, "trotbot", "a named robot was renamed");
    }

    #[test]
    fn set_fields_are_kept_and_zero_is_a_seed_and_a_settling_time() {
        let spec = RunSpec {
            robot: "mine".into(),
            evaluations: 8,
            candidates: 2,
            seed: Some(0),
            mutation_rule: MutationRule::SeedCode as i32,
            settings: Some(EpisodeSettings {
                duration: 2.0,
                ..Default::default()
            }),
            ..Default::default()
        };
        let resolved = resolve(spec);
        assert_eq!(resolved.robot, "mine");
        assert_eq!((resolved.evaluations, resolved.candidates), (8, 2));
        assert_eq!(resolved.seed, Some(0));
        assert_eq!(resolved.mutation_rate, DEFAULT_MUTATION_RATE);
        assert_eq!(
            resolved.settings,
            Some(EpisodeSettings {
                duration: 2.0,
                settle: 0.0,
                step_hz: 240.0,
                terrain: None,
            })
        );
        assert_eq!(
            check(&resolved).unwrap().mutation,
            Mutation::SeedCode { rate: 0.9 }
        );
        // A set field out of range is still refused, not replaced.
        let refused = resolve(good_but(|s| s.mutation_scale = -1.0));
        assert!(check(&refused).is_err());
    }

    #[test]
    fn rounds_of_ten_thousand_candidates_are_accepted_and_one_more_refused() {
        let at_cap = good_but(|s| {
            s.candidates = 10_000;
            s.evaluations = 20_000;
        });
        assert_eq!(check(&at_cap).unwrap().mutation, Mutation::Paper);
        assert_eq!(rounds(&at_cap), 2);
        let over = good_but(|s| {
            s.candidates = 10_001;
            s.evaluations = 20_002;
        });
        assert_eq!(refused(over), "candidates = 10001: must be in 1..=10000");
    }

    #[test]
    fn a_good_spec_passes_and_counts_its_rounds() {
        assert_eq!(check(&good()).unwrap().mutation, Mutation::Paper);
        assert_eq!(rounds(&good()), 25);
        for replicas in 0..=MAX_REPLICAS {
            assert!(check(&good_but(|s| s.replicas = replicas)).is_ok());
        }
        let pinned = good_but(|s| s.worker_fingerprint = "0123456789abcdef".into());
        assert_eq!(check(&pinned).unwrap().mutation, Mutation::Paper);
    }

    #[test]
    fn a_run_requires_rapier_unless_it_says_otherwise_and_only_then_is_bit_identical() {
        assert!(bit_identical(&good()));
        let unstated = good_but(|s| s.requires.clear());
        assert_eq!(requirements(&unstated), Capabilities::rapier());
        assert!(bit_identical(&unstated), "an older stored spec");
        let bullet = resolve(good_but(|s| s.requires = vec!["simulator=pybullet".into()]));
        assert_eq!(
            bullet.requires,
            ["simulator=pybullet"],
            "replaced by the default"
        );
        assert_eq!(check(&bullet).unwrap().mutation, Mutation::Paper);
        assert!(!bit_identical(&bullet));
        let robot = good_but(|s| s.requires = vec!["robot=physical:rig-1".into()]);
        assert!(!bit_identical(&robot));
    }

    #[test]
    fn refusals_read_word_for_word_as_clients_see_them() {
        let cases = [
            (
                good_but(|s| s.evaluations = 2),
                "evaluations = 2: must be in 4..=1000000 (at least one round of 4 candidates)",
            ),
            (
                good_but(|s| s.evaluations = 10),
                "evaluations = 10 is not a multiple of candidates = 4: a run has evaluations / \
                 candidates whole rounds (try 8 or 12)",
            ),
            (
                good_but(|s| s.mutation_scale = 11.0),
                "mutation_scale = 11: must be a number in (0, 10]",
            ),
            (
                good_but(|s| {
                    s.mutation_rule = MutationRule::SeedCode as i32;
                    s.mutation_rate = 1.5;
                }),
                "mutation_rate = 1.5: the seed code's rule needs a probability in (0, 1]",
            ),
            (
                good_but(|s| s.settings = None),
                "settings: missing (duration, settle, step_hz)",
            ),
            (
                good_but(|s| s.settings.as_mut().unwrap().step_hz = 10.0),
                "settings.step_hz = 10: must be in [30, 2000]",
            ),
            (
                good_but(|s| s.replicas = 4),
                "replicas = 4: must be in 0..=3 (0 or 1: each candidate evaluated once; 2 or \
                 more: by that many workers that must agree)",
            ),
            (
                good_but(|s| s.requires = vec![RAPIER.into(), "simulator pybullet".into()]),
                "requires: \"simulator pybullet\" is not a capability: one is key=value, a key \
                 of lowercase letters, digits, '_', '-' or '.' that starts with a letter and a \
                 value of printable ASCII without spaces or '=' (e.g. simulator=rapier)",
            ),
            (
                good_but(|s| s.worker_fingerprint = "ABC".into()),
                "worker_fingerprint: \"ABC\" is not a fingerprint: one is 16 lowercase \
                 hexadecimal digits, as `trot workers` shows them (or empty, for the \
                 coordinator's own)",
            ),
        ];
        for (spec, message) in cases {
            assert_eq!(refused(spec), message);
        }
    }

    #[test]
    fn strategies_resolve_to_their_defaults_and_check_their_parameters() {
        let resolved = resolve(RunSpec::default());
        assert_eq!(resolved.strategy(), Strategy::HillClimber);
        assert_eq!(
            check(&resolved).unwrap().strategy,
            StrategyChoice::HillClimber
        );
        let restarts = resolve(good_but(|s| s.set_strategy(Strategy::Restarts)));
        assert_eq!(restarts.restart_after, DEFAULT_RESTART_AFTER);
        assert_eq!(resolve(restarts.clone()), restarts, "not idempotent");
        assert_eq!(
            check(&restarts).unwrap().strategy,
            StrategyChoice::Restarts {
                after: DEFAULT_RESTART_AFTER
            }
        );
        let adaptive = resolve(good_but(|s| s.set_strategy(Strategy::Adaptive)));
        assert_eq!(check(&adaptive).unwrap().strategy, StrategyChoice::Adaptive);
        let cma = resolve(good_but(|s| {
            s.set_strategy(Strategy::CmaEs);
            s.candidates = 2;
        }));
        assert_eq!(check(&cma).unwrap().strategy, StrategyChoice::CmaEs);
        let cases = [
            (
                good_but(|s| s.strategy = 9),
                "strategy = 9: not a strategy this coordinator knows (STRATEGY_HILL_CLIMBER = 1, \
                 STRATEGY_ADAPTIVE = 2, STRATEGY_RESTARTS = 3, STRATEGY_CMA_ES = 4)",
            ),
            (
                good_but(|s| s.set_strategy(Strategy::Restarts)),
                "restart_after = 0: the restarts strategy needs 1..=1000000 rounds without \
                 improvement before a restart",
            ),
            (
                good_but(|s| {
                    s.set_strategy(Strategy::Restarts);
                    s.restart_after = 1_000_001;
                }),
                "restart_after = 1000001: the restarts strategy needs 1..=1000000 rounds \
                 without improvement before a restart",
            ),
            (
                good_but(|s| {
                    s.set_strategy(Strategy::CmaEs);
                    s.candidates = 1;
                }),
                "candidates = 1: STRATEGY_CMA_ES needs at least 2 candidates a round (with one \
                 it has nothing to select from)",
            ),
            (
                good_but(|s| {
                    s.set_strategy(Strategy::Adaptive);
                    s.restart_after = 5;
                }),
                "restart_after = 5: only the restarts strategy takes it, not STRATEGY_ADAPTIVE",
            ),
        ];
        for (spec, message) in cases {
            assert_eq!(refused(spec), message);
        }
    }

    #[test]
    fn champion_reevaluations_are_bounded_and_only_for_strategies_with_one_champion() {
        for k in [0, 1, MAX_CHAMPION_REEVALUATIONS] {
            assert!(check(&good_but(|s| s.champion_reevaluations = k)).is_ok());
            let restarts = good_but(|s| {
                s.set_strategy(Strategy::Restarts);
                s.restart_after = 3;
                s.champion_reevaluations = k;
            });
            assert!(check(&restarts).is_ok());
        }
        assert_eq!(
            refused(good_but(|s| s.champion_reevaluations = 101)),
            "champion_reevaluations = 101: must be in 0..=100"
        );
        let adaptive = refused(good_but(|s| {
            s.set_strategy(Strategy::Adaptive);
            s.champion_reevaluations = 2;
        }));
        assert!(
            adaptive.starts_with("champion_reevaluations = 2: only STRATEGY_HILL_CLIMBER")
                && adaptive.contains("not STRATEGY_ADAPTIVE"),
            "{adaptive}"
        );
    }

    #[test]
    fn every_bad_field_is_named_with_its_range() {
        let duration = |d| good_but(|s| s.settings.as_mut().unwrap().duration = d);
        let cases: [(RunSpec, &[&str]); 9] = [
            (
                good_but(|s| s.candidates = 0),
                &["candidates = 0", "1..=10000"],
            ),
            (
                good_but(|s| s.evaluations = 2),
                &["evaluations = 2", "4..="],
            ),
            (
                good_but(|s| s.evaluations = 10),
                &["not a multiple", "try 8 or 12"],
            ),
            (good_but(|s| s.mutation_scale = -0.1), &["mutation_scale"]),
            (
                good_but(|s| s.mutation_scale = f64::NAN),
                &["mutation_scale"],
            ),
            (good_but(|s| s.mutation_scale = 0.0), &["mutation_scale"]),
            (
                good_but(|s| s.mutation_rule = MutationRule::SeedCode as i32),
                &["mutation_rate"],
            ),
            (duration(0.0), &["settings.duration", "[0.01, 600]"]),
            (duration(1e6), &["settings.duration", "[0.01, 600]"]),
        ];
        for (spec, named) in cases {
            let m = refused(spec);
            assert!(
                named.iter().all(|n| m.contains(n)),
                "{m} names not all of {named:?}"
            );
        }
    }

    #[test]
    fn a_physical_run_gets_default_trials_and_others_may_not_have_any() {
        let physical = |s: &mut RunSpec| s.requires = vec!["robot=physical:rig".into()];
        let resolved = resolve(good_but(physical));
        let trials = resolved.trials.expect("a physical run's trials");
        assert_eq!(
            (
                trials.approval,
                trials.operator_fitness,
                trials.max_attempts
            ),
            (false, false, DEFAULT_MAX_ATTEMPTS)
        );
        assert!(physical_run_passes(&resolved));
        assert_eq!(resolve(good()).trials, None, "a rapier run got trials");
        let with_trials = good_but(|s| s.trials = Some(trot_proto::Trials::default()));
        let m = refused(resolve(with_trials));
        assert!(m.starts_with("trials: only a physical run"), "{m}");
        assert!(m.contains("simulator=rapier"), "{m}");
        let too_many = good_but(|s| {
            physical(s);
            s.trials = Some(trot_proto::Trials {
                max_attempts: MAX_ATTEMPTS + 1,
                ..Default::default()
            });
        });
        assert!(refused(too_many).contains("trials.max_attempts = 101"));
        let replicated = good_but(|s| {
            physical(s);
            s.replicas = 2;
        });
        assert!(refused(resolve(replicated)).contains("replicas = 2: a physical run"));
    }

    fn physical_run_passes(spec: &RunSpec) -> bool {
        check(spec).is_ok() && physical(spec) && !bit_identical(spec)
    }

    fn rough(roughness_m: f64) -> trot_proto::Terrain {
        trot_proto::Terrain {
            kind: trot_proto::TerrainKind::Rough.into(),
            roughness_m,
            ..Default::default()
        }
    }

    #[test]
    fn terrains_and_robustness_resolve_and_are_checked_with_their_ranges() {
        let robust = resolve(good_but(|s| {
            s.settings.as_mut().unwrap().terrain = Some(rough(0.03));
            s.robustness = Some(trot_proto::Robustness::default());
        }));
        assert_eq!(robust.robustness.unwrap().conditions, 1);
        assert_eq!(
            robust.settings.unwrap().terrain.unwrap().cell_m,
            DEFAULT_CELL
        );
        assert!(check(&robust).is_ok());
        let too_rough = good_but(|s| s.settings.as_mut().unwrap().terrain = Some(rough(0.5)));
        let m = refused(too_rough);
        assert!(m.starts_with("settings.terrain.roughness_m = 0.5"), "{m}");
        let robustness = |r: trot_proto::Robustness| good_but(|s| s.robustness = Some(r));
        let many = robustness(trot_proto::Robustness {
            conditions: 17,
            ..Default::default()
        });
        assert!(refused(many).starts_with("robustness.conditions = 17: must be in 1..=16"));
        let yaw = robustness(trot_proto::Robustness {
            conditions: 2,
            yaw_deg: 200.0,
            ..Default::default()
        });
        assert!(refused(yaw).starts_with("robustness.yaw_deg = 200"));
    }

    #[test]
    fn terrains_and_robustness_on_another_simulator_are_refused_naming_the_field() {
        let bullet = |change: fn(&mut RunSpec)| {
            good_but(|s| {
                s.requires = vec!["simulator=pybullet".into()];
                change(s);
            })
        };
        assert!(
            check(&bullet(|_| {})).is_ok(),
            "a flat pybullet run is as before"
        );
        let m = refused(bullet(|s| {
            s.settings.as_mut().unwrap().terrain = Some(rough(0.03));
        }));
        assert!(
            m.starts_with("settings.terrain: only trot's rapier worker"),
            "{m}"
        );
        assert!(m.contains("simulator=pybullet"), "{m}");
        let m = refused(bullet(|s| {
            s.robustness = Some(trot_proto::Robustness {
                conditions: 3,
                ..Default::default()
            });
        }));
        assert!(
            m.starts_with("robustness: only trot's rapier worker"),
            "{m}"
        );
    }
}
