//! Faults, with real processes: a coordinator killed with SIGKILL in the middle of a run and
//! started again on the same data folder resumes the run from its last committed round;
//! workers killed, hung (SIGSTOP until their leases expire, then SIGCONT) or all replaced. In
//! every case the run ends exactly as an undisturbed one, and the store holds every round and
//! every evaluation exactly once. Clean stops (SIGTERM, SIGUSR1) are tests/stopping.rs.

use crate::support::{
    Cluster, PATIENCE, TINY_RUN, counts_of, results_of, undisturbed, wait_for, wait_until,
    worker_name,
};
use serde_json::Value;
use std::time::Duration;
use trot_harness::Signal;

const SPEC: &str = "--evaluations 120 --candidates 4 --seed 9 --duration 5";

#[test]
fn a_coordinator_killed_mid_run_resumes_to_the_same_result() {
    let undisturbed = undisturbed(&[SPEC]).remove(0);
    let total = undisturbed["total_rounds"].as_u64().unwrap();

    let mut cluster = Cluster::start(2);
    let id = cluster.create_run(SPEC);
    let killed_at = wait_for("the run to reach round 3", PATIENCE, || {
        let round = cluster.run_status(&id)["round"].as_u64().unwrap();
        (round >= 3).then_some(round)
    });
    assert!(
        (3..total).contains(&killed_at),
        "killed at round {killed_at} of {total}"
    );
    let restarted = std::time::Instant::now();
    cluster.restart_coordinator();
    let reloaded = cluster.run_status(&id);
    assert_eq!(
        reloaded["state"], "running",
        "the run did not resume: {reloaded}"
    );
    let resumed_from = reloaded["round"].as_u64().unwrap();
    assert!(resumed_from < total);
    // A figure, not a check: restart, reload, the workers' reconnection, one more round.
    cluster.wait_for_round(&id, resumed_from + 1);
    println!(
        "resume: killed at round {killed_at}, resumed from round {resumed_from}, next round \
         committed {:.2} s after the restart began",
        restarted.elapsed().as_secs_f64()
    );
    let resumed = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(resumed["state"], "succeeded", "{resumed}");
    assert_eq!(resumed["evaluations_done"], undisturbed["evaluations_done"]);
    assert_eq!(results_of(&resumed), results_of(&undisturbed));

    // Nothing lost from the store: every round and every evaluation, once each.
    assert_eq!(cluster.stored(&id), counts_of(&undisturbed));
    cluster.restart_coordinator();
    let after = cluster.run_status(&id);
    assert_eq!(after["state"], "succeeded");
    assert_eq!(results_of(&after), results_of(&undisturbed));
}

#[test]
fn a_run_cancelled_mid_episode_then_a_coordinator_restart_leave_no_stale_task_on_the_worker() {
    const AFTER: &str = "--evaluations 6 --candidates 2 --seed 4 --duration 1";
    let twin = undisturbed(&[AFTER]).remove(0);

    let mut cluster = Cluster::start(1);
    // One long episode (600 s simulated): cancelled while the worker simulates it, so that
    // the worker holds its cancellation when the coordinator goes.
    let cancelled = cluster.create_run("--evaluations 1 --candidates 1 --duration 600");
    wait_until("the worker to simulate the long episode", PATIENCE, || {
        cluster.workers().iter().any(|w| w["busy"] == 1)
    });
    assert!(
        cluster
            .client(&["run", "cancel", &cancelled])
            .status
            .success()
    );
    cluster.restart_coordinator();

    // The same worker, reconnected, evaluates the next run's tasks: none is skipped.
    let id = cluster.create_run(AFTER);
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(results_of(&run), results_of(&twin));
    assert_eq!(cluster.stored(&id), counts_of(&twin));
    assert_eq!(
        cluster.failed_evaluations(&id),
        0,
        "a candidate was not evaluated"
    );
}

#[test]
fn killed_hung_and_replaced_workers_change_nothing() {
    let undisturbed = undisturbed(&[SPEC]).remove(0);

    // SIGKILL a worker mid-run: its leased tasks go to the other.
    assert_ends_as_undisturbed("a killed worker", &undisturbed, |cluster, _| {
        cluster.signal_worker(0, Signal::Kill);
    });

    // SIGSTOP a worker until its lease expires, then SIGCONT it: its late results are harmless.
    assert_ends_as_undisturbed("a hung worker", &undisturbed, |cluster, id| {
        cluster.signal_worker(0, Signal::Stop);
        let before = cluster.run_status(id)["round"].as_u64().unwrap();
        // The hung worker's task is issued again once its lease expires: the run goes on
        // without it (it stays stopped until the run has gone three rounds further, or the
        // test gives up).
        cluster.wait_for_round(id, before + 3);
        // `trot workers` shows it silent; the other one is not.
        let workers = cluster.workers();
        let silent = |name: String| {
            let worker = workers.iter().find(|w| w["name"] == name.as_str());
            worker.unwrap_or_else(|| panic!("no {name} in {workers:?}"))["silent"].clone()
        };
        assert_eq!(silent(worker_name(0)), true, "{workers:?}");
        assert_eq!(silent(worker_name(1)), false, "{workers:?}");
        cluster.signal_worker(0, Signal::Cont);
    });

    // Kill every worker, then start new ones: the run waits, then goes on.
    assert_ends_as_undisturbed("replacing every worker", &undisturbed, |cluster, id| {
        cluster.signal_worker(0, Signal::Kill);
        cluster.signal_worker(1, Signal::Kill);
        wait_until(
            "the run to say it waits for workers",
            Duration::from_secs(5),
            || cluster.run_status(id)["waiting_for_workers"] == true,
        );
        cluster.add_worker();
        cluster.add_worker();
    });
}

/// Runs SPEC on a new cluster of two workers with short leases, lets `disturbance` strike the
/// run once round 2 is committed, and asserts that the run ends as the `undisturbed` one did,
/// with each of its rounds and evaluations stored once.
fn assert_ends_as_undisturbed(
    disturbance: &str,
    undisturbed: &Value,
    disturb: impl FnOnce(&mut Cluster, &str),
) {
    let mut cluster = Cluster::start_with(2, &["--lease-timeout", "0.5"]);
    let id = cluster.create_run(SPEC);
    cluster.wait_for_round(&id, 2);
    disturb(&mut cluster, &id);
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(
        results_of(&run),
        results_of(undisturbed),
        "after {disturbance}"
    );
    assert_eq!(
        counts_of(&run),
        counts_of(undisturbed),
        "counts after {disturbance}"
    );
    assert_eq!(
        cluster.stored(&id),
        counts_of(undisturbed),
        "store after {disturbance}"
    );
}

#[test]
fn a_task_failing_on_every_worker_fails_its_run_with_their_messages() {
    let mut cluster = Cluster::start(0);
    // Workers that cannot store the robot they are sent.
    let caches = crate::support::temp_dir();
    for _ in 0..3 {
        cluster.add_worker_unable_to_cache(caches.path());
    }
    wait_until("the three workers to join", PATIENCE, || {
        cluster.workers().len() == 3
    });
    let id = cluster.create_run(TINY_RUN);
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "failed", "{run}");
    let error = run["error"].as_str().unwrap();
    assert!(error.contains("failed 3 times on 3 workers"), "{error}");
    assert!(error.contains("test-worker-"), "{error}");
}
