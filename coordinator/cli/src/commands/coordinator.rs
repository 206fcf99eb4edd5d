//! `trot coordinator`: serve the cluster until Ctrl-C or SIGTERM, then stop within `--grace`.
//!
//! Without `--data` its store goes to the user's data folder ([`data_folder`]), not to
//! whatever folder it was started from; a `./trot-data` there (the default before) is still
//! used, with a warning, so that no store is orphaned.

use crate::cli::CoordinatorArgs;
use crate::exit::InvalidInput;
use crate::logs::say;
use anyhow::Context;
use std::path::{Path, PathBuf};
use trot_coordinator::api::server::{Listeners, Security, Tokens};
use trot_coordinator::coordinator::Coordinator;
use trot_proto::auth::{CLIENT_TOKEN_ENV, WORKER_TOKEN_ENV, read_token};

pub async fn run(args: &CoordinatorArgs) -> anyhow::Result<()> {
    // A socket per worker session: as servers do, take the open-file limit up to the hard one.
    match crate::fd_limit::raise_to_hard() {
        Ok(limit) => tracing::info!(before = limit.before, now = limit.now, "open-file limit"),
        Err(error) => tracing::warn!("could not raise the open-file limit: {error}"),
    }
    let listener = tokio::net::TcpListener::bind(&args.listen)
        .await
        .with_context(|| format!("listening on {}", args.listen))?;
    let address = listener.local_addr()?;
    let probe = super::bind_optional(args.probe_listen.as_deref(), "--probe-listen").await?;
    let http = super::bind_optional(args.http_listen.as_deref(), "--http-listen").await?;
    let lease_timeout = super::seconds("--lease-timeout", args.lease_timeout, 0.1..=3600.0)?;
    let fault_wait = super::seconds("--fault-wait", args.fault_wait, 0.0..=86_400.0)?;
    let grace = super::seconds("--grace", args.grace, 0.0..=3600.0)?;
    let tokens = Tokens {
        worker: read_token(args.worker_token_file.as_deref(), WORKER_TOKEN_ENV)
            .map_err(InvalidInput)?,
        client: read_token(args.client_token_file.as_deref(), CLIENT_TOKEN_ENV)
            .map_err(InvalidInput)?,
    };
    let tls = match (&args.certificate.tls_cert, &args.certificate.tls_key) {
        (Some(cert), Some(key)) => Some(
            trot_coordinator::api::server::tls_config(cert, key, args.tls_client_ca.as_deref())
                .map_err(|e| InvalidInput(e.to_string()))?,
        ),
        _ => None,
    };
    let protected = tls.is_some() && tokens.worker.is_some() && tokens.client.is_some();
    check_exposure(address, protected, args.insecure)?;
    for listener in [&http, &probe].into_iter().flatten() {
        check_exposure(listener.local_addr()?, protected, args.insecure)?;
    }
    let http_tls = match (&args.certificate.tls_cert, &args.certificate.tls_key) {
        (Some(cert), Some(key)) => Some(
            trot_coordinator::api::http::tls_config(cert, key)
                .await
                .map_err(|e| InvalidInput(e.to_string()))?,
        ),
        _ => None,
    };
    let bundle_cache = args.bundle_cache_mib.checked_mul(1 << 20).ok_or_else(|| {
        InvalidInput(format!(
            "--bundle-cache-mib {}: too large for this machine",
            args.bundle_cache_mib
        ))
    })?;
    let data = data_folder(args.data.as_deref())?;
    let coordinator = Coordinator::open(
        &data,
        lease_timeout,
        fault_wait,
        args.max_runs,
        bundle_cache,
    )?;
    if let Some(probe) = &probe {
        say(
            false,
            &format!(
                "probes (health, KEDA's external scaler) on {}",
                probe.local_addr()?
            ),
        );
    }
    // Told once the store is open and its runs resumed: from here on, calls are answered.
    match &args.listen_file {
        Some(path) => trot_harness::listen_file::write(path, address)
            .with_context(|| format!("writing the listen file {}", path.display()))?,
        None => say(
            false,
            &format!(
                "trot coordinator listening on {address} (data in {}, fingerprint {})",
                data.display(),
                coordinator.fingerprint
            ),
        ),
    }
    if let Some(http) = &http {
        let http_address = http.local_addr()?;
        match &args.http_listen_file {
            Some(path) => trot_harness::listen_file::write(path, http_address)
                .with_context(|| format!("writing the HTTP listen file {}", path.display()))?,
            None => say(
                false,
                &format!("HTTP (metrics, dashboard) on {http_address}"),
            ),
        }
    }
    let listeners = Listeners {
        main: listener,
        probe,
        http,
    };
    trot_coordinator::api::server::serve(
        listeners,
        coordinator,
        Security {
            tokens,
            tls,
            http_tls,
        },
        super::shutdown_signal(),
        grace,
    )
    .await
}

