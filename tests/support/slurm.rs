//! Jobs of deploy/slurm/trot.sbatch on a real Slurm (the one deploy/slurm/ci-setup.sh starts):
//! submitted with sbatch running the `trot` under test, their state read back with scontrol,
//! signalled with scancel, and `trot` client commands against the coordinator a job serves.

use super::{json_of, repo_root, trot, trot_binary, wait_for};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

/// Whether this machine has Slurm's commands; otherwise the test skips
/// ([`super::skip_unless`]). CI runs deploy/slurm/ci-setup.sh first, so it has them and a
/// cluster that answers, and there a missing Slurm fails the test.
pub fn slurm_available() -> bool {
    let available = Command::new("sbatch")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    super::skip_unless(
        available,
        "Slurm (sbatch); deploy/slurm/ci-setup.sh installs and starts it",
    )
}

/// A job folder (FOLDER of trot.sbatch) and the jobs submitted on it.
pub struct JobFolder {
    pub path: PathBuf,
}

/// A job's state as scontrol says it once the job has ended.
#[derive(Debug)]
pub struct Ended {
    /// COMPLETED, FAILED, CANCELLED, TIMEOUT...
    pub state: String,
    /// The script's exit status (`ExitCode=STATUS:SIGNAL`).
    pub exit_code: String,
    /// What the job printed (its --output file).
    pub output: String,
}

/// Job states after which scontrol says nothing more.
const ENDED: [&str; 8] = [
    "COMPLETED",
    "FAILED",
    "CANCELLED",
    "TIMEOUT",
    "NODE_FAIL",
    "PREEMPTED",
    "OUT_OF_MEMORY",
    "BOOT_FAIL",
];

impl JobFolder {
    /// Makes the folder `path`: Slurm writes the jobs' output there, and a job whose output
    /// file cannot be opened does not start.
    pub fn new(path: PathBuf) -> JobFolder {
        std::fs::create_dir_all(&path).expect("making the job folder");
        JobFolder { path }
    }

    /// Submits trot.sbatch on this folder for the study `study` (`trot study` arguments,
    /// separated by spaces), each worker with `cpus` slots; returns the job id.
    pub fn submit(&self, study: &str, cpus: u32) -> String {
        let output = Command::new("sbatch")
            .arg("--parsable")
            .arg(format!("--cpus-per-task={cpus}"))
            .arg(format!("--output={}/slurm-%j.out", self.path.display()))
            .arg(repo_root().join("deploy/slurm/trot.sbatch"))
            .arg(&self.path)
            .args(study.split_whitespace())
            .env("TROT", trot_binary())
            .output()
            .expect("running sbatch");
        assert!(output.status.success(), "sbatch: {output:?}");
        let id = String::from_utf8(output.stdout).unwrap();
        // --parsable prints `ID` or `ID;CLUSTER`.
        id.trim().split(';').next().unwrap().to_string()
    }

    /// Waits for job `id` to end, within `timeout`.
    pub fn wait_for_end(&self, id: &str, timeout: Duration) -> Ended {
        let (state, exit_code) = wait_for(&format!("job {id} to end"), timeout, || {
            let fields = job_fields(id);
            let state = field(&fields, "JobState")?;
            ENDED
                .contains(&state.as_str())
                .then(|| (state, field(&fields, "ExitCode").unwrap_or_default()))
        });
        Ended {
            state,
            exit_code,
            output: self.output_of(id),
        }
    }

    /// What job `id` has printed so far.
    pub fn output_of(&self, id: &str) -> String {
        std::fs::read_to_string(self.path.join(format!("slurm-{id}.out"))).unwrap_or_default()
    }

    /// The URL of the coordinator job `id` serves, once it has said so; fails the test if the
    /// job ends first.
    pub fn coordinator_url(&self, id: &str, timeout: Duration) -> String {
        let file = self.path.join("coordinator");
        wait_for(
            &format!("job {id}'s coordinator to be ready"),
            timeout,
            || {
                let state = field(&job_fields(id), "JobState").unwrap_or_default();
                assert!(
                    !ENDED.contains(&state.as_str()),
                    "job {id} ended {state} before its coordinator was ready: {}",
                    self.output_of(id)
                );
                Some(std::fs::read_to_string(&file).ok()?.trim().to_string())
            },
        )
    }

    /// A `trot` client command against the coordinator at `url`, with the job's CA and
    /// client token.
    pub fn client(&self, url: &str, args: &[&str]) -> Output {
        let mut all: Vec<String> = args.iter().map(|a| a.to_string()).collect();
        all.extend(["--coordinator".into(), url.into()]);
        all.extend(["--tls-ca".into(), self.cert("ca.pem")]);
        all.extend(["--token-file".into(), self.cert("client-token")]);
        trot(&all)
    }

    /// `trot ARGS --json` against the job's coordinator as JSON, or None while it does not
    /// answer.
    pub fn answer(&self, url: &str, args: &[&str]) -> Option<serde_json::Value> {
        let output = self.client(url, args);
        output.status.success().then(|| json_of(&output))
    }

    /// The folder the job copies its store to.
    pub fn backup(&self) -> PathBuf {
        self.path.join("store")
    }

    /// The study's report folder.
    pub fn report(&self) -> PathBuf {
        self.path.join("report")
    }

    /// The path of `name` in the job folder's `certs/`.
    pub fn cert(&self, name: &str) -> String {
        self.path
            .join("certs")
            .join(name)
            .to_string_lossy()
            .into_owned()
    }
}

/// Sends `signal` to the batch shell of job `id` alone, as `--signal=B:SIGNAL@TIME` does
/// before the job's time limit.
pub fn signal_batch_shell(id: &str, signal: &str) {
    let output = Command::new("scancel")
        .args(["--batch", &format!("--signal={signal}"), id])
        .output()
        .expect("running scancel");
    assert!(output.status.success(), "scancel: {output:?}");
}

/// Requeues job `id` as a preemption or an administrator does: Slurm sends SIGTERM to all its
/// processes and, once they have ended, starts it again.
pub fn requeue(id: &str) {
    let output = Command::new("scontrol")
        .args(["requeue", id])
        .output()
        .expect("running scontrol");
    assert!(output.status.success(), "scontrol requeue: {output:?}");
}

/// `scontrol show job -o ID`'s KEY=VALUE fields; none once Slurm has forgotten the job.
fn job_fields(id: &str) -> Vec<(String, String)> {
    let output = Command::new("scontrol")
        .args(["show", "job", "-o", id])
        .output()
        .expect("running scontrol");
    String::from_utf8_lossy(&output.stdout)
        .split_whitespace()
        .filter_map(|pair| {
            let (key, value) = pair.split_once('=')?;
            Some((key.to_string(), value.to_string()))
        })
        .collect()
}

fn field(fields: &[(String, String)], key: &str) -> Option<String> {
    fields
        .iter()
        .find(|(k, _)| k == key)
        .map(|(_, v)| v.clone())
}

/// Restores the backup in `from` into the new data folder `data` with `trot store restore`.
pub fn restore_backup(from: &Path, data: &Path) {
    let output = trot(&[
        "store",
        "restore",
        "--from",
        from.to_str().unwrap(),
        "--data",
        data.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "trot store restore: {output:?}");
}
