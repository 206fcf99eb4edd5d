//! How workers and clients reach a coordinator: its URL, and TLS when the URL is `https://`.
//!
//! With TLS the coordinator's certificate is verified against the CA in `ca` (or the
//! system's roots when none is given); a client certificate is presented when the
//! coordinator asks for one (`cert` and `key`).

use std::path::PathBuf;
use std::time::Duration;
use tonic::transport::{Certificate, Channel, ClientTlsConfig, Endpoint, Identity};

/// HTTP/2 pings on every connection, both ways: a peer cut off silently by the network (no
/// reset, no error) is noticed within interval + timeout, so a worker dials again and the
/// coordinator drops its session instead of both waiting on TCP's retransmissions.
pub const KEEPALIVE_INTERVAL: Duration = Duration::from_secs(15);
pub const KEEPALIVE_TIMEOUT: Duration = Duration::from_secs(10);

/// Files for TLS on the client side.
#[derive(Debug, Clone, Default)]
pub struct ClientTls {
    pub ca: Option<PathBuf>,
    pub cert: Option<PathBuf>,
    pub key: Option<PathBuf>,
}

fn read(path: &PathBuf, what: &str) -> Result<Vec<u8>, String> {
    std::fs::read(path).map_err(|e| format!("reading the {what} {}: {e}", path.display()))
}

/// Connects to `url`; `Err` says why, with the URL.
pub async fn dial(url: &str, tls: &ClientTls) -> Result<Channel, DialError> {
    let mut endpoint = Endpoint::from_shared(url.to_string())
        .map_err(|e| DialError::Invalid(format!("coordinator URL {url}: {e}")))?;
    if url.starts_with("https://") {
        let mut config = ClientTlsConfig::new();
        config = match &tls.ca {
            Some(ca) => config.ca_certificate(Certificate::from_pem(
                read(ca, "CA certificate").map_err(DialError::Invalid)?,
            )),
            None => config.with_enabled_roots(),
        };
        if let (Some(cert), Some(key)) = (&tls.cert, &tls.key) {
            let identity = Identity::from_pem(
                read(cert, "client certificate").map_err(DialError::Invalid)?,
                read(key, "client key").map_err(DialError::Invalid)?,
            );
            config = config.identity(identity);
        }
        endpoint = endpoint
            .tls_config(config)
            .map_err(|e| DialError::Invalid(format!("TLS for {url}: {e}")))?;
    } else if tls.ca.is_some() || tls.cert.is_some() {
        return Err(DialError::Invalid(format!(
            "TLS files were given but {url} is not an https:// URL"
        )));
    }
    endpoint
        .http2_keep_alive_interval(KEEPALIVE_INTERVAL)
        .keep_alive_timeout(KEEPALIVE_TIMEOUT)
        .keep_alive_while_idle(true)
        .connect()
        .await
        .map_err(|e| DialError::Unreachable(format!("no coordinator at {url}: {e}")))
}

#[derive(Debug, thiserror::Error)]
pub enum DialError {
    /// The URL or the TLS files are wrong: retrying cannot help.
    #[error("{0}")]
    Invalid(String),
    /// Nothing answered (yet).
    #[error("{0}")]
    Unreachable(String),
}
