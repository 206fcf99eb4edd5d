//! Support for the end-to-end tests: the real `trot` binary, and where the robots are.
//!
//! The tests are the `trot` package's integration tests (its Cargo.toml points here), so
//! cargo builds the very `trot` binary under test, in the tests' profile, and says where it
//! is (`CARGO_BIN_EXE_trot`).

#![allow(dead_code)] // each test file uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The path of the `trot` binary, built once per test process.
pub fn trot_binary() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_trot"))
}

/// Runs `trot` with `args` from the repository root and returns what it did.
pub fn trot(args: &[&str]) -> Output {
    Command::new(trot_binary())
        .args(args)
        .current_dir(repo_root())
        .output()
        .expect("running trot")
}

pub fn repo_root() -> PathBuf {
    // The tests belong to the `trot` package in coordinator/cli.
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `robots/urdf-assembly` (relative to the repository root) if the paper's robot is present
/// in `../shared` beside the repository; otherwise says the test is skipped. CI has it.
pub fn paper_robot() -> Option<&'static str> {
    let urdf = repo_root().join("../shared/robots/urdf-assembly/urdf-assembly.urdf");
    if urdf.exists() {
        Some("robots/urdf-assembly")
    } else {
        eprintln!("skipped: needs the paper's robot in ../shared beside the repository");
        None
    }
}

/// Asserts that a `trot` command was refused: exit code 3 (invalid input), a message
/// containing every `needle`, and no panic.
pub fn assert_refused(output: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(3), "{stderr}");
    for needle in needles {
        assert!(stderr.contains(needle), "no '{needle}' in: {stderr}");
    }
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// What the determinism contract covers in a run's status (`trot run get --json`): the best
/// gait and fitness, and each round's best so far, round best and whether it improved.
pub type RunResults = (
    serde_json::Value,
    serde_json::Value,
    Vec<(serde_json::Value, serde_json::Value, serde_json::Value)>,
);

pub fn results_of(run: &serde_json::Value) -> RunResults {
    let rounds = run["rounds"]
        .as_array()
        .expect("rounds")
        .iter()
        .map(|r| {
            (
                r["best_fitness"].clone(),
                r["round_best"].clone(),
                r["improved"].clone(),
            )
        })
        .collect();
    (
        run["best_gait"].clone(),
        run["best_fitness"].clone(),
        rounds,
    )
}

