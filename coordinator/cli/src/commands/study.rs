//! `trot study ...` and the study behind `trot up`: create a study on a remote coordinator or
//! on a local cluster, follow it with a progress bar (through restarts of the coordinator),
//! then write its report; inspect, watch and cancel studies.

use super::client::{self, Client, connect, state_name};
use super::local_cluster::LocalCluster;
use super::study_report;
use crate::cli::{CoordinatorUrl, ReportOut, StudyArgs, StudyCommand};
use crate::exit::InvalidInput;
use indicatif::{ProgressBar, ProgressStyle};
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use tonic::{Code, Status};
use trot_coordinator::run::has_ended;
use trot_proto::{self as proto, RunState, StudyConfig, StudyKind};

/// Runs per configuration when `--seeds` is not given.
pub const DEFAULT_SEEDS: u32 = 5;

/// Where local clusters keep their store, and reports go by default.
const RESULTS: &str = "trot-results";

pub async fn run(command: &StudyCommand) -> anyhow::Result<()> {
    match command {
        StudyCommand::Split {
            evaluations,
            candidates,
            study,
        } => {
            let configs = candidates.iter().map(|&candidates| StudyConfig {
                evaluations: *evaluations,
                candidates,
                ..Default::default()
            });
            conduct(StudyKind::Split, configs.collect(), study, DEFAULT_SEEDS).await
        }
        StudyCommand::Iterations {
            evaluations,
            candidates,
            study,
        } => {
            let configs = evaluations.iter().map(|&evaluations| StudyConfig {
                evaluations,
                candidates: *candidates,
                ..Default::default()
            });
            conduct(
                StudyKind::Iterations,
                configs.collect(),
                study,
                DEFAULT_SEEDS,
            )
            .await
        }
        StudyCommand::Duration {
            durations,
            evaluations,
            candidates,
            study,
        } => {
            let configs = durations.iter().map(|&duration| StudyConfig {
                evaluations: *evaluations,
                candidates: *candidates,
                duration,
                ..Default::default()
            });
            conduct(StudyKind::Duration, configs.collect(), study, DEFAULT_SEEDS).await
        }
        StudyCommand::Get {
            id,
            coordinator,
            json,
        } => {
            let study = get(&mut connect(coordinator).await?, id).await?;
            if *json {
                super::print(&format!(
                    "{}\n",
                    serde_json::to_string_pretty(&study_json(&study))?
                ))
            } else {
                super::print(&describe(&study)?)
            }
        }
        StudyCommand::List { coordinator } => {
            let studies = connect(coordinator)
                .await?
                .list_studies(proto::ListStudiesRequest {})
                .await?
                .into_inner()
                .studies;
            let mut out = String::from("id            state       kind        runs  name\n");
            for study in &studies {
                let spec = study.spec.clone().unwrap_or_default();
                writeln!(
                    out,
                    "{:<13} {:<11} {:<11} {:>4}  {}",
                    study.id,
                    state_name(study.state()),
                    kind_name(spec.kind()),
                    study.runs.len(),
                    spec.name
                )?;
            }
            super::print(&out)
        }
        StudyCommand::Watch { id, coordinator } => {
            let study = follow(&mut connect(coordinator).await?, id).await?;
            super::print(&describe(&study)?)
        }
        StudyCommand::Cancel { id, coordinator } => {
            let study = connect(coordinator)
                .await?
                .cancel_study(proto::GetStudyRequest { id: id.clone() })
                .await?
                .into_inner();
            super::print(&format!("{} {}\n", study.id, state_name(study.state())))
        }
        StudyCommand::Report {
            id,
            coordinator,
            out,
            robot,
        } => {
            let mut client = connect(coordinator).await?;
            let study = get(&mut client, id).await?;
            if !reportable(&study) {
                return Err(InvalidInput(format!(
                    "study {id} is {}: a report needs every run to have run its budget, \
                     succeeded or failed (watch it with `trot study watch {id}`)",
                    state_name(study.state())
                ))
                .into());
            }
            let folder = report_folder(out, &study)?;
            let text = study_report::write(&mut client, &study, &folder, out.force, robot).await?;
            super::print(&text)
        }
    }
}

