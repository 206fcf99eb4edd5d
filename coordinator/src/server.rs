//! The coordinator's gRPC server: the worker and client services, standard health and
//! reflection, on a listener the caller binds, until the caller's shutdown signal.

use crate::service::Coordinator;
use crate::service::clients::Clients;
use crate::service::workers::Workers;
use std::future::Future;
use std::sync::Arc;
use tokio::net::TcpListener;
use tokio_stream::wrappers::TcpListenerStream;
use tonic::service::interceptor::InterceptedService;
use trot_proto::auth::RequireToken;
use trot_proto::trot_service_server::TrotServiceServer;
use trot_proto::worker_service_server::WorkerServiceServer;

/// Largest message accepted (bytes): a robot bundle and its envelope.
pub const MAX_MESSAGE_BYTES: usize = trot_worker::pack::MAX_BUNDLE_BYTES + (1 << 20);

/// The bearer tokens each service requires (none: open).
#[derive(Debug, Clone, Default)]
pub struct Tokens {
    pub worker: Option<String>,
    pub client: Option<String>,
}

/// Serves `coordinator` on `listener` until `shutdown` resolves. Health and reflection stay
/// open, for probes and tools; the worker and client services require their tokens.
pub async fn serve(
    listener: TcpListener,
    coordinator: Arc<Coordinator>,
    tokens: Tokens,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> anyhow::Result<()> {
    let (health, health_service) = tonic_health::server::health_reporter();
    health.set_serving::<TrotServiceServer<Clients>>().await;
    health.set_serving::<WorkerServiceServer<Workers>>().await;
    let reflection = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(trot_proto::FILE_DESCRIPTOR_SET)
        .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        .build_v1()?;
    let clients = TrotServiceServer::new(Clients {
        coordinator: coordinator.clone(),
    })
    .max_decoding_message_size(MAX_MESSAGE_BYTES);
    let workers = WorkerServiceServer::new(Workers { coordinator })
        .max_decoding_message_size(MAX_MESSAGE_BYTES)
        .max_encoding_message_size(MAX_MESSAGE_BYTES);
    tonic::transport::Server::builder()
        .add_service(health_service)
        .add_service(reflection)
        .add_service(InterceptedService::new(
            clients,
            RequireToken(tokens.client),
        ))
        .add_service(InterceptedService::new(
            workers,
            RequireToken(tokens.worker),
        ))
        .serve_with_incoming_shutdown(TcpListenerStream::new(listener), shutdown)
        .await?;
    Ok(())
}
