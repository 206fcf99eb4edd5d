//! What client commands share: dialling the coordinator, packing the robot, showing runs.

use crate::cli::{
    CoordinatorUrl, EpisodeArgs, MutationArgs, MutationRuleArg, RobotArg, RunSpecArgs,
};
use crate::exit::InvalidInput;
use anyhow::Context;
use std::fmt::Write;
use tonic::service::interceptor::InterceptedService;
use tonic::transport::Channel;
use trot_proto::auth::{CLIENT_TOKEN_ENV, PresentToken, read_token};
use trot_proto::dial::{DialError, dial};
use trot_proto::limits::MAX_MESSAGE_BYTES;
use trot_proto::trot_service_client::TrotServiceClient;
use trot_proto::{self as proto, MutationRule, RunState};
use trot_worker::{PackedBundle, RobotBundle};

pub type Client = TrotServiceClient<InterceptedService<Channel, PresentToken>>;

/// Dials the coordinator at `coordinator.coordinator`, presenting the client token (from
/// `--token-file` or `TROT_CLIENT_TOKEN`) if there is one.
pub async fn connect(coordinator: &CoordinatorUrl) -> anyhow::Result<Client> {
    let url = &coordinator.coordinator;
    let credentials = &coordinator.credentials;
    let token =
        read_token(credentials.token_file.as_deref(), CLIENT_TOKEN_ENV).map_err(InvalidInput)?;
    let channel = dial(url, &credentials.tls()).await.map_err(|e| match e {
        DialError::Invalid(message) => anyhow::Error::new(InvalidInput(message)),
        DialError::Unreachable(message) => anyhow::anyhow!(message),
    })?;
    Ok(
        TrotServiceClient::with_interceptor(channel, PresentToken(token))
            .max_decoding_message_size(MAX_MESSAGE_BYTES)
            .max_encoding_message_size(MAX_MESSAGE_BYTES),
    )
}

/// The create request for `spec`: the robot is loaded and packed here, so the coordinator
/// can be on another machine.
pub fn create_request(spec: &RunSpecArgs) -> anyhow::Result<proto::CreateRunRequest> {
    let (base, bundle) = base_spec(&spec.robot, &spec.mutation, &spec.episode)?;
    Ok(proto::CreateRunRequest {
        spec: Some(proto::RunSpec {
            evaluations: spec.evaluations,
            candidates: spec.candidates,
            seed: spec.seed,
            ..base
        }),
        bundle: Some(bundle),
    })
}

/// The robot loaded and packed, and a spec with its name, the mutation and the episode
/// settings (the budget and seed left at zero).
pub fn base_spec(
    robot: &RobotArg,
    mutation: &MutationArgs,
    episode: &EpisodeArgs,
) -> anyhow::Result<(proto::RunSpec, proto::Bundle)> {
    let bundle = RobotBundle::load(&robot.robot)?;
    let packed = PackedBundle::pack(&bundle)?;
    let mutation_rule = match mutation.mutation_rule {
        MutationRuleArg::Paper => MutationRule::Paper,
        MutationRuleArg::SeedCode => MutationRule::SeedCode,
    };
    let spec = proto::RunSpec {
        robot: bundle.name.clone(),
        mutation_scale: mutation.mutation_scale,
        mutation_rule: mutation_rule as i32,
        mutation_rate: mutation.mutation_rate,
        settings: Some(episode.settings().into()),
        ..Default::default()
    };
    Ok((spec, (&packed).into()))
}

pub fn state_name(state: RunState) -> &'static str {
    match state {
        RunState::Unspecified => "unknown",
        RunState::Queued => "queued",
        RunState::Running => "running",
        RunState::Succeeded => "succeeded",
        RunState::Failed => "failed",
        RunState::Cancelled => "cancelled",
    }
}

