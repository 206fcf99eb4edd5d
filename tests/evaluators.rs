//! Evaluators written in Python with the SDK (worker/python, docs/evaluators.md), as real
//! `trot-evaluator` processes beside a real coordinator: a pure-Python evaluate function
//! completes a run that requires what it offers, and the run's best fitness is what the function
//! computes; an exception in it is the candidate's error; SIGTERM hands the tasks held back
//! and another worker finishes the run; a worker reconnects after the coordinator restarts; a
//! bundle is fetched once and then read from the cache, by a later process too; and the
//! PyBullet evaluator runs small runs of trotbot and of the paper's robot, and a whole split
//! study of the paper's robot (issue 14's end-to-end test of the paper's simulator as
//! workers); the worker token is
//! presented, and a wrong one ends the worker with exit code 4; and the SDK speaks this build's
//! protocol version.
//!
//! They need the venv deploy/python/ci-setup.sh makes (the SDK and PyBullet); without it each
//! test says so and skips, except under CI, where it fails. The paper's robot needs
//! ../shared beside the repository (skipped without it).

use crate::support::{
    Cluster, PATIENCE, PYBULLET_EVALUATOR, SdkFleet, TOY_EVALUATOR, json_of, sdk_fingerprint,
    sdk_venv, study_id, temp_dir, wait_until,
};
use std::time::Duration;
use trot_harness::Signal;

/// A small run: the initial gait and two rounds of two candidates, 1 s episodes.
const SMALL_RUN: &str = "--evaluations 4 --candidates 2 --duration 1";

/// The toy evaluator's fitness of a gait as `trot run get --json` prints it: the sum of its
/// amplitudes, in order, plus a hundredth of its omega (tests/python/toy_evaluator.py).
fn toy_fitness(gait: &serde_json::Value) -> f64 {
    let amplitudes = gait["amplitude"].as_array().expect("amplitudes");
    let sum = amplitudes
        .iter()
        .fold(0.0, |sum, a| sum + a.as_f64().unwrap());
    sum + gait["omega"].as_f64().unwrap() * 0.01
}

/// What `evaluator` offers (its `capabilities` attribute), which a run for it requires.
fn capability_of(evaluator: &str) -> &'static str {
    match evaluator {
        TOY_EVALUATOR => "simulator=toy",
        PYBULLET_EVALUATOR => "simulator=pybullet",
        other => panic!("no capability known for {other}"),
    }
}

/// Creates a run of `spec` requiring what `evaluator` offers; returns its id.
fn run_on(cluster: &Cluster, spec: &str, evaluator: &str) -> String {
    cluster.create_run(&format!("{spec} --requires {}", capability_of(evaluator)))
}

/// Runs `spec` on `evaluator`'s workers to its end, asserts that it succeeded outside the
/// bit-identical contract, and returns its id and final status.
fn succeeded_run(cluster: &Cluster, spec: &str, evaluator: &str) -> (String, serde_json::Value) {
    let id = run_on(cluster, spec, evaluator);
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{spec}: {run}");
    assert_eq!(run["bit_identical"], false, "{spec}: {run}");
    (id, run)
}

#[test]
fn an_sdk_worker_completes_a_run_whose_best_fitness_is_the_python_function_s() {
    let Some(venv) = sdk_venv() else { return };
    let cluster = Cluster::start(0);
    let fleet = SdkFleet::new(venv.clone(), &cluster.url);
    let mut worker = fleet.start("toy", TOY_EVALUATOR, &["--slots", "2"], &[]);
    let listed = worker.wait_until_listed(&cluster);
    let fingerprint = sdk_fingerprint(&venv, TOY_EVALUATOR);
    assert_eq!(listed["fingerprint"], fingerprint.as_str(), "{listed}");
    assert_eq!(listed["slots"], 2, "{listed}");
    let (id, run) = succeeded_run(&cluster, SMALL_RUN, TOY_EVALUATOR);
    let best = run["best_fitness"].as_f64().expect("a best fitness");
    assert_eq!(best, toy_fitness(&run["best_gait"]), "{run}");
    assert_eq!(
        cluster.stored_by(&id, &worker.name),
        5,
        "every evaluation is the SDK worker's"
    );
}

#[test]
fn an_exception_in_evaluate_is_the_candidate_s_error_not_the_worker_s() {
    let Some(venv) = sdk_venv() else { return };
    let cluster = Cluster::start(0);
    let fleet = SdkFleet::new(venv.clone(), &cluster.url);
    // Every omega is below 11 (the bounds end at 10): the initial gait raises, failing the run.
    let env = [("TROT_TOY_FAIL_OMEGA_BELOW", "11")];
    let mut worker = fleet.start("raising", TOY_EVALUATOR, &[], &env);
    worker.wait_until_listed(&cluster);
    let id = run_on(&cluster, SMALL_RUN, TOY_EVALUATOR);
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "failed", "{run}");
    let error = run["error"].as_str().unwrap();
    assert!(
        error.contains("evaluate raised ValueError: omega"),
        "{error}"
    );
    assert_eq!(cluster.reissued(&id), 0, "the task was issued again: {run}");
    worker.assert_logged("Traceback");
}

