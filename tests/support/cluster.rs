//! Clusters for the tests: a ready coordinator process of the `trot` under test and worker
//! processes dialling it, started by the cluster harness (trot-harness) and driven from the
//! tests' threads, with the client commands and store counts the tests check.

use super::{PATIENCE, json_of, trot, trot_binary, wait_for, wait_until};
use std::path::Path;
use std::process::Output;
use std::time::{Duration, Instant};
use trot_harness::{CoordinatorConfig, Signal, WorkerConfig};

/// A coordinator of the `trot` under test, on a free loopback port with a temporary data
/// folder: the configuration [`Cluster::start_from`] takes.
pub fn coordinator() -> CoordinatorConfig {
    CoordinatorConfig::new(trot_binary())
}

/// A cluster started by the harness (trot-harness): a ready coordinator process and the worker
/// processes dialling it, driven from the tests' threads; every process is killed when the
/// cluster is dropped.
pub struct Cluster {
    pub url: String,
    /// Appended to every client command (a token file, a CA for TLS).
    pub client_args: Vec<String>,
    harness: trot_harness::Cluster,
    /// Drives the harness's processes; dropped after them.
    runtime: tokio::runtime::Runtime,
}

impl Cluster {
    /// A run of `spec` on a new cluster of `workers` whose coordinator is restarted once the
    /// run has finished `round` rounds: asserted to come back running before its last round
    /// (`rounds`) and to end succeeded. Returns the cluster (for its store), the run's id and
    /// its final status, for a test to compare with the run's undisturbed twin.
    pub fn run_across_a_restart(
        workers: usize,
        spec: &str,
        round: u64,
        rounds: u64,
    ) -> (Cluster, String, serde_json::Value) {
        let mut cluster = Cluster::start(workers);
        let id = cluster.create_run(spec);
        cluster.wait_for_round(&id, round);
        cluster.restart_coordinator();
        let reloaded = cluster.run_status(&id);
        assert_eq!(reloaded["state"], "running", "did not resume: {reloaded}");
        assert!(reloaded["round"].as_u64().unwrap() < rounds, "{reloaded}");
        let run = cluster.wait_for_end(&id, PATIENCE);
        assert_eq!(run["state"], "succeeded", "{run}");
        (cluster, id, run)
    }

    /// Starts a coordinator and `workers` workers of one slot each.
    pub fn start(workers: usize) -> Cluster {
        Cluster::start_with(workers, &[])
    }

    /// The same, with extra `trot coordinator` arguments.
    pub fn start_with(workers: usize, coordinator_args: &[&str]) -> Cluster {
        Cluster::start_from(
            coordinator().args(coordinator_args.iter().copied()),
            workers,
        )
    }

    /// The same, with a coordinator of `config` (another address, TLS).
    pub fn start_from(config: CoordinatorConfig, workers: usize) -> Cluster {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .expect("a runtime for the harness");
        let harness = runtime
            .block_on(trot_harness::Cluster::start(config))
            .unwrap_or_else(|e| panic!("starting the coordinator: {e}"));
        let mut cluster = Cluster {
            url: harness.url().to_string(),
            client_args: Vec::new(),
            harness,
            runtime,
        };
        for _ in 0..workers {
            cluster.add_worker();
        }
        cluster
    }

    /// Kills the coordinator (SIGKILL) and starts a new one on the same address, with the same
    /// arguments; returns once it is ready.
    pub fn restart_coordinator(&mut self) {
        self.runtime
            .block_on(self.harness.restart_coordinator())
            .unwrap_or_else(|e| panic!("restarting the coordinator: {e}"));
    }

    /// Starts one more worker of one slot; returns its index.
    pub fn add_worker(&mut self) -> usize {
        self.add_worker_with(&[])
    }

    /// The same, with extra `trot worker` arguments.
    pub fn add_worker_with(&mut self, extra: &[&str]) -> usize {
        self.add_worker_via(&[], extra)
    }

    /// Starts a worker that cannot store the robots it is sent, so that every task it takes
    /// fails as its fault: its cache folder (under `caches`) is replaced by a file once the
    /// worker has joined (after it checked the folder at start-up, which a file would fail).
    pub fn add_worker_unable_to_cache(&mut self, caches: &Path) -> usize {
        let cache = caches.join(self.harness.workers().len().to_string());
        let index = self.add_worker_with(&["--cache", cache.to_str().expect("a UTF-8 path")]);
        let name = worker_name(index);
        wait_until("the worker to join", PATIENCE, || {
            self.workers().iter().any(|w| w["name"] == name.as_str())
        });
        std::fs::remove_dir(&cache).expect("removing the cache folder");
        std::fs::write(&cache, "not a folder").expect("a file in its place");
        index
    }

