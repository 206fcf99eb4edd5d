//! deploy/compose/ for real: the image built FROM scratch, a coordinator and three workers on a
//! Compose project's own network, a split study run from the host. Mid-study a worker is
//! killed, the coordinator restarted and another worker cut off the network and put back:
//! every run ends equal to its twin on an undisturbed local cluster, each evaluation stored
//! once. Then `docker-compose down` keeps the store's volume, and `up` again resumes a run
//! left unfinished. The containers hold only their share of the secrets, and the
//! coordinator's HTTP port answers the host over TLS with metrics behind the client token.
//! Needs Docker and docker-compose, and curl for the HTTP port (each test skips, saying so,
//! without them; under CI, which has them, it fails).

use crate::support::{
    Compose, PATIENCE, assert_equal_to_twins, curl_get, finish_within, have, json_of, temp_dir,
    trot_binary, undisturbed, wait_for,
};
use std::process::{Command, Stdio};
use std::time::Instant;

const STUDY: &str = "--evaluations 60 --candidates 1,4 --seeds 1 --duration 10";
/// The study's runs, alone, as `trot run create` takes them.
const STUDY_RUNS: [&str; 2] = [
    "--evaluations 60 --candidates 1 --seed 1 --duration 10",
    "--evaluations 60 --candidates 4 --seed 1 --duration 10",
];
/// A run left unfinished by `docker-compose down`.
const LEFT_RUNNING: &str = "--evaluations 80 --candidates 2 --seed 7 --duration 10";

/// What `trot ARGS --json` prints, or `None` while the coordinator does not answer (it may be
/// restarting).
fn answer(compose: &Compose, args: &[&str]) -> Option<serde_json::Value> {
    let output = compose.client(args);
    output.status.success().then(|| json_of(&output))
}

/// The study's status once it has done at least `at_least` evaluations.
fn study_done(compose: &Compose, id: &str, at_least: u64) -> serde_json::Value {
    wait_for(
        &format!("{at_least} of the study's evaluations"),
        PATIENCE,
        || {
            let status = answer(compose, &["study", "get", id, "--json"])?;
            (status["evaluations_done"].as_u64()? >= at_least).then_some(status)
        },
    )
}

#[test]
fn a_study_on_compose_outlives_a_killed_worker_a_restarted_coordinator_and_a_cut_network() {
    if !Compose::available() {
        return;
    }
    let compose = Compose::new();
    let started = Instant::now();
    compose.up(3);
    eprintln!(
        "compose up to healthy: {:.1} s",
        started.elapsed().as_secs_f64()
    );

    let out = temp_dir();
    let report = out.path().join("report");
    let mut args = vec!["study", "split"];
    args.extend(STUDY.split_whitespace());
    args.extend(["--out", report.to_str().unwrap()]);
    let follower = Command::new(trot_binary())
        .args(compose.with_coordinator(&args, true))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let id = wait_for("the study in `trot study list`", PATIENCE, || {
        let listed = String::from_utf8(compose.client(&["study", "list"]).stdout).ok()?;
        Some(
            listed
                .lines()
                .nth(1)?
                .split_whitespace()
                .next()?
                .to_string(),
        )
    });

    study_done(&compose, &id, 10);
    compose.docker(&["kill", &compose.container("worker", 1)]);
    let status = study_done(&compose, &id, 30);
    assert_eq!(status["state"], "running", "restarted too late: {status}");
    compose.docker(&["restart", &compose.container("coordinator", 1)]);
    study_done(&compose, &id, 50);
    let cut = compose.container("worker", 2);
    compose.docker(&["network", "disconnect", &compose.network(), &cut]);
    let status = study_done(&compose, &id, 70);
    assert_eq!(status["state"], "running", "reconnected too late: {status}");
    compose.docker(&["network", "connect", &compose.network(), &cut]);

    let output = finish_within(follower, "the study's follower", PATIENCE);
    assert!(
        output.status.success(),
        "the follower gave up: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(report.join("report.md").exists(), "no report.md");
    let runs: Vec<String> = json_of(&compose.client(&["study", "get", &id, "--json"]))["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["id"].as_str().unwrap().to_string())
        .collect();

    // Left unfinished by `down`, resumed by `up`.
    let mut create = vec!["run", "create"];
    create.extend(LEFT_RUNNING.split_whitespace());
    let created = compose.client(&create);
    assert!(created.status.success(), "{created:?}");
    let left = String::from_utf8(created.stdout)
        .unwrap()
        .trim()
        .to_string();
    wait_for("two rounds of the run left running", PATIENCE, || {
        let status = answer(&compose, &["run", "get", &left, "--json"])?;
        (status["round"].as_u64()? >= 2).then_some(())
    });
    compose.compose(&["down"]);
    let data = compose.data_folder();
    assert!(
        data.join("trot.sqlite").exists(),
        "down removed the store's volume"
    );
    compose.up(2);
    let resumed = wait_for("the run left running to end", PATIENCE, || {
        let status = answer(&compose, &["run", "get", &left, "--json"])?;
        (status["state"] != "running" && status["state"] != "queued").then_some(status)
    });

    let mut specs = STUDY_RUNS.to_vec();
    specs.push(LEFT_RUNNING);
    let twins = undisturbed(&specs);
    let mut finished: Vec<serde_json::Value> = runs
        .iter()
        .map(|run| json_of(&compose.client(&["run", "get", run, "--json"])))
        .collect();
    finished.push(resumed);
    compose.compose(&["stop"]);
    assert_equal_to_twins(&finished, &twins, &data);
}

#[test]
fn the_containers_get_only_their_secrets_and_the_http_port_serves_metrics_behind_the_token() {
    if !Compose::available() || !have("curl", "Debian's curl package") {
        return;
    }
    let compose = Compose::new();
    // Neither the CA's key nor the client certificate's key is handed to the containers.
    assert_eq!(
        compose.installed_secrets(),
        [
            "ca.pem",
            "client-token",
            "server-key.pem",
            "server.pem",
            "worker-token"
        ]
    );
    compose.up(1);
    // And compose.yaml mounts into each container only its own.
    assert_eq!(
        compose.secrets_in(&compose.container("coordinator", 1)),
        [
            "ca.pem",
            "client-token",
            "server-key.pem",
            "server.pem",
            "worker-token"
        ]
    );
    assert_eq!(
        compose.secrets_in(&compose.container("worker", 1)),
        ["ca.pem", "worker-token"]
    );
    let metrics = format!("{}/metrics", compose.http_url());
    let ca = compose.secret("ca.pem");
    let (code, body) = curl_get(&metrics, None, Some(&ca));
    assert_eq!(code, 401, "metrics without the token: {body}");
    let token = std::fs::read_to_string(compose.secret("client-token")).unwrap();
    let (code, body) = curl_get(&metrics, Some(token.trim()), Some(&ca));
    assert_eq!(code, 200, "{body}");
    assert!(
        body.contains("# TYPE trot_workers_connected gauge") && body.ends_with("# EOF\n"),
        "{body}"
    );
}
