//! Every limit a run or study spec is checked against and every default an unset field takes:
//! one leaf that the spec's checks, the search, the services and the `trot` command line all read,
//! so that a client in any language and the CLI agree on them. Bounds internal to one mechanism
//! (CMA-ES's condition number, the scheduler's fault count, the replay's frames) stay beside it.

use trot_proto::capabilities::RAPIER;

/// Most candidates per round: a round of this many is issued to as many worker sessions at
/// once (`trot bench coordinator` loads 10,000 of them); the scheduler's cost per task does
/// not grow with it.
pub const MAX_CANDIDATES: u32 = 10_000;
pub const MAX_EVALUATIONS: u64 = 1_000_000;
pub const MAX_MUTATION_SCALE: f64 = 10.0;

/// Candidate evaluations of a run that names none.
pub const DEFAULT_EVALUATIONS: u64 = 400;
/// Candidates per round of a run that names none.
pub const DEFAULT_CANDIDATES: u32 = 4;
/// The seed of a run that names none (RunSpec.seed unset).
pub const DEFAULT_SEED: u64 = 1;
/// The default mutation scale. The paper gives none; every result in docs/ was measured at 0.1,
/// though a sweep (docs/study.md, "The mutation scale") found 0.2-0.8 learn faster at 400
/// evaluations.
pub const DEFAULT_MUTATION_SCALE: f64 = 0.1;
/// The seed code's per-parameter mutation probability, when its rule names none.
pub const DEFAULT_MUTATION_RATE: f64 = 0.9;
/// What a run that states no requirements requires of its workers: trot's own simulator.
pub const DEFAULT_REQUIRES: &str = RAPIER;
/// Most flat rounds before a restart: as many as a run may have.
pub const MAX_RESTART_AFTER: u32 = MAX_EVALUATIONS as u32;
/// Invalid trials of one candidate after which a physical run's candidate fails, when its
/// spec names none.
pub const DEFAULT_MAX_ATTEMPTS: u32 = 3;
/// Most invalid trials of one candidate a physical run may allow.
pub const MAX_ATTEMPTS: u32 = 100;
/// Most re-evaluations of the champion a round: beyond this many the mean hardly moves.
pub const MAX_CHAMPION_REEVALUATIONS: u32 = 100;
/// Largest start yaw offset of a robust run (degrees): any heading.
pub const MAX_START_YAW: f64 = 180.0;
/// Largest start position offset of a robust run (m).
pub const MAX_START_OFFSET: f64 = 5.0;

/// Flat rounds before a restart, for a spec that names none.
pub const DEFAULT_RESTART_AFTER: u32 = 10;
/// The most replicas a run may ask for.
pub const MAX_REPLICAS: u32 = 3;
/// Most configurations in one study.
pub const MAX_CONFIGS: usize = 64;
/// Most seeds per configuration.
pub const MAX_SEEDS: u32 = 1000;
/// The longest reason an operator may give (RejectTrial, SetTrialFitness).
pub const MAX_REASON_BYTES: usize = 1000;