    /// Starts a worker of `slots` slots that passes for another build: its determinism
    /// fingerprint is perturbed by `salt` (the test-only `TROT_TEST_PERTURB_FINGERPRINT`), its
    /// episodes are not. Returns its index.
    pub fn add_worker_of_another_build(&mut self, salt: &str, slots: u32) -> usize {
        let config = WorkerConfig::new(worker_name(self.harness.workers().len()), slots)
            .env(trot_worker::fingerprint::PERTURB_ENV, salt);
        self.add_worker_from(&config)
    }

    /// The same, started through the command `prefix` (such as `ip netns exec NAME`, which
    /// must exec the worker so that its process is the worker's).
    pub fn add_worker_via(&mut self, prefix: &[&str], extra: &[&str]) -> usize {
        let config = WorkerConfig::new(worker_name(self.harness.workers().len()), 1)
            .args(extra.iter().copied())
            .prefix(prefix.iter().copied());
        self.add_worker_from(&config)
    }

    /// Starts the worker `config`; returns its index.
    pub fn add_worker_from(&mut self, config: &WorkerConfig) -> usize {
        let _guard = self.runtime.enter();
        self.harness
            .add_worker(config)
            .unwrap_or_else(|e| panic!("starting a worker: {e}"))
    }

    /// The URL of the coordinator's HTTP port (it must have been started with
    /// `CoordinatorConfig::http`).
    pub fn http_url(&self) -> String {
        self.harness
            .http_url()
            .expect("a coordinator started with its HTTP port")
    }

    /// The address of worker `index`'s metrics port (started with `WorkerConfig::metrics`).
    pub fn worker_metrics_address(&mut self, index: usize) -> std::net::SocketAddr {
        self.runtime
            .block_on(self.harness.worker_metrics_address(index))
            .unwrap_or_else(|e| panic!("{e}"))
    }

    /// The coordinator's data folder.
    pub fn data_folder(&self) -> &Path {
        self.harness.data_folder()
    }

    /// Counts, in the coordinator's store, the evaluations and rounds committed for run `id`.
    pub fn stored(&self, id: &str) -> (u64, u64) {
        stored_in(self.data_folder(), id)
    }

    /// Counts, in the coordinator's store, the evaluations of run `id` that failed (that have
    /// an error instead of a fitness).
    pub fn failed_evaluations(&self, id: &str) -> u64 {
        self.count_stored(
            "SELECT COUNT(*) FROM evaluations WHERE run_id = ?1 AND error IS NOT NULL",
            [id],
        )
    }

    /// The count that `query`, given `params`, finds in the coordinator's store.
    fn count_stored(&self, query: &str, params: impl rusqlite::Params) -> u64 {
        count_in(self.data_folder(), query, params)
    }

    /// The workers connected now, as `trot workers --json` prints them.
    pub fn workers(&self) -> Vec<serde_json::Value> {
        let list = json_of(&self.client(&["workers", "--json"]));
        list.as_array().expect("a list of workers").clone()
    }

    /// Sends `signal` to worker `index`; after SIGKILL, waits until it is gone.
    pub fn signal_worker(&mut self, index: usize, signal: Signal) {
        self.runtime
            .block_on(self.harness.signal_worker(index, signal))
            .unwrap_or_else(|e| panic!("{signal} to worker {index}: {e}"));
    }

    /// Waits for worker `index` to exit and returns its exit code.
    pub fn worker_exit_code(&mut self, index: usize) -> Option<i32> {
        self.runtime
            .block_on(self.harness.wait_for_worker(index))
            .unwrap_or_else(|e| panic!("waiting for worker {index}: {e}"))
            .code()
    }

    /// Sends `signal` to worker `index` and waits for it to exit; returns its exit code and the
    /// time it took. Fails the test if it is still running after `limit`.
    pub fn stop_worker_within(
        &mut self,
        index: usize,
        signal: Signal,
        limit: Duration,
    ) -> (Option<i32>, Duration) {
        let started = Instant::now();
        self.signal_worker(index, signal);
        let exited = self.runtime.block_on(async {
            tokio::time::timeout(limit, self.harness.wait_for_worker(index)).await
        });
        let status = exited
            .unwrap_or_else(|_| panic!("worker {index} still running {limit:?} after {signal}"))
            .unwrap_or_else(|e| panic!("waiting for worker {index}: {e}"));
        (status.code(), started.elapsed())
    }

