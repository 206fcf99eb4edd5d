//! The commands that simulate a gait on this machine, without a coordinator: `trot eval`,
//! `trot render` and `trot export`.

use super::episode::{EpisodeArgs, RobotArg, TerrainArgs};
use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct EvalArgs {
    #[command(flatten)]
    pub robot: RobotArg,
    /// A gait as JSON: {"omega": .., "amplitude": [..], "phase": [..], "offset": [..]}, one
    /// value per driven joint in each list, radians and rad/s (as `trot run results` writes
    /// best-gait.json).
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
    #[command(flatten)]
    pub terrain: TerrainArgs,
    /// Print the gait, settings and outcome as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct RenderArgs {
    #[command(flatten)]
    pub robot: RobotArg,
    /// The gait to draw, as JSON (as `trot eval --gait` reads it).
    #[arg(long)]
    pub gait: PathBuf,
    /// Folder to write filmstrip.svg/.png, joints.svg/.png and trace.json into; refused if it
    /// exists, unless --force.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace --out if it exists.
    #[arg(long)]
    pub force: bool,
    /// Side views in the filmstrip, evenly spaced over the window (its start and end included).
    #[arg(long, default_value_t = 8)]
    pub frames: usize,
    /// Joint angle samples per simulated second.
    #[arg(long, default_value_t = 60.0)]
    pub samples_per_second: f64,
    #[command(flatten)]
    pub episode: EpisodeArgs,
}

#[derive(Debug, Args)]
pub struct ExportArgs {
    #[command(flatten)]
    pub robot: RobotArg,
    /// The gait to export, as JSON (as `trot eval --gait` reads it, e.g. a run's best-gait.json).
    #[arg(long)]
    pub gait: PathBuf,
    /// Ticks per second of the table (a servo loop's rate).
    #[arg(long, default_value_t = 50.0)]
    pub hz: f64,
    /// Seconds of ramp-in, from the pose at rest to the gait (0: none). Default: the robot's
    /// [safety] ramp_in if it sets one, else 1; never less than the robot's [safety] ramp_in.
    #[arg(long, value_name = "SECONDS")]
    pub ramp_in: Option<f64>,
    #[arg(long, value_enum, default_value_t = ExportFormat::Csv)]
    pub format: ExportFormat,
    /// The file to write (default: stdout).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum ExportFormat {
    /// One row per tick: tick, time_s, section (ramp or loop), each joint's degrees and radians.
    Csv,
    /// The table with its rate, sections and joints (limits, rest pose, ticks clamped).
    Json,
    /// A C header of arrays (degrees and radians) for an Arduino-style loop.
    CArray,
}
