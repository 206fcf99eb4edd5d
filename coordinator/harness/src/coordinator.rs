//! A `trot coordinator` process: how to start it ([`CoordinatorConfig`]) and the running
//! process ([`CoordinatorProcess`]), which is returned only once it is ready: its address read
//! from its listen file, its health service answering SERVING.

use crate::log_tail::LogTail;
use crate::process::Process;
use crate::{HarnessError, Signal, readiness};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{ExitStatus, Stdio};
use tokio::process::Command;
use trot_proto::dial::ClientTls;

/// Where a coordinator's log (its stderr) goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Log {
    /// Kept out of sight; its last lines explain a coordinator that exits before it is ready.
    Captured,
    /// To this process's stderr, as if it ran here (`trot up`'s local cluster).
    Inherited,
    /// Into this file, whole, for a test to read (a coordinator that exits before it is ready
    /// is then explained by the file alone).
    File(PathBuf),
}

/// How to start a coordinator.
#[derive(Debug, Clone)]
pub struct CoordinatorConfig {
    /// The `trot` binary.
    pub binary: PathBuf,
    /// The address it listens on; port 0 for a free one.
    pub listen: String,
    /// Its data folder; `None`: a temporary folder the cluster removes when dropped.
    pub data: Option<PathBuf>,
    /// More `trot coordinator` arguments (lease timeout, tokens, TLS, run cap).
    pub args: Vec<String>,
    /// How to dial it, when it serves TLS (its URL is then `https://`).
    pub tls: Option<ClientTls>,
    pub log: Log,
    /// Environment variables set for it (such as RUST_LOG), beside those it inherits.
    pub env: Vec<(String, String)>,
    /// Whether it also serves its HTTP port (metrics, dashboard), on a free loopback port.
    pub http: bool,
}

impl CoordinatorConfig {
    /// A coordinator of `binary` on a free loopback port, with a temporary data folder, plain
    /// text, its log captured.
    pub fn new(binary: impl Into<PathBuf>) -> CoordinatorConfig {
        CoordinatorConfig {
            binary: binary.into(),
            listen: "127.0.0.1:0".into(),
            data: None,
            args: Vec::new(),
            tls: None,
            log: Log::Captured,
            env: Vec::new(),
            http: false,
        }
    }

    /// Also serve the HTTP port, on a free loopback port ([`CoordinatorProcess::http_address`]).
    pub fn http(mut self) -> CoordinatorConfig {
        self.http = true;
        self
    }

    pub fn listen(mut self, address: impl Into<String>) -> CoordinatorConfig {
        self.listen = address.into();
        self
    }

    pub fn data(mut self, folder: impl Into<PathBuf>) -> CoordinatorConfig {
        self.data = Some(folder.into());
        self
    }

    pub fn args<I, S>(mut self, args: I) -> CoordinatorConfig
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        self.args.extend(args.into_iter().map(Into::into));
        self
    }

    pub fn tls(mut self, tls: ClientTls) -> CoordinatorConfig {
        self.tls = Some(tls);
        self
    }

    pub fn log(mut self, log: Log) -> CoordinatorConfig {
        self.log = log;
        self
    }

    pub fn env(mut self, key: impl Into<String>, value: impl Into<String>) -> CoordinatorConfig {
        self.env.push((key.into(), value.into()));
        self
    }

    /// The URL of a coordinator of this configuration bound to `address`.
    pub fn url(&self, address: SocketAddr) -> String {
        let scheme = if self.tls.is_some() { "https" } else { "http" };
        format!("{scheme}://{address}")
    }
}

/// A running, ready coordinator process; killed when dropped.
#[derive(Debug)]
pub struct CoordinatorProcess {
    process: Process,
    address: SocketAddr,
    http_address: Option<SocketAddr>,
}

impl CoordinatorProcess {
    /// Starts a coordinator of `config` on `listen` with its files in `data`, and waits until
    /// it is ready.
    pub async fn start(
        config: &CoordinatorConfig,
        listen: &str,
        data: &Path,
    ) -> Result<CoordinatorProcess, HarnessError> {
        let folder = tempfile::Builder::new()
            .prefix("trot-listen-")
            .tempdir()
            .map_err(HarnessError::TemporaryFolder)?;
        let listen_file = folder.path().join("address");
        let http_listen_file = folder.path().join("http-address");
        let mut command = Command::new(&config.binary);
        command
            .args(["coordinator", "--listen", listen, "--data"])
            .arg(data)
            .arg("--listen-file")
            .arg(&listen_file)
            .args(&config.args)
            .args(if config.http {
                vec![
                    "--http-listen".into(),
                    "127.0.0.1:0".into(),
                    "--http-listen-file".into(),
                    http_listen_file.clone().into_os_string(),
                ]
            } else {
                Vec::new()
            })
            .envs(config.env.iter().map(|(key, value)| (key, value)))
            .stderr(match &config.log {
                Log::Captured => Stdio::piped(),
                Log::Inherited => Stdio::inherit(),
                Log::File(path) => log_file(path)?.into(),
            });
        let mut process = Process::spawn(
            &mut command,
            format!("{} coordinator", config.binary.display()),
            "the coordinator".into(),
        )?;
        let child = process.child_mut();
        let log = child.stderr.take().map(LogTail::follow).unwrap_or_default();
        let address = readiness::listen_address(child, &listen_file, &log).await?;
        readiness::serving(child, &config.url(address), config.tls.as_ref(), &log).await?;
        // Written before the listen file, so present once that is.
        let http_address = match config.http {
            true => crate::listen_file::read(&http_listen_file).map_err(|e| {
                HarnessError::ListenFile {
                    path: http_listen_file.display().to_string(),
                    reason: e.to_string(),
                }
            })?,
            false => None,
        };
        Ok(CoordinatorProcess {
            process,
            address,
            http_address,
        })
    }

    /// The address of its HTTP port, if it serves one ([`CoordinatorConfig::http`]).
    pub fn http_address(&self) -> Option<SocketAddr> {
        self.http_address
    }

    /// The address it listens on.
    pub fn address(&self) -> SocketAddr {
        self.address
    }

    /// Its process id, while it runs.
    pub fn pid(&self) -> Option<u32> {
        self.process.pid()
    }

    /// SIGKILLs it and waits until it is gone.
    pub async fn kill(&mut self) -> Result<(), HarnessError> {
        self.process.kill().await
    }

    /// Sends it SIGTERM, unless it has exited already, and waits for it to exit.
    pub async fn terminate(&mut self) -> Result<ExitStatus, HarnessError> {
        if self.process.pid().is_some() {
            self.process.send(Signal::Term)?;
        }
        self.process.wait().await
    }
}

/// A new file at `path` for a process's stderr.
pub(crate) fn log_file(path: &Path) -> Result<std::fs::File, HarnessError> {
    std::fs::File::create(path).map_err(|source| HarnessError::LogFile {
        path: path.display().to_string(),
        source,
    })
}