    /// Sends SIGTERM to the coordinator and returns its exit code; fails the test if it is
    /// still running after [`STOP_PATIENCE`].
    pub fn terminate_coordinator(&mut self) -> Option<i32> {
        self.terminate_coordinator_within(STOP_PATIENCE).0
    }

    /// Sends SIGTERM to the coordinator and waits for it to exit; returns its exit code and the
    /// time it took. Fails the test if it is still running after `limit`.
    pub fn terminate_coordinator_within(&mut self, limit: Duration) -> (Option<i32>, Duration) {
        let started = Instant::now();
        let exited = self.runtime.block_on(async {
            tokio::time::timeout(limit, self.harness.terminate_coordinator()).await
        });
        let status = exited
            .unwrap_or_else(|_| panic!("the coordinator still running {limit:?} after SIGTERM"))
            .unwrap_or_else(|e| panic!("terminating the coordinator: {e}"));
        (status.code(), started.elapsed())
    }

    /// Evaluations of run `id` stored with more than one attempt: tasks that were issued
    /// again after a worker failed, was lost or fell silent.
    pub fn reissued(&self, id: &str) -> u64 {
        self.count_stored(
            "SELECT COUNT(*) FROM evaluations WHERE run_id = ?1 AND attempts != 1",
            [id],
        )
    }

    /// Evaluations of run `id` stored with the workers that confirmed them (a verified run's),
    /// none of them named `not`.
    pub fn confirmed_without(&self, id: &str, not: &str) -> u64 {
        self.count_stored(
            "SELECT COUNT(*) FROM evaluations WHERE run_id = ?1 AND confirmed_by IS NOT NULL
             AND ',' || confirmed_by || ',' NOT LIKE '%,' || ?2 || ',%'",
            [id, not],
        )
    }

    /// Evaluations of run `id` stored as done by the worker named `worker`.
    pub fn stored_by(&self, id: &str, worker: &str) -> u64 {
        self.count_stored(
            "SELECT COUNT(*) FROM evaluations WHERE run_id = ?1 AND worker = ?2",
            [id, worker],
        )
    }

    /// Runs a `trot` client command against this cluster (`--coordinator` and `client_args`
    /// are appended).
    pub fn client(&self, args: &[&str]) -> Output {
        let mut all: Vec<&str> = args.to_vec();
        all.extend(["--coordinator", &self.url]);
        all.extend(self.client_args.iter().map(String::as_str));
        trot(&all)
    }

    /// Starts a `trot` client command against this cluster, as [`Cluster::client`] runs one,
    /// without waiting for it: its output is piped, for [`super::finish_within`].
    pub fn spawn_client(&self, args: &[&str]) -> std::process::Child {
        std::process::Command::new(trot_binary())
            .args(args)
            .args(["--coordinator", &self.url])
            .args(&self.client_args)
            .current_dir(super::repo_root())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("starting a trot client")
    }

    /// Runs `trot run create` with `spec`, its options written as on a command line
    /// (separated by spaces), and returns what it did, refused or not.
    pub fn try_create_run(&self, spec: &str) -> Output {
        let mut all = vec!["run", "create"];
        all.extend(spec.split_whitespace());
        self.client(&all)
    }

