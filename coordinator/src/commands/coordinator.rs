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
    let coordinator = Coordinator::open(&args.data)?;
    trot_coordinator::server::serve(listener, coordinator, super::shutdown_signal()).await
}
