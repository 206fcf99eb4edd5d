//! One module per command (a folder for a command group of several modules: [`bench`],
//! [`study`]); [`run`] dispatches.

mod backup;
mod bench;
mod certs;
mod cli_reference;
mod client;
mod coordinator;
mod eval;
mod export;
mod follow;
mod health;
mod local_cluster;
mod render;
mod robot;
mod run;
mod store;
mod study;
mod tracked;
mod trial;
mod up;
mod worker;

use crate::cli::{Command, RobotCommand};
use crate::exit::InvalidInput;
use crate::views::{KeyOrder, to_json};
use serde::Serialize;
use std::io::Write;
use std::ops::RangeInclusive;
use std::path::Path;
use std::time::Duration;
use trot_worker::{Gait, RobotBundle, RobotModel};

pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Eval(args) => eval::run(&args),
        Command::Render(args) => render::run(&args),
        Command::Export(args) => export::run(&args),
        Command::Robot(RobotCommand::Show { robot, json }) => robot::show(&robot, json),
        Command::Robot(command) => runtime()?.block_on(robot::remote(&command)),
        Command::Bench(command) => bench::run(&command),
        Command::Coordinator(args) => until_stopped(coordinator::run(&args)),
        Command::Worker(args) => until_stopped(worker::run(&args)),
        Command::Up(args) => runtime()?.block_on(up::run(&args)),
        Command::Run(command) => runtime()?.block_on(run::run(&command)),
        Command::Trial(command) => runtime()?.block_on(trial::run(&command)),
        Command::Study(command) => runtime()?.block_on(study::run(&command)),
        Command::Health {
            coordinator,
            timeout,
        } => {
            let timeout = seconds("--timeout", timeout, 0.001..=3600.0)?;
            runtime()?.block_on(health::run(&coordinator, timeout))
        }
        Command::Certs(args) => certs::run(&args),
        Command::Store(command) => store::run(&command),
        Command::Workers(args) => runtime()?.block_on(run::workers(&args)),
        Command::Backup(args) => runtime()?.block_on(backup::run(&args)),
        Command::CliReference => print(&cli_reference::markdown()),
    }
}

/// How long a stopped coordinator or worker waits for work still in progress on its runtime
/// (a round being committed, a robot being built) before it exits anyway.
const LEFTOVER_WORK: Duration = Duration::from_secs(1);

/// Runs a coordinator or a worker on a runtime of its own and, once it has stopped, gives work
/// still in progress at most [`LEFTOVER_WORK`] to end, so that its exit stays bounded.
fn until_stopped(serving: impl Future<Output = anyhow::Result<()>>) -> anyhow::Result<()> {
    let runtime = runtime()?;
    let outcome = runtime.block_on(serving);
    runtime.shutdown_timeout(LEFTOVER_WORK);
    outcome
}

fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    Ok(tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?)
}

/// Resolves on Ctrl-C or SIGTERM.
async fn shutdown_signal() {
    let mut terminate = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        .expect("installing a SIGTERM handler");
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {}
        _ = terminate.recv() => {}
    }
}

/// A flag's seconds as a duration, refused as invalid input outside `range`.
fn seconds(flag: &str, value: f64, range: RangeInclusive<f64>) -> Result<Duration, InvalidInput> {
    if value.is_finite() && range.contains(&value) {
        return Ok(Duration::from_secs_f64(value));
    }
    Err(InvalidInput(format!(
        "{flag} {value}: must be in [{}, {}] seconds",
        range.start(),
        range.end()
    )))
}

/// Writes a command's output to stdout. A closed pipe (`trot ... | head`) ends the output
/// quietly instead of failing.
fn print(text: &str) -> anyhow::Result<()> {
    let mut stdout = std::io::stdout().lock();
    match stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush())
    {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}

/// Prints what a command shows: with `--json`, `view` as JSON (keys sorted, as every `--json`
/// but bench's), else `text`.
pub(super) fn print_json_or_text<V: Serialize>(
    json: bool,
    view: impl FnOnce() -> V,
    text: impl FnOnce() -> Result<String, std::fmt::Error>,
) -> anyhow::Result<()> {
    if json {
        print(&to_json(&view(), KeyOrder::Sorted)?)
    } else {
        print(&text()?)
    }
}

/// Loads a bundle and builds its simulation model.
fn load_model(path: &Path) -> anyhow::Result<(RobotBundle, RobotModel)> {
    let bundle = RobotBundle::load(path)?;
    let model = RobotModel::build(&bundle)?;
    Ok((bundle, model))
}

/// Reads a gait file (JSON, as `trot run results` writes it), refusing a missing or malformed
/// one as invalid input.
fn read_gait(path: &Path) -> anyhow::Result<Gait> {
    let refused = |e: &dyn std::fmt::Display| InvalidInput(format!("gait {}: {e}", path.display()));
    let text = std::fs::read_to_string(path).map_err(|e| refused(&e))?;
    Ok(serde_json::from_str(&text).map_err(|e| refused(&e))?)
}

/// A listener on `address`, if one is given (`flag` names it in errors).
pub(crate) async fn bind_optional(
    address: Option<&str>,
    flag: &str,
) -> anyhow::Result<Option<tokio::net::TcpListener>> {
    let Some(address) = address else {
        return Ok(None);
    };
    let listener =
        anyhow::Context::with_context(tokio::net::TcpListener::bind(address).await, || {
            format!("listening on {address} ({flag})")
        })?;
    Ok(Some(listener))
}