/// The data folder the working folder may hold from before the default moved; used, with a
/// warning, where it exists.
const LEGACY_DATA: &str = "trot-data";

/// The coordinator's data folder: `given` (`--data`) if any, else [`LEGACY_DATA`] where the
/// working folder has one (warned about), else `trot` in the user's data folder (XDG).
fn data_folder(given: Option<&Path>) -> Result<PathBuf, InvalidInput> {
    let user = dirs::data_dir().map(|folder| folder.join("trot"));
    let chosen = choose_data_folder(given, Path::new(LEGACY_DATA).is_dir(), user)?;
    if let Some(warning) = &chosen.warning {
        say(true, warning);
    }
    Ok(chosen.folder)
}

/// A data folder chosen, and what to warn about it.
#[derive(Debug, PartialEq)]
struct DataFolder {
    folder: PathBuf,
    warning: Option<String>,
}

/// [`data_folder`]'s rule, given whether the working folder holds [`LEGACY_DATA`] and the
/// user's data folder for trot (None if the user has none: no HOME).
fn choose_data_folder(
    given: Option<&Path>,
    legacy_here: bool,
    user: Option<PathBuf>,
) -> Result<DataFolder, InvalidInput> {
    let folder = |folder: PathBuf| DataFolder {
        folder,
        warning: None,
    };
    if let Some(given) = given {
        return Ok(folder(given.to_path_buf()));
    }
    if legacy_here {
        let default = user.map_or("the user's data folder".into(), |user| {
            user.display().to_string()
        });
        return Ok(DataFolder {
            folder: PathBuf::from(LEGACY_DATA),
            warning: Some(format!(
                "using ./{LEGACY_DATA}, found in the working folder: without --data the store \
                 now goes to {default}; move the folder there, or pass --data {LEGACY_DATA}, \
                 to silence this"
            )),
        });
    }
    user.map(folder).ok_or_else(|| {
        InvalidInput("this user has no data folder (is HOME set?): give one with --data DIR".into())
    })
}

/// Refuses to listen on `address` beyond loopback unless the coordinator is `protected` (TLS
/// and both tokens), or the user accepted that (`insecure`) and is warned.
fn check_exposure(
    address: std::net::SocketAddr,
    protected: bool,
    insecure: bool,
) -> anyhow::Result<()> {
    if address.ip().is_loopback() || protected {
        return Ok(());
    }
    if !insecure {
        return Err(InvalidInput(format!(
            "refusing to listen on {address}, which is not a loopback address, without TLS \
             (--tls-cert, --tls-key) and both tokens (worker and client): anyone reaching it \
             could submit and read runs. Pass --insecure to accept that, on a network you trust"
        ))
        .into());
    }
    say(
        true,
        &format!("listening on {address} without TLS and tokens (--insecure)"),
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_data_folder_given_wins_over_a_legacy_one_and_the_user_s() {
        let user = Some(PathBuf::from("/home/u/.local/share/trot"));
        let chosen = choose_data_folder(Some(Path::new("mine")), true, user).unwrap();
        assert_eq!(chosen.folder, Path::new("mine"));
        assert_eq!(chosen.warning, None);
    }

    #[test]
    fn without_data_the_user_s_data_folder_is_used_and_a_legacy_one_here_first_with_a_warning() {
        let user = PathBuf::from("/home/u/.local/share/trot");
        let fresh = choose_data_folder(None, false, Some(user.clone())).unwrap();
        assert_eq!(fresh.folder, user);
        assert_eq!(fresh.warning, None);
        let legacy = choose_data_folder(None, true, Some(user)).unwrap();
        assert_eq!(legacy.folder, Path::new("trot-data"));
        let warning = legacy.warning.unwrap();
        assert!(warning.contains("/home/u/.local/share/trot"), "{warning}");
        assert!(warning.contains("--data trot-data"), "{warning}");
    }

    #[test]
    fn a_user_without_a_data_folder_is_told_to_give_one() {
        let error = choose_data_folder(None, false, None).unwrap_err();
        assert!(error.0.contains("--data DIR"), "{error}");
        // A legacy folder here is still found.
        let legacy = choose_data_folder(None, true, None).unwrap();
        assert_eq!(legacy.folder, Path::new("trot-data"));
    }
}
