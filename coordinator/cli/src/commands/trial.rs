//! `trot trial list|approve|reject|fitness`: an operator's calls on a physical run's trials
//! (docs/physical.md). Each change prints the trial as it now stands.

use super::client::connect;
use super::print_json_or_text;
use crate::cli::{TrialCommand, TrialStateArg};
use crate::views::trial::{self, TrialView};
use trot_proto::{self as proto, TrialState, set_trial_fitness_request};

pub async fn run(command: &TrialCommand) -> anyhow::Result<()> {
    match command {
        TrialCommand::List {
            run,
            state,
            coordinator,
            json,
        } => {
            let request = proto::ListTrialsRequest {
                run_id: run.clone(),
                state: state.map_or(TrialState::Unspecified, state_of) as i32,
            };
            let trials = connect(coordinator)
                .await?
                .list_trials(request)
                .await?
                .into_inner()
                .trials;
            let views = || trials.iter().map(TrialView::from).collect::<Vec<_>>();
            print_json_or_text(*json, views, || trial::table(&trials))
        }
        TrialCommand::Approve { trial, coordinator } => {
            let request = proto::TrialRequest { id: trial.clone() };
            let trial = connect(coordinator)
                .await?
                .approve_trial(request)
                .await?
                .into_inner();
            super::print(&trial::changed(&trial))
        }
        TrialCommand::Reject {
            trial,
            reason,
            coordinator,
        } => {
            let request = proto::RejectTrialRequest {
                id: trial.clone(),
                reason: reason.clone(),
            };
            let trial = connect(coordinator)
                .await?
                .reject_trial(request)
                .await?
                .into_inner();
            super::print(&trial::changed(&trial))
        }
        TrialCommand::Fitness {
            trial,
            value,
            invalid: _,
            reason,
            coordinator,
        } => {
            use set_trial_fitness_request::Result;
            // clap lets exactly one of a value and --invalid --reason through.
            let result = match (value, reason) {
                (Some(value), _) => Result::Fitness(*value),
                (None, reason) => Result::Invalid(reason.clone().unwrap_or_default()),
            };
            let request = proto::SetTrialFitnessRequest {
                id: trial.clone(),
                result: Some(result),
            };
            let trial = connect(coordinator)
                .await?
                .set_trial_fitness(request)
                .await?
                .into_inner();
            super::print(&trial::changed(&trial))
        }
    }
}

fn state_of(state: TrialStateArg) -> TrialState {
    match state {
        TrialStateArg::AwaitingApproval => TrialState::AwaitingApproval,
        TrialStateArg::Queued => TrialState::Queued,
        TrialStateArg::Running => TrialState::Running,
        TrialStateArg::AwaitingFitness => TrialState::AwaitingFitness,
        TrialStateArg::Done => TrialState::Done,
        TrialStateArg::Invalid => TrialState::Invalid,
        TrialStateArg::Rejected => TrialState::Rejected,
        TrialStateArg::Failed => TrialState::Failed,
    }
}
