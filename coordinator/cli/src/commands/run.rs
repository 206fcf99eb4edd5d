//! `trot run ...` and `trot workers` (and `trot workers unfence`): the client commands.

use super::client::{self, Client, all_pages, connect};
use super::follow::watch;
use super::print_json_or_text;
use super::tracked::cancel;
use crate::cli::{CoordinatorUrl, RunCommand, WorkersArgs, WorkersCommand};
use crate::views::run::{RunSummaryView, RunView, describe, history_csv, table};
use crate::views::worker::{self, WorkerView};
use crate::views::{self, KeyOrder, to_json};
use anyhow::Context;
use std::path::Path;
use trot_proto::limits::MAX_PAGE_SIZE;
use trot_proto::{self as proto, ListRunsRequest, ListWorkersRequest};

pub async fn run(command: &RunCommand) -> anyhow::Result<()> {
    match command {
        RunCommand::Create {
            coordinator,
            spec,
            trials,
            json,
        } => {
            let request = client::create_request(spec, trials)?;
            let run = connect(coordinator)
                .await?
                .create_run(request)
                .await?
                .into_inner();
            print_json_or_text(
                *json,
                || RunView::from(&run),
                || Ok(format!("{}\n", run.id)),
            )
        }
        RunCommand::Get {
            id,
            coordinator,
            json,
        } => {
            let run = get(coordinator, id).await?;
            print_json_or_text(*json, || RunView::from(&run), || describe(&run))
        }
        RunCommand::List { coordinator, json } => {
            let runs = list_all(&mut connect(coordinator).await?).await?;
            let views = || runs.iter().map(RunSummaryView::from).collect::<Vec<_>>();
            print_json_or_text(*json, views, || table(&runs))
        }
        RunCommand::Watch { id, coordinator } => {
            let run: proto::Run = watch(coordinator, id).await?;
            super::print(&describe(&run)?)
        }
        RunCommand::Cancel { id, coordinator } => cancel::<proto::Run>(coordinator, id).await,
        RunCommand::Extend {
            id,
            evaluations,
            coordinator,
        } => {
            let request = proto::ExtendRunRequest {
                id: id.clone(),
                evaluations: *evaluations,
            };
            let run = connect(coordinator)
                .await?
                .extend_run(request)
                .await?
                .into_inner();
            super::print(&format!("{}\n", run.id))
        }
        RunCommand::Delete { id, coordinator } => {
            let request = proto::DeleteRunRequest { id: id.clone() };
            let deleted = connect(coordinator)
                .await?
                .delete_run(request)
                .await?
                .into_inner();
            super::print(&views::data::deleted(&deleted)?)
        }
        RunCommand::Results {
            id,
            coordinator,
            out,
        } => {
            let run = get(coordinator, id).await?;
            write_results(&run, out)?;
            super::print(&format!(
                "wrote best-gait.json, history.csv and run.json to {}\n",
                out.display()
            ))
        }
    }
}

/// Every run of the coordinator, as summaries in creation order, a page at a time.
pub(super) async fn list_all(client: &mut Client) -> anyhow::Result<Vec<proto::Run>> {
    all_pages(async |page_token| {
        let request = ListRunsRequest {
            page_size: MAX_PAGE_SIZE,
            page_token,
        };
        let page = client.list_runs(request).await?.into_inner();
        Ok((page.runs, page.next_page_token))
    })
    .await
}

async fn get(coordinator: &CoordinatorUrl, id: &str) -> anyhow::Result<proto::Run> {
    Ok(connect(coordinator)
        .await?
        .get_run(proto::GetRunRequest { id: id.to_string() })
        .await?
        .into_inner())
}

/// Writes best-gait.json (as `trot eval --gait` reads it), history.csv and run.json for
/// `run` into `out`.
fn write_results(run: &proto::Run, out: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let gait: trot_worker::Gait = run.best_gait.clone().unwrap_or_default().into();
    let write = |name: &str, contents: &[u8]| {
        let path = out.join(name);
        std::fs::write(&path, contents).with_context(|| format!("writing {}", path.display()))
    };
    write(
        "best-gait.json",
        (serde_json::to_string_pretty(&gait)? + "\n").as_bytes(),
    )?;
    write("history.csv", &history_csv(run)?)?;
    write(
        "run.json",
        to_json(&RunView::from(run), KeyOrder::Sorted)?.as_bytes(),
    )?;
    Ok(())
}

pub async fn workers(args: &WorkersArgs) -> anyhow::Result<()> {
    if let Some(WorkersCommand::Unfence {
        name,
        all,
        coordinator,
    }) = &args.command
    {
        let request = proto::ClearFencesRequest {
            name: name.clone().unwrap_or_default(),
            all: *all,
        };
        let cleared = connect(coordinator)
            .await?
            .clear_fences(request)
            .await?
            .into_inner()
            .cleared;
        return super::print(&worker::cleared(&cleared)?);
    }
    let workers = connect(&args.coordinator)
        .await?
        .list_workers(ListWorkersRequest {})
        .await?
        .into_inner()
        .workers;
    let views = || workers.iter().map(WorkerView::from).collect::<Vec<_>>();
    print_json_or_text(args.json, views, || worker::table(&workers))
}
