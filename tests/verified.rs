//! Verified runs (`--replicas 2`) on fleets that are not trusted, with real processes: honest
//! `trot worker`s beside a raw worker-protocol client that lies plausibly (an outcome that
//! passes every check of a single result and would win its round). The liar joins first, so
//! that dispatch offers it every task first. A verified run must end exactly as its
//! unverified twin on a fresh honest cluster, the liar must be fenced off every run (shown by
//! `trot workers`) until an operator clears it or the coordinator restarts, and a verified run
//! waits, saying why, while fewer than two workers can answer it.

use crate::support::{
    Cluster, PATIENCE, RawWorker, assert_refused, counts_of, plausible_outcome, results_of,
    undisturbed, wait_for, wait_until,
};
use trot_proto::{self as proto, task_result};

const SPEC: &str = "--evaluations 20 --candidates 2 --seed 5 --duration 1";
const VERIFIED: &str = "--replicas 2";
const LIAR: &str = "liar";

/// A raw worker named [`LIAR`] that answers every task with a plausible lie.
fn start_liar(cluster: &Cluster) -> RawWorker {
    let lie = |task: &proto::Task| proto::TaskResult {
        task_id: task.task_id,
        result: Some(task_result::Result::Outcome(plausible_outcome(task))),
        worker_fault: false,
    };
    RawWorker::start(&cluster.url, LIAR, Box::new(lie))
}

/// `spec` as a verified run.
fn verified(spec: &str) -> String {
    format!("{spec} {VERIFIED}")
}

/// The worker named `name` as `trot workers --json` shows it.
fn worker(cluster: &Cluster, name: &str) -> serde_json::Value {
    let workers = cluster.workers();
    let found = workers.iter().find(|w| w["name"] == name);
    found
        .unwrap_or_else(|| panic!("no worker {name} in {workers:?}"))
        .clone()
}

/// Waits until `count` workers are connected.
fn wait_for_workers(cluster: &Cluster, count: usize) {
    wait_until(&format!("{count} workers to join"), PATIENCE, || {
        cluster.workers().len() == count
    });
}

/// A cluster of the liar (joined first) and two honest workers.
fn cluster_with_a_liar() -> (Cluster, RawWorker) {
    let mut cluster = Cluster::start(0);
    let liar = start_liar(&cluster);
    wait_for_workers(&cluster, 1);
    cluster.add_worker();
    cluster.add_worker();
    wait_for_workers(&cluster, 3);
    (cluster, liar)
}

#[test]
fn a_verified_run_beside_a_liar_ends_as_its_twin_and_the_liar_gets_no_task_of_any_run() {
    let twin = undisturbed(&[SPEC]).remove(0);
    let (cluster, liar) = cluster_with_a_liar();
    let id = cluster.create_run(&verified(SPEC));
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(results_of(&run), results_of(&twin));
    // Each evaluation stored once, by an honest worker and confirmed by the other.
    let (evaluations, _) = counts_of(&twin);
    assert_eq!(cluster.stored(&id), counts_of(&twin));
    assert_eq!(cluster.stored_by(&id, LIAR), 0);
    assert_eq!(cluster.confirmed_without(&id, LIAR), evaluations);

    let fenced = worker(&cluster, LIAR);
    assert_eq!(fenced["fenced"], true, "{fenced}");
    let reason = fenced["fence_reason"].as_str().unwrap();
    assert!(
        reason.starts_with("disagreed with test-worker-") && reason.contains("fitness = 5.0"),
        "{reason}"
    );
    for honest in ["test-worker-0", "test-worker-1"] {
        let honest = worker(&cluster, honest);
        assert_eq!(
            (&honest["fenced"], &honest["fence_reason"]),
            (&false.into(), &"".into())
        );
    }
    let table = String::from_utf8(cluster.client(&["workers"]).stdout).unwrap();
    assert!(table.contains(&format!("fenced: {reason}")), "{table}");

    // Fenced off every run: an unverified one gets none of its tasks to the liar, and ends
    // as its twin.
    let lies = liar.answered();
    assert!(lies >= 1);
    let plain = cluster.create_run(SPEC);
    let plain = cluster.wait_for_end(&plain, PATIENCE);
    assert_eq!(plain["state"], "succeeded", "{plain}");
    assert_eq!(results_of(&plain), results_of(&twin));
    assert_eq!(liar.answered(), lies, "the fenced liar was given tasks");
}

