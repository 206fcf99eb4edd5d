//! How a run searches (mutation, strategy), how its candidates are checked (replicas) and
//! which workers serve it: the options `trot run create` and every study share. A run's
//! defaults are the coordinator's own, so that a flag left out and an API field left unset
//! give the same run.

use clap::Args;

// A run's defaults are the coordinator's (its spec module owns them), so that `trot run
// create` without a flag and an API client that leaves the field unset get the same run.
pub use trot_coordinator::spec::limits::{
    DEFAULT_CANDIDATES, DEFAULT_EVALUATIONS, DEFAULT_MUTATION_RATE, DEFAULT_MUTATION_SCALE,
    DEFAULT_SEED,
};

#[derive(Debug, Clone, Copy, Args)]
pub struct MutationArgs {
    /// Mutation scale eps (the paper gives no value; docs/study.md, "The mutation scale").
    #[arg(long, default_value_t = DEFAULT_MUTATION_SCALE)]
    pub mutation_scale: f64,
    /// Mutation rule: the paper's, or the seed code's (per-parameter probability --mutation-rate).
    #[arg(long, value_enum, default_value_t = MutationRuleArg::Paper)]
    pub mutation_rule: MutationRuleArg,
    /// Per-parameter mutation probability of the seed code's rule.
    #[arg(long, default_value_t = DEFAULT_MUTATION_RATE)]
    pub mutation_rate: f64,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum MutationRuleArg {
    Paper,
    SeedCode,
}

/// How a run searches (docs/cluster.md, "Strategies").
#[derive(Debug, Clone, Copy, Default, Args)]
pub struct StrategyArgs {
    /// The search strategy: the paper's greedy hill-climber; adaptive mutation (a
    /// (1+lambda)-ES whose scale follows the one-fifth success rule, starting at
    /// --mutation-scale); the hill-climber restarted from a fresh random gait after
    /// --restart-after rounds without improvement, keeping the best ever; or CMA-ES
    /// (lambda = --candidates, at least 2; step size starting at --mutation-scale, in units of
    /// each parameter's range).
    /// [default: hill-climber]
    #[arg(long, value_enum)]
    pub strategy: Option<StrategyArg>,
    /// With --strategy restarts: rounds in a row without improvement before a restart
    /// [default: 10].
    #[arg(long, value_name = "R")]
    pub restart_after: Option<u32>,
    /// Noisy fitness: evaluate the champion (the best gait) K more times each round beside
    /// the candidates, and replace it only by a challenger that beats the mean of its
    /// evaluations (0: off; at most 100; hill-climber and restarts only). The budget counts
    /// candidates: the re-evaluations are extra episodes.
    #[arg(long, value_name = "K", default_value_t = 0)]
    pub reevaluate_champion: u32,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, clap::ValueEnum)]
pub enum StrategyArg {
    #[default]
    HillClimber,
    Adaptive,
    Restarts,
    CmaEs,
}

/// Verified evaluation, for fleets that are not trusted.
#[derive(Debug, Clone, Copy, Args)]
pub struct VerificationArgs {
    /// Workers that must return the same bits for each candidate before it counts (1: one
    /// worker's result counts; 2: two different workers must agree, a third decides when
    /// they differ, and the one that disagreed is fenced off; at most 3). Costs that many
    /// episodes per candidate at least.
    #[arg(long, default_value_t = 1)]
    pub replicas: u32,
}

/// Which workers serve a run: what they must offer and of which build (docs/cluster.md,
/// "Capabilities"; docs/reliability.md, determinism).
#[derive(Debug, Clone, Default, Args)]
pub struct ServingArgs {
    /// Let only workers of this determinism fingerprint, as `trot workers` shows it, serve the
    /// run(s): a fleet of another build than the coordinator's (default: the coordinator's own
    /// for a run requiring simulator=rapier, any build for others).
    #[arg(long, value_name = "FINGERPRINT")]
    pub worker_fingerprint: Option<String>,
    /// A capability the workers must offer, e.g. simulator=pybullet or robot=physical:NAME
    /// (repeat for several; default: simulator=rapier). A run that does not require
    /// simulator=rapier is outside the bit-identical contract.
    #[arg(long = "requires", value_name = "KEY=VALUE")]
    pub requires: Vec<String>,
}
