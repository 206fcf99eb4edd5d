//! The command line: every command, flag and default, with the help `trot --help` prints.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use trot_worker::agent::DEFAULT_EPISODE_TIMEOUT;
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

#[derive(Debug, Args)]
pub struct BackupArgs {
    #[command(flatten)]
    pub coordinator: CoordinatorUrl,
    /// The file to write (written beside it, then renamed into place once complete and
    /// checked); refused if it exists, unless --force.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace --out if it exists.
    #[arg(long)]
    pub force: bool,
}

/// `trot workers [--json]`, or `trot workers unfence ...` with options of its own (an option
/// before the subcommand is refused rather than silently not applied to it).
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct WorkersArgs {
    #[command(subcommand)]
    pub command: Option<WorkersCommand>,
    #[command(flatten)]
    pub coordinator: CoordinatorUrl,
    /// Print as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Subcommand)]
pub enum WorkersCommand {
    /// Let fenced workers take tasks again: those of one name (every fingerprint), or all. A
    /// worker is fenced when its answer in a verified run (--replicas) disagreed with the
    /// others'.
    Unfence {
        /// The worker's name, as `trot workers` shows it.
        #[arg(required_unless_present = "all", conflicts_with = "all")]
        name: Option<String>,
        /// Clear every fence.
        #[arg(long)]
        all: bool,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
    },
}

/// `trot coordinator --bundle-cache-mib`'s default: the coordinator library's default cap.
pub const DEFAULT_BUNDLE_CACHE_MIB: usize =
    trot_coordinator::storage::bundles::DEFAULT_CACHE_BYTES >> 20;

/// The default address a coordinator listens on and clients dial.
pub const DEFAULT_LISTEN: &str = "127.0.0.1:50051";
// A run's defaults are the coordinator's (its spec module owns them), so that `trot run
// create` without a flag and an API client that leaves the field unset get the same run.
use trot_coordinator::dispatch::scheduler::DEFAULT_FAULT_WAIT;
pub use trot_coordinator::spec::limits::{
    DEFAULT_CANDIDATES, DEFAULT_EVALUATIONS, DEFAULT_MUTATION_RATE, DEFAULT_MUTATION_SCALE,
    DEFAULT_SEED,
};
use trot_worker::episode::{DEFAULT_DURATION, DEFAULT_SETTLE, DEFAULT_STEP_HZ};
use trot_worker::terrain::Terrain;

#[derive(Debug, Args)]
pub struct CoordinatorUrl {
    /// The coordinator's URL.
    #[arg(long, default_value = "http://127.0.0.1:50051")]
    pub coordinator: String,
    #[command(flatten)]
    pub credentials: Credentials,
}

/// How a client or worker proves itself to a coordinator and checks it.
#[derive(Debug, Clone, Default, Args)]
pub struct Credentials {
    /// File holding the bearer token to present (default: the TROT_CLIENT_TOKEN variable for
    /// client commands, TROT_WORKER_TOKEN for `trot worker`, if set).
    #[arg(long)]
    pub token_file: Option<PathBuf>,
    /// For an https:// coordinator: the CA certificate (PEM) to verify it with (default: the
    /// system's roots).
    #[arg(long)]
    pub tls_ca: Option<PathBuf>,
    #[command(flatten)]
    pub certificate: Certificate,
}

/// The certificate a process presents in TLS, and its key: `--tls-cert` and `--tls-key`, the
/// same two flags on the processes that dial a coordinator (a client certificate, for
/// coordinators that require one) and on the coordinator, which serves TLS with them
/// ([`CoordinatorArgs`] words `--tls-cert`'s help for that).
#[derive(Debug, Clone, Default, Args)]
pub struct Certificate {
    /// A client certificate (PEM) to present, for coordinators that require one.
    #[arg(long, requires = "tls_key")]
    pub tls_cert: Option<PathBuf>,
    /// The private key (PEM) of --tls-cert.
    #[arg(long, requires = "tls_cert")]
    pub tls_key: Option<PathBuf>,
}

impl CoordinatorUrl {
    /// A local coordinator, dialled without token or TLS.
    pub fn local(url: &str) -> CoordinatorUrl {
        CoordinatorUrl {
            coordinator: url.to_string(),
            credentials: Credentials::default(),
        }
    }
}

impl Credentials {
    pub fn tls(&self) -> trot_proto::dial::ClientTls {
        trot_proto::dial::ClientTls {
            ca: self.tls_ca.clone(),
            cert: self.certificate.tls_cert.clone(),
            key: self.certificate.tls_key.clone(),
        }
    }
}

#[derive(Debug, Args)]
#[command(mut_arg("tls_cert", |cert| {
    cert.help("Serve TLS with this certificate (PEM; with --tls-key)")
}))]
pub struct CoordinatorArgs {
    /// Address to listen on (use port 0 for any free port; the chosen one is printed, or
    /// written to --listen-file).
    #[arg(long, default_value = DEFAULT_LISTEN)]
    pub listen: String,
    /// Once ready (store open, runs resumed), write the address bound, as one IP:PORT line,
    /// to this file instead of printing it: for programs that start a coordinator on port 0
    /// (`trot up`'s local cluster, the benches, the tests). The file appears whole, at once.
    #[arg(long)]
    pub listen_file: Option<PathBuf>,
    /// Also listen here for probes, in plain text and without tokens: grpc.health.v1 (for
    /// Kubernetes' gRPC probes, which speak no TLS) and KEDA's external scaler (its activity
    /// and the candidates outstanding, for autoscaling workers). Nothing else is served there.
    #[arg(long, value_name = "ADDR")]
    pub probe_listen: Option<String>,
    /// Also serve HTTP here: Prometheus metrics at /metrics and the dashboard at /, with the
    /// client token as a bearer header and the TLS certificate, if the coordinator has them;
    /// beyond loopback, the same rule as --listen (TLS and tokens, or --insecure).
    #[arg(long, value_name = "ADDR")]
    pub http_listen: Option<String>,
    /// Once ready, write the HTTP address bound (IP:PORT) to this file, as --listen-file.
    #[arg(long, value_name = "PATH", requires = "http_listen")]
    pub http_listen_file: Option<PathBuf>,
    /// Folder for the coordinator's files: its store (trot.sqlite) and robot bundles.
    #[arg(long, default_value = "trot-data")]
    pub data: PathBuf,
    /// Seconds a worker may stay silent (no heartbeat) before its tasks are issued again.
    #[arg(long, default_value_t = 10.0)]
    pub lease_timeout: f64,
    /// Seconds a task that every connected worker has failed waits for a worker that has not,
    /// before its run fails (it fails at once when 3 different workers have failed it).
    #[arg(long, default_value_t = DEFAULT_FAULT_WAIT.as_secs_f64())]
    pub fault_wait: f64,
    /// File holding the token workers must present (default: the TROT_WORKER_TOKEN variable).
    #[arg(long)]
    pub worker_token_file: Option<PathBuf>,
    /// File holding the token clients must present (default: the TROT_CLIENT_TOKEN variable).
    #[arg(long)]
    pub client_token_file: Option<PathBuf>,
    // --tls-cert (its help worded for a coordinator above) and --tls-key.
    #[command(flatten)]
    pub certificate: Certificate,
    /// Require client certificates signed by this CA (PEM), from workers and clients alike.
    #[arg(long, requires = "tls_cert")]
    pub tls_client_ca: Option<PathBuf>,
    /// Listen on a non-loopback address without TLS and both tokens: anyone who reaches the
    /// port may then submit and read runs, or read tokens on the wire.
    #[arg(long)]
    pub insecure: bool,
    /// Most runs that may be unfinished at once.
    #[arg(long, default_value_t = 1000)]
    pub max_runs: usize,
    /// Most MiB of robot bundles held in memory, for workers to fetch; the least recently
    /// used past it are read back from --data when asked for (0: none held).
    #[arg(long, value_name = "MIB", default_value_t = DEFAULT_BUNDLE_CACHE_MIB)]
    pub bundle_cache_mib: usize,
    /// On SIGTERM or Ctrl-C: seconds to wait for connections (clients watching runs, workers
    /// that ignore Goodbye) to end before closing them and exiting.
    #[arg(long, default_value_t = 5.0)]
    pub grace: f64,
}

