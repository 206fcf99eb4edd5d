//! How a client command or a worker reaches a coordinator and proves itself to it: the URL,
//! the token, the CA to check it by and the client certificate to present.

use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct CoordinatorUrl {
    /// The coordinator's URL.
    #[arg(long, default_value = "http://127.0.0.1:50051")]
    pub coordinator: String,
    #[command(flatten)]
    pub credentials: Credentials,
}

/// How a client or worker proves itself to a coordinator and checks it.
#[derive(Debug, Clone, Default, Args)]
pub struct Credentials {
    /// File holding the bearer token to present (default: the TROT_CLIENT_TOKEN variable for
    /// client commands, TROT_WORKER_TOKEN for `trot worker`, if set).
    #[arg(long)]
    pub token_file: Option<PathBuf>,
    /// For an https:// coordinator: the CA certificate (PEM) to verify it with (default: the
    /// system's roots).
    #[arg(long)]
    pub tls_ca: Option<PathBuf>,
    #[command(flatten)]
    pub certificate: Certificate,
}

/// The certificate a process presents in TLS, and its key: `--tls-cert` and `--tls-key`, the
/// same two flags on the processes that dial a coordinator (a client certificate, for
/// coordinators that require one) and on the coordinator, which serves TLS with them
/// ([`CoordinatorArgs`] words `--tls-cert`'s help for that).
#[derive(Debug, Clone, Default, Args)]
pub struct Certificate {
    /// A client certificate (PEM) to present, for coordinators that require one.
    #[arg(long, requires = "tls_key")]
    pub tls_cert: Option<PathBuf>,
    /// The private key (PEM) of --tls-cert.
    #[arg(long, requires = "tls_cert")]
    pub tls_key: Option<PathBuf>,
}

impl CoordinatorUrl {
    /// A local coordinator, dialled without token or TLS.
    pub fn local(url: &str) -> CoordinatorUrl {
        CoordinatorUrl {
            coordinator: url.to_string(),
            credentials: Credentials::default(),
        }
    }
}

impl Credentials {
    pub fn tls(&self) -> trot_proto::dial::ClientTls {
        trot_proto::dial::ClientTls {
            ca: self.tls_ca.clone(),
            cert: self.certificate.tls_cert.clone(),
            key: self.certificate.tls_key.clone(),
        }
    }
}
