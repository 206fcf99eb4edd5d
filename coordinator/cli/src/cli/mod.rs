//! The command line: every command, flag and default, with the help `trot --help` prints,
//! one module per command group. This module holds the top level ([`Cli`], [`Command`]) and
//! re-exports every group's types, so that commands name them as `crate::cli::EvalArgs`
//! whichever file defines them. docs/cli.md is generated from these definitions (`trot
//! cli-reference`, a hidden command; tests/cli.rs fails when the file differs).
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
    about = "Learn walking gaits for legged robots with a parallel hill-climber",
    after_long_help = EXIT_CODES
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// How log lines are written to stderr: text, or one JSON object per line (with the spans
    /// a line belongs to: run, round, task, worker). Which lines: RUST_LOG (default `warn`).
    #[arg(long, global = true, value_enum, default_value_t = LogFormat::Text)]
    pub log_format: LogFormat,
}

/// What `trot --help` says of exit codes (crate::exit defines them).
const EXIT_CODES: &str = "Exit codes: 0 success; 1 the command failed while running (a \
simulation diverged, no coordinator answered); 2 the command line is wrong; 3 an input was \
refused (a robot bundle, a gait, a setting, a run spec, an unknown run, an output folder that \
exists), with a message naming the file, field or joint, and nothing was run or changed; 4 the \
coordinator refused the call (a missing or wrong token, too many runs, deleting a run that has \
not ended).";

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
    ///
    /// Tokens, TLS, limits and the plaintext probe port: docs/cluster.md; metrics and the
    /// dashboard on the HTTP port: docs/operations.md; the store: docs/store.md. At start it
    /// raises its open-file soft limit to the hard limit (a socket per worker).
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
    /// Print the command reference in Markdown, generated from these definitions: the part of
    /// docs/cli.md below its hand-written head (tests/cli.rs checks that they agree).
    #[command(hide = true)]
    CliReference,
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_command_line_is_well_formed() {
        use clap::CommandFactory;
        super::Cli::command().debug_assert();
    }
}
