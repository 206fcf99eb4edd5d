//! Asking a coordinator whether it serves: one grpc.health.v1 check of its client service.
//! The one question every probe asks: `trot health` (a container's or a job script's health
//! check, since the image has no other tools) and the harness waiting for a coordinator it
//! started.

use crate::dial::{ClientTls, DialError, dial};
use crate::trot_service_server::SERVICE_NAME;
use tonic_health::pb::HealthCheckRequest;
pub use tonic_health::pb::health_check_response::ServingStatus;
use tonic_health::pb::health_client::HealthClient;

#[derive(Debug, thiserror::Error)]
pub enum HealthError {
    #[error("{0}")]
    Dial(#[from] DialError),
    #[error("its health check failed: {0}")]
    Status(#[from] tonic::Status),
}

/// The serving status of the client service of the coordinator at `url`. Health is served
/// without a token, so none is presented; TLS is used for an `https://` URL.
pub async fn check(url: &str, tls: &ClientTls) -> Result<ServingStatus, HealthError> {
    let mut health = HealthClient::new(dial(url, tls).await?);
    let response = health
        .check(HealthCheckRequest {
            service: SERVICE_NAME.into(),
        })
        .await?;
    Ok(response.into_inner().status())
}
