//! Support for the end-to-end tests: the real `trot` binary and what it prints, where the
//! robots are, and (in the submodules) clusters of it, bounded waits and the one rule for a
//! test that needs what a machine may lack ([`skip_unless`]: skipped here, a failure under CI).
//!
//! The tests are the `trot` package's integration tests (its Cargo.toml points here), so
//! cargo builds the very `trot` binary under test, in the tests' profile, and says where it
//! is (`CARGO_BIN_EXE_trot`).

mod cluster;
mod compose;
mod curl;
mod raw_worker;
mod sdk_worker;
mod skip;
mod slurm;
mod venv;
mod wait;

pub use cluster::{
    Cluster, assert_equal_to_twins, coordinator, counts_of, stored_in, undisturbed, worker_name,
};
pub use compose::Compose;
pub use curl::curl_get;
pub use raw_worker::{Answer, RawWorker, plausible_outcome};
pub use sdk_worker::{
    PYBULLET_EVALUATOR, SdkFleet, SdkWorker, TOY_EVALUATOR, sdk_fingerprint, sdk_venv,
};
pub use skip::{skip, skip_unless};
pub use slurm::{Ended, JobFolder, requeue, restore_backup, signal_batch_shell, slurm_available};
pub use venv::Venv;
pub use wait::{finish_within, output_within, wait_for, wait_until, within};

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

/// How long a test's run or study (or one of its waits) may take.
pub const PATIENCE: Duration = Duration::from_secs(120);

/// The options of `trot run create` for a tiny run: two evaluations in one round of two
/// candidates, of 1 s episodes.
pub const TINY_RUN: &str = "--evaluations 2 --candidates 2 --duration 1";

/// The path of the `trot` binary, built once per test process.
pub fn trot_binary() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_trot"))
}

/// Runs `trot` with `args` from the repository root and returns what it did.
pub fn trot<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Output {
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
/// in `../shared` beside the repository; otherwise the test skips ([`skip_unless`]: under CI,
/// which has it, it fails).
pub fn paper_robot() -> Option<&'static str> {
    let urdf = repo_root().join("../shared/robots/urdf-assembly/urdf-assembly.urdf");
    skip_unless(
        urdf.exists(),
        "the paper's robot in ../shared beside the repository",
    )
    .then_some("robots/urdf-assembly")
}

/// Whether `tool` runs here (`tool --version` succeeds); without it the test skips, saying
/// that `installs` installs it ([`skip_unless`]: under CI it fails).
pub fn have(tool: &str, installs: &str) -> bool {
    let found = Command::new(tool)
        .arg("--version")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    skip_unless(found, format_args!("{tool} ({installs} installs it)"))
}

/// Whether the tests that hold output in files (tests/golden/, docs/cli.md) rewrite them from
/// what `trot` prints now instead of comparing (`TROT_BLESS=1`); CI leaves it unset, so that a
/// change of output fails.
pub fn bless() -> bool {
    std::env::var_os("TROT_BLESS").is_some_and(|v| v == "1")
}

/// Every round's strategy state, as `trot run get --json` shows it.
pub fn strategy_states(run: &serde_json::Value) -> Vec<serde_json::Value> {
    run["rounds"]
        .as_array()
        .expect("rounds")
        .iter()
        .map(|round| round["strategy_state"].clone())
        .collect()
}

/// Stdout of a `trot` command that succeeded; a panic showing its stdout and stderr if it
/// did not.
pub fn stdout_of(output: &Output) -> String {
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    assert!(
        output.status.success(),
        "trot failed ({}): {stdout}{}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    stdout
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

/// Asserts that a call was refused as INVALID_ARGUMENT with a message containing every
/// `needle`.
pub fn assert_invalid_argument(status: &tonic::Status, needles: &[&str]) {
    assert_eq!(
        status.code(),
        tonic::Code::InvalidArgument,
        "{}",
        status.message()
    );
    for needle in needles {
        assert!(
            status.message().contains(needle),
            "no '{needle}' in {}",
            status.message()
        );
    }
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

/// The id of the study that `trot study` announces on stderr (`study ID ...`).
pub fn study_id(stderr: &[u8]) -> String {
    let stderr = String::from_utf8_lossy(stderr);
    stderr
        .lines()
        .find_map(|l| l.strip_prefix("study ")?.split_whitespace().next())
        .unwrap_or_else(|| panic!("no study id in: {stderr}"))
        .to_string()
}

/// A port free on the host's loopback now, for a process that must be told its port (it has no
/// listen file for it). Another process could take the port in between: the process told it
/// then fails to start, saying so.
pub fn free_port() -> u16 {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("a free port");
    listener.local_addr().expect("its address").port()
}

/// A runtime for one test's own gRPC calls.
pub fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Runtime::new().expect("a tokio runtime")
}

/// A TrotService client of the coordinator at `url` (plaintext, no token), that may send
/// messages as large as the coordinator takes.
pub async fn grpc_client(
    url: &str,
) -> trot_proto::trot_service_client::TrotServiceClient<tonic::transport::Channel> {
    trot_proto::trot_service_client::TrotServiceClient::connect(url.to_string())
        .await
        .expect("connecting to the coordinator")
        .max_encoding_message_size(trot_proto::limits::MAX_MESSAGE_BYTES)
}

/// A temporary folder, removed when dropped.
pub fn temp_dir() -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix("trot-test-")
        .tempdir()
        .expect("a temporary folder")
}