#[test]
fn sigterm_hands_the_tasks_back_and_another_sdk_worker_finishes_the_run() {
    let Some(venv) = sdk_venv() else { return };
    let cluster = Cluster::start(0);
    let fleet = SdkFleet::new(venv.clone(), &cluster.url);
    // Each evaluation takes 30 s: the worker is stopped with its task in progress.
    let slow = [("TROT_TOY_SECONDS", "30")];
    let mut stopped = fleet.start("stopped", TOY_EVALUATOR, &["--grace", "0"], &slow);
    stopped.wait_until_listed(&cluster);
    let id = run_on(&cluster, SMALL_RUN, TOY_EVALUATOR);
    wait_until("the worker to hold a task", PATIENCE, || {
        let workers = cluster.workers();
        workers
            .iter()
            .any(|w| w["name"] == stopped.name.as_str() && w["busy"] == 1)
    });
    stopped.signal(Signal::Term);
    let status = stopped.exit_within(Duration::from_secs(20));
    assert!(status.success(), "{status}: {}", stopped.log_text());
    stopped.assert_logged("handing back 1 unfinished tasks");
    let finisher = fleet.start("finisher", TOY_EVALUATOR, &[], &[]);
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(cluster.stored_by(&id, &finisher.name), 5, "{run}");
    assert_eq!(
        cluster.reissued(&id),
        0,
        "a task handed back counts no attempt"
    );
}

#[test]
fn an_sdk_worker_reconnects_after_the_coordinator_restarts() {
    let Some(venv) = sdk_venv() else { return };
    let mut cluster = Cluster::start(0);
    let fleet = SdkFleet::new(venv.clone(), &cluster.url);
    let mut worker = fleet.start("reconnecting", TOY_EVALUATOR, &[], &[]);
    worker.wait_until_listed(&cluster);
    cluster.restart_coordinator();
    worker.wait_until_listed(&cluster);
    let (id, run) = succeeded_run(&cluster, SMALL_RUN, TOY_EVALUATOR);
    assert_eq!(cluster.stored_by(&id, &worker.name), 5, "{run}");
    worker.assert_logged("retrying in");
}

#[test]
fn a_bundle_is_fetched_once_and_read_from_the_cache_afterwards() {
    let Some(venv) = sdk_venv() else { return };
    let cluster = Cluster::start(0);
    let fleet = SdkFleet::new(venv.clone(), &cluster.url);
    let mut first = fleet.start("first", TOY_EVALUATOR, &["--slots", "2"], &[]);
    first.wait_until_listed(&cluster);
    let (_, run) = succeeded_run(&cluster, SMALL_RUN, TOY_EVALUATOR);
    let hash = run["bundle_hash"].as_str().unwrap().to_string();
    let fetched = format!("fetched bundle {hash}");
    assert_eq!(
        first.log_text().matches(&fetched).count(),
        1,
        "{}",
        first.log_text()
    );
    assert!(fleet.cache().join(&hash).join("robot.toml").is_file());
    first.signal(Signal::Term);
    first.exit_within(Duration::from_secs(20));
    // A new process finds the bundle on disk and fetches nothing.
    let mut second = fleet.start("second", TOY_EVALUATOR, &[], &[]);
    second.wait_until_listed(&cluster);
    succeeded_run(&cluster, SMALL_RUN, TOY_EVALUATOR);
    second.assert_logged(&format!("bundle {hash} found in the cache"));
    let log = second.log_text();
    assert!(!log.contains("fetched bundle"), "{log}");
}

#[test]
fn a_pybullet_worker_evaluates_small_runs_of_trotbot_and_of_the_paper_s_robot() {
    let Some(venv) = sdk_venv() else { return };
    let cluster = Cluster::start(0);
    let fleet = SdkFleet::new(venv.clone(), &cluster.url);
    let args = ["--slots", "2", "--processes"];
    let mut worker = fleet.start("pybullet", PYBULLET_EVALUATOR, &args, &[]);
    let listed = worker.wait_until_listed(&cluster);
    let fingerprint = sdk_fingerprint(&venv, PYBULLET_EVALUATOR);
    assert_eq!(listed["fingerprint"], fingerprint.as_str(), "{listed}");
    let mut robots = vec!["builtin:trotbot"];
    robots.extend(crate::support::paper_robot());
    for robot in robots {
        let spec = format!("{SMALL_RUN} --robot {robot}");
        let (id, run) = succeeded_run(&cluster, &spec, PYBULLET_EVALUATOR);
        assert!(run["best_fitness"].as_f64().unwrap().is_finite(), "{run}");
        assert_eq!(cluster.stored_by(&id, &worker.name), 5, "{robot}: {run}");
    }
}

