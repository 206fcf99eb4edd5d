//! Continuing a run, with real processes (docs/cluster.md, "Warm starts and extending a run"):
//! a succeeded run extended by N evaluations ends bit for bit as one run of the total budget
//! (the hill-climber's and CMA-ES's, whose state carries over), its extension kept across a
//! restart of the coordinator; a run that has not succeeded, or a bad count, is refused; a run
//! warm-started from another run's best gait evaluates that gait first, to the same bits, and
//! a gait that does not fit the robot is refused, naming the field.

use crate::support::{
    Cluster, PATIENCE, assert_refused, results_of, strategy_states, temp_dir, undisturbed,
};
use serde_json::Value;
use trot_harness::Signal;

const BASE: &str = "--candidates 4 --seed 5 --duration 1";

fn spec(strategy: &str, evaluations: u64) -> String {
    format!("{BASE} --strategy {strategy} --evaluations {evaluations}")
}

/// Asserts that `run` is queued or running, short of the last of its 4 rounds.
fn assert_unfinished_of_4_rounds(run: &Value) {
    assert!(
        matches!(run["state"].as_str(), Some("queued" | "running")),
        "not unfinished: {run}"
    );
    assert_eq!(run["total_rounds"], 4, "{run}");
    assert!(run["round"].as_u64().unwrap() < 4, "{run}");
}

#[test]
fn an_extended_run_ends_bit_identical_to_one_run_of_the_total_budget() {
    let strategies = ["hill-climber", "cma-es"];
    let whole: Vec<String> = strategies.iter().map(|s| spec(s, 16)).collect();
    let twins = undisturbed(&whole.iter().map(String::as_str).collect::<Vec<_>>());
    let mut cluster = Cluster::start(2);
    let ids: Vec<String> = strategies
        .iter()
        .map(|s| cluster.create_run(&spec(s, 8)))
        .collect();
    for id in &ids {
        let first = cluster.wait_for_end(id, PATIENCE);
        assert_eq!(first["state"], "succeeded", "{first}");
        assert_eq!(first["total_rounds"], 2);
    }
    // The workers paused, so that the extended runs cannot end before the restart.
    for worker in 0..2 {
        cluster.signal_worker(worker, Signal::Stop);
    }
    for id in &ids {
        let output = cluster.client(&["run", "extend", id, "--evaluations", "8"]);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(output.status.success(), "run extend failed: {stderr}");
        assert_eq!(String::from_utf8_lossy(&output.stdout).trim(), id);
        assert_unfinished_of_4_rounds(&cluster.run_status(id));
    }
    // Stored: a coordinator killed while the extended runs are running resumes them with their
    // new budgets.
    cluster.restart_coordinator();
    for id in &ids {
        assert_unfinished_of_4_rounds(&cluster.run_status(id));
    }
    for worker in 0..2 {
        cluster.signal_worker(worker, Signal::Cont);
    }
    for (id, twin) in ids.iter().zip(&twins) {
        let run = cluster.wait_for_end(id, PATIENCE);
        assert_eq!(run["state"], "succeeded", "{run}");
        assert_eq!(run["spec"]["evaluations"], 16);
        assert_eq!(run["total_rounds"], 4);
        assert_eq!(run["evaluations_done"], twin["evaluations_done"]);
        assert_eq!(results_of(&run), results_of(twin), "run {id} and its twin");
        assert_eq!(
            strategy_states(&run),
            strategy_states(twin),
            "strategy states of {id}"
        );
    }
    assert!(
        strategy_states(&twins[1])
            .iter()
            .all(|s| s["cma"].is_object()),
        "the CMA-ES run stored no state: {}",
        twins[1]
    );
}

#[test]
fn extending_a_run_that_has_not_succeeded_or_by_a_bad_count_is_refused() {
    let cluster = Cluster::start(1);
    let done = cluster.create_run("--evaluations 2 --candidates 2 --duration 1");
    cluster.wait_for_end(&done, PATIENCE);
    for (count, needle) in [
        (
            "0",
            "evaluations = 0: must be a positive multiple of the run's candidates (2)",
        ),
        ("3", "evaluations = 3"),
        (
            "1000000",
            "the extended spec is refused: evaluations = 1000002",
        ),
    ] {
        let output = cluster.client(&["run", "extend", &done, "--evaluations", count]);
        assert_refused(&output, &[needle]);
    }
    let unknown = cluster.client(&["run", "extend", "000000000000", "--evaluations", "2"]);
    assert_refused(&unknown, &["no run with id '000000000000'"]);
    // A cancelled run: refused as it stands (FAILED_PRECONDITION, exit 4).
    let long = cluster.create_run("--evaluations 400 --candidates 2 --duration 1");
    let cancelled = cluster.client(&["run", "cancel", &long]);
    assert!(cancelled.status.success(), "{cancelled:?}");
    let output = cluster.client(&["run", "extend", &long, "--evaluations", "2"]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(4), "{stderr}");
    assert!(
        stderr.contains("is cancelled: only a succeeded run can be extended"),
        "{stderr}"
    );
    let status = cluster.run_status(&done);
    assert_eq!(
        status["spec"]["evaluations"], 2,
        "a refusal changed the run"
    );
}

#[test]
fn a_warm_started_run_evaluates_the_given_gait_first_and_one_that_does_not_fit_is_refused() {
    let cluster = Cluster::start(1);
    let source = cluster.create_run("--evaluations 4 --candidates 2 --seed 3 --duration 1");
    let source_run = cluster.wait_for_end(&source, PATIENCE);
    let folder = temp_dir();
    let results = folder.path().join("results");
    let out = results.to_str().unwrap();
    let written = cluster.client(&["run", "results", &source, "--out", out]);
    assert!(written.status.success(), "{written:?}");
    let gait = results.join("best-gait.json");
    let warm = cluster.create_run(&format!(
        "--evaluations 2 --candidates 2 --seed 8 --duration 1 --initial-gait {}",
        gait.display()
    ));
    let run = cluster.wait_for_end(&warm, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(run["spec"]["initial_gait"], source_run["best_gait"]);
    assert_eq!(
        run["rounds"][0]["best_fitness"], source_run["best_fitness"],
        "round 0 did not evaluate the warm start's gait to the same bits"
    );
    // One joint too few, and an omega out of bounds: refused, naming the field.
    let mut short: Value = serde_json::from_str(&std::fs::read_to_string(&gait).unwrap()).unwrap();
    short["amplitude"].as_array_mut().unwrap().pop();
    let mut fast = serde_json::from_str::<Value>(&std::fs::read_to_string(&gait).unwrap()).unwrap();
    fast["omega"] = Value::from(1e6);
    for (name, bad, needle) in [
        (
            "short.json",
            short,
            "initial_gait: gait field 'amplitude' has",
        ),
        (
            "fast.json",
            fast,
            "initial_gait: gait omega = 1000000 is outside its bounds",
        ),
    ] {
        let path = folder.path().join(name);
        std::fs::write(&path, bad.to_string()).unwrap();
        let output = cluster.try_create_run(&format!(
            "--evaluations 2 --candidates 2 --initial-gait {}",
            path.display()
        ));
        assert_refused(&output, &[needle]);
    }
}
