//! `trot worker`: join a coordinator and simulate until Ctrl-C or SIGTERM.

use crate::cli::WorkerArgs;
use trot_worker::agent::{self, WorkerConfig};

pub async fn run(args: &WorkerArgs) -> anyhow::Result<()> {
    let slots = args
        .slots
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get() as u32));
    if slots == 0 {
        return Err(crate::exit::InvalidInput(
            "--slots 0: a worker needs at least one slot".into(),
        )
        .into());
    }
    let name = args.name.clone().unwrap_or_else(|| {
        let host = std::fs::read_to_string("/etc/hostname").unwrap_or_else(|_| "worker".into());
        format!("{}-{}", host.trim(), std::process::id())
    });
    let cache = match &args.cache {
        Some(cache) => cache.clone(),
        None => dirs::cache_dir()
            .map(|folder| folder.join("trot-worker"))
            .ok_or_else(|| {
                crate::exit::InvalidInput(
                    "this user has no cache folder (is HOME set?): give one with --cache DIR"
                        .into(),
                )
            })?,
    };
    eprintln!(
        "trot worker '{name}' with {slots} slots, dialling {}",
        args.coordinator.coordinator
    );
    let token = trot_proto::auth::read_token(
        args.coordinator.credentials.token_file.as_deref(),
        trot_proto::auth::WORKER_TOKEN_ENV,
    )
    .map_err(crate::exit::InvalidInput)?;
    let config = WorkerConfig {
        coordinator: args.coordinator.coordinator.clone(),
        name,
        slots,
        cache,
        token,
        tls: args.coordinator.credentials.tls(),
    };
    Ok(agent::run(config, super::shutdown_signal()).await?)
}