/// Creates the study, follows it to the end and writes its report.
pub async fn conduct(
    kind: StudyKind,
    configs: Vec<StudyConfig>,
    args: &StudyArgs,
    default_seeds: u32,
) -> anyhow::Result<()> {
    if let Some(out) = &args.out.out
        && out.exists()
        && !args.out.force
    {
        return Err(exists(out).into());
    }
    let (base, bundle) = client::base_spec(&args.robot, &args.mutation, &args.episode)?;
    let mut spec = proto::StudySpec {
        name: args.name.clone().unwrap_or_else(|| kind_name(kind).into()),
        base: Some(base),
        configs,
        seeds: args.seeds.unwrap_or(default_seeds),
        first_seed: args.first_seed,
        ..Default::default()
    };
    spec.set_kind(kind);
    let request = proto::CreateStudyRequest {
        spec: Some(spec),
        bundle: Some(bundle),
    };
    match &args.coordinator {
        Some(url) => {
            let coordinator = CoordinatorUrl {
                coordinator: url.clone(),
                credentials: args.credentials.clone(),
            };
            let mut client = connect(&coordinator).await?;
            complete(&mut client, request, args).await
        }
        None => {
            let data = Path::new(RESULTS).join("data");
            let cluster = LocalCluster::start(&data, args.workers.max(1), 1).await?;
            eprintln!(
                "local cluster: coordinator at {} (store: {}), {} worker processes",
                cluster.url,
                data.join("trot.sqlite").display(),
                cluster.worker_count()
            );
            let outcome = tokio::select! {
                outcome = async {
                    let mut client = connect(&CoordinatorUrl::local(&cluster.url)).await?;
                    complete(&mut client, request, args).await
                } => outcome,
                _ = super::shutdown_signal() => Err(anyhow::anyhow!(
                    "interrupted; the study's committed rounds are kept in {} and its runs \
                     resume the next time a local cluster starts there",
                    data.display()
                )),
            };
            cluster.stop().await;
            outcome
        }
    }
}

async fn complete(
    client: &mut Client,
    request: proto::CreateStudyRequest,
    args: &StudyArgs,
) -> anyhow::Result<()> {
    let study = client.create_study(request).await?.into_inner();
    eprintln!(
        "study {} ({} runs); follow it elsewhere with `trot study watch {}`",
        study.id,
        study.runs.len(),
        study.id
    );
    let study = follow(client, &study.id).await?;
    let ended = || {
        anyhow::anyhow!(
            "study {} ended {}:\n{}",
            study.id,
            state_name(study.state()),
            describe(&study).unwrap_or_default()
        )
    };
    if !reportable(&study) {
        return Err(ended());
    }
    let folder = report_folder(&args.out, &study)?;
    let text = study_report::write(client, &study, &folder, args.out.force, &args.robot).await?;
    super::print(&text)?;
    // A failed run is shown apart in the report; the command still says the study failed.
    match study.state() {
        RunState::Succeeded => Ok(()),
        _ => Err(ended()),
    }
}

/// Every run has ended and none was cancelled, so each ran its budget or failed: the
/// report's statistics mean what they say.
fn reportable(study: &proto::Study) -> bool {
    has_ended(study.state()) && !study.runs.iter().any(|r| r.state() == RunState::Cancelled)
}

fn exists(out: &Path) -> InvalidInput {
    InvalidInput(format!(
        "{} exists: choose another --out, or add --force to replace it",
        out.display()
    ))
}

fn report_folder(out: &ReportOut, study: &proto::Study) -> anyhow::Result<PathBuf> {
    let kind = study
        .spec
        .as_ref()
        .map_or(StudyKind::Unspecified, |s| s.kind());
    let folder = out
        .out
        .clone()
        .unwrap_or_else(|| Path::new(RESULTS).join(format!("{}-{}", kind_name(kind), study.id)));
    if folder.exists() && !out.force {
        return Err(exists(&folder).into());
    }
    Ok(folder)
}

async fn get(client: &mut Client, id: &str) -> anyhow::Result<proto::Study> {
    Ok(client
        .get_study(proto::GetStudyRequest { id: id.to_string() })
        .await?
        .into_inner())
}

/// How long `follow` keeps calling a coordinator that went away: one restarted on its data
/// folder resumes the study, and the progress bar carries on.
const RECONNECT_PATIENCE: Duration = Duration::from_secs(120);
const RECONNECT_PAUSE: Duration = Duration::from_millis(500);

