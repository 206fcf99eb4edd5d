//! The cluster, as real processes on loopback: a `trot coordinator` on port 0, `trot worker`
//! processes dialling it, and the `trot` client commands. A run's result must not depend on
//! how many workers evaluate it, and a bad request must be refused before anything changes.

use crate::support::{
    Cluster, PATIENCE, TINY_RUN, assert_refused, json_of, results_of, temp_dir, trot, wait_until,
};
use std::time::Duration;

#[test]
fn a_finished_run_s_best_gait_re_evaluates_to_exactly_its_fitness() {
    let cluster = Cluster::start(2);
    let id = cluster.create_run("--evaluations 12 --candidates 4 --duration 1");
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(run["round"], 3);
    assert_eq!(run["evaluations_done"], 13);
    assert_eq!(run["rounds"].as_array().unwrap().len(), 4);
    let times = &run["rounds"][1]["times"];
    assert!(times["evaluation"].as_f64().unwrap() > 0.0, "{times}");

    let out = temp_dir();
    let written = cluster.client(&["run", "results", &id, "--out", out.path().to_str().unwrap()]);
    assert!(written.status.success());
    let history = std::fs::read_to_string(out.path().join("history.csv")).unwrap();
    assert_eq!(history.lines().count(), 5, "{history}");
    let gait = out.path().join("best-gait.json");
    let replay = json_of(&trot(&[
        "eval",
        "--gait",
        gait.to_str().unwrap(),
        "--duration",
        "1",
        "--json",
    ]));
    assert_eq!(replay["outcome"]["fitness"], run["best_fitness"]);
}

#[test]
fn one_worker_and_three_workers_give_bit_identical_runs() {
    let spec = "--evaluations 24 --candidates 4 --seed 5 --duration 1";
    let mut finished = Vec::new();
    for workers in [1, 3] {
        let cluster = Cluster::start(workers);
        let id = cluster.create_run(spec);
        let run = cluster.wait_for_end(&id, PATIENCE);
        assert_eq!(run["state"], "succeeded", "{run}");
        assert_eq!(run["workers"].as_array().unwrap().len(), workers, "{run}");
        finished.push(results_of(&run));
    }
    assert_eq!(finished[0], finished[1]);
}

#[test]
fn a_run_waits_for_workers_and_a_worker_joining_mid_run_receives_work() {
    let mut cluster = Cluster::start(0);
    let id = cluster.create_run("--evaluations 60 --candidates 2 --duration 5");
    wait_until(
        "the run to say it waits for workers",
        Duration::from_secs(10),
        || cluster.run_status(&id)["waiting_for_workers"] == true,
    );
    assert_eq!(
        cluster.run_status(&id)["waiting_reason"],
        "no worker is connected"
    );
    cluster.add_worker();
    // The first worker takes the run's work.
    cluster.wait_for_round(&id, 2);
    cluster.add_worker();
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(
        run["workers"],
        serde_json::json!(["test-worker-0", "test-worker-1"]),
        "{run}"
    );
}

#[test]
fn cancel_stops_a_run_and_frees_its_workers() {
    let cluster = Cluster::start(1);
    let id = cluster.create_run("--evaluations 5000 --candidates 1");
    cluster.wait_for_round(&id, 1);
    let cancelled = cluster.client(&["run", "cancel", &id]);
    assert!(cancelled.status.success());
    let run = cluster.run_status(&id);
    assert_eq!(run["state"], "cancelled");
    let progress = |run: &serde_json::Value| {
        (
            run["round"].clone(),
            run["evaluations_done"].clone(),
            cluster.stored(&id),
        )
    };
    let at_cancel = progress(&run);
    // A known event: the only worker evaluates a second run from start to end. Had the
    // cancelled run still had tasks, they would have been issued to that worker, already
    // waiting before the second run's: its progress would have moved.
    let short = cluster.create_run(TINY_RUN);
    let finished = cluster.wait_for_end(&short, PATIENCE);
    assert_eq!(finished["state"], "succeeded", "{finished}");
    assert_eq!(finished["workers"], serde_json::json!(["test-worker-0"]));
    assert_eq!(progress(&cluster.run_status(&id)), at_cancel);
    let workers = cluster.workers();
    assert_eq!(workers[0]["busy"], 0, "{workers:?}");
}

