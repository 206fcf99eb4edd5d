//! A `trot worker` process dialling a cluster's coordinator: how to start it
//! ([`WorkerConfig`]) and the running process ([`WorkerProcess`]). Its log is discarded unless
//! given a file. Asked to, it serves its metrics on a free loopback port, which it writes to a
//! listen file ([`WorkerProcess::metrics_address`]).

use crate::process::Process;
use crate::{HarnessError, Signal};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{ExitStatus, Stdio};
use std::time::Instant;
use tokio::process::Command;

/// How to start a worker.
#[derive(Debug, Clone)]
pub struct WorkerConfig {
    /// The name it joins with (`trot workers`, a run's workers).
    pub name: String,
    pub slots: u32,
    /// More `trot worker` arguments (a token file, a CA, a cache folder).
    pub args: Vec<String>,
    /// A command that runs the worker, such as `ip netns exec NAME` (which must exec it, so
    /// that the process signalled is the worker).
    pub prefix: Vec<String>,
    /// Environment variables set for it (such as the test-only
    /// `TROT_TEST_PERTURB_FINGERPRINT`), beside those it inherits.
    pub env: Vec<(String, String)>,
    /// A file for its stderr (its log); `None`: discarded.
    pub log: Option<PathBuf>,
    /// Serve its metrics (`--metrics-listen`) on a free loopback port.
    pub metrics: bool,
}

impl WorkerConfig {
    pub fn new(name: impl Into<String>, slots: u32) -> WorkerConfig {
        WorkerConfig {
            name: name.into(),
            slots,
            args: Vec::new(),
            prefix: Vec::new(),
            env: Vec::new(),
            log: None,
            metrics: false,
        }
    }

    /// Also serve its metrics, on a free loopback port ([`WorkerProcess::metrics_address`]).
    pub fn metrics(mut self) -> WorkerConfig {
        self.metrics = true;
        self
    }

    pub fn args<I, S>(mut self, args: I) -> WorkerConfig
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        self.args.extend(args.into_iter().map(Into::into));
        self
    }

    pub fn log_file(mut self, path: impl Into<PathBuf>) -> WorkerConfig {
        self.log = Some(path.into());
        self
    }

    pub fn env(mut self, key: impl Into<String>, value: impl Into<String>) -> WorkerConfig {
        self.env.push((key.into(), value.into()));
        self
    }

    pub fn prefix<I, S>(mut self, prefix: I) -> WorkerConfig
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        self.prefix = prefix.into_iter().map(Into::into).collect();
        self
    }
}

/// A running worker process; killed when dropped.
#[derive(Debug)]
pub struct WorkerProcess {
    name: String,
    process: Process,
    /// The folder of its metrics listen file, and the file, if it serves metrics.
    metrics_file: Option<(tempfile::TempDir, PathBuf)>,
}

impl WorkerProcess {
    /// Starts `binary` as the worker `config` dialling `url`.
    pub fn start(
        binary: &Path,
        url: &str,
        config: &WorkerConfig,
    ) -> Result<WorkerProcess, HarnessError> {
        let mut command = match config.prefix.split_first() {
            Some((program, args)) => {
                let mut command = Command::new(program);
                command.args(args).arg(binary);
                command
            }
            None => Command::new(binary),
        };
        let metrics_file = match config.metrics {
            true => {
                let folder = tempfile::tempdir().map_err(HarnessError::TemporaryFolder)?;
                let file = folder.path().join("metrics-address");
                Some((folder, file))
            }
            false => None,
        };
        command
            .args(["worker", "--coordinator", url, "--name", &config.name])
            .args(["--slots", &config.slots.to_string()])
            .args(&config.args)
            .args(metrics_file.iter().flat_map(|(_, file)| {
                [
                    "--metrics-listen".as_ref(),
                    "127.0.0.1:0".as_ref(),
                    "--metrics-listen-file".as_ref(),
                    file.as_os_str(),
                ]
            }))
            .envs(config.env.iter().map(|(key, value)| (key, value)))
            .stderr(match &config.log {
                Some(path) => crate::coordinator::log_file(path)?.into(),
                None => Stdio::null(),
            });
        let name = format!("worker {}", config.name);
        Ok(WorkerProcess {
            name: config.name.clone(),
            process: Process::spawn(&mut command, name.clone(), name)?,
            metrics_file,
        })
    }

    /// The address of its metrics port, once it listens there (waited for up to
    /// [`crate::readiness::READY_TIMEOUT`]); an error if it was not asked to serve metrics
    /// ([`WorkerConfig::metrics`]) or exits first.
    pub async fn metrics_address(&mut self) -> Result<SocketAddr, HarnessError> {
        let refused = |reason: String| HarnessError::WorkerMetrics {
            worker: self.name.clone(),
            reason,
        };
        let Some((_, file)) = &self.metrics_file else {
            return Err(refused("it was not asked to serve metrics".into()));
        };
        let started = Instant::now();
        loop {
            match crate::listen_file::read(file) {
                Ok(Some(address)) => return Ok(address),
                Ok(None) => {}
                Err(error) => return Err(refused(format!("{}: {error}", file.display()))),
            }
            if let Ok(Some(status)) = self.process.child_mut().try_wait() {
                return Err(refused(format!("it exited ({status}) first")));
            }
            if started.elapsed() > crate::readiness::READY_TIMEOUT {
                return Err(refused(format!(
                    "nothing in {} after {:?}",
                    file.display(),
                    crate::readiness::READY_TIMEOUT
                )));
            }
            tokio::time::sleep(std::time::Duration::from_millis(10)).await;
        }
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// Its process id, until it has been waited for.
    pub fn pid(&self) -> Option<u32> {
        self.process.pid()
    }

    /// SIGKILLs it, unless it has exited already, and waits until it is gone.
    pub async fn kill(&mut self) -> Result<(), HarnessError> {
        self.process.kill().await
    }

    /// Sends it `signal`; after SIGKILL, waits until it is gone.
    pub async fn signal(&mut self, signal: Signal) -> Result<(), HarnessError> {
        if signal == Signal::Kill {
            return self.process.kill().await;
        }
        self.process.send(signal)
    }

    /// Waits for it to exit.
    pub async fn wait(&mut self) -> Result<ExitStatus, HarnessError> {
        self.process.wait().await
    }
}