#[test]
fn a_split_study_of_the_paper_s_robot_runs_end_to_end_on_pybullet_workers() {
    let Some(venv) = sdk_venv() else { return };
    let Some(robot) = crate::support::paper_robot() else {
        return;
    };
    let cluster = Cluster::start(0);
    let fleet = SdkFleet::new(venv, &cluster.url);
    let args = ["--slots", "2", "--processes"];
    let mut worker = fleet.start("pybullet", PYBULLET_EVALUATOR, &args, &[]);
    worker.wait_until_listed(&cluster);
    let out = temp_dir();
    let report = out.path().join("report");
    let budget = format!(
        "--evaluations 4 --candidates 1,2,4 --seeds 2 --duration 0.5 --robot {robot} \
         --requires {}",
        capability_of(PYBULLET_EVALUATOR)
    );
    let output = cluster.split_study(&budget, &report);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let id = study_id(&output.stderr);
    let study = json_of(&cluster.client(&["study", "get", &id, "--json"]));
    assert_eq!(study["state"], "succeeded", "{study}");
    let runs = study["runs"].as_array().expect("the study's runs");
    assert_eq!(runs.len(), 3 * 2, "{study}");
    for listed in runs {
        let id = listed["id"].as_str().expect("a run id");
        let run = cluster.run_status(id);
        assert_eq!(run["bit_identical"], false, "{run}");
        assert_eq!(run["spec"]["requires"][0], "simulator=pybullet", "{run}");
        assert_eq!(cluster.stored_by(id, &worker.name), 5, "{run}");
    }
    let runs_csv = std::fs::read_to_string(report.join("runs.csv")).expect("runs.csv");
    assert_eq!(runs_csv.lines().count(), 1 + 6, "{runs_csv}");
    let markdown = std::fs::read_to_string(report.join("report.md")).expect("report.md");
    for label in ["4x1", "2x2", "1x4"] {
        assert!(
            markdown.contains(label),
            "no {label} in the report:\n{markdown}"
        );
    }
    assert!(
        markdown.contains("a rapier replay of a gait scored in PyBullet"),
        "the filmstrip is not said to be rapier's replay:\n{markdown}"
    );
    assert!(
        !stderr.contains("does not reproduce the workers' simulation"),
        "{stderr}"
    );
}

#[test]
fn an_sdk_worker_presents_its_token_and_a_wrong_one_is_refused_with_exit_code_4() {
    let Some(venv) = sdk_venv() else { return };
    let tokens = crate::support::temp_dir();
    let (right, wrong) = (tokens.path().join("right"), tokens.path().join("wrong"));
    std::fs::write(&right, "the-worker-token\n").unwrap();
    std::fs::write(&wrong, "another-token\n").unwrap();
    let cluster = Cluster::start_with(0, &["--worker-token-file", right.to_str().unwrap()]);
    let fleet = SdkFleet::new(venv.clone(), &cluster.url);
    let mut refused = fleet.start(
        "refused",
        TOY_EVALUATOR,
        &["--token-file", wrong.to_str().unwrap()],
        &[],
    );
    let status = refused.exit_within(PATIENCE);
    assert_eq!(status.code(), Some(4), "{}", refused.log_text());
    refused.assert_logged("wrong bearer token");
    let mut worker = fleet.start(
        "admitted",
        TOY_EVALUATOR,
        &["--token-file", right.to_str().unwrap()],
        &[],
    );
    worker.wait_until_listed(&cluster);
    succeeded_run(&cluster, SMALL_RUN, TOY_EVALUATOR);
}

#[test]
fn the_sdk_speaks_the_protocol_version_of_this_build() {
    let Some(venv) = sdk_venv() else { return };
    let output = std::process::Command::new(venv.join("bin/python"))
        .args([
            "-c",
            "from trot_evaluator.wire import PROTOCOL_VERSION; print(PROTOCOL_VERSION)",
        ])
        .output()
        .expect("running the venv's python");
    let version = String::from_utf8_lossy(&output.stdout);
    assert_eq!(
        version.trim(),
        trot_proto::PROTOCOL_VERSION.to_string(),
        "worker/python/src/trot_evaluator/wire.py's PROTOCOL_VERSION is not trot_proto's: \
         update it with the SDK's side of the protocol change"
    );
}
