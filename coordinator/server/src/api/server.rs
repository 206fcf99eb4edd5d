//! The coordinator's gRPC server: the worker and client services, standard health and
//! reflection (v1 and v1alpha), on a listener the caller binds, until the caller's shutdown
//! signal; and, on a second listener if the caller binds one (`--probe-listen`), the probe
//! port: grpc.health.v1 and KEDA's external scaler, in plain text and without tokens, for
//! what can speak neither TLS nor tokens (Kubernetes' gRPC probes, KEDA). The probe port
//! serves nothing else: no run, no worker, no reflection. On a third listener, if bound
//! (`--http-listen`), the HTTP port ([`crate::api::http`]), behind the client token.
//!
//! Stopping: once the signal resolves, no task is issued any more, every worker is told Goodbye
//! and its stream closed, StreamIsActive streams end, and the servers wait for their
//! connections to end (a client watching a run, a worker that ignores Goodbye) for at most the
//! grace; then the store's log is folded into its file and `serve` returns. Rounds are
//! committed whole or not at all, so a round in progress is simply evaluated again by the next
//! coordinator on the folder.

use crate::api::service::clients::Clients;
use crate::api::service::scaler::Scaler;
use crate::api::service::workers::Workers;
use crate::coordinator::Coordinator;
use axum_server::tls_rustls::RustlsConfig;
use std::future::Future;
use std::sync::Arc;
use std::time::Duration;
use tokio::net::TcpListener;
use tokio::sync::watch;
use tokio_stream::wrappers::TcpListenerStream;
use tonic::service::interceptor::InterceptedService;
use tonic::transport::{Certificate, Identity, ServerTlsConfig};
use tonic_health::pb::health_server::{Health, HealthServer};
use trot_proto::auth::RequireToken;
use trot_proto::externalscaler::external_scaler_server::ExternalScalerServer;
use trot_proto::limits::MAX_MESSAGE_BYTES;
use trot_proto::trot_service_server::TrotServiceServer;
use trot_proto::worker_service_server::WorkerServiceServer;

/// The bearer tokens each service requires (none: open).
#[derive(Debug, Clone, Default)]
pub struct Tokens {
    pub worker: Option<String>,
    pub client: Option<String>,
}

/// Who may talk to the coordinator: tokens, and TLS if configured.
#[derive(Debug, Clone, Default)]
pub struct Security {
    pub tokens: Tokens,
    pub tls: Option<ServerTlsConfig>,
    /// The HTTP port's TLS: the same certificate and key, offering HTTP/1.1 and HTTP/2.
    pub http_tls: Option<RustlsConfig>,
}

/// Where the coordinator listens.
#[derive(Debug)]
pub struct Listeners {
    /// Its services, health and reflection, with the TLS and tokens of its [`Security`].
    pub main: TcpListener,
    /// The probe port, if any: grpc.health.v1 and KEDA's external scaler only, plain text,
    /// no tokens.
    pub probe: Option<TcpListener>,
    /// The HTTP port, if any, with the client token and TLS of the [`Security`].
    pub http: Option<TcpListener>,
}

/// The TLS configuration for a certificate and key (PEM files) and, to require client
/// certificates, the CA that signs them.
pub fn tls_config(
    cert: &std::path::Path,
    key: &std::path::Path,
    client_ca: Option<&std::path::Path>,
) -> anyhow::Result<ServerTlsConfig> {
    let read = |path: &std::path::Path, what: &str| {
        std::fs::read(path)
            .map_err(|e| anyhow::anyhow!("reading the {what} {}: {e}", path.display()))
    };
    let mut config = ServerTlsConfig::new().identity(Identity::from_pem(
        read(cert, "TLS certificate")?,
        read(key, "TLS key")?,
    ));
    if let Some(ca) = client_ca {
        config = config.client_ca_root(Certificate::from_pem(read(ca, "client CA certificate")?));
    }
    Ok(config)
}