/// Stdout as JSON, or a panic that shows stderr.
pub fn json_of(output: &Output) -> serde_json::Value {
    assert!(
        output.status.success(),
        "trot failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("trot printed JSON")
}

/// A coordinator process on a free loopback port and the worker processes dialling it; every
/// process is killed when the cluster is dropped.
pub struct Cluster {
    pub url: String,
    /// Appended to every client command (a token file, a CA for TLS).
    pub client_args: Vec<String>,
    coordinator: std::process::Child,
    /// The extra `trot coordinator` arguments, kept for restarts.
    coordinator_args: Vec<String>,
    workers: Vec<std::process::Child>,
    _data: TempDir,
}

/// A temporary folder removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(label: &str) -> TempDir {
        static NEXT: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path =
            std::env::temp_dir().join(format!("trot-test-{label}-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&path).expect("a temporary folder");
        TempDir(path)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        std::fs::remove_dir_all(&self.0).ok();
    }
}

impl Cluster {
    /// Starts a coordinator and `workers` workers of one slot each.
    pub fn start(workers: usize) -> Cluster {
        Cluster::start_with(workers, &[])
    }

    /// The same, with extra `trot coordinator` arguments.
    pub fn start_with(workers: usize, coordinator_args: &[&str]) -> Cluster {
        Cluster::start_on("127.0.0.1:0", workers, coordinator_args)
    }

    /// The same, with the coordinator listening on `listen` (an address, port 0 for any).
    pub fn start_on(listen: &str, workers: usize, coordinator_args: &[&str]) -> Cluster {
        let data = TempDir::new("coordinator");
        let (coordinator, address) = spawn_coordinator(listen, &data.0, coordinator_args);
        let mut cluster = Cluster {
            url: format!("http://{address}"),
            client_args: Vec::new(),
            coordinator,
            coordinator_args: coordinator_args.iter().map(|a| a.to_string()).collect(),
            workers: Vec::new(),
            _data: data,
        };
        for _ in 0..workers {
            cluster.add_worker();
        }
        cluster
    }

    /// Kills the coordinator (SIGKILL) and starts a new one on the same address, with the same
    /// arguments.
    pub fn restart_coordinator(&mut self) {
        self.coordinator.kill().ok();
        self.coordinator.wait().ok();
        let address = self.url.trim_start_matches("http://").to_string();
        let args: Vec<&str> = self.coordinator_args.iter().map(String::as_str).collect();
        let (coordinator, _) = spawn_coordinator(&address, &self._data.0, &args);
        self.coordinator = coordinator;
    }

    /// Starts one more worker of one slot; returns its index.
    pub fn add_worker(&mut self) -> usize {
        self.add_worker_with(&[])
    }

    /// The same, with extra `trot worker` arguments.
    pub fn add_worker_with(&mut self, extra: &[&str]) -> usize {
        self.add_worker_via(&[], extra)
    }

    /// The same, started through the command `prefix` (such as `ip netns exec NAME`, which
    /// must exec the worker so that its process is the worker's).
    pub fn add_worker_via(&mut self, prefix: &[&str], extra: &[&str]) -> usize {
        let index = self.workers.len();
        let mut command = match prefix.split_first() {
            Some((program, args)) => {
                let mut command = Command::new(program);
                command.args(args).arg(trot_binary());
                command
            }
            None => Command::new(trot_binary()),
        };
        let child = command
            .args([
                "worker",
                "--coordinator",
                &self.url,
                "--slots",
                "1",
                "--name",
            ])
            .arg(worker_name(index))
            .args(extra)
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("starting a worker");
        self.workers.push(child);
        index
    }

    /// The coordinator's data folder.
    pub fn data_folder(&self) -> &Path {
        &self._data.0
    }

    /// Counts, in the coordinator's store, the evaluations and rounds committed for run `id`.
    pub fn stored(&self, id: &str) -> (u64, u64) {
        let store =
            rusqlite::Connection::open(self._data.0.join("trot.sqlite")).expect("the store");
        let count = |table: &str| -> u64 {
            store
                .query_row(
                    &format!("SELECT COUNT(*) FROM {table} WHERE run_id = ?1"),
                    [id],
                    |r| r.get::<_, i64>(0),
                )
                .expect("a count") as u64
        };
        (count("evaluations"), count("rounds"))
    }

    /// The workers connected now, as `trot workers --json` prints them.
    pub fn workers(&self) -> Vec<serde_json::Value> {
        let list = json_of(&self.client(&["workers", "--json"]));
        list.as_array().expect("a list of workers").clone()
    }

    /// Sends `signal` (a `kill` name: KILL, STOP, CONT, TERM) to worker `index`.
    pub fn signal_worker(&mut self, index: usize, signal: &str) {
        send_signal(self.workers[index].id(), signal);
        if signal == "KILL" {
            self.workers[index].wait().ok();
        }
    }

    /// Waits for worker `index` to exit and returns its exit code.
    pub fn worker_exit_code(&mut self, index: usize) -> Option<i32> {
        self.workers[index]
            .wait()
            .ok()
            .and_then(|status| status.code())
    }

    /// Sends SIGTERM to the coordinator and returns its exit code.
    pub fn terminate_coordinator(&mut self) -> Option<i32> {
        send_signal(self.coordinator.id(), "TERM");
        self.coordinator
            .wait()
            .ok()
            .and_then(|status| status.code())
    }

    /// Runs a `trot` client command against this cluster (`--coordinator` and `client_args`
    /// are appended).
    pub fn client(&self, args: &[&str]) -> Output {
        let mut all: Vec<&str> = args.to_vec();
        all.extend(["--coordinator", &self.url]);
        all.extend(self.client_args.iter().map(String::as_str));
        trot(&all)
    }

    /// Creates a run from `args` (after `run create`) and returns its id.
    pub fn create_run(&self, args: &[&str]) -> String {
        let mut all = vec!["run", "create"];
        all.extend_from_slice(args);
        let output = self.client(&all);
        assert!(
            output.status.success(),
            "run create failed: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        String::from_utf8(output.stdout).unwrap().trim().to_string()
    }

    /// The run's status as `trot run get --json` prints it.
    pub fn run_status(&self, id: &str) -> serde_json::Value {
        json_of(&self.client(&["run", "get", id, "--json"]))
    }

    /// Waits until run `id` has finished `round` rounds.
    pub fn wait_for_round(&self, id: &str, round: u64) {
        let reached = (0..2000).any(|_| {
            std::thread::sleep(std::time::Duration::from_millis(10));
            self.run_status(id)["round"].as_u64().unwrap() >= round
        });
        assert!(reached, "run {id} never reached round {round}");
    }

    /// Polls until the run has ended (or `timeout` passes) and returns its final status.
    pub fn wait_for_end(&self, id: &str, timeout: std::time::Duration) -> serde_json::Value {
        let started = std::time::Instant::now();
        loop {
            let status = self.run_status(id);
            let state = status["state"].as_str().unwrap_or_default().to_string();
            if ["succeeded", "failed", "cancelled"].contains(&state.as_str()) {
                return status;
            }
            assert!(
                started.elapsed() < timeout,
                "run {id} still {state} after {timeout:?}"
            );
            std::thread::sleep(std::time::Duration::from_millis(100));
        }
    }
}

/// The name worker `index` of a cluster joins with.
pub fn worker_name(index: usize) -> String {
    format!("test-worker-{index}")
}

/// The final statuses of runs of `specs` (each the arguments after `run create`), all run at
/// once on a fresh, undisturbed cluster of two workers: what a disturbed run must equal.
pub fn undisturbed(specs: &[Vec<&str>]) -> Vec<serde_json::Value> {
    let cluster = Cluster::start(2);
    let ids: Vec<String> = specs.iter().map(|spec| cluster.create_run(spec)).collect();
    ids.iter()
        .map(|id| {
            let run = cluster.wait_for_end(id, std::time::Duration::from_secs(120));
            assert_eq!(run["state"], "succeeded", "undisturbed run: {run}");
            run
        })
        .collect()
}

fn send_signal(pid: u32, signal: &str) {
    let status = Command::new("kill")
        .args([&format!("-{signal}"), &pid.to_string()])
        .status()
        .expect("running kill");
    assert!(status.success(), "kill -{signal} {pid} failed");
}

/// Starts `trot coordinator` listening on `listen`; returns it and the address it bound.
fn spawn_coordinator(listen: &str, data: &Path, extra: &[&str]) -> (std::process::Child, String) {
    use std::io::{BufRead, BufReader};
    let mut coordinator = Command::new(trot_binary())
        .args(["coordinator", "--listen", listen, "--data"])
        .arg(data)
        .args(extra)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("starting the coordinator");
    // It prints "trot coordinator listening on ADDR (...)" once bound.
    let stderr = coordinator.stderr.take().expect("coordinator stderr");
    let mut lines = BufReader::new(stderr).lines();
    let address = lines
        .by_ref()
        .map_while(Result::ok)
        .find_map(|line| {
            line.strip_prefix("trot coordinator listening on ")
                .and_then(|rest| rest.split_whitespace().next())
                .map(str::to_string)
        })
        .expect("the coordinator's address");
    // Keep draining its log so that it never blocks on a full pipe.
    std::thread::spawn(move || for _ in lines {});
    (coordinator, address)
}

impl Drop for Cluster {
    fn drop(&mut self) {
        for child in self.workers.iter_mut().chain([&mut self.coordinator]) {
            child.kill().ok();
            child.wait().ok();
        }
    }
}
