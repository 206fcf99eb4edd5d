//! The command line: every command, flag and default, with the help `trot --help` prints,
//! one module per command group. This module holds the top level ([`Cli`], [`Command`]) and
//! re-exports every group's types, so that commands name them as `crate::cli::EvalArgs`
//! whichever file defines them.
//!
//! - [`connection`]: how a client or worker reaches a coordinator and proves itself;
//! - [`episode`]: what an episode is (the robot, its window, the ground, robust conditions),
//!   shared by every command that simulates or creates runs;
//! - [`simulate`]: `eval`, `render`, `export`, which simulate on this machine;
//! - [`robot`]: `robot show|upload|list|delete`;
//! - [`spec`]: how a run searches and which workers serve it, shared by runs and studies;
//! - [`run`], [`trial`], [`study`]: the client commands of runs, trials and studies;
//! - [`cluster`]: `coordinator`, `worker`, `up`, `workers`, `certs`;
//! - [`store`]: `store backup|restore`, `backup`;
//! - [`bench`]: `bench ...`, the measurements of the project's targets.

mod bench;
mod cluster;
mod connection;
mod episode;
mod robot;
mod run;
mod simulate;
mod spec;
mod store;
mod study;
mod trial;

pub use bench::*;
pub use cluster::*;
pub use connection::*;
pub use episode::*;
pub use robot::*;
pub use run::*;
pub use simulate::*;
pub use spec::*;
pub use store::*;
pub use study::*;
pub use trial::*;

use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    name = "trot",
    version,
    about = "Learn walking gaits for legged robots with a parallel hill-climber"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// How log lines are written to stderr: text, or one JSON object per line (with the spans
    /// a line belongs to: run, round, task, worker). Which lines: RUST_LOG (default `warn`).
    #[arg(long, global = true, value_enum, default_value_t = LogFormat::Text)]
    pub log_format: LogFormat,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LogFormat {
    Text,
    Json,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate one gait on a robot and print the distance walked and the metrics.
    Eval(EvalArgs),
    /// Simulate one gait and draw it: the robot from the side at regular moments (a
    /// filmstrip) and every joint's commanded and measured angle against time.
    Render(RenderArgs),
    /// Write a gait as servo angles per tick for a microcontroller: the gait clamped into the
    /// robot's safety envelope if it has one, a ramp-in from the pose at rest, then one period
    /// to loop, every angle clamped to the robot's joint limits, in degrees and radians with
    /// the joint names (docs/export.md).
    Export(ExportArgs),
    /// Inspect robot bundles; upload, list and delete those a coordinator keeps.
    #[command(subcommand)]
    Robot(RobotCommand),
    /// Measure the project's speed and quality targets.
    #[command(subcommand)]
    Bench(BenchCommand),
    /// Serve the cluster: hold runs, farm their candidates out to workers, answer clients.
    Coordinator(CoordinatorArgs),
    /// Join a coordinator and simulate the candidates it hands out.
    Worker(WorkerArgs),
    /// The main job: the paper's split study (iterations x candidates) on a local cluster, at a
    /// budget of a few minutes (or full size with --full), ending with its report.
    Up(UpArgs),
    /// Run a study (configurations x seeds) and write its report; inspect studies.
    #[command(subcommand)]
    Study(StudyCommand),
    /// Create, inspect, watch and cancel runs on a coordinator.
    #[command(subcommand)]
    Run(RunCommand),
    /// A physical run's trials (docs/physical.md): list them, approve or reject one before it
    /// runs on the robot, type in its fitness after.
    #[command(subcommand)]
    Trial(TrialCommand),
    /// Ask a coordinator whether it serves (grpc.health.v1; no token needed): exit 0 if it
    /// does, 1 if it answers otherwise or not in time. For health checks of containers and jobs.
    Health {
        #[command(flatten)]
        coordinator: CoordinatorUrl,
        /// Seconds to wait for the answer.
        #[arg(long, default_value_t = 5.0)]
        timeout: f64,
    },
    /// Make what a coordinator beyond loopback needs, without openssl: a CA, a server and a
    /// client certificate it signs, and the worker and client tokens.
    Certs(CertsArgs),
    /// Copy a coordinator's data folder (store and robot bundles) to another folder, or back,
    /// with SQLite's online backup API: taken while the coordinator runs, for shared storage
    /// that cannot hold the live store (deploy/slurm).
    #[command(subcommand)]
    Store(StoreCommand),
    /// List the workers connected to a coordinator (fenced ones marked); clear fences.
    Workers(WorkersArgs),
    /// Fetch a consistent copy of a running coordinator's store (SQLite's online backup) into
    /// one file, which `trot store restore --from FILE` puts in a data folder. Robot bundles
    /// are not in it (docs/store.md, "Backups").
    Backup(BackupArgs),
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_command_line_is_well_formed() {
        use clap::CommandFactory;
        super::Cli::command().debug_assert();
    }
}