#[derive(Debug, Args)]
pub struct WorkerArgs {
    #[command(flatten)]
    pub coordinator: CoordinatorUrl,
    /// Episodes simulated at once, each on its own OS thread (default: the machine's cores).
    #[arg(long)]
    pub slots: Option<u32>,
    /// The name shown in `trot workers` and run status (default: the host name and pid).
    #[arg(long)]
    pub name: Option<String>,
    /// Folder where fetched robot bundles are cached, private to this user (made with mode
    /// 0700; default: `trot-worker` in the user's cache folder, e.g. ~/.cache/trot-worker).
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// Most wall time one episode may take (seconds); past it the episode is stopped and its
    /// task fails as this worker's fault, to be evaluated by another worker.
    #[arg(long, value_name = "SECONDS", default_value_t = DEFAULT_EPISODE_TIMEOUT.as_secs_f64())]
    pub episode_timeout: f64,
    /// On SIGTERM, SIGUSR1 (sent by Slurm before a time limit) or Ctrl-C: seconds to finish
    /// the episodes in progress; those still running then are handed back to the coordinator.
    #[arg(long, default_value_t = 10.0)]
    pub grace: f64,
    /// Also serve this worker's Prometheus metrics at http://ADDR/metrics (plain text, no
    /// token); beyond loopback only with --insecure.
    #[arg(long, value_name = "ADDR")]
    pub metrics_listen: Option<String>,
    /// Once listening, write the metrics address bound (IP:PORT) to this file.
    #[arg(long, value_name = "PATH", requires = "metrics_listen")]
    pub metrics_listen_file: Option<PathBuf>,
    /// Serve --metrics-listen on a non-loopback address: anyone who reaches it may read how
    /// busy this worker is.
    #[arg(long, requires = "metrics_listen")]
    pub insecure: bool,
}