#[test]
fn bad_run_specs_are_refused_and_create_nothing() {
    let cluster = Cluster::start(0);
    let create = |extra: &[&'static str]| {
        let mut args = vec!["run", "create"];
        args.extend_from_slice(extra);
        args
    };
    for (args, needles) in [
        (
            create(&["--candidates", "0"]),
            vec!["candidates = 0", "1..=10000"],
        ),
        (
            create(&["--evaluations", "2", "--candidates", "4"]),
            vec!["evaluations = 2"],
        ),
        (
            create(&["--evaluations", "10", "--candidates", "4"]),
            vec!["not a multiple", "try 8 or 12"],
        ),
        (
            create(&["--mutation-scale=-0.5"]),
            vec!["mutation_scale = -0.5"],
        ),
        (
            create(&["--mutation-scale", "NaN"]),
            vec!["mutation_scale = NaN"],
        ),
        (
            create(&["--duration", "0"]),
            vec!["settings.duration = 0", "[0.01, 600]"],
        ),
        (
            create(&["--duration", "100000"]),
            vec!["settings.duration = 100000"],
        ),
        (create(&["--robot", "no/such/robot"]), vec!["no/such/robot"]),
        (
            vec!["run", "get", "nosuchrun"],
            vec!["no run with id 'nosuchrun'"],
        ),
        (
            vec!["run", "cancel", "nosuchrun"],
            vec!["no run with id 'nosuchrun'"],
        ),
    ] {
        assert_refused(&cluster.client(&args), &needles);
    }
    cluster.assert_no_runs();
}

/// The coordinator's refusal of a worker stream that opens with `hello`.
fn refusal_of(cluster: &Cluster, hello: trot_proto::Hello) -> tonic::Status {
    use trot_proto::worker_service_client::WorkerServiceClient;
    use trot_proto::{WorkerMessage, worker_message::Kind};
    let runtime = tokio::runtime::Runtime::new().unwrap();
    runtime.block_on(async {
        let mut client = WorkerServiceClient::connect(cluster.url.clone())
            .await
            .unwrap();
        let hello = WorkerMessage {
            kind: Some(Kind::Hello(hello)),
        };
        client
            .attach(tokio_stream::iter([hello]))
            .await
            .expect_err("a refusal")
    })
}

#[test]
fn a_worker_of_another_protocol_version_is_refused_naming_both() {
    let cluster = Cluster::start(0);
    // The previous version (a worker that offers no capabilities) and a far one.
    for version in [trot_proto::PROTOCOL_VERSION - 1, 99] {
        let status = refusal_of(
            &cluster,
            trot_proto::Hello {
                name: "old".into(),
                slots: 1,
                protocol_version: version,
                version: "0.0.0".into(),
                ..Default::default()
            },
        );
        assert_eq!(status.code(), tonic::Code::FailedPrecondition);
        let message = status.message();
        let ours = format!("version {}", trot_proto::PROTOCOL_VERSION);
        assert!(
            message.contains(&format!("version {version}")) && message.contains(&ours),
            "{message}"
        );
    }
    assert_eq!(cluster.workers(), Vec::<serde_json::Value>::new());
}

#[test]
fn a_worker_without_a_well_formed_fingerprint_is_refused_naming_the_field() {
    let cluster = Cluster::start(0);
    for fingerprint in ["", "D1EF503D8630E26F"] {
        let status = refusal_of(
            &cluster,
            trot_proto::Hello {
                name: "unmarked".into(),
                slots: 1,
                protocol_version: trot_proto::PROTOCOL_VERSION,
                version: "0.1.0".into(),
                fingerprint: fingerprint.into(),
                capabilities: vec![trot_proto::capabilities::RAPIER.into()],
            },
        );
        assert_eq!(status.code(), tonic::Code::InvalidArgument);
        let message = status.message();
        assert!(
            message.contains(&format!(
                "hello.fingerprint: \"{fingerprint}\" is not a fingerprint"
            )),
            "{message}"
        );
    }
    assert_eq!(cluster.workers(), Vec::<serde_json::Value>::new());
}

