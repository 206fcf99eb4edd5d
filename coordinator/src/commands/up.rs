//! `trot up`: the embedded default. A local cluster (a coordinator in this process plus
//! `--workers` worker processes), one hill-climb on the chosen robot with a live progress bar,
//! and its results written to a folder that is printed. The workers are stopped on the way
//! out, also on Ctrl-C.

use super::client::{self, describe};
use super::local_cluster::LocalCluster;
use crate::cli::{CoordinatorUrl, UpArgs};

pub async fn run(args: &UpArgs) -> anyhow::Result<()> {
    let request = client::create_request(&args.run)?;
    let cluster = LocalCluster::start(&args.out.join(".data"), args.workers.max(1), 1).await?;
    eprintln!(
        "local cluster: coordinator at {}, {} worker processes",
        cluster.url,
        cluster.worker_count()
    );
    let outcome = tokio::select! {
        outcome = climb(&cluster.url, request, args) => outcome,
        _ = super::shutdown_signal() => Err(anyhow::anyhow!("interrupted")),
    };
    cluster.stop().await;
    outcome
}

async fn climb(
    url: &str,
    request: trot_proto::CreateRunRequest,
    args: &UpArgs,
) -> anyhow::Result<()> {
    let coordinator = CoordinatorUrl::local(url);
    let run = client::connect(&coordinator)
        .await?
        .create_run(request)
        .await?
        .into_inner();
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
