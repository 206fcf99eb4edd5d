//! A trot cluster on Docker Compose, as deploy/compose/ ships it: the image built by
//! deploy/container/build.sh from the binary under test, secrets made by `trot certs`, a
//! project of its own (its own network and volume), and `trot` client commands run from the
//! host against it. Everything is removed when dropped.

use super::{PATIENCE, free_port, trot_binary, wait_until};
use std::path::PathBuf;
use std::process::{Command, Output};

/// The tag the tests build the image under.
const IMAGE: &str = "trot:test";
/// The image's user, who must be able to read the secrets.
const IMAGE_USER: u32 = 10001;

pub struct Compose {
    project: String,
    port: u16,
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

    /// Builds the image and makes the secrets; nothing runs yet ([`Compose::up`]).
    pub fn new() -> Compose {
        let built = Command::new(super::repo_root().join("deploy/container/build.sh"))
            .arg(IMAGE)
            .env("TROT_BINARY", trot_binary())
            .output()
            .expect("running deploy/container/build.sh");
        assert!(built.status.success(), "building the image: {built:?}");
        let secrets = super::temp_dir();
        let certs = super::trot(&[
            "certs",
            "--out",
            secrets.path().to_str().unwrap(),
            "--server-name",
            "localhost",
            "--server-name",
            "127.0.0.1",
            "--server-name",
            "coordinator",
        ]);
        assert!(certs.status.success(), "trot certs: {certs:?}");
        // Compose's file secrets are bind mounts with the host's owner and mode: the image's
        // user owns them, this (root) process still reads them.
        for entry in std::fs::read_dir(secrets.path()).unwrap() {
            let path = entry.unwrap().path();
            std::os::unix::fs::chown(&path, Some(IMAGE_USER), None).unwrap();
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o640)).unwrap();
        }
        Compose {
            project: format!("trot-test-{}", std::process::id()),
            port: free_port(),
            secrets,
            lease_timeout: "2",
        }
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

    /// The project's own network.
    pub fn network(&self) -> String {
        format!("{}_default", self.project)
    }

    /// The coordinator's URL from the host.
    pub fn url(&self) -> String {
        format!("https://127.0.0.1:{}", self.port)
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

    fn secret(&self, name: &str) -> String {
        self.secrets
            .path()
            .join(name)
            .to_string_lossy()
            .into_owned()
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
