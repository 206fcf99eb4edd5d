//! The cluster's own processes and what sets them up: `trot coordinator`, `trot worker`,
//! `trot up` (a local cluster running the main job), `trot workers` (who is connected) and
//! `trot certs` (what a coordinator beyond loopback needs).

use super::connection::{Certificate, CoordinatorUrl};
use super::study::StudyArgs;
use clap::{Args, Subcommand};
use std::path::PathBuf;
use trot_coordinator::dispatch::scheduler::DEFAULT_FAULT_WAIT;
use trot_worker::agent::DEFAULT_EPISODE_TIMEOUT;

/// `trot coordinator --bundle-cache-mib`'s default: the coordinator library's default cap.
pub const DEFAULT_BUNDLE_CACHE_MIB: usize =
    trot_coordinator::storage::bundles::DEFAULT_CACHE_BYTES >> 20;

/// The default address a coordinator listens on and clients dial.
pub const DEFAULT_LISTEN: &str = "127.0.0.1:50051";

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
    /// Folder for the coordinator's files: its store (trot.sqlite) and robot bundles (made if
    /// missing). Default: `trot` in the user's data folder ($XDG_DATA_HOME, else
    /// ~/.local/share), or `./trot-data` where the working folder has one (the default before),
    /// with a warning.
    #[arg(long, value_name = "DIR")]
    pub data: Option<PathBuf>,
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
pub struct UpArgs {
    /// The full-size study: 1000 evaluations and 5 seeds (instead of 400 and 3).
    #[arg(long)]
    pub full: bool,
    #[command(flatten)]
    pub study: StudyArgs,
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
