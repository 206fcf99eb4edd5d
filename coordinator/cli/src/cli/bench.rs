//! `trot bench`: the measurements of the project's speed and quality targets, from the
//! simulator alone to a coordinator under thousands of simulated sessions.

use super::episode::{EpisodeArgs, RobotArg, TerrainArgs};
use clap::{Args, Subcommand};
use std::path::PathBuf;

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Seconds per evaluation and joint tracking of the simulator, against the targets.
    Sim(BenchArgs),
    /// Parallel speed-up, coordinator overhead, the cost of verification and (optionally)
    /// learning, on a local cluster.
    Cluster(BenchClusterArgs),
    /// The coordinator alone under load: many simulated worker sessions, each its own
    /// connection, answering at once; connection time, evaluations/s, CPU, memory, overhead.
    Coordinator(BenchCoordinatorArgs),
    /// What faults cost on real processes: re-issue after a worker's death or hang, the
    /// coordinator's memory with 100 runs, and its resume after SIGKILL.
    Faults(BenchFaultsArgs),
    /// The coordinator's memory after many runs, each of a distinct robot bundle, finished.
    Memory(BenchMemoryArgs),
    /// What the determinism fingerprint costs workers and coordinators at start-up.
    Fingerprint(BenchFingerprintArgs),
    /// What Prometheus metrics cost: /metrics' scrape time and size with many runs and
    /// workers, and the round overhead with /metrics scraped and not (and another build's).
    Metrics(BenchMetricsArgs),
    /// One worker process per slot count: episodes per second, per busy core, and the
    /// worker's resident memory, against the targets.
    Worker(BenchWorkerArgs),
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
    #[command(flatten)]
    pub terrain: TerrainArgs,
    /// Print the results as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct BenchClusterArgs {
    #[command(flatten)]
    pub robot: RobotArg,
    /// Also run the learning benchmark (1000-evaluation runs, M of 1, 2, 4, 8; several minutes).
    #[arg(long)]
    pub learning: bool,
    /// Seeds per configuration in the learning benchmark.
    #[arg(long, default_value_t = 5)]
    pub seeds: u32,
    /// Skip the speed-up measurement.
    #[arg(long)]
    pub skip_speedup: bool,
    /// Skip the overhead measurement.
    #[arg(long)]
    pub skip_overhead: bool,
    /// Skip the verification measurement (--replicas 2 against an unverified run).
    #[arg(long)]
    pub skip_verification: bool,
}

#[derive(Debug, Args)]
pub struct BenchCoordinatorArgs {
    /// Worker sessions to simulate, one load (and one coordinator) per count, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "10000")]
    pub sessions: Vec<u32>,
    /// Slots each session announces.
    #[arg(long, default_value_t = 1)]
    pub slots: u32,
    /// Candidates per round of each run (the loads' runs; the overhead run has 32).
    #[arg(long, default_value_t = 1000)]
    pub candidates: u32,
    /// Milliseconds each session takes to answer a task.
    #[arg(long, default_value_t = 0.0)]
    pub delay_ms: f64,
    /// Seconds each load is measured for, once every session has work.
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// Skip the round overhead measurement (M = 32 on 32 slots: 4 sessions of 8, 32 of 1).
    #[arg(long)]
    pub skip_overhead: bool,
    /// Rounds the overhead run measures in each shape (after its round 0).
    #[arg(long, default_value_t = 2000)]
    pub overhead_rounds: u32,
    /// Write each load's figures to this CSV file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Draw performance-scaling.svg and .png into this folder from the --csv file.
    #[arg(long, requires = "csv")]
    pub plot: Option<PathBuf>,
    /// Load this program's coordinator instead of this binary's: another build, or a wrapper
    /// script that runs it under a profiler (it is given `coordinator` and its options).
    #[arg(long)]
    pub coordinator_binary: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct BenchFaultsArgs {
    /// Faults of each kind to inject; the figure is their median.
    #[arg(long, default_value_t = 5)]
    pub trials: u32,
}

#[derive(Debug, Args)]
pub struct BenchMemoryArgs {
    /// Runs to create, each with a bundle of its own.
    #[arg(long, default_value_t = 1000)]
    pub runs: usize,
    /// KiB of padding added to each bundle as an extra file (0: the robot alone, about 8 KiB).
    #[arg(long, default_value_t = 256)]
    pub padding_kib: usize,
    /// Measure this `trot` binary's coordinator and worker instead of this one's (another
    /// build, for comparison; started with its defaults).
    #[arg(long)]
    pub binary: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct BenchFingerprintArgs {
    /// Times to compute it; the figure is their median.
    #[arg(long, default_value_t = 10)]
    pub trials: u32,
}

#[derive(Debug, Args)]
pub struct BenchMetricsArgs {
    /// Unfinished runs while /metrics is scraped.
    #[arg(long, default_value_t = 100)]
    pub runs: usize,
    /// Workers (of one slot each) connected while /metrics is scraped.
    #[arg(long, default_value_t = 32)]
    pub workers: usize,
    /// Scrapes timed; the figures are their median and slowest.
    #[arg(long, default_value_t = 50)]
    pub scrapes: usize,
    /// Round overhead measurements of each coordinator, interleaved; the figure is their median.
    #[arg(long, default_value_t = 3)]
    pub trials: usize,
    /// Also measure the round overhead of this `trot` binary's coordinator and workers (another
    /// build, such as one from before the metrics; its /metrics is not read).
    #[arg(long)]
    pub binary: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct BenchWorkerArgs {
    // The robot the worker simulates (the paper's: robots/urdf-assembly).
    #[command(flatten)]
    pub robot: RobotArg,
    /// Slot counts to measure, one worker process each, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2,4")]
    pub slots: Vec<u32>,
    /// Episodes in each measured run (rounded up to whole rounds of 4 candidates per slot).
    #[arg(long, default_value_t = 400)]
    pub evaluations: u64,
    #[command(flatten)]
    pub episode: EpisodeArgs,
}