#[derive(Debug, Args)]
pub struct CertsArgs {
    /// Folder to write them to (created if missing; files already there are never replaced).
    #[arg(long)]
    pub out: PathBuf,
    /// A name (DNS name or IP address) clients and workers dial the coordinator by; repeat for
    /// several. The first is also the certificate's common name.
    #[arg(long = "server-name", default_values_t = ["localhost".to_string(), "127.0.0.1".to_string()])]
    pub server_names: Vec<String>,
    /// The client certificate's name.
    #[arg(long, default_value = "trot-client")]
    pub client_name: String,
    /// Years the certificates stay valid (until January 1st of the year reached).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u16).range(1..=100))]
    pub years: u16,
}

#[derive(Debug, Subcommand)]
pub enum StoreCommand {
    /// Copy a data folder, its coordinator running or not, into a folder that then holds the
    /// store in rollback-journal mode (fit for a network file system) and the bundles; a copy
    /// already there is replaced whole, once the new one is complete.
    Backup {
        /// The coordinator's data folder.
        #[arg(long)]
        data: PathBuf,
        /// The folder to copy into (made if missing).
        #[arg(long)]
        to: PathBuf,
    },
    /// Copy a folder `trot store backup` wrote into a data folder that has no store yet, for a
    /// coordinator to start on.
    Restore {
        /// The folder a backup was written to.
        #[arg(long)]
        from: PathBuf,
        /// The data folder to restore into (made if missing; refused if it holds a store).
        #[arg(long)]
        data: PathBuf,
    },
}

#[derive(Debug, Args)]
pub struct UpArgs {
    /// The full-size study: 1000 evaluations and 5 seeds (instead of 400 and 3).
    #[arg(long)]
    pub full: bool,
    #[command(flatten)]
    pub study: StudyArgs,
}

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
    /// Follow a study until all its runs end.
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
    /// Follow a run round by round until it ends.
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
    #[command(flatten)]
    pub terrain: TerrainArgs,
    /// Print the gait, settings and outcome as JSON.
    #[arg(long)]
    pub json: bool,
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

#[derive(Debug, Clone, Args)]
pub struct RobotArg {
    /// A robot bundle folder, its robot.toml, a bare URDF, or the built-in robot.
    #[arg(long, default_value = BUILTIN_NAME)]
    pub robot: PathBuf,
}

#[derive(Debug, Clone, Copy, Args)]
pub struct EpisodeArgs {
    /// Length of the measured window (s).
    #[arg(long, default_value_t = DEFAULT_DURATION)]
    pub duration: f64,
    /// Settling time before the window, motors holding the gait's starting pose (s).
    #[arg(long, default_value_t = DEFAULT_SETTLE)]
    pub settle: f64,
    /// Physics steps per simulated second (Hz).
    #[arg(long, default_value_t = DEFAULT_STEP_HZ)]
    pub step_hz: f64,
}

/// The ground episodes walk on (docs/physics.md, "Terrains and robust fitness").
#[derive(Debug, Clone, Copy, Args)]
pub struct TerrainArgs {
    /// The ground: `flat` (the plane z = 0), `slope:DEG` (a plane uphill along the robot's
    /// forward axis, in [-30, 30] degrees) or `rough:M[:CELL]` (a seeded heightfield of
    /// heights in [0, M] m, M in (0, 0.2], its vertices CELL m apart, in [0.05, 1], default
    /// 0.1). A run on another terrain than flat must require simulator=rapier. `trot eval`
    /// and `trot bench` draw a rough terrain from seed 0.
    #[arg(long, value_name = "TERRAIN", default_value = "flat", value_parser = parse_terrain)]
    pub terrain: Terrain,
}

