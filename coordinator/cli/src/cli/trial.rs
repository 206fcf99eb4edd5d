//! A physical run's trials (docs/physical.md): how they wait on the operator (`trot run create
//! --approval ...`) and `trot trial`, which lists, approves, rejects and scores them.

use super::connection::CoordinatorUrl;
use clap::{Args, Subcommand};

/// How a physical run's trials wait on the operator (a run requiring robot=physical:NAME;
/// docs/physical.md). Without any of them a physical run gets the defaults.
#[derive(Debug, Clone, Copy, Default, Args)]
pub struct TrialArgs {
    /// Each trial waits for `trot trial approve` (the robot reset and in place) before it runs.
    #[arg(long)]
    pub approval: bool,
    /// The operator types in each trial's fitness (`trot trial fitness`), instead of the
    /// evaluator's.
    #[arg(long)]
    pub operator_fitness: bool,
    /// Trials of one candidate that may be invalid before the candidate fails [default: 3].
    #[arg(long, value_name = "N")]
    pub max_attempts: Option<u32>,
}

#[derive(Debug, Subcommand)]
pub enum TrialCommand {
    /// List a run's trials, the oldest first.
    List {
        /// The run's id.
        run: String,
        /// Only the trials in this state.
        #[arg(long, value_enum)]
        state: Option<TrialStateArg>,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Let a trial waiting for approval run on the robot.
    Approve {
        /// The trial's id (RUN-ROUND-CANDIDATE-ATTEMPT, as `trot trial list` shows it).
        trial: String,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
    },
    /// Refuse a trial waiting for approval: its candidate fails with the reason.
    Reject {
        trial: String,
        /// Why (the candidate's error).
        #[arg(long)]
        reason: String,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
    },
    /// Give a performed trial its fitness (m walked forward), or say it was invalid (it is
    /// then repeated).
    Fitness {
        trial: String,
        /// The fitness measured.
        #[arg(
            required_unless_present = "invalid",
            conflicts_with = "invalid",
            allow_negative_numbers = true
        )]
        value: Option<f64>,
        /// The trial was invalid (give --reason): it is repeated, not counted.
        #[arg(long, requires = "reason")]
        invalid: bool,
        /// Why it was invalid.
        #[arg(long, requires = "invalid")]
        reason: Option<String>,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
    },
}

/// A trial's state, as `trot trial list --state` names it.
#[derive(Debug, Clone, Copy, PartialEq, clap::ValueEnum)]
pub enum TrialStateArg {
    AwaitingApproval,
    Queued,
    Running,
    AwaitingFitness,
    Done,
    Invalid,
    Rejected,
    Failed,
}
