//! `trot study`: the paper's experiments (split, iterations, duration) and the strategies
//! compared, each a set of runs (configurations x seeds) with a report; and the commands that
//! inspect, follow, cancel, delete and report studies.

use super::connection::{CoordinatorUrl, Credentials};
use super::episode::{EpisodeArgs, RobotArg, RobustnessArgs, TerrainArgs};
use super::spec::{MutationArgs, ServingArgs, StrategyArg, StrategyArgs, VerificationArgs};
use clap::{Args, Subcommand};
use std::path::PathBuf;

#[derive(Debug, Subcommand)]
pub enum StudyCommand {
    /// One budget split into iterations x candidates (the paper's figure 5).
    Split {
        /// The evaluation budget of every run; a multiple of every candidate count.
        #[arg(long, default_value_t = 1000)]
        evaluations: u64,
        /// Candidates per round, one configuration each (comma-separated).
        #[arg(long, value_delimiter = ',', default_values_t = [1, 2, 4, 8])]
        candidates: Vec<u32>,
        #[command(flatten)]
        study: StudyArgs,
    },
    /// Budgets of different sizes (the paper's figure 4).
    Iterations {
        /// Evaluation budgets, one configuration each (comma-separated).
        #[arg(long, value_delimiter = ',', default_values_t = [250, 500, 1000, 2000])]
        evaluations: Vec<u64>,
        /// Candidates per round in every configuration.
        #[arg(long, default_value_t = 1)]
        candidates: u32,
        #[command(flatten)]
        study: StudyArgs,
    },
    /// Search strategies compared at equal budgets, with paired seeds (issue 15).
    Strategies {
        /// Strategies, one configuration each (comma-separated); each is compared with the
        /// first, seed by seed.
        #[arg(
            long,
            value_enum,
            value_delimiter = ',',
            default_values_t = [
                StrategyArg::HillClimber,
                StrategyArg::Adaptive,
                StrategyArg::Restarts,
                StrategyArg::CmaEs,
            ]
        )]
        strategies: Vec<StrategyArg>,
        /// The evaluation budget of every run.
        #[arg(long, default_value_t = 400)]
        evaluations: u64,
        /// Candidates per round in every configuration (lambda for CMA-ES: at least 2).
        #[arg(long, default_value_t = 4)]
        candidates: u32,
        #[command(flatten)]
        study: StudyArgs,
    },
    /// Simulated durations, compared by walking speed (the paper's figure 6).
    Duration {
        /// Measured seconds per episode, one configuration each (comma-separated).
        #[arg(long, value_delimiter = ',', default_values_t = [1.25, 2.5, 5.0, 10.0, 20.0])]
        durations: Vec<f64>,
        /// The evaluation budget of every run.
        #[arg(long, default_value_t = 500)]
        evaluations: u64,
        /// Candidates per round in every configuration.
        #[arg(long, default_value_t = 1)]
        candidates: u32,
        /// After training, each run's best gait is assessed on a window of this many measured
        /// seconds, and the report draws the Pareto front of that long-window speed against
        /// training compute; 0: no assessment (docs/study.md, "The Pareto duration").
        #[arg(long, default_value_t = 60.0)]
        assess_duration: f64,
        /// Each best gait is also assessed from this many perturbed starts (its distance the
        /// mean over them; 1: the usual start only), each turned by up to --assess-yaw and
        /// moved by up to --assess-offset (as --conditions, --start-yaw and --start-offset).
        #[arg(long, value_name = "K", default_value_t = 3)]
        assess_starts: u32,
        /// Largest yaw (degrees) of an assessment's perturbed start.
        #[arg(long, value_name = "DEG", default_value_t = 10.0)]
        assess_yaw: f64,
        /// Largest position offset (m) of an assessment's perturbed start.
        #[arg(long, value_name = "M", default_value_t = 0.05)]
        assess_offset: f64,
        #[command(flatten)]
        study: StudyArgs,
    },
    /// Print a study's status.
    Get {
        id: String,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// List the coordinator's studies.
    List {
        #[command(flatten)]
        coordinator: CoordinatorUrl,
    },
    /// Follow a study until all its runs end, through restarts of its coordinator (it
    /// reconnects while the coordinator is away).
    Watch {
        id: String,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
    },
    /// Cancel every unfinished run of a study.
    Cancel {
        id: String,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
    },
    /// Delete a finished study and all its runs from the coordinator and its store (refused
    /// while any of its runs is queued or running), and its robot bundle if no other run uses
    /// it.
    Delete {
        id: String,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
    },
    /// Write a finished study's report (CSV, JSON, plots, report.md).
    Report {
        id: String,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
        #[command(flatten)]
        out: ReportOut,
        /// The study's robot, for the filmstrip of its best gait (skipped if this is not it).
        #[command(flatten)]
        robot: RobotArg,
    },
}

/// What every study command shares: where it runs, the robot, seeds, mutation and episodes.
#[derive(Debug, Args)]
pub struct StudyArgs {
    /// A remote coordinator to run the study on; without it, a local cluster is started.
    #[arg(long)]
    pub coordinator: Option<String>,
    #[command(flatten)]
    pub credentials: Credentials,
    /// Local worker processes to start (one slot each) when no --coordinator is given.
    #[arg(long, default_value_t = 2)]
    pub workers: u32,
    #[command(flatten)]
    pub robot: RobotArg,
    /// Runs per configuration (default: 5; `trot up`: 3, or 5 with --full).
    #[arg(long)]
    pub seeds: Option<u32>,
    /// Seed of the first run of every configuration; seed index i uses first-seed + i.
    #[arg(long, default_value_t = 1)]
    pub first_seed: u64,
    /// The study's name (default: its kind).
    #[arg(long)]
    pub name: Option<String>,
    #[command(flatten)]
    pub out: ReportOut,
    #[command(flatten)]
    pub mutation: MutationArgs,
    /// Every run's strategy (a strategies study takes --strategies instead; its
    /// --restart-after is the restarts configuration's).
    #[command(flatten)]
    pub strategy: StrategyArgs,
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

#[derive(Debug, Args)]
pub struct ReportOut {
    /// Folder for the report (default: trot-results/<kind>-<study id>); it must not exist.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace --out if it exists.
    #[arg(long)]
    pub force: bool,
    /// Iterations studies: a run has plateaued where its fitted improvement per 1,000
    /// evaluations falls below this fraction of its final distance, in (0, 1]
    /// (docs/study.md, "The plateau").
    #[arg(long, default_value_t = trot_report::plateau::DEFAULT_THRESHOLD, value_parser = fraction)]
    pub plateau_threshold: f64,
}

/// A fraction in (0, 1].
fn fraction(text: &str) -> Result<f64, String> {
    let value: f64 = text.parse().map_err(|e| format!("{e}"))?;
    if value > 0.0 && value <= 1.0 {
        Ok(value)
    } else {
        Err(format!("{value}: must be in (0, 1]"))
    }
}
