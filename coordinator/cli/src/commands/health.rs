//! `trot health`: exit 0 when a coordinator's grpc.health.v1 says SERVING, 1 otherwise. The
//! health check of containers, Compose services and job scripts, whose images have no other
//! tools.

use crate::cli::CoordinatorUrl;
use crate::exit::InvalidInput;
use std::time::Duration;
use trot_proto::dial::DialError;
use trot_proto::health::{HealthError, ServingStatus, check};

pub async fn run(coordinator: &CoordinatorUrl, timeout: Duration) -> anyhow::Result<()> {
    let url = &coordinator.coordinator;
    match tokio::time::timeout(timeout, check(url, &coordinator.credentials.tls())).await {
        Ok(Ok(ServingStatus::Serving)) => crate::commands::print(&format!("{url}: SERVING\n")),
        Ok(Ok(status)) => anyhow::bail!(
            "{url} is not serving: its health service says {}",
            status.as_str_name()
        ),
        Ok(Err(HealthError::Dial(DialError::Invalid(reason)))) => Err(InvalidInput(reason).into()),
        Ok(Err(HealthError::Dial(DialError::Unreachable(reason)))) => anyhow::bail!(reason),
        Ok(Err(error @ HealthError::Status(_))) => anyhow::bail!("{url}: {error}"),
        Err(_) => anyhow::bail!("{url}: no answer within {timeout:?}"),
    }
}
