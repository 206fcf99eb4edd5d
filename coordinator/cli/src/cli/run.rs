//! `trot run`: create, inspect, follow, extend, cancel and delete runs on a coordinator.

use super::connection::CoordinatorUrl;
use super::episode::{EpisodeArgs, RobotArg, RobustnessArgs, TerrainArgs};
use super::spec::{
    DEFAULT_CANDIDATES, DEFAULT_EVALUATIONS, DEFAULT_SEED, MutationArgs, ServingArgs, StrategyArgs,
    VerificationArgs,
};
use super::trial::TrialArgs;
use clap::{Args, Subcommand};
use std::path::PathBuf;

#[derive(Debug, Subcommand)]
pub enum RunCommand {
    /// Create a run and print its id.
    Create {
        #[command(flatten)]
        coordinator: CoordinatorUrl,
        #[command(flatten)]
        spec: RunSpecArgs,
        #[command(flatten)]
        trials: TrialArgs,
        /// Print the created run as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Print a run's status.
    Get {
        id: String,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// List the coordinator's runs.
    List {
        #[command(flatten)]
        coordinator: CoordinatorUrl,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Follow a run round by round until it ends, through restarts of its coordinator (it
    /// reconnects while the coordinator is away); then print it as `trot run get` does.
    Watch {
        id: String,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
    },
    /// Cancel a run.
    Cancel {
        id: String,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
    },
    /// Give a succeeded run more evaluations: it goes on from its last round and ends as one
    /// run of the total budget would (bit for bit). Prints its id.
    Extend {
        id: String,
        /// Evaluations to add: a multiple of the run's candidates.
        #[arg(long)]
        evaluations: u64,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
    },
    /// Delete a finished run from the coordinator and its store (refused while it is queued or
    /// running, and for a run of a study: `trot study delete` deletes those), and its robot
    /// bundle if no other run uses it.
    Delete {
        id: String,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
    },
    /// Write a run's results: best-gait.json (for `trot eval --gait`), history.csv, run.json.
    Results {
        id: String,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
        /// Folder to write into (made if missing).
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Debug, Clone, Args)]
pub struct RunSpecArgs {
    #[command(flatten)]
    pub robot: RobotArg,
    /// Candidate evaluations after the initial gait; a multiple of --candidates.
    #[arg(long, default_value_t = DEFAULT_EVALUATIONS)]
    pub evaluations: u64,
    /// Candidates per round (M), evaluated in parallel.
    #[arg(long, default_value_t = DEFAULT_CANDIDATES)]
    pub candidates: u32,
    /// Seed of every random draw of the run.
    #[arg(long, default_value_t = DEFAULT_SEED)]
    pub seed: u64,
    #[command(flatten)]
    pub mutation: MutationArgs,
    #[command(flatten)]
    pub strategy: StrategyArgs,
    /// Start from this gait instead of a random one (a warm start): JSON as `trot eval --gait`
    /// reads it, e.g. the best-gait.json of `trot run results`. It must fit the robot.
    #[arg(long, value_name = "FILE")]
    pub initial_gait: Option<PathBuf>,
    #[command(flatten)]
    pub episode: EpisodeArgs,
    #[command(flatten)]
    pub terrain: TerrainArgs,
    #[command(flatten)]
    pub robustness: RobustnessArgs,
    #[command(flatten)]
    pub verification: VerificationArgs,
    #[command(flatten)]
    pub serving: ServingArgs,
}
