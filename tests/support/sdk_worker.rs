//! Workers of the Python evaluator SDK (worker/python) for the tests: `trot-evaluator`
//! processes from the venv deploy/python/ci-setup.sh makes, serving an evaluate function (the
//! pure-Python one in tests/python, or PyBullet's), their log kept in a file to read, killed
//! when dropped.

use super::{PATIENCE, Venv, repo_root, wait_for};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::Duration;
use trot_harness::Signal;

/// The pure-Python evaluator of tests/python/toy_evaluator.py, as `trot-evaluator` names it.
pub const TOY_EVALUATOR: &str = "toy_evaluator:evaluate";
/// The PyBullet evaluator of the SDK.
pub const PYBULLET_EVALUATOR: &str = "trot_evaluator.pybullet:evaluate";

/// The venv with the SDK and PyBullet installed, or `None` after saying the test is skipped
/// (under CI a missing venv fails the test instead).
pub fn sdk_venv() -> Option<PathBuf> {
    Venv::python("trot-evaluator and pybullet").find(|venv| {
        venv.join("bin/trot-evaluator").exists()
            && Command::new(venv.join("bin/python"))
                .args(["-c", "import trot_evaluator.pybullet"])
                .stderr(Stdio::null())
                .status()
                .is_ok_and(|s| s.success())
    })
}

/// The fingerprint the SDK derives from an evaluator's identity (asked of the SDK itself).
pub fn sdk_fingerprint(venv: &Path, evaluator: &str) -> String {
    let (module, function) = evaluator.split_once(':').expect("MODULE:FUNCTION");
    let script = format!(
        "import trot_evaluator, {module} as m\n\
         from trot_evaluator.worker import identity_of\n\
         print(trot_evaluator.fingerprint(identity_of(m.{function})))"
    );
    let output = Command::new(venv.join("bin/python"))
        .args(["-c", &script])
        .env("PYTHONPATH", repo_root().join("tests/python"))
        .output()
        .expect("running the venv's python");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    // The last line: importing PyBullet prints its build time first.
    let stdout = String::from_utf8(output.stdout).unwrap();
    stdout.lines().last().unwrap_or_default().trim().to_string()
}

/// Where a test's SDK workers run from: the venv, the coordinator they dial, and a temporary
/// folder holding their logs and the bundle cache they share (as workers on one machine share
/// theirs).
pub struct SdkFleet {
    venv: PathBuf,
    url: String,
    folder: tempfile::TempDir,
}

impl SdkFleet {
    pub fn new(venv: PathBuf, url: &str) -> SdkFleet {
        SdkFleet {
            venv,
            url: url.to_string(),
            folder: super::temp_dir(),
        }
    }

    /// The bundle cache of its workers.
    pub fn cache(&self) -> PathBuf {
        self.folder.path().join("cache")
    }

    /// Starts `trot-evaluator` serving `evaluator` as `name`, with more `args` and `env`; its
    /// log goes to NAME.log in the fleet's folder.
    pub fn start(
        &self,
        name: &str,
        evaluator: &str,
        args: &[&str],
        env: &[(&str, &str)],
    ) -> SdkWorker {
        let log = self.folder.path().join(format!("{name}.log"));
        let log_file = std::fs::File::create(&log).expect("the worker's log file");
        let child = Command::new(self.venv.join("bin/trot-evaluator"))
            .arg(evaluator)
            .args(["--coordinator", &self.url, "--name", name])
            .arg("--cache")
            .arg(self.cache())
            .args(args)
            .env("PYTHONPATH", repo_root().join("tests/python"))
            .envs(env.iter().copied())
            .current_dir(repo_root())
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(log_file)
            .spawn()
            .expect("starting trot-evaluator");
        SdkWorker {
            name: name.to_string(),
            log,
            child,
        }
    }
}

/// A running `trot-evaluator` process.
pub struct SdkWorker {
    pub name: String,
    /// Its stderr (its log).
    pub log: PathBuf,
    child: Child,
}

impl SdkWorker {
    /// What it has logged so far.
    /// Waits until the coordinator lists this worker, and returns its listing (as `trot
    /// workers --json` prints it). A worker that exits meanwhile (refused: another protocol
    /// version, a wrong token) fails the wait at once, with its log.
    pub fn wait_until_listed(&mut self, cluster: &super::Cluster) -> serde_json::Value {
        let name = self.name.clone();
        wait_for(&format!("worker {name} to join"), PATIENCE, || {
            if let Some(status) = self.child.try_wait().expect("waiting for it") {
                panic!(
                    "worker {name} exited ({status}) before joining:\n{}",
                    self.log_text()
                );
            }
            cluster
                .workers()
                .into_iter()
                .find(|w| w["name"] == name.as_str())
        })
    }

    pub fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// Asserts that its log holds `needle`, showing the log if not.
    pub fn assert_logged(&self, needle: &str) {
        let log = self.log_text();
        assert!(
            log.contains(needle),
            "no '{needle}' in the log of {}: {log}",
            self.name
        );
    }

    pub fn signal(&self, signal: Signal) {
        signal
            .send(self.child.id())
            .unwrap_or_else(|e| panic!("{signal} to {}: {e}", self.name));
    }

    /// Waits for it to exit; fails the test, showing its log, if it runs past `limit`.
    pub fn exit_within(&mut self, limit: Duration) -> ExitStatus {
        let what = format!("{} to exit (its log: {})", self.name, self.log.display());
        wait_for(&what, limit, || {
            self.child.try_wait().expect("waiting for it")
        })
    }
}

impl Drop for SdkWorker {
    fn drop(&mut self) {
        self.child.kill().ok();
        self.child.wait().ok();
    }
}
