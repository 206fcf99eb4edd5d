//! `trot worker`: join a coordinator and simulate until Ctrl-C, SIGTERM or SIGUSR1 (which
//! Slurm sends before a job's time limit), then stop within `--grace`.
//!
//! At start-up it computes the build's determinism fingerprint, which its Hello carries; for
//! tests only, `TROT_TEST_PERTURB_FINGERPRINT` perturbs it (`trot_worker::fingerprint`).

use crate::cli::WorkerArgs;
use crate::exit::InvalidInput;
use crate::logs::say;
use anyhow::Context;
use std::sync::Arc;
use std::time::Duration;
use trot_proto::limits::MAX_SLOTS;
use trot_worker::Fingerprint;
use trot_worker::agent::{self, WorkerConfig};
use trot_worker::fingerprint::PERTURB_ENV;
use trot_worker::metrics::WorkerMetrics;

pub async fn run(args: &WorkerArgs) -> anyhow::Result<()> {
    let slots = args.slots.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, |n| (n.get() as u32).min(MAX_SLOTS))
    });
    if !(1..=MAX_SLOTS).contains(&slots) {
        return Err(crate::exit::InvalidInput(format!(
            "--slots {slots}: must be in 1..={MAX_SLOTS}"
        ))
        .into());
    }
    let episode_timeout = Duration::try_from_secs_f64(args.episode_timeout)
        .ok()
        .filter(|timeout| !timeout.is_zero())
        .ok_or_else(|| {
            crate::exit::InvalidInput(format!(
                "--episode-timeout {}: must be a positive number of seconds",
                args.episode_timeout
            ))
        })?;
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
    let fingerprint = fingerprint()?;
    say(
        false,
        &format!(
            "trot worker '{name}' with {slots} slots, fingerprint {fingerprint}, dialling {}",
            args.coordinator.coordinator
        ),
    );
    let token = trot_proto::auth::read_token(
        args.coordinator.credentials.token_file.as_deref(),
        trot_proto::auth::WORKER_TOKEN_ENV,
    )
    .map_err(crate::exit::InvalidInput)?;
    let grace = super::seconds("--grace", args.grace, 0.0..=3600.0)?;
    let metrics = Arc::new(WorkerMetrics::new(slots));
    let listener = super::bind_optional(args.metrics_listen.as_deref(), "--metrics-listen").await?;
    let config = WorkerConfig {
        coordinator: args.coordinator.coordinator.clone(),
        name,
        slots,
        fingerprint,
        cache,
        token,
        tls: args.coordinator.credentials.tls(),
        episode_timeout,
        grace,
        metrics: metrics.clone(),
    };
    let worker = agent::run(config, stop_signal());
    let Some(listener) = listener else {
        return Ok(worker.await?);
    };
    let address = listener.local_addr()?;
    if !address.ip().is_loopback() && !args.insecure {
        return Err(InvalidInput(format!(
            "refusing to serve metrics on {address}, which is not a loopback address: they are \
             plain text without a token. Pass --insecure to accept that, on a network you trust"
        ))
        .into());
    }
    match &args.metrics_listen_file {
        Some(path) => trot_harness::listen_file::write(path, address)
            .with_context(|| format!("writing the metrics listen file {}", path.display()))?,
        None => say(false, &format!("metrics on http://{address}/metrics")),
    }
    let app = trot_coordinator::api::http::metrics::router(metrics);
    let serving = trot_coordinator::api::http::serve_http(
        listener,
        app,
        None,
        std::future::pending(),
        Duration::ZERO,
    );
    // The metrics are served for as long as the worker runs.
    tokio::select! {
        stopped = worker => Ok(stopped?),
        served = serving => Err(anyhow::anyhow!("serving --metrics-listen on {address} ended: {served:?}")),
    }
}

/// This build's fingerprint, perturbed if the test-only variable says so.
fn fingerprint() -> anyhow::Result<Fingerprint> {
    let own = Fingerprint::of_this_build()?;
    match std::env::var(PERTURB_ENV) {
        Ok(salt) if !salt.is_empty() => {
            say(
                true,
                &format!("{PERTURB_ENV} is set: announcing a perturbed fingerprint (tests only)"),
            );
            Ok(own.perturbed(&salt))
        }
        _ => Ok(own),
    }
}

/// Resolves on Ctrl-C, SIGTERM or SIGUSR1.
async fn stop_signal() {
    let mut usr1 = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::user_defined1())
        .expect("installing a SIGUSR1 handler");
    tokio::select! {
        () = super::shutdown_signal() => {}
        _ = usr1.recv() => {}
    }
}
