//! The coordinator's HTTP port (`--http-listen`): what tools that speak HTTP rather than gRPC
//! read, on one router. Everything on it asks for the client token as a bearer header when the
//! coordinator has one, the one rule of the gRPC client service ([`access`]); it is served in
//! plain text or, with the coordinator's certificate, TLS offering both HTTP/1.1 and HTTP/2
//! ([`serve_http`]). It serves Prometheus metrics at `/metrics` ([`metrics`]) and the
//! dashboard ([`dashboard`]), whose page and assets are the exception: public, so that a
//! browser can load them and then ask for the token.

pub mod access;
pub mod dashboard;
pub mod metrics;

use crate::coordinator::Coordinator;
use axum::Router;
use axum_server::tls_rustls::{RustlsAcceptor, RustlsConfig};
use std::future::Future;
use std::sync::Arc;
use std::time::Duration;
use tokio::net::TcpListener;

/// The TLS configuration of the HTTP port for a certificate and key (PEM files).
pub async fn tls_config(
    cert: &std::path::Path,
    key: &std::path::Path,
) -> anyhow::Result<RustlsConfig> {
    RustlsConfig::from_pem_file(cert, key).await.map_err(|e| {
        anyhow::anyhow!(
            "reading the TLS certificate {} and key {} for the HTTP port: {e}",
            cert.display(),
            key.display()
        )
    })
}

/// Everything the HTTP port serves for `coordinator`, behind the client token (but the
/// dashboard's page and assets), gzip-compressed for clients that accept it.
pub fn router(coordinator: Arc<Coordinator>, client_token: Option<String>) -> Router {
    let read_only = client_token.is_none();
    Router::new()
        .merge(metrics::router(coordinator.metrics.clone()))
        .merge(dashboard::api(coordinator, read_only))
        .layer(axum::middleware::from_fn_with_state(
            access::Token(client_token.map(Arc::from)),
            access::require_token,
        ))
        .merge(dashboard::pages())
        .layer(tower_http::compression::CompressionLayer::new())
}

/// Serves `app` on `listener` (TLS if `tls` is given) until `shutdown` resolves, then lets the
/// requests in progress finish for at most `grace`.
pub async fn serve_http(
    listener: TcpListener,
    app: Router,
    tls: Option<RustlsConfig>,
    shutdown: impl Future<Output = ()> + Send + 'static,
    grace: Duration,
) -> std::io::Result<()> {
    let handle = axum_server::Handle::<std::net::SocketAddr>::new();
    tokio::spawn({
        let handle = handle.clone();
        async move {
            shutdown.await;
            handle.graceful_shutdown(Some(grace));
        }
    });
    let server = axum_server::Server::from_listener(listener).handle(handle);
    let service = app.into_make_service();
    match tls {
        Some(tls) => {
            server
                .acceptor(RustlsAcceptor::new(tls))
                .serve(service)
                .await
        }
        None => server.serve(service).await,
    }
}
