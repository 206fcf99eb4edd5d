//! The API as other languages see it, against a real coordinator and real workers: a spec of
//! only evaluations, candidates and seed is accepted, its unset fields filled in with the
//! command line's defaults and stored so (a restart reads the same spec); robots named by
//! reference (the built-in robot, a bundle uploaded or already held, by hash; an unknown hash
//! NOT_FOUND naming it), uploaded bundles listed and kept across restarts; and the Python
//! example client (docs/examples/python/walk.py), its stubs generated from proto/ by
//! grpcio-tools, creating, watching and fetching a run.
//!
//! The Python test needs the venv deploy/python/ci-setup.sh makes (CI runs it first); without
//! it the test says so and skips, except under CI, where it fails.

use crate::support::{Cluster, PATIENCE, Venv, grpc_client as client, repo_root, runtime};
use std::path::PathBuf;
use std::process::Command;
use tonic::Code;
use tonic::transport::Channel;
use trot_proto::trot_service_client::TrotServiceClient;
use trot_proto::{self as proto, robot_ref::Robot};
use trot_worker::{PackedBundle, RobotBundle};

/// CreateRun of `spec` on the robot `robot` names (or, with `bundle`, these files).
async fn create(
    client: &mut TrotServiceClient<Channel>,
    spec: proto::RunSpec,
    bundle: Option<proto::Bundle>,
    robot: Robot,
) -> Result<proto::Run, tonic::Status> {
    let request = proto::CreateRunRequest {
        spec: Some(spec),
        bundle,
        robot: Some(proto::RobotRef { robot: Some(robot) }),
    };
    client.create_run(request).await.map(|r| r.into_inner())
}

/// A spec as a new user writes it: the budget and the seed, nothing else.
fn minimal_spec() -> proto::RunSpec {
    proto::RunSpec {
        evaluations: 4,
        candidates: 2,
        seed: Some(0),
        ..Default::default()
    }
}

fn get(id: &str) -> proto::GetRunRequest {
    proto::GetRunRequest { id: id.into() }
}

#[test]
fn a_spec_of_budget_and_seed_takes_the_defaults_stored_resolved_across_a_restart() {
    let mut cluster = Cluster::start(0);
    let rt = runtime();
    let created = rt.block_on(async {
        let request = proto::CreateRunRequest {
            spec: Some(minimal_spec()),
            ..Default::default()
        };
        client(&cluster.url).await.create_run(request).await
    });
    let created = created.expect("a minimal spec is accepted").into_inner();
    let resolved = proto::RunSpec {
        robot: "trotbot".into(),
        evaluations: 4,
        candidates: 2,
        seed: Some(0),
        mutation_scale: 0.1,
        mutation_rule: proto::MutationRule::Paper as i32,
        mutation_rate: 0.0,
        settings: Some(trot_worker::EpisodeSettings::default().into()),
        replicas: 0,
        worker_fingerprint: String::new(),
        requires: vec!["simulator=rapier".into()],
        strategy: proto::Strategy::HillClimber as i32,
        restart_after: 0,
        trials: None,
        initial_gait: None,
        champion_reevaluations: 0,
        robustness: None,
    };
    assert_eq!(created.spec.as_ref(), Some(&resolved));
    // The built-in robot, as the command line names it, is the same bundle.
    let packed = PackedBundle::pack(&RobotBundle::builtin().unwrap()).unwrap();
    assert_eq!(created.bundle_hash, packed.hash());
    cluster.restart_coordinator();
    let reread = rt.block_on(async {
        client(&cluster.url)
            .await
            .get_run(get(&created.id))
            .await
            .expect("the run after the restart")
            .into_inner()
    });
    assert_eq!(
        reread.spec.as_ref(),
        Some(&resolved),
        "the restart read another spec"
    );
    // A worker runs it to the end with those settings.
    cluster.add_worker();
    let ended = cluster.wait_for_end(&created.id, PATIENCE);
    assert_eq!(ended["state"], "succeeded", "{ended}");
    assert_eq!(ended["spec"]["settings"]["duration"], 10.0, "{ended}");
}