#[test]
fn a_fenced_worker_stays_fenced_when_it_reconnects_until_an_operator_clears_the_fence() {
    let (cluster, liar) = cluster_with_a_liar();
    let tiny = "--evaluations 2 --candidates 2 --duration 1";
    let id = cluster.create_run(&verified(tiny));
    assert_eq!(cluster.wait_for_end(&id, PATIENCE)["state"], "succeeded");
    assert_eq!(worker(&cluster, LIAR)["fenced"], true);

    // The fence holds the name and fingerprint, not the connection.
    drop(liar);
    wait_for_workers(&cluster, 2);
    let again = start_liar(&cluster);
    wait_for_workers(&cluster, 3);
    assert_eq!(worker(&cluster, LIAR)["fenced"], true);
    let plain = cluster.create_run("--evaluations 4 --candidates 4 --duration 1");
    assert_eq!(cluster.wait_for_end(&plain, PATIENCE)["state"], "succeeded");
    assert_eq!(again.answered(), 0, "the fenced liar was given tasks");

    assert_refused(
        &cluster.client(&["workers", "unfence", "nobody"]),
        &["no fenced worker is named 'nobody'"],
    );
    let cleared = cluster.client(&["workers", "unfence", LIAR]);
    let said = String::from_utf8_lossy(&cleared.stdout);
    assert!(cleared.status.success(), "{cleared:?}");
    let own = trot_worker::Fingerprint::of_this_build().unwrap();
    assert!(
        said.starts_with(&format!(
            "cleared the fence on liar (fingerprint {own}), fenced as it disagreed with"
        )),
        "{said}"
    );
    let unfenced = worker(&cluster, LIAR);
    assert_eq!(
        (&unfenced["fenced"], &unfenced["fence_reason"]),
        (&false.into(), &"".into())
    );
    // Four candidates a round and two honest slots: the liar, free again, gets some.
    let plain = cluster.create_run("--evaluations 4 --candidates 4 --duration 1");
    cluster.wait_for_end(&plain, PATIENCE);
    assert!(again.answered() > 0, "the cleared liar was given no task");
}

#[test]
fn a_verified_run_with_one_worker_waits_and_says_why_until_a_second_joins() {
    let twin = undisturbed(&[SPEC]).remove(0);
    let mut cluster = Cluster::start(1);
    assert_refused(
        &cluster.try_create_run(&format!("{SPEC} --replicas 4")),
        &["replicas = 4: must be in 0..=3"],
    );
    let id = cluster.create_run(&verified(SPEC));
    wait_until("the run to wait for workers", PATIENCE, || {
        cluster.run_status(&id)["waiting_for_workers"] == true
    });
    let status = cluster.run_status(&id);
    assert_eq!(status["evaluations_done"], 0, "{status}");
    assert_eq!(status["spec"]["replicas"], 2);
    let text = String::from_utf8(cluster.client(&["run", "get", &id]).stdout).unwrap();
    assert!(
        text.contains(
            "(waiting for workers: a task needs another worker (2 different ones must answer \
             each candidate): of the 1 connected workers of the run's fingerprint, 0 are fenced"
        ),
        "{text}"
    );
    cluster.add_worker();
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(run["waiting_for_workers"], false);
    assert_eq!(results_of(&run), results_of(&twin));
    assert_eq!(cluster.stored(&id), counts_of(&twin));
}

#[test]
fn a_verified_run_resumed_after_a_restart_stays_verified_and_the_restart_lifts_fences() {
    let spec = "--evaluations 100 --candidates 2 --seed 3 --duration 2";
    let twin = undisturbed(&[spec]).remove(0);
    let total = twin["total_rounds"].as_u64().unwrap();
    let (mut cluster, liar) = cluster_with_a_liar();
    let id = cluster.create_run(&verified(spec));
    wait_until("the liar to be fenced", PATIENCE, || {
        worker(&cluster, LIAR)["fenced"] == true
    });
    let killed_at = wait_for("the run to reach round 3", PATIENCE, || {
        let round = cluster.run_status(&id)["round"].as_u64().unwrap();
        (round >= 3).then_some(round)
    });
    cluster.restart_coordinator();
    drop(liar); // its stream ended with the coordinator
    let reloaded = cluster.run_status(&id);
    assert_eq!(reloaded["state"], "running", "not resumed: {reloaded}");
    assert!(killed_at < total, "killed at round {killed_at} of {total}");

    // Fences lived in the killed coordinator: the liar, back, is given tasks again, and the
    // resumed run checks its answers as before.
    let again = start_liar(&cluster);
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(results_of(&run), results_of(&twin));
    assert_eq!(cluster.stored(&id), counts_of(&twin));
    assert!(
        again.answered() > 0,
        "the liar got no task after the restart"
    );
    assert_eq!(worker(&cluster, LIAR)["fenced"], true);
}
