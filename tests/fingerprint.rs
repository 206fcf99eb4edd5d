//! Mixed builds are detected, not trusted: a run's tasks go only to workers whose determinism
//! fingerprint is the run's (the coordinator's own, or the one the run is pinned to), so the
//! first worker to answer cannot choose a run's bits.
//!
//! The worker "of another build" is this build with its fingerprint perturbed by the test-only
//! `TROT_TEST_PERTURB_FINGERPRINT`: to the coordinator it is foreign, while its episodes are
//! this build's, so that a pinned run served by it can still be compared with its twin.

use crate::support::{
    Cluster, PATIENCE, assert_refused, results_of, undisturbed, wait_for, worker_name,
};
use trot_worker::Fingerprint;

const SPEC: &str = "--evaluations 6 --candidates 2 --seed 3 --duration 0.5";
/// What the worker of another build perturbs its fingerprint with.
const SALT: &str = "another build";

/// The fingerprint the worker of another build announces.
fn foreign_fingerprint() -> String {
    Fingerprint::of_this_build()
        .expect("this build's fingerprint")
        .perturbed(SALT)
        .to_string()
}

/// Waits until `count` workers are connected and returns them, as `trot workers --json` lists
/// them.
fn connected(cluster: &Cluster, count: usize) -> Vec<serde_json::Value> {
    wait_for(&format!("{count} workers to join"), PATIENCE, || {
        let workers = cluster.workers();
        (workers.len() == count).then_some(workers)
    })
}

#[test]
fn a_worker_of_another_build_is_listed_as_such_and_a_run_it_cannot_serve_waits_saying_why() {
    let mut cluster = Cluster::start(0);
    cluster.add_worker_of_another_build(SALT, 2);
    let listed = connected(&cluster, 1).remove(0);
    let foreign = foreign_fingerprint();
    assert_eq!(listed["fingerprint"], foreign.as_str(), "{listed}");
    assert_eq!(listed["fingerprint_mismatch"], true, "{listed}");
    let table = String::from_utf8(cluster.client(&["workers"]).stdout).unwrap();
    assert!(
        table.contains(&format!("{foreign} *")) && table.contains("* another build"),
        "{table}"
    );

    let id = cluster.create_run(SPEC);
    let waiting = wait_for("the run to say it waits for workers", PATIENCE, || {
        let status = cluster.run_status(&id);
        (status["waiting_for_workers"] == true).then_some(status)
    });
    let own = Fingerprint::of_this_build().unwrap().to_string();
    let reason = waiting["waiting_reason"].as_str().unwrap();
    assert!(
        reason.contains(&format!(
            "no connected worker has the run's fingerprint {own}"
        )) && reason.contains("1 of other builds"),
        "{reason}"
    );
    assert_eq!(waiting["evaluations_done"], 0, "{waiting}");
    let text = String::from_utf8(cluster.client(&["run", "get", &id]).stdout).unwrap();
    assert!(
        text.contains(&format!("(waiting for workers: {reason})")),
        "{text}"
    );
    assert_eq!(cluster.workers()[0]["evaluations"], 0);
}

#[test]
fn a_run_beside_a_worker_of_another_build_is_served_by_its_own_build_alone_and_ends_as_its_twin() {
    let twin = undisturbed(&[SPEC]).remove(0);
    let mut cluster = Cluster::start(0);
    // Joined first and with the most free slots: the worker dispatch would pick first.
    let foreign = cluster.add_worker_of_another_build(SALT, 4);
    connected(&cluster, 1);
    let own = cluster.add_worker();
    connected(&cluster, 2);
    let id = cluster.create_run(SPEC);
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(results_of(&run), results_of(&twin));
    assert_eq!(cluster.stored_by(&id, &worker_name(foreign)), 0);
    assert_eq!(run["workers"], serde_json::json!([worker_name(own)]));
}

#[test]
fn a_run_pinned_to_another_build_is_served_by_that_build_alone() {
    let twin = undisturbed(&[SPEC]).remove(0);
    let mut cluster = Cluster::start(1);
    let foreign = cluster.add_worker_of_another_build(SALT, 1);
    connected(&cluster, 2);
    let pin = foreign_fingerprint();
    let id = cluster.create_run(&format!("{SPEC} --worker-fingerprint {pin}"));
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(run["spec"]["worker_fingerprint"], pin.as_str());
    assert_eq!(run["workers"], serde_json::json!([worker_name(foreign)]));
    let (evaluations, _) = cluster.stored(&id);
    assert_eq!(cluster.stored_by(&id, &worker_name(foreign)), evaluations);
    // Its episodes are this build's, perturbed fingerprint or not: the bits are the twin's.
    assert_eq!(results_of(&run), results_of(&twin));
}

#[test]
fn a_malformed_fingerprint_pin_is_refused_naming_the_field() {
    let cluster = Cluster::start(0);
    let output =
        cluster.try_create_run("--evaluations 2 --candidates 2 --worker-fingerprint NOT-HEX");
    assert_refused(
        &output,
        &[
            "worker_fingerprint",
            "NOT-HEX",
            "16 lowercase hexadecimal digits",
        ],
    );
    cluster.assert_no_runs();
}
