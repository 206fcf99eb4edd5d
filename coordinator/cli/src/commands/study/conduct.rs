//! Conducting a study: create it on a remote coordinator or on a local cluster started for
//! it, follow it to the end, then write its report.

use super::report::{self, RESULTS, refuse_existing, report_folder, reportable};
use crate::cli::{CoordinatorUrl, StrategyArgs, StudyArgs};
use crate::commands::client::{self, Client, connect};
use crate::commands::follow::follow;
use crate::commands::local_cluster::LocalCluster;
use crate::views::study::{describe, kind_name};
use std::path::Path;
use trot_proto::states::state_name;
use trot_proto::{self as proto, RunState, StudyConfig, StudyKind};

/// Runs per configuration when `--seeds` is not given.
pub const DEFAULT_SEEDS: u32 = 5;

/// Creates the study (assessed on a long window if `assessment`), its base spec's strategy
/// `base_strategy`, follows it to the end and writes its report.
pub async fn conduct(
    kind: StudyKind,
    configs: Vec<StudyConfig>,
    assessment: Option<proto::Assessment>,
    args: &StudyArgs,
    base_strategy: &StrategyArgs,
    default_seeds: u32,
) -> anyhow::Result<()> {
    if let Some(out) = &args.out.out {
        refuse_existing(out, args.out.force)?;
    }
    let (base, bundle) = client::base_spec(
        &args.robot,
        &args.mutation,
        &args.episode,
        &args.terrain,
        &args.robustness,
        &args.serving,
    )?;
    let base = proto::RunSpec {
        replicas: args.verification.replicas,
        ..client::strategy_spec(base_strategy, base)
    };
    let mut spec = proto::StudySpec {
        name: args.name.clone().unwrap_or_else(|| kind_name(kind).into()),
        base: Some(base),
        configs,
        seeds: args.seeds.unwrap_or(default_seeds),
        first_seed: args.first_seed,
        assessment,
        ..Default::default()
    };
    spec.set_kind(kind);
    let request = proto::CreateStudyRequest {
        spec: Some(spec),
        bundle: Some(bundle),
        robot: None,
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
        None => on_a_local_cluster(request, args).await,
    }
}

/// Conducts the study on a local cluster kept under `RESULTS`, stopped on the way out, also
/// on Ctrl-C.
async fn on_a_local_cluster(
    request: proto::CreateStudyRequest,
    args: &StudyArgs,
) -> anyhow::Result<()> {
    let data = Path::new(RESULTS).join("data");
    let cluster = LocalCluster::start(&data, args.workers.max(1), 1).await?;
    eprintln!(
        "local cluster: coordinator at {} (store: {}), {} worker processes\n\
         dashboard: {}",
        cluster.url,
        data.join("trot.sqlite").display(),
        cluster.worker_count(),
        cluster.dashboard
    );
    let outcome = tokio::select! {
        outcome = async {
            let mut client = connect(&CoordinatorUrl::local(&cluster.url)).await?;
            complete(&mut client, request, args).await
        } => outcome,
        _ = crate::commands::shutdown_signal() => Err(anyhow::anyhow!(
            "interrupted; the study's committed rounds are kept in {} and its runs \
             resume the next time a local cluster starts there",
            data.display()
        )),
    };
    cluster.stop().await;
    outcome
}

/// Creates the study, follows it, and writes its report if its statistics mean something.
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
    let study: proto::Study = follow(client, &study.id).await?;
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
    let text = report::write(client, &study, &folder, &args.out, &args.robot).await?;
    crate::commands::print(&text)?;
    // A failed run is shown apart in the report; the command still says the study failed.
    match study.state() {
        RunState::Succeeded => Ok(()),
        _ => Err(ended()),
    }
}
