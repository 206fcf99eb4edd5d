//! A trot cluster on Docker Compose, as deploy/compose/ ships it: the image built by
//! deploy/container/build.sh from the binary under test, certificates made by `trot certs` and
//! the containers' share of them installed by deploy/compose/install-secrets.sh, a project of
//! its own (its own network and volume), and `trot` client commands run from the host against
//! it. Everything is removed when dropped.

use super::{PATIENCE, free_port, trot_binary, wait_until};
use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The tag the tests build the image under.
const IMAGE: &str = "trot:test";

pub struct Compose {
    project: String,
    port: u16,
    http_port: u16,
    /// What `trot certs` wrote: the operator's copy, whose CA and client token the host's
    /// clients use.
    certs: tempfile::TempDir,
    /// What install-secrets.sh gave the containers (compose.yaml's TROT_SECRETS).
    secrets: tempfile::TempDir,
    pub lease_timeout: &'static str,
}

impl Compose {
    /// Docker's engine and docker-compose, if this machine has them; otherwise the test
    /// skips ([`super::skip_unless`]: under CI, which has them, it fails).
    pub fn available() -> bool {
        let works = |program: &str, args: &[&str]| {
            Command::new(program)
                .args(args)
                .output()
                .is_ok_and(|o| o.status.success())
        };
        let available = works("docker", &["info"]) && works("docker-compose", &["version"]);
        super::skip_unless(available, "a running Docker engine and docker-compose")
    }

    /// Builds the image (once per test process) and makes the secrets as deploy/README.md
    /// says; nothing runs yet ([`Compose::up`]).
    pub fn new() -> Compose {
        build_image();
        let certs = super::temp_dir();
        let made = super::trot(&[
            "certs",
            "--out",
            certs.path().to_str().unwrap(),
            "--server-name",
            "localhost",
            "--server-name",
            "127.0.0.1",
            "--server-name",
            "coordinator",
        ]);
        assert!(made.status.success(), "trot certs: {made:?}");
        let secrets = super::temp_dir();
        let installed = Command::new(super::repo_root().join("deploy/compose/install-secrets.sh"))
            .arg(certs.path())
            .arg(secrets.path())
            .output()
            .expect("running deploy/compose/install-secrets.sh");
        assert!(
            installed.status.success(),
            "install-secrets.sh: {installed:?}"
        );
        Compose {
            project: format!("trot-test-{}-{}", std::process::id(), next_project()),
            port: free_port(),
            http_port: free_port(),
            certs,
            secrets,
            lease_timeout: "2",
        }
    }

    /// The files install-secrets.sh gave the containers, sorted.
    pub fn installed_secrets(&self) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(self.secrets.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    /// `docker-compose` on the project with `args`; fails the test if it fails.
    pub fn compose(&self, args: &[&str]) -> Output {
        let output = self
            .docker_compose(args)
            .output()
            .expect("running docker-compose");
        assert!(
            output.status.success(),
            "docker-compose {args:?}: {output:?}"
        );
        output
    }

    /// `docker-compose ARGS` on the project's file, with its settings in the environment.
    fn docker_compose(&self, args: &[&str]) -> Command {
        let mut command = Command::new("docker-compose");
        command
            .args(["-p", &self.project, "-f"])
            .arg(super::repo_root().join("deploy/compose/compose.yaml"))
            .args(args)
            .env("TROT_IMAGE", IMAGE)
            .env("TROT_PORT", self.port.to_string())
            .env("TROT_HTTP_PORT", self.http_port.to_string())
            .env("TROT_SECRETS", self.secrets.path())
            .env("TROT_LEASE_TIMEOUT", self.lease_timeout);
        command
    }

    /// Starts the coordinator and `workers` workers and waits for the coordinator to be healthy.
    pub fn up(&self, workers: usize) {
        self.compose(&["up", "-d", "--scale", &format!("worker={workers}")]);
        wait_until("the coordinator healthy from the host", PATIENCE, || {
            super::trot(&self.with_coordinator(&["health"], false))
                .status
                .success()
        });
    }

    /// `docker` with `args`; fails the test if it fails.
    pub fn docker(&self, args: &[&str]) -> Output {
        let output = Command::new("docker")
            .args(args)
            .output()
            .expect("running docker");
        assert!(output.status.success(), "docker {args:?}: {output:?}");
        output
    }

    /// The container of the `index`th (from 1) replica of `service`.
    pub fn container(&self, service: &str, index: usize) -> String {
        format!("{}_{service}_{index}", self.project)
    }

    /// The secrets mounted into `container` (under /run/secrets), sorted, as Docker lists its
    /// mounts.
    pub fn secrets_in(&self, container: &str) -> Vec<String> {
        let format = "{{range .Mounts}}{{println .Destination}}{{end}}";
        let output = self.docker(&["inspect", "--format", format, container]);
        let mut names: Vec<String> = String::from_utf8(output.stdout)
            .unwrap()
            .lines()
            .filter_map(|l| l.strip_prefix("/run/secrets/"))
            .map(str::to_string)
            .collect();
        names.sort();
        names
    }

    /// The project's own network.
    pub fn network(&self) -> String {
        format!("{}_default", self.project)
    }

    /// The coordinator's URL from the host.
    pub fn url(&self) -> String {
        format!("https://127.0.0.1:{}", self.port)
    }

    /// The coordinator's HTTP port (metrics, dashboard) from the host.
    pub fn http_url(&self) -> String {
        format!("https://127.0.0.1:{}", self.http_port)
    }

    /// `args` followed by the options that reach the coordinator from the host: its URL, the
    /// CA, and (with `token`) the client token.
    pub fn with_coordinator(&self, args: &[&str], token: bool) -> Vec<String> {
        let mut all: Vec<String> = args.iter().map(|a| a.to_string()).collect();
        all.extend(["--coordinator".into(), self.url()]);
        all.extend(["--tls-ca".into(), self.secret("ca.pem")]);
        if token {
            all.extend(["--token-file".into(), self.secret("client-token")]);
        }
        all
    }

    /// A `trot` client command against the coordinator.
    pub fn client(&self, args: &[&str]) -> Output {
        super::trot(&self.with_coordinator(args, true))
    }

    /// The path of `name` in the folder `trot certs` wrote (the host's copy).
    pub fn secret(&self, name: &str) -> String {
        self.certs.path().join(name).to_string_lossy().into_owned()
    }

    /// Where the coordinator's named volume keeps its files on this host.
    pub fn data_folder(&self) -> PathBuf {
        let volume = format!("{}_trot-data", self.project);
        let output = self.docker(&["volume", "inspect", "--format", "{{.Mountpoint}}", &volume]);
        PathBuf::from(String::from_utf8(output.stdout).unwrap().trim())
    }
}

impl Drop for Compose {
    fn drop(&mut self) {
        let _ = self
            .docker_compose(&["down", "--volumes", "--timeout", "1"])
            .output();
    }
}

/// A number for each project this test process starts, so that their names differ.
fn next_project() -> usize {
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

/// Builds the image from the binary under test with deploy/container/build.sh, once per test
/// process (the tests that use it may run at once).
fn build_image() {
    static BUILT: OnceLock<()> = OnceLock::new();
    BUILT.get_or_init(|| {
        let built = Command::new(super::repo_root().join("deploy/container/build.sh"))
            .arg(IMAGE)
            .env("TROT_BINARY", trot_binary())
            .output()
            .expect("running deploy/container/build.sh");
        assert!(built.status.success(), "building the image: {built:?}");
    });
}
