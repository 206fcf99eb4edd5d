//! `trot coordinator`: serve the cluster until Ctrl-C or SIGTERM.

use crate::cli::CoordinatorArgs;
use anyhow::Context;
use trot_coordinator::service::Coordinator;

pub async fn run(args: &CoordinatorArgs) -> anyhow::Result<()> {
    let listener = tokio::net::TcpListener::bind(&args.listen)
        .await
        .with_context(|| format!("listening on {}", args.listen))?;
    let address = listener.local_addr()?;
    eprintln!(
        "trot coordinator listening on {address} (data in {})",
        args.data.display()
    );
    if !(args.lease_timeout.is_finite() && (0.1..=3600.0).contains(&args.lease_timeout)) {
        return Err(crate::exit::InvalidInput(format!(
            "--lease-timeout {}: must be in [0.1, 3600] seconds",
            args.lease_timeout
        ))
        .into());
    }
    let lease_timeout = std::time::Duration::from_secs_f64(args.lease_timeout);
    let coordinator = Coordinator::open(&args.data, lease_timeout)?;
    trot_coordinator::server::serve(listener, coordinator, super::shutdown_signal()).await
}