    /// Creates a run of `spec` (as [`Cluster::try_create_run`] takes it) and returns its id.
    pub fn create_run(&self, spec: &str) -> String {
        let output = self.try_create_run(spec);
        assert!(
            output.status.success(),
            "run create failed: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        String::from_utf8(output.stdout).unwrap().trim().to_string()
    }

    /// Runs `trot study split` with `budget` (its options, separated by spaces), followed to
    /// its report in `report`, and returns what it did.
    pub fn split_study(&self, budget: &str, report: &Path) -> Output {
        let mut all = vec!["study", "split"];
        all.extend(budget.split_whitespace());
        all.extend(["--out", report.to_str().expect("a UTF-8 path")]);
        self.client(&all)
    }

    /// Asserts that the coordinator holds no run: `trot run list --json` prints `[]`.
    pub fn assert_no_runs(&self) {
        assert_eq!(
            json_of(&self.client(&["run", "list", "--json"])),
            serde_json::json!([])
        );
    }

    /// The run's status as `trot run get --json` prints it.
    pub fn run_status(&self, id: &str) -> serde_json::Value {
        json_of(&self.client(&["run", "get", id, "--json"]))
    }

    /// Waits until run `id` has finished `round` rounds.
    pub fn wait_for_round(&self, id: &str, round: u64) {
        wait_until(
            &format!("run {id} to reach round {round}"),
            ROUND_PATIENCE,
            || self.run_status(id)["round"].as_u64().unwrap() >= round,
        );
    }

    /// Waits until the run has ended (or `timeout` passes) and returns its final status.
    pub fn wait_for_end(&self, id: &str, timeout: Duration) -> serde_json::Value {
        wait_for(&format!("run {id} to end"), timeout, || {
            let status = self.run_status(id);
            let state = status["state"].as_str().unwrap_or_default();
            ["succeeded", "failed", "cancelled"]
                .contains(&state)
                .then_some(status)
        })
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        // Every process gone before the data folder is removed.
        if let Err(e) = self.runtime.block_on(self.harness.kill()) {
            eprintln!("stopping the cluster: {e}");
        }
    }
}

/// How long a coordinator may take to exit after SIGTERM in [`Cluster::terminate_coordinator`].
const STOP_PATIENCE: Duration = Duration::from_secs(30);

/// How long one round may take in [`Cluster::wait_for_round`].
const ROUND_PATIENCE: Duration = Duration::from_secs(60);

/// The name worker `index` of a cluster joins with.
pub fn worker_name(index: usize) -> String {
    format!("test-worker-{index}")
}

/// The final statuses of runs of `specs` (each as [`Cluster::create_run`] takes it), all run at
/// once on a fresh, undisturbed cluster of two workers: what a disturbed run must equal.
pub fn undisturbed(specs: &[&str]) -> Vec<serde_json::Value> {
    let cluster = Cluster::start(2);
    let ids: Vec<String> = specs.iter().map(|spec| cluster.create_run(spec)).collect();
    ids.iter()
        .map(|id| {
            let run = cluster.wait_for_end(id, PATIENCE);
            assert_eq!(run["state"], "succeeded", "undisturbed run: {run}");
            run
        })
        .collect()
}

/// Asserts that each of `runs` (final statuses, as `trot run get --json` prints them)
/// succeeded equal to its twin, the run of the same index in `twins` (as [`undisturbed`] gives
/// them), with its every evaluation and round stored once in the data folder `data`; returns
/// the evaluations stored.
pub fn assert_equal_to_twins(
    runs: &[serde_json::Value],
    twins: &[serde_json::Value],
    data: &Path,
) -> u64 {
    assert_eq!(runs.len(), twins.len(), "runs and twins");
    let mut stored = 0;
    for (run, twin) in runs.iter().zip(twins) {
        let id = run["id"].as_str().expect("a run id");
        assert_eq!(run["state"], "succeeded", "{run}");
        assert_eq!(
            super::results_of(run),
            super::results_of(twin),
            "run {id} differs from its twin"
        );
        assert_eq!(
            stored_in(data, id),
            counts_of(twin),
            "run {id}: stored once each"
        );
        stored += stored_in(data, id).0;
    }
    stored
}

/// A run's evaluations and rounds (round 0 included) as its status counts them: what
/// [`Cluster::stored`] must find for a run that ends as this one did.
pub fn counts_of(run: &serde_json::Value) -> (u64, u64) {
    let evaluations = run["evaluations_done"].as_u64().expect("evaluations_done");
    let rounds = run["total_rounds"].as_u64().expect("total_rounds") + 1;
    (evaluations, rounds)
}

/// Counts, in the store of the data folder `data`, the evaluations and rounds committed for
/// run `id`.
pub fn stored_in(data: &Path, id: &str) -> (u64, u64) {
    let count = |table: &str| {
        count_in(
            data,
            &format!("SELECT COUNT(*) FROM {table} WHERE run_id = ?1"),
            [id],
        )
    };
    (count("evaluations"), count("rounds"))
}

/// The count that `query`, given `params`, finds in the store of the data folder `data`.
fn count_in(data: &Path, query: &str, params: impl rusqlite::Params) -> u64 {
    let store = rusqlite::Connection::open(data.join("trot.sqlite")).expect("the store");
    store
        .query_row(query, params, |r| r.get::<_, i64>(0))
        .expect("a count") as u64
}