/// A `--terrain` value, its numbers checked as the coordinator checks them.
fn parse_terrain(text: &str) -> Result<Terrain, String> {
    let number = |s: &str| {
        s.parse::<f64>()
            .map_err(|_| format!("{s:?} is not a number"))
    };
    let mut terrain = trot_proto::Terrain::default();
    match text.split(':').collect::<Vec<_>>().as_slice() {
        ["flat"] => {}
        ["slope", degrees] => {
            terrain.set_kind(trot_proto::TerrainKind::Slope);
            terrain.slope_deg = number(degrees)?;
        }
        ["rough", height] | ["rough", height, ""] => {
            terrain.set_kind(trot_proto::TerrainKind::Rough);
            terrain.roughness_m = number(height)?;
        }
        ["rough", height, cell] => {
            terrain.set_kind(trot_proto::TerrainKind::Rough);
            terrain.roughness_m = number(height)?;
            terrain.cell_m = number(cell)?;
        }
        _ => return Err("expected flat, slope:DEG or rough:M[:CELL]".into()),
    }
    Terrain::from_proto(Some(&terrain)).map_err(|e| e.to_string())
}

/// Robust fitness: each candidate evaluated under K conditions, its fitness their mean
/// (docs/physics.md, "Terrains and robust fitness").
#[derive(Debug, Clone, Copy, Args)]
pub struct RobustnessArgs {
    /// K, the episodes per candidate (1..=16), each under its own condition: a heightfield
    /// of its own on a rough terrain, and the start perturbed by --start-yaw and
    /// --start-offset. Counted as one evaluation of the budget; the same K conditions for
    /// every candidate of a round, new ones each round, drawn from the run's seed.
    #[arg(long, value_name = "K", default_value_t = 1)]
    pub conditions: u32,
    /// Largest start yaw offset (degrees, in [0, 180]): each condition's start is turned by a
    /// yaw uniform in [-DEG, DEG].
    #[arg(long, value_name = "DEG", default_value_t = 0.0)]
    pub start_yaw: f64,
    /// Largest start position offset (m, in [0, 5]): each condition's start is moved by x and
    /// y offsets uniform in [-M, M].
    #[arg(long, value_name = "M", default_value_t = 0.0)]
    pub start_offset: f64,
}

impl Default for TerrainArgs {
    /// The flat plane, as without the option.
    fn default() -> Self {
        TerrainArgs {
            terrain: Terrain::Flat,
        }
    }
}

impl Default for RobustnessArgs {
    /// One condition, the usual start: no robustness.
    fn default() -> Self {
        RobustnessArgs {
            conditions: 1,
            start_yaw: 0.0,
            start_offset: 0.0,
        }
    }
}

impl RobustnessArgs {
    /// The spec's robustness: none when every option is at its default (one condition, the
    /// usual start), so such a run is exactly as without the options.
    pub fn spec(&self) -> Option<trot_proto::Robustness> {
        let given = self.conditions != 1 || self.start_yaw != 0.0 || self.start_offset != 0.0;
        given.then_some(trot_proto::Robustness {
            conditions: self.conditions,
            yaw_deg: self.start_yaw,
            offset_m: self.start_offset,
        })
    }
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
    /// Keep a robot bundle on the coordinator, for runs and studies to name by its hash; prints
    /// the hash (uploading it again is no error and prints the same).
    Upload {
        /// A robot bundle folder, its robot.toml, a bare URDF, or the built-in robot.
        #[arg(default_value = BUILTIN_NAME)]
        robot: PathBuf,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
    },
    /// List the bundles uploaded to the coordinator, the oldest first.
    List {
        #[command(flatten)]
        coordinator: CoordinatorUrl,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Delete an uploaded bundle from the coordinator (refused while a stored run or study
    /// uses it, naming them: delete those first).
    Delete {
        /// The bundle's hash, as `trot robot upload` printed it.
        hash: String,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
    },
}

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
pub struct BenchFaultsArgs {
    /// Faults of each kind to inject; the figure is their median.
    #[arg(long, default_value_t = 5)]
    pub trials: u32,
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

impl EpisodeArgs {
    pub fn settings(&self) -> trot_worker::EpisodeSettings {
        trot_worker::EpisodeSettings {
            duration: self.duration,
            settle: self.settle,
            step_hz: self.step_hz,
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_command_line_is_well_formed() {
        use clap::CommandFactory;
        super::Cli::command().debug_assert();
    }
}
