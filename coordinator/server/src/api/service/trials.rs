//! TrotService's calls on a physical run's trials ([`crate::physical::trials`]): ListTrials from the
//! store (the round in flight as it stands), and the operator's ApproveTrial, RejectTrial and
//! SetTrialFitness on the trial a gate holds. Each call is logged with the trial it changed.

use crate::coordinator::Coordinator;
use crate::physical::trials::Verdict;
use tonic::Status;
use trot_proto::{self as proto, TrialState, set_trial_fitness_request};

/// A run's trials, all or those in the state asked for.
pub fn list(
    coordinator: &Coordinator,
    request: proto::ListTrialsRequest,
) -> Result<proto::ListTrialsResponse, Status> {
    let state = TrialState::try_from(request.state).map_err(|_| {
        Status::invalid_argument(format!(
            "state = {}: not a trial state (TRIAL_STATE_AWAITING_APPROVAL = 1 .. \
             TRIAL_STATE_FAILED = 8, or 0 for every trial)",
            request.state
        ))
    })?;
    if coordinator.runs.get(&request.run_id).is_none() {
        return Err(Status::not_found(format!(
            "no run with id '{}'",
            request.run_id
        )));
    }
    let trials = coordinator
        .trials
        .list(&coordinator.store, &request.run_id, state)?;
    Ok(proto::ListTrialsResponse { trials })
}

pub fn approve(
    coordinator: &Coordinator,
    request: proto::TrialRequest,
) -> Result<proto::Trial, Status> {
    let trial = coordinator
        .trials
        .approve(&coordinator.store, &request.id)?;
    tracing::info!(trial = %trial.id, "trial approved by the operator");
    Ok(trial)
}

pub fn reject(
    coordinator: &Coordinator,
    request: proto::RejectTrialRequest,
) -> Result<proto::Trial, Status> {
    let trial = coordinator
        .trials
        .reject(&coordinator.store, &request.id, &request.reason)?;
    tracing::info!(trial = %trial.id, reason = %trial.reason, "trial rejected by the operator");
    Ok(trial)
}

pub fn set_fitness(
    coordinator: &Coordinator,
    request: proto::SetTrialFitnessRequest,
) -> Result<proto::Trial, Status> {
    let verdict = match request.result {
        Some(set_trial_fitness_request::Result::Fitness(fitness)) => Verdict::Fitness(fitness),
        Some(set_trial_fitness_request::Result::Invalid(reason)) => Verdict::Invalid(reason),
        None => {
            return Err(Status::invalid_argument(
                "result: give a fitness, or that the trial was invalid and why",
            ));
        }
    };
    let trial = coordinator
        .trials
        .set_fitness(&coordinator.store, &request.id, verdict)?;
    tracing::info!(trial = %trial.id, state = ?trial.state(), "trial given its result by the operator");
    Ok(trial)
}
