//! The command line: every command, flag and default, with the help `trot --help` prints.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use trot_worker::bundle::BUILTIN_NAME;

#[derive(Debug, Parser)]
#[command(
    name = "trot",
    version,
    about = "Learn walking gaits for legged robots with a parallel hill-climber"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate one gait on a robot and print the distance walked and the metrics.
    Eval(EvalArgs),
    /// Inspect robot bundles.
    #[command(subcommand)]
    Robot(RobotCommand),
    /// Measure seconds per evaluation and joint tracking against the project's targets.
    Bench(BenchArgs),
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    #[command(flatten)]
    pub robot: RobotArg,
    /// A gait as JSON: {"omega": .., "amplitude": [..], "phase": [..], "offset": [..]}.
    #[arg(
        long,
        required_unless_present = "random_gait",
        conflicts_with = "random_gait"
    )]
    pub gait: Option<PathBuf>,
    /// Draw a gait uniformly from the robot's bounds instead of reading one.
    #[arg(long)]
    pub random_gait: bool,
    /// Seed of the random gait.
    #[arg(long, default_value_t = 0, requires = "random_gait")]
    pub seed: u64,
    #[command(flatten)]
    pub episode: EpisodeArgs,
    /// Print the gait, settings and outcome as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct RobotArg {
    /// A robot bundle folder, its robot.toml, a bare URDF, or the built-in robot.
    #[arg(long, default_value = BUILTIN_NAME)]
    pub robot: PathBuf,
}

#[derive(Debug, Args)]
pub struct EpisodeArgs {
    /// Length of the measured window (s).
    #[arg(long, default_value_t = 10.0)]
    pub duration: f64,
    /// Settling time before the window, motors holding the gait's starting pose (s).
    #[arg(long, default_value_t = 0.5)]
    pub settle: f64,
    /// Physics steps per simulated second (Hz).
    #[arg(long, default_value_t = 240.0)]
    pub step_hz: f64,
}

#[derive(Debug, Subcommand)]
pub enum RobotCommand {
    /// Print what was loaded: links, masses, joints, driven joints and their bounds.
    Show {
        /// A robot bundle folder, its robot.toml, a bare URDF, or the built-in robot.
        #[arg(default_value = BUILTIN_NAME)]
        robot: PathBuf,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Robots to measure (repeatable); default: the built-in robot and, if present,
    /// robots/urdf-assembly (the paper's robot).
    #[arg(long)]
    pub robot: Vec<PathBuf>,
    /// Evaluations per robot; the figure is their median.
    #[arg(long, default_value_t = 10)]
    pub evaluations: u32,
    /// Seed of the first random gait; evaluation i uses seed + i.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub episode: EpisodeArgs,
    /// Print the results as JSON.
    #[arg(long)]
    pub json: bool,
}

impl EpisodeArgs {
    pub fn settings(&self) -> trot_worker::EpisodeSettings {
        trot_worker::EpisodeSettings {
            duration: self.duration,
            settle: self.settle,
            step_hz: self.step_hz,
        }
    }
}
