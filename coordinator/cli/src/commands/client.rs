//! What client commands share: dialling the coordinator, packing the robot into a request.

use crate::cli::{
    CoordinatorUrl, EpisodeArgs, MutationArgs, MutationRuleArg, RobotArg, RobustnessArgs,
    RunSpecArgs, ServingArgs, StrategyArg, StrategyArgs, TerrainArgs, TrialArgs,
};
use crate::exit::InvalidInput;
use tonic::service::interceptor::InterceptedService;
use tonic::transport::Channel;
use trot_coordinator::spec::limits::DEFAULT_RESTART_AFTER;
use trot_proto::auth::{CLIENT_TOKEN_ENV, PresentToken, read_token};
use trot_proto::dial::{DialError, dial};
use trot_proto::limits::MAX_MESSAGE_BYTES;
use trot_proto::trot_service_client::TrotServiceClient;
use trot_proto::{self as proto, MutationRule};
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

/// Every item of a paged listing: `page` answers the items after a page token and the next
/// token, empty after the last page.
pub async fn all_pages<T>(
    mut page: impl AsyncFnMut(String) -> Result<(Vec<T>, String), tonic::Status>,
) -> anyhow::Result<Vec<T>> {
    let mut items = Vec::new();
    let mut page_token = String::new();
    loop {
        let (more, next) = page(page_token).await?;
        items.extend(more);
        if next.is_empty() {
            return Ok(items);
        }
        page_token = next;
    }
}

/// The create request for `spec`: the robot is loaded and packed here, so the coordinator
/// can be on another machine. The spec is checked here too: on the wire an unset field and a
/// zero are one (the coordinator takes both for its default), while a zero typed on the
/// command line is a value, refused as the coordinator would refuse it. A physical run's
/// `trials` are set only if a trial option is given.
pub fn create_request(
    spec: &RunSpecArgs,
    trials: &TrialArgs,
) -> anyhow::Result<proto::CreateRunRequest> {
    let (base, bundle) = base_spec(
        &spec.robot,
        &spec.mutation,
        &spec.episode,
        &spec.terrain,
        &spec.robustness,
        &spec.serving,
    )?;
    let spec = proto::RunSpec {
        evaluations: spec.evaluations,
        candidates: spec.candidates,
        seed: Some(spec.seed),
        replicas: spec.verification.replicas,
        trials: trials_spec(trials),
        initial_gait: match &spec.initial_gait {
            Some(path) => Some(super::read_gait(path)?.into()),
            None => None,
        },
        ..strategy_spec(&spec.strategy, base)
    };
    trot_coordinator::spec::check(&spec).map_err(|e| InvalidInput(e.to_string()))?;
    Ok(proto::CreateRunRequest {
        spec: Some(spec),
        bundle: Some(bundle),
        robot: None,
    })
}

/// The trials the options ask for; none if no trial option is given.
fn trials_spec(args: &TrialArgs) -> Option<proto::Trials> {
    let given = args.approval || args.operator_fitness || args.max_attempts.is_some();
    given.then(|| proto::Trials {
        approval: args.approval,
        operator_fitness: args.operator_fitness,
        max_attempts: args
            .max_attempts
            .unwrap_or(trot_coordinator::spec::limits::DEFAULT_MAX_ATTEMPTS),
    })
}

/// `base` with the strategy `args` name (the hill-climber if none) and its champion
/// re-evaluations; `--restart-after` defaults for the restarts strategy only, so that one
/// given with another strategy is refused by the check.
pub fn strategy_spec(args: &StrategyArgs, base: proto::RunSpec) -> proto::RunSpec {
    let strategy = args.strategy.unwrap_or_default();
    let default_after = match strategy {
        StrategyArg::Restarts => DEFAULT_RESTART_AFTER,
        _ => 0,
    };
    proto::RunSpec {
        strategy: wire_strategy(strategy) as i32,
        restart_after: args.restart_after.unwrap_or(default_after),
        champion_reevaluations: args.reevaluate_champion,
        ..base
    }
}

/// The wire's name of a strategy the command line names.
pub fn wire_strategy(strategy: StrategyArg) -> proto::Strategy {
    match strategy {
        StrategyArg::HillClimber => proto::Strategy::HillClimber,
        StrategyArg::Adaptive => proto::Strategy::Adaptive,
        StrategyArg::Restarts => proto::Strategy::Restarts,
        StrategyArg::CmaEs => proto::Strategy::CmaEs,
    }
}

/// The robot loaded and packed, and a spec with its name, the mutation, the episode settings
/// and terrain, its robustness and what its workers must offer and be (the budget and seed
/// left at zero).
pub fn base_spec(
    robot: &RobotArg,
    mutation: &MutationArgs,
    episode: &EpisodeArgs,
    terrain: &TerrainArgs,
    robustness: &RobustnessArgs,
    serving: &ServingArgs,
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
        settings: Some(proto::EpisodeSettings {
            terrain: terrain.terrain.to_proto(),
            ..episode.settings().into()
        }),
        robustness: robustness.spec(),
        worker_fingerprint: serving.worker_fingerprint.clone().unwrap_or_default(),
        requires: serving.requires.clone(),
        ..Default::default()
    };
    Ok((spec, (&packed).into()))
}