/// A run's status as text.
pub fn describe(run: &proto::Run) -> Result<String, std::fmt::Error> {
    let mut out = String::new();
    let spec = run.spec.clone().unwrap_or_default();
    writeln!(out, "run           {}", run.id)?;
    writeln!(
        out,
        "robot         {} (bundle {})",
        spec.robot,
        &run.bundle_hash[..12.min(run.bundle_hash.len())]
    )?;
    writeln!(
        out,
        "budget        {} evaluations, {} candidates per round, seed {}, mutation scale {}",
        spec.evaluations, spec.candidates, spec.seed, spec.mutation_scale
    )?;
    let waiting = if run.waiting_for_workers {
        " (waiting for workers)"
    } else {
        ""
    };
    writeln!(out, "state         {}{waiting}", state_name(run.state()))?;
    writeln!(
        out,
        "progress      round {} of {}, {} evaluations done",
        run.round, run.total_rounds, run.evaluations_done
    )?;
    if run.best_fitness.is_finite() {
        writeln!(out, "best          {:.4} m", run.best_fitness)?;
    }
    if !run.workers.is_empty() {
        writeln!(out, "workers       {}", run.workers.join(", "))?;
    }
    if !run.error.is_empty() {
        writeln!(out, "error         {}", run.error)?;
    }
    if let Some(last) = run.rounds.last() {
        let t = last.times.unwrap_or_default();
        writeln!(
            out,
            "last round    mutation {:.6} s, evaluation {:.3} s, selection {:.6} s, waiting {:.3} s",
            t.mutation, t.evaluation, t.selection, t.waiting
        )?;
    }
    Ok(out)
}

/// The round history as CSV: one row per round.
pub fn history_csv(run: &proto::Run) -> String {
    let mut csv = String::from(
        "round,best_fitness_m,round_best_m,improved,mutation_s,evaluation_s,selection_s,waiting_s,wall_s,slowest_candidate_s\n",
    );
    for r in &run.rounds {
        let t = r.times.unwrap_or_default();
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{}\n",
            r.round,
            r.best_fitness,
            r.round_best,
            r.improved,
            t.mutation,
            t.evaluation,
            t.selection,
            t.waiting,
            t.wall,
            t.slowest_candidate
        ));
    }
    csv
}

/// Writes best-gait.json, history.csv and run.json for `run` into `out`.
pub fn write_results(run: &proto::Run, out: &std::path::Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let gait: trot_worker::Gait = run.best_gait.clone().unwrap_or_default().into();
    let write = |name: &str, text: String| {
        let path = out.join(name);
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))
    };
    write(
        "best-gait.json",
        serde_json::to_string_pretty(&gait)? + "\n",
    )?;
    write("history.csv", history_csv(run))?;
    write(
        "run.json",
        serde_json::to_string_pretty(&run_json(run))? + "\n",
    )?;
    Ok(())
}

/// A run as JSON, with the best gait in the form `trot eval --gait` reads.
pub fn run_json(run: &proto::Run) -> serde_json::Value {
    let spec = run.spec.clone().unwrap_or_default();
    let settings = spec.settings.unwrap_or_default();
    let gait: trot_worker::Gait = run.best_gait.clone().unwrap_or_default().into();
    let rounds: Vec<_> = run
        .rounds
        .iter()
        .map(|r| {
            let t = r.times.unwrap_or_default();
            serde_json::json!({"round": r.round, "best_fitness": r.best_fitness,
                "round_best": r.round_best, "improved": r.improved,
                "times": {"mutation": t.mutation, "evaluation": t.evaluation,
                          "selection": t.selection, "waiting": t.waiting, "wall": t.wall,
                          "slowest_candidate": t.slowest_candidate}})
        })
        .collect();
    serde_json::json!({
        "id": run.id,
        "state": state_name(run.state()),
        "robot": spec.robot,
        "bundle_hash": run.bundle_hash,
        "spec": {"evaluations": spec.evaluations, "candidates": spec.candidates, "seed": spec.seed,
                 "mutation_scale": spec.mutation_scale, "mutation_rule": spec.mutation_rule().as_str_name(),
                 "mutation_rate": spec.mutation_rate,
                 "settings": {"duration": settings.duration, "settle": settings.settle, "step_hz": settings.step_hz}},
        "round": run.round,
        "total_rounds": run.total_rounds,
        "evaluations_done": run.evaluations_done,
        "best_fitness": if run.best_fitness.is_finite() { Some(run.best_fitness) } else { None },
        "best_gait": gait,
        "workers": run.workers,
        "waiting_for_workers": run.waiting_for_workers,
        "error": run.error,
        "rounds": rounds,
    })
}