/// Follows a study with a progress bar over its evaluations until every run has ended,
/// through restarts of its coordinator.
async fn follow(client: &mut Client, id: &str) -> anyhow::Result<proto::Study> {
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} {pos}/{len} evaluations [{bar:30}] {elapsed_precise} (eta {eta}) {msg}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    let mut last: Option<proto::Study> = None;
    let mut lost_since: Option<Instant> = None;
    loop {
        let outcome = watch_until_lost(client, id, &bar, &mut last, &mut lost_since).await;
        if last.as_ref().is_some_and(|s| has_ended(s.state())) {
            break;
        }
        let lost = match outcome {
            Ok(()) => Status::unavailable("the study's stream ended before the study"),
            Err(status) if is_outage(&status) => status,
            Err(status) => return Err(status.into()),
        };
        let since = *lost_since.get_or_insert_with(Instant::now);
        if since.elapsed() > RECONNECT_PATIENCE {
            bar.finish_and_clear();
            anyhow::bail!(
                "lost the coordinator for {} s while following study {id} ({}); it keeps \
                 running there: `trot study watch {id}` once it is back",
                RECONNECT_PATIENCE.as_secs(),
                lost.message()
            );
        }
        bar.set_message("coordinator unreachable, retrying");
        tokio::time::sleep(RECONNECT_PAUSE).await;
    }
    bar.finish_and_clear();
    last.ok_or_else(|| anyhow::anyhow!("the coordinator sent no status for study {id}"))
}

/// Shows the study's progress until its stream ends (Ok) or breaks (the status).
async fn watch_until_lost(
    client: &mut Client,
    id: &str,
    bar: &ProgressBar,
    last: &mut Option<proto::Study>,
    lost_since: &mut Option<Instant>,
) -> Result<(), Status> {
    let mut events = client
        .watch_study(proto::GetStudyRequest { id: id.to_string() })
        .await?
        .into_inner();
    while let Some(study) = events.message().await? {
        *lost_since = None;
        bar.set_length(study.evaluations_total);
        bar.set_position(study.evaluations_done);
        let ended = study.runs.iter().filter(|r| has_ended(r.state())).count();
        let waiting = if study.waiting_for_workers {
            " (waiting for workers)"
        } else {
            ""
        };
        bar.set_message(format!("{ended}/{} runs done{waiting}", study.runs.len()));
        *last = Some(study);
    }
    Ok(())
}

/// A status that means the coordinator is away (stopped, restarting, unreachable), not that
/// the call was wrong.
fn is_outage(status: &Status) -> bool {
    matches!(
        status.code(),
        Code::Unavailable | Code::Unknown | Code::Internal | Code::Cancelled | Code::Aborted
    )
}

pub fn kind_name(kind: StudyKind) -> &'static str {
    match kind {
        StudyKind::Split => "split",
        StudyKind::Iterations => "iterations",
        StudyKind::Duration => "duration",
        StudyKind::Unspecified => "unknown",
    }
}

/// A study's status as text: its state, then a line per configuration.
fn describe(study: &proto::Study) -> Result<String, std::fmt::Error> {
    let spec = study.spec.clone().unwrap_or_default();
    let mut out = String::new();
    writeln!(
        out,
        "study {} ({}, {}): {}, {}/{} evaluations{}",
        study.id,
        spec.name,
        kind_name(spec.kind()),
        state_name(study.state()),
        study.evaluations_done,
        study.evaluations_total,
        if study.waiting_for_workers {
            ", waiting for workers"
        } else {
            ""
        }
    )?;
    for (i, config) in spec.configs.iter().enumerate() {
        let runs: Vec<&proto::StudyRun> =
            study.runs.iter().filter(|r| r.config == i as u32).collect();
        let best: Vec<String> = runs
            .iter()
            .map(|r| {
                if r.best_fitness.is_finite() {
                    format!("{:.3}", r.best_fitness)
                } else {
                    "-".into()
                }
            })
            .collect();
        writeln!(
            out,
            "  {:<18} {} runs, best so far (m): {}",
            config.label,
            runs.len(),
            best.join(" ")
        )?;
    }
    Ok(out)
}

fn study_json(study: &proto::Study) -> serde_json::Value {
    let spec = study.spec.clone().unwrap_or_default();
    serde_json::json!({
        "id": study.id,
        "name": spec.name,
        "kind": kind_name(spec.kind()),
        "state": state_name(study.state()),
        "bundle_hash": study.bundle_hash,
        "evaluations_done": study.evaluations_done,
        "evaluations_total": study.evaluations_total,
        "waiting_for_workers": study.waiting_for_workers,
        "seeds": spec.seeds,
        "first_seed": spec.first_seed,
        "configs": spec.configs.iter().map(|c| serde_json::json!({
            "label": c.label, "evaluations": c.evaluations, "candidates": c.candidates,
            "duration": c.duration,
        })).collect::<Vec<_>>(),
        "runs": study.runs.iter().map(|r| serde_json::json!({
            "id": r.run_id, "config": r.config, "seed_index": r.seed_index,
            "state": state_name(r.state()), "evaluations_done": r.evaluations_done,
            "best_fitness": r.best_fitness.is_finite().then_some(r.best_fitness),
        })).collect::<Vec<_>>(),
    })
}