#[test]
fn robots_by_name_and_by_hash_and_an_unknown_hash_is_not_found() {
    let mut cluster = Cluster::start(1);
    let rt = runtime();
    let bundle =
        proto::Bundle::from(&PackedBundle::pack(&RobotBundle::builtin().unwrap()).unwrap());
    let quick = || proto::RunSpec {
        settings: Some(proto::EpisodeSettings {
            duration: 0.5,
            ..Default::default()
        }),
        ..minimal_spec()
    };
    let (uploaded, by_hash, by_name) = rt.block_on(async {
        let mut client = client(&cluster.url).await;
        let uploaded = client
            .upload_bundle(bundle.clone())
            .await
            .unwrap()
            .into_inner();
        let again = client
            .upload_bundle(bundle.clone())
            .await
            .unwrap()
            .into_inner();
        assert_eq!(again, uploaded, "a second upload answered otherwise");
        let c = &mut client;
        let by_hash = create(c, quick(), None, Robot::BundleHash(uploaded.hash.clone()));
        let by_hash = by_hash.await.unwrap();
        let builtin = || Robot::Builtin("builtin:trotbot".into());
        let by_name = create(c, quick(), None, builtin()).await.unwrap();
        let unknown = "0".repeat(64);
        let refused = create(c, quick(), None, Robot::BundleHash(unknown.clone()));
        let refused = refused.await.unwrap_err();
        assert_eq!(refused.code(), Code::NotFound, "{}", refused.message());
        assert!(
            refused.message().contains(&unknown),
            "{}",
            refused.message()
        );
        let other = create(c, quick(), None, Robot::Builtin("builtin:spot".into()));
        let other = other.await.unwrap_err();
        crate::support::assert_invalid_argument(&other, &["builtin:spot", "builtin:trotbot"]);
        let both = create(c, quick(), Some(bundle.clone()), builtin());
        let both = both.await.unwrap_err();
        crate::support::assert_invalid_argument(&both, &["both"]);
        (uploaded, by_hash, by_name)
    });
    assert_eq!(uploaded.robot, "trotbot");
    let counted = |f: &proto::BundleFile| (f.path.len() + f.content.len()) as u64;
    assert_eq!(uploaded.size, bundle.files.iter().map(counted).sum::<u64>());
    for run in [&by_hash, &by_name] {
        assert_eq!(run.bundle_hash, uploaded.hash);
        let ended = cluster.wait_for_end(&run.id, PATIENCE);
        assert_eq!(ended["state"], "succeeded", "{ended}");
    }
    // Deleting every run of an uploaded bundle leaves it, and it is still listed after a
    // restart, and still names a robot.
    for run in [&by_hash, &by_name] {
        let deleted = cluster.client(&["run", "delete", &run.id]);
        assert!(
            deleted.status.success(),
            "{}",
            String::from_utf8_lossy(&deleted.stderr)
        );
    }
    cluster.restart_coordinator();
    rt.block_on(async {
        let mut client = client(&cluster.url).await;
        let listed = client
            .list_bundles(proto::ListBundlesRequest::default())
            .await
            .unwrap()
            .into_inner();
        assert_eq!(listed.bundles, std::slice::from_ref(&uploaded));
        assert!(listed.next_page_token.is_empty());
        let bad = client
            .list_bundles(proto::ListBundlesRequest {
                page_size: 0,
                page_token: "nope".into(),
            })
            .await
            .unwrap_err();
        crate::support::assert_invalid_argument(&bad, &["page_token"]);
        create(
            &mut client,
            quick(),
            None,
            Robot::BundleHash(uploaded.hash.clone()),
        )
        .await
        .expect("the uploaded bundle after the restart");
    });
}

/// The venv deploy/python/ci-setup.sh makes, with grpcio and grpcio-tools.
fn python_venv() -> Option<PathBuf> {
    Venv::python("grpcio").find(|venv| {
        Command::new(venv.join("bin/python"))
            .args(["-c", "import grpc, grpc_tools"])
            .status()
            .is_ok_and(|s| s.success())
    })
}

#[test]
fn the_python_example_client_runs_the_built_in_robot_and_prints_its_best_gait() {
    let Some(venv) = python_venv() else {
        return;
    };
    let cluster = Cluster::start(2);
    let address = cluster.url.trim_start_matches("http://").to_string();
    let output = crate::support::output_within(
        Command::new(venv.join("bin/python"))
            .arg(repo_root().join("docs/examples/python/walk.py"))
            .args(["--coordinator", &address])
            .args(["--evaluations", "8", "--candidates", "4", "--duration", "1"]),
        "the Python example client",
        PATIENCE,
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "walk.py failed: {stderr}");
    let id = stderr
        .lines()
        .find_map(|l| l.strip_prefix("run ")?.split(':').next())
        .unwrap_or_else(|| panic!("no run id in: {stderr}"))
        .to_string();
    assert!(stderr.contains("round 2: best"), "{stderr}");
    let printed: serde_json::Value =
        serde_json::from_slice(&output.stdout).expect("walk.py printed JSON");
    let run = cluster.run_status(&id);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(
        printed, run["best_gait"],
        "the printed gait is not GetRun's"
    );
}
