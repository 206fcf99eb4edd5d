//! `trot run ...` and `trot workers`: the client commands.

use super::client::{self, connect, describe, run_json, state_name};
use crate::cli::{CoordinatorUrl, RunCommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::fmt::Write;
use trot_proto::{self as proto, ListRunsRequest, ListWorkersRequest};

pub async fn run(command: &RunCommand) -> anyhow::Result<()> {
    match command {
        RunCommand::Create {
            coordinator,
            spec,
            json,
        } => {
            let request = client::create_request(spec)?;
            let run = connect(coordinator)
                .await?
                .create_run(request)
                .await?
                .into_inner();
            if *json {
                super::print(&format!(
                    "{}\n",
                    serde_json::to_string_pretty(&run_json(&run))?
                ))
            } else {
                super::print(&format!("{}\n", run.id))
            }
        }
        RunCommand::Get {
            id,
            coordinator,
            json,
        } => {
            let run = get(coordinator, id).await?;
            if *json {
                super::print(&format!(
                    "{}\n",
                    serde_json::to_string_pretty(&run_json(&run))?
                ))
            } else {
                super::print(&describe(&run)?)
            }
        }
        RunCommand::List { coordinator, json } => {
            let runs = connect(coordinator)
                .await?
                .list_runs(ListRunsRequest {})
                .await?
                .into_inner()
                .runs;
            if *json {
                let runs: Vec<_> = runs.iter().map(run_json).collect();
                return super::print(&format!("{}\n", serde_json::to_string_pretty(&runs)?));
            }
            let mut out =
                String::from("id            state       robot        round      best (m)\n");
            for run in &runs {
                writeln!(
                    out,
                    "{:<13} {:<11} {:<12} {:>4}/{:<5} {}",
                    run.id,
                    state_name(run.state()),
                    run.spec.as_ref().map_or("", |s| s.robot.as_str()),
                    run.round,
                    run.total_rounds,
                    if run.best_fitness.is_finite() {
                        format!("{:.4}", run.best_fitness)
                    } else {
                        "-".into()
                    }
                )?;
            }
            super::print(&out)
        }
        RunCommand::Watch { id, coordinator } => {
            let run = watch(coordinator, id).await?;
            super::print(&describe(&run)?)
        }
        RunCommand::Cancel { id, coordinator } => {
            let run = connect(coordinator)
                .await?
                .cancel_run(proto::GetRunRequest { id: id.clone() })
                .await?
                .into_inner();
            super::print(&format!("{} {}\n", run.id, state_name(run.state())))
        }
        RunCommand::Results {
            id,
            coordinator,
            out,
        } => {
            let run = get(coordinator, id).await?;
            client::write_results(&run, out)?;
            super::print(&format!(
                "wrote best-gait.json, history.csv and run.json to {}\n",
                out.display()
            ))
        }
    }
}

async fn get(coordinator: &CoordinatorUrl, id: &str) -> anyhow::Result<proto::Run> {
    Ok(connect(coordinator)
        .await?
        .get_run(proto::GetRunRequest { id: id.to_string() })
        .await?
        .into_inner())
}

/// Follows a run with a progress bar until it ends; returns its final status.
pub async fn watch(coordinator: &CoordinatorUrl, id: &str) -> anyhow::Result<proto::Run> {
    let mut events = connect(coordinator)
        .await?
        .watch_run(proto::GetRunRequest { id: id.to_string() })
        .await?
        .into_inner();
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} round {pos}/{len} [{bar:30}] {elapsed_precise} {msg}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    let mut last = None;
    while let Some(run) = events.message().await? {
        bar.set_length(u64::from(run.total_rounds));
        bar.set_position(u64::from(run.round));
        let best = if run.best_fitness.is_finite() {
            format!("best {:.4} m", run.best_fitness)
        } else {
            String::new()
        };
        let waiting = if run.waiting_for_workers {
            " (waiting for workers)"
        } else {
            ""
        };
        bar.set_message(format!("{best}{waiting}"));
        last = Some(run);
    }
    bar.finish_and_clear();
    last.ok_or_else(|| anyhow::anyhow!("the coordinator sent no status for run {id}"))
}

pub async fn workers(coordinator: &CoordinatorUrl, json: bool) -> anyhow::Result<()> {
    let workers = connect(coordinator)
        .await?
        .list_workers(ListWorkersRequest {})
        .await?
        .into_inner()
        .workers;
    if json {
        let list: Vec<_> = workers
            .iter()
            .map(|w| {
                serde_json::json!({"id": w.id, "name": w.name, "slots": w.slots, "busy": w.busy,
                                        "version": w.version, "evaluations": w.evaluations,
                                        "last_heard_s": w.last_heard_s, "silent": w.silent})
            })
            .collect();
        return super::print(&format!("{}\n", serde_json::to_string_pretty(&list)?));
    }
    let mut out = String::from(
        "id                   name                 slots busy evaluations  last heard\n",
    );
    for w in &workers {
        writeln!(
            out,
            "{:<20} {:<20} {:>5} {:>4} {:>11}  {:.1} s ago{}",
            w.id,
            w.name,
            w.slots,
            w.busy,
            w.evaluations,
            w.last_heard_s,
            if w.silent { " (silent)" } else { "" }
        )?;
    }
    super::print(&out)
}
