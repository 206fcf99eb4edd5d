//! `trot up`: the embedded default. A coordinator in this process on a free loopback port,
//! `--workers` worker processes (this same binary) dialling it, one hill-climb on the chosen
//! robot with a live progress bar, and its results written to a folder that is printed. The
//! workers are stopped on the way out, also on Ctrl-C.

use super::client::{self, describe};
use crate::cli::{CoordinatorUrl, UpArgs};
use anyhow::Context;
use tokio::process::{Child, Command};
use trot_coordinator::service::Coordinator;

pub async fn run(args: &UpArgs) -> anyhow::Result<()> {
    let request = client::create_request(&args.run)?;
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await?;
    let url = format!("http://{}", listener.local_addr()?);
    let data = args.out.join(".data");
    let coordinator = Coordinator::new(data);
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(trot_coordinator::server::serve(
        listener,
        coordinator,
        async {
            stopped.await.ok();
        },
    ));

    let exe = std::env::current_exe().context("locating the trot binary")?;
    let mut workers: Vec<Child> = (0..args.workers.max(1))
        .map(|i| {
            Command::new(&exe)
                .args([
                    "worker",
                    "--coordinator",
                    &url,
                    "--slots",
                    "1",
                    "--name",
                    &format!("local-{i}"),
                ])
                .kill_on_drop(true)
                .spawn()
                .context("starting a worker process")
        })
        .collect::<anyhow::Result<_>>()?;
    eprintln!(
        "local cluster: coordinator at {url}, {} worker processes",
        workers.len()
    );

    let outcome = tokio::select! {
        outcome = climb(&url, request, args) => outcome,
        _ = super::shutdown_signal() => Err(anyhow::anyhow!("interrupted")),
    };
    for worker in &mut workers {
        worker.kill().await.ok();
    }
    stop.send(()).ok();
    server.await.ok();
    outcome
}

async fn climb(
    url: &str,
    request: trot_proto::CreateRunRequest,
    args: &UpArgs,
) -> anyhow::Result<()> {
    let run = client::connect(url)
        .await?
        .create_run(request)
        .await?
        .into_inner();
    let coordinator = CoordinatorUrl {
        coordinator: url.to_string(),
    };
    let run = super::run::watch(&coordinator, &run.id).await?;
    let out = args.out.join(&run.id);
    client::write_results(&run, &out)?;
    let mut text = describe(&run)?;
    text.push_str(&format!(
        "\nresults in {}: best-gait.json (try `trot eval --gait {}/best-gait.json`), history.csv, run.json\n",
        out.display(),
        out.display()
    ));
    super::print(&text)
}