/// Serves `coordinator` on `listeners` until `shutdown` resolves, then stops within `grace`
/// (see the module's documentation). Health and reflection stay open, for probes and tools;
/// the worker and client services require their tokens.
pub async fn serve(
    listeners: Listeners,
    coordinator: Arc<Coordinator>,
    security: Security,
    shutdown: impl Future<Output = ()> + Send + 'static,
    grace: Duration,
) -> anyhow::Result<()> {
    let tokens = security.tokens;
    let (health, health_service) = tonic_health::server::health_reporter();
    health.set_serving::<TrotServiceServer<Clients>>().await;
    health.set_serving::<WorkerServiceServer<Workers>>().await;
    // Both versions of reflection in use: v1, and v1alpha, the only one some stock clients
    // (Python's grpcio-reflection among them) speak.
    let reflection = || {
        tonic_reflection::server::Builder::configure()
            .register_encoded_file_descriptor_set(trot_proto::FILE_DESCRIPTOR_SET)
            .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
    };
    let reflection_v1 = reflection().build_v1()?;
    let reflection_v1alpha = reflection().build_v1alpha()?;
    let clients = TrotServiceServer::new(Clients {
        coordinator: coordinator.clone(),
    })
    .max_decoding_message_size(MAX_MESSAGE_BYTES);
    let workers = WorkerServiceServer::new(Workers {
        coordinator: coordinator.clone(),
    })
    .max_decoding_message_size(MAX_MESSAGE_BYTES)
    .max_encoding_message_size(MAX_MESSAGE_BYTES);
    let mut builder = server_builder();
    if let Some(tls) = security.tls {
        builder = builder.tls_config(tls)?;
    }
    let (stopping, stopped) = watch::channel(false);
    let stop = {
        let coordinator = coordinator.clone();
        async move {
            shutdown.await;
            tracing::info!("stopping: no more tasks issued, workers told Goodbye");
            coordinator.scheduler.stop();
            stopping.send_replace(true);
        }
    };
    let main = builder
        .add_service(health_service.clone())
        .add_service(reflection_v1)
        .add_service(reflection_v1alpha)
        .add_service(InterceptedService::new(
            clients,
            RequireToken(tokens.client.clone()),
        ))
        .add_service(InterceptedService::new(
            workers,
            RequireToken(tokens.worker),
        ))
        .serve_with_incoming_shutdown(TcpListenerStream::new(listeners.main), stop);
    let probe = async {
        match listeners.probe {
            Some(listener) => {
                let scaler = Scaler::new(coordinator.clone(), stopped.clone());
                serve_probes(listener, health_service, scaler, stopped.clone()).await
            }
            None => Ok(()),
        }
    };
    let http = async {
        match listeners.http {
            Some(listener) => {
                let app = crate::api::http::router(coordinator.clone(), tokens.client.clone());
                crate::api::http::serve_http(
                    listener,
                    app,
                    security.http_tls,
                    once_true(stopped.clone()),
                    grace,
                )
                .await
                .map_err(anyhow::Error::from)
            }
            None => Ok(()),
        }
    };
    let served = async {
        let (main, probe, http) = tokio::join!(main, probe, http);
        main.and(probe)?;
        http
    };
    let grace_over = async {
        once_true(stopped.clone()).await;
        tokio::time::sleep(grace).await;
    };
    tokio::select! {
        served = served => served?,
        () = grace_over => tracing::warn!("connections still open {grace:?} after the stop: closed"),
    }
    coordinator.store.checkpoint()?;
    Ok(())
}

/// Serves the probe port: health and the external scaler, nothing else, in plain text and
/// without tokens, until `stopping` turns true.
async fn serve_probes(
    listener: TcpListener,
    health: HealthServer<impl Health>,
    scaler: Scaler,
    stopping: watch::Receiver<bool>,
) -> Result<(), tonic::transport::Error> {
    let stopped = once_true(stopping);
    server_builder()
        .add_service(health)
        .add_service(ExternalScalerServer::new(scaler))
        .serve_with_incoming_shutdown(TcpListenerStream::new(listener), stopped)
        .await
}

/// A server with the keepalive every peer of the coordinator expects.
fn server_builder() -> tonic::transport::Server {
    tonic::transport::Server::builder()
        .http2_keepalive_interval(Some(trot_proto::dial::KEEPALIVE_INTERVAL))
        .http2_keepalive_timeout(Some(trot_proto::dial::KEEPALIVE_TIMEOUT))
}

/// Resolves once `flag` is true (or its sender is gone).
async fn once_true(mut flag: watch::Receiver<bool>) {
    let _ = flag.wait_for(|set| *set).await;
}
