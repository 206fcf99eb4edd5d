//! A duration study's assessment (StudySpec.assessment; docs/study.md, "The Pareto
//! duration"): each succeeded run's best gait evaluated again on the study's long window, so
//! that a training duration is judged by how its gait really walks.
//!
//! The client that conducts or reports the study runs it, on the study's coordinator, as ordinary
//! runs: one assessment run per gait, a warm start from it (RunSpec.initial_gait) with the long
//! window and the smallest budget (one candidate), whose round 0 fitness is the gait's long-window
//! distance. They are the coordinator's runs, so they survive its restarts and resume like any
//! other; and an assessment run is recognised by its spec (the study's robot, the gait, the window,
//! the starts, the seed, the budget), so a second `trot study report` after an interrupted one
//! waits for the runs already there instead of creating them again.

use crate::commands::client::Client;
use crate::commands::follow::follow;
use crate::commands::run::list_all;
use std::collections::HashMap;
use trot_proto::states::state_name;
use trot_proto::{self as proto, RunState, Strategy, robot_ref};

/// The long-window distance (m) of each assessed run's best gait, by the run's id; empty for a
/// study without an assessment.
pub async fn assess(
    client: &mut Client,
    study: &proto::Study,
    runs: &[proto::Run],
) -> anyhow::Result<HashMap<String, f64>> {
    let Some(window) = study.spec.as_ref().and_then(|s| s.assessment) else {
        return Ok(HashMap::new());
    };
    let planned: Vec<(&str, proto::RunSpec)> = runs
        .iter()
        .filter(|run| run.state() == RunState::Succeeded)
        .filter_map(|run| {
            Some((
                run.id.as_str(),
                assessment_spec(run, window.duration, window.starts)?,
            ))
        })
        .collect();
    // Two runs with the same best gait (a seed's initial gait, kept by every configuration)
    // share one assessment: round 0's fitness depends on the gait and the window alone.
    let mut known = list_all(client).await?;
    let mut assessments = Vec::new();
    for (member, spec) in planned {
        let found = known.iter().find(|r| {
            r.bundle_hash == study.bundle_hash
                && r.spec.as_ref().is_some_and(|s| same_assessment(s, &spec))
                && !matches!(r.state(), RunState::Cancelled | RunState::Failed)
        });
        let id = match found {
            Some(run) => run.id.clone(),
            None => {
                let id = create(client, study, spec.clone()).await?;
                known.push(proto::Run {
                    id: id.clone(),
                    bundle_hash: study.bundle_hash.clone(),
                    spec: Some(spec),
                    ..Default::default()
                });
                id
            }
        };
        assessments.push((member, id));
    }
    let distinct: std::collections::BTreeSet<&str> =
        assessments.iter().map(|(_, id)| id.as_str()).collect();
    eprintln!(
        "assessing {} best gaits on a {} s window ({} assessment runs)",
        assessments.len(),
        window.duration,
        distinct.len()
    );
    let mut distances = HashMap::new();
    for (member, id) in &assessments {
        let ended: proto::Run = follow(client, id).await?;
        if ended.state() != RunState::Succeeded {
            eprintln!(
                "warning: assessment run {id} of run {member} ended {}: that run is left out \
                 of the Pareto front",
                state_name(ended.state())
            );
            continue;
        }
        let run = client
            .get_run(proto::GetRunRequest { id: id.clone() })
            .await?
            .into_inner();
        if let Some(initial) = run.rounds.iter().find(|r| r.round == 0) {
            distances.insert(member.to_string(), initial.best_fitness);
        }
    }
    Ok(distances)
}

/// The assessment run of `run`'s best gait: its spec with that gait as the warm start, the
/// long window, the assessment's perturbed starts (if any; else the run's own robustness), one
/// candidate of budget and the hill-climber (any strategy evaluates round 0 alike, but CMA-ES
/// refuses one candidate); none for a run without a best gait.
fn assessment_spec(
    run: &proto::Run,
    window: f64,
    starts: Option<proto::Robustness>,
) -> Option<proto::RunSpec> {
    let mut spec = run.spec.clone()?;
    spec.initial_gait = Some(run.best_gait.clone()?);
    spec.evaluations = 1;
    spec.candidates = 1;
    spec.set_strategy(Strategy::HillClimber);
    spec.restart_after = 0;
    spec.champion_reevaluations = 0;
    if starts.is_some() {
        spec.robustness = starts;
    }
    let mut settings = spec.settings.unwrap_or_default();
    settings.duration = window;
    spec.settings = Some(settings);
    Some(spec)
}

/// Whether `existing` (as the coordinator completed it) is the assessment `planned` asks for:
/// the same gait, episode, starts, seed, budget and workers.
fn same_assessment(existing: &proto::RunSpec, planned: &proto::RunSpec) -> bool {
    existing.initial_gait == planned.initial_gait
        && existing.settings == planned.settings
        && existing.robustness == planned.robustness
        && existing.seed == planned.seed
        && existing.evaluations == planned.evaluations
        && existing.candidates == planned.candidates
        && existing.requires == planned.requires
        && existing.replicas == planned.replicas
        && existing.strategy == planned.strategy
}

/// Creates the assessment run on the study's robot, named by its bundle's hash.
async fn create(
    client: &mut Client,
    study: &proto::Study,
    spec: proto::RunSpec,
) -> anyhow::Result<String> {
    let request = proto::CreateRunRequest {
        spec: Some(spec),
        bundle: None,
        robot: Some(proto::RobotRef {
            robot: Some(robot_ref::Robot::BundleHash(study.bundle_hash.clone())),
        }),
    };
    Ok(client.create_run(request).await?.into_inner().id)
}