#[test]
fn a_worker_whose_name_or_version_is_too_long_is_refused_naming_the_field() {
    use trot_proto::limits::{MAX_WORKER_NAME_BYTES, MAX_WORKER_VERSION_BYTES};
    let cluster = Cluster::start(0);
    let fingerprint = trot_worker::Fingerprint::of_this_build().unwrap();
    let hello = |name: String, version: String| trot_proto::Hello {
        name,
        slots: 1,
        protocol_version: trot_proto::PROTOCOL_VERSION,
        version,
        fingerprint: fingerprint.to_string(),
        capabilities: vec![trot_proto::capabilities::RAPIER.into()],
    };
    let long_name = hello("n".repeat(MAX_WORKER_NAME_BYTES + 1), "0.1.0".into());
    let long_version = hello("w".into(), "v".repeat(MAX_WORKER_VERSION_BYTES + 1));
    for (hello, needle) in [
        (
            long_name,
            format!(
                "hello.name: {} bytes, at most {MAX_WORKER_NAME_BYTES}",
                MAX_WORKER_NAME_BYTES + 1
            ),
        ),
        (
            long_version,
            format!(
                "hello.version: {} bytes, at most {MAX_WORKER_VERSION_BYTES}",
                MAX_WORKER_VERSION_BYTES + 1
            ),
        ),
    ] {
        let status = refusal_of(&cluster, hello);
        assert_eq!(status.code(), tonic::Code::InvalidArgument, "{status:?}");
        assert!(status.message().contains(&needle), "{}", status.message());
    }
    assert_eq!(cluster.workers(), Vec::<serde_json::Value>::new());
}

#[test]
fn a_worker_offering_no_capability_or_a_malformed_one_is_refused_naming_it() {
    let cluster = Cluster::start(0);
    let fingerprint = trot_worker::Fingerprint::of_this_build().unwrap();
    let cases: [(&[&str], &str); 3] = [
        (&[], "hello.capabilities: none given"),
        (
            &["simulator=rapier", "simulator pybullet"],
            "hello.capabilities: \"simulator pybullet\" is not a capability: one is key=value",
        ),
        (
            &["Simulator=rapier"],
            "\"Simulator=rapier\" is not a capability",
        ),
    ];
    for (capabilities, needle) in cases {
        let status = refusal_of(
            &cluster,
            trot_proto::Hello {
                name: "odd".into(),
                slots: 1,
                protocol_version: trot_proto::PROTOCOL_VERSION,
                version: "0.1.0".into(),
                fingerprint: fingerprint.to_string(),
                capabilities: capabilities.iter().map(|c| c.to_string()).collect(),
            },
        );
        assert_eq!(status.code(), tonic::Code::InvalidArgument, "{status:?}");
        assert!(status.message().contains(needle), "{}", status.message());
    }
    assert_eq!(cluster.workers(), Vec::<serde_json::Value>::new());
}

#[test]
fn workers_reconnect_to_a_restarted_coordinator() {
    let mut cluster = Cluster::start(1);
    let first = cluster.create_run(TINY_RUN);
    assert_eq!(cluster.wait_for_end(&first, PATIENCE)["state"], "succeeded");
    cluster.restart_coordinator();
    let second = cluster.create_run(TINY_RUN);
    let run = cluster.wait_for_end(&second, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(run["workers"], serde_json::json!(["test-worker-0"]));
}

#[test]
fn a_create_request_with_a_broken_bundle_is_refused() {
    use trot_proto::trot_service_client::TrotServiceClient;
    use trot_proto::{Bundle, BundleFile, CreateRunRequest, RunSpec};
    use trot_worker::EpisodeSettings;
    let cluster = Cluster::start(0);
    // A good spec: only the bundle is broken.
    let spec = RunSpec {
        robot: "broken".into(),
        evaluations: 4,
        candidates: 2,
        seed: Some(1),
        mutation_scale: 0.1,
        settings: Some(
            EpisodeSettings {
                duration: 1.0,
                ..EpisodeSettings::default()
            }
            .into(),
        ),
        ..Default::default()
    };
    let file = |path: &str, content: &str| BundleFile {
        path: path.into(),
        content: content.into(),
    };
    let bundles = [
        (Bundle { files: vec![] }, "no robot.toml"),
        (
            Bundle {
                files: vec![file("robot.toml", "urdf = 'r.urdf'\n")],
            },
            "r.urdf",
        ),
        (
            Bundle {
                files: vec![file("robot.toml", "x"), file("../up.urdf", "")],
            },
            "'../up.urdf'",
        ),
    ];
    let runtime = tokio::runtime::Runtime::new().unwrap();
    for (bundle, needle) in bundles {
        let status = runtime.block_on(async {
            let mut client = TrotServiceClient::connect(cluster.url.clone())
                .await
                .unwrap();
            let request = CreateRunRequest {
                spec: Some(spec.clone()),
                bundle: Some(bundle),
                robot: None,
            };
            client.create_run(request).await.expect_err("a refusal")
        });
        assert_eq!(status.code(), tonic::Code::InvalidArgument, "{status:?}");
        assert!(status.message().contains(needle), "{}", status.message());
    }
    cluster.assert_no_runs();
}
