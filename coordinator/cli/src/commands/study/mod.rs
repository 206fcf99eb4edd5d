//! `trot study ...` (and the study behind `trot up`): [`conduct`] creates a study on a
//! remote coordinator or a local cluster, follows it and writes its report; the other
//! commands inspect, follow, cancel and report studies. Following and cancelling are
//! `commands::tracked`'s, printing `views::study`'s.

mod assess;
mod conduct;
mod report;

pub use conduct::{DEFAULT_SEEDS, conduct};

use super::client::{Client, connect, wire_strategy};
use super::follow::watch;
use super::tracked::cancel;
use crate::cli::{StrategyArg, StrategyArgs, StudyArgs, StudyCommand};
use crate::exit::InvalidInput;
use crate::views::study::{StudyView, describe, table};
use clap::ValueEnum;
use trot_proto::states::state_name;
use trot_proto::{self as proto, StudyConfig, StudyKind};

pub async fn run(command: &StudyCommand) -> anyhow::Result<()> {
    match command {
        StudyCommand::Split {
            evaluations,
            candidates,
            study,
        } => {
            let configs = split_configs(*evaluations, candidates);
            conduct(
                StudyKind::Split,
                configs,
                None,
                study,
                &study.strategy,
                DEFAULT_SEEDS,
            )
            .await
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
                None,
                study,
                &study.strategy,
                DEFAULT_SEEDS,
            )
            .await
        }
        StudyCommand::Strategies {
            strategies,
            evaluations,
            candidates,
            study,
        } => {
            let configs = strategy_configs(strategies, *evaluations, *candidates, study)?;
            conduct(
                StudyKind::Strategies,
                configs,
                None,
                study,
                &StrategyArgs::default(),
                DEFAULT_SEEDS,
            )
            .await
        }
        StudyCommand::Duration {
            durations,
            evaluations,
            candidates,
            assess_duration,
            assess_starts,
            assess_yaw,
            assess_offset,
            study,
        } => {
            let configs = durations.iter().map(|&duration| StudyConfig {
                evaluations: *evaluations,
                candidates: *candidates,
                duration,
                ..Default::default()
            });
            let starts = (*assess_starts != 1).then_some(proto::Robustness {
                conditions: *assess_starts,
                yaw_deg: *assess_yaw,
                offset_m: *assess_offset,
            });
            let assessment = (*assess_duration > 0.0).then_some(proto::Assessment {
                duration: *assess_duration,
                starts,
            });
            conduct(
                StudyKind::Duration,
                configs.collect(),
                assessment,
                study,
                &study.strategy,
                DEFAULT_SEEDS,
            )
            .await
        }
        StudyCommand::Get {
            id,
            coordinator,
            json,
        } => {
            let study = get(&mut connect(coordinator).await?, id).await?;
            super::print_json_or_text(*json, || StudyView::from(&study), || describe(&study))
        }
        StudyCommand::List { coordinator } => {
            let studies = connect(coordinator)
                .await?
                .list_studies(proto::ListStudiesRequest {})
                .await?
                .into_inner()
                .studies;
            super::print(&table(&studies)?)
        }
        StudyCommand::Watch { id, coordinator } => {
            let study: proto::Study = watch(coordinator, id).await?;
            super::print(&describe(&study)?)
        }
        StudyCommand::Cancel { id, coordinator } => cancel::<proto::Study>(coordinator, id).await,
        StudyCommand::Delete { id, coordinator } => {
            let request = proto::DeleteStudyRequest { id: id.clone() };
            let deleted = connect(coordinator)
                .await?
                .delete_study(request)
                .await?
                .into_inner();
            super::print(&crate::views::data::deleted(&deleted)?)
        }
        StudyCommand::Report {
            id,
            coordinator,
            out,
            robot,
        } => {
            let mut client = connect(coordinator).await?;
            let study = get(&mut client, id).await?;
            if !report::reportable(&study) {
                return Err(InvalidInput(format!(
                    "study {id} is {}: a report needs every run to have run its budget, \
                     succeeded or failed (watch it with `trot study watch {id}`)",
                    state_name(study.state())
                ))
                .into());
            }
            let folder = report::report_folder(out, &study)?;
            let text = report::write(&mut client, &study, &folder, out, robot).await?;
            super::print(&text)
        }
    }
}

/// A split study's configurations: one budget of `evaluations`, each of `candidates` per round
/// (`trot study split`, `trot up`).
pub fn split_configs(evaluations: u64, candidates: &[u32]) -> Vec<StudyConfig> {
    candidates
        .iter()
        .map(|&candidates| StudyConfig {
            evaluations,
            candidates,
            ..Default::default()
        })
        .collect()
}

/// A strategies study's configurations: one per strategy, at one budget; `--restart-after`
/// is the restarts configuration's, and `--strategy` is refused (the list names them).
fn strategy_configs(
    strategies: &[StrategyArg],
    evaluations: u64,
    candidates: u32,
    study: &StudyArgs,
) -> Result<Vec<StudyConfig>, InvalidInput> {
    if let Some(strategy) = study.strategy.strategy {
        return Err(InvalidInput(format!(
            "--strategy {}: a strategies study compares the --strategies it is given",
            strategy
                .to_possible_value()
                .map_or(String::new(), |v| v.get_name().to_string())
        )));
    }
    let restart_after = study.strategy.restart_after;
    if restart_after.is_some() && !strategies.contains(&StrategyArg::Restarts) {
        return Err(InvalidInput(
            "--restart-after: only with restarts among --strategies".into(),
        ));
    }
    Ok(strategies
        .iter()
        .map(|&strategy| {
            let mut config = StudyConfig {
                evaluations,
                candidates,
                restart_after: match strategy {
                    StrategyArg::Restarts => restart_after.unwrap_or(0),
                    _ => 0,
                },
                ..Default::default()
            };
            config.set_strategy(wire_strategy(strategy));
            config
        })
        .collect())
}

async fn get(client: &mut Client, id: &str) -> anyhow::Result<proto::Study> {
    Ok(client
        .get_study(proto::GetStudyRequest { id: id.to_string() })
        .await?
        .into_inner())
}
