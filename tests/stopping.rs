//! Clean stops, with real processes: a coordinator SIGTERMed while two workers are busy exits 0
//! within its grace and, started again on its folder, ends its run as its undisturbed twin
//! did; a busy worker told to stop (SIGTERM, or SIGUSR1 as Slurm sends it before a time limit)
//! exits 0 after finishing its episode within its grace, or hands the episode back when the
//! grace is shorter, and either way the run ends as its twin with no task issued twice. And a
//! worker keeps sending heartbeats while it fetches a robot and builds its model, which is what
//! lets a stopping worker, like any other, keep its leases while it readies a task.

use std::time::Duration;
mod support;
use support::{
    Cluster, PATIENCE, counts_of, paper_robot, results_of, undisturbed, wait_for, worker_name,
};
use trot_harness::Signal;

/// Short episodes on two busy workers.
const SPEC: &str = "--evaluations 120 --candidates 4 --seed 9 --duration 5";

/// One candidate a round, of episodes that take a second or two to simulate.
const LONG: &str = "--evaluations 3 --candidates 1 --seed 4 --duration 150";

/// The coordinator's grace in the test, and what its exit may take beyond it.
const GRACE: Duration = Duration::from_secs(3);
const MARGIN: Duration = Duration::from_secs(3);

#[test]
fn a_coordinator_sigtermed_with_busy_workers_exits_0_within_its_grace_and_resumes_to_the_same_result()
 {
    let undisturbed = undisturbed(&[SPEC]).remove(0);
    let grace = GRACE.as_secs().to_string();
    let mut cluster = Cluster::start_with(2, &["--grace", &grace]);
    let id = cluster.create_run(SPEC);
    cluster.wait_for_round(&id, 3);
    let (code, took) = cluster.terminate_coordinator_within(GRACE + MARGIN);
    assert_eq!(code, Some(0), "the coordinator's exit after SIGTERM");
    println!(
        "coordinator with 2 busy workers: SIGTERM to exit {:.0} ms",
        took.as_secs_f64() * 1e3
    );

    // The workers dial again by themselves: the run can only end through them.
    cluster.restart_coordinator();
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(results_of(&run), results_of(&undisturbed));
    assert_eq!(cluster.stored(&id), counts_of(&undisturbed));
}

#[test]
fn a_busy_worker_sigtermed_finishes_its_episode_within_its_grace_then_exits_0() {
    let (cluster, id, before) = stop_worker_mid_episode(Signal::Term, "30");
    // Its episode's result was sent and committed: one more evaluation than when it stopped.
    assert_eq!(cluster.stored_by(&id, &worker_name(0)), before + 1);
}

#[test]
fn a_busy_worker_sigusr1ed_with_a_grace_shorter_than_its_episode_hands_it_back_then_exits_0() {
    let (cluster, id, before) = stop_worker_mid_episode(Signal::Usr1, "0.05");
    // Its episode went to the other worker: nothing more from it after the signal.
    assert_eq!(cluster.stored_by(&id, &worker_name(0)), before);
}

/// Runs LONG on worker 0 (its grace `grace` seconds) alone; once it has just taken a new task,
/// stops it with `signal` and asserts that it exits 0. Then a second worker finishes the run,
/// which must end as its undisturbed twin with no task issued twice (a task handed back is no
/// fault and no attempt). Returns the cluster, the run and the evaluations worker 0 had done
/// when it was stopped.
fn stop_worker_mid_episode(signal: Signal, grace: &str) -> (Cluster, String, u64) {
    let undisturbed = undisturbed(&[LONG]).remove(0);
    let mut cluster = Cluster::start(0);
    cluster.add_worker_with(&["--grace", grace]);
    let id = cluster.create_run(LONG);
    // The moment its count of evaluations goes up, it has just taken the next task, whose
    // episode takes far longer than it takes to send the signal.
    let evaluations = |cluster: &Cluster| {
        let workers = cluster.workers();
        workers
            .first()
            .map(|w| w["evaluations"].as_u64().unwrap_or(0))
    };
    let before = wait_for("worker 0 to finish round 0", PATIENCE, || {
        evaluations(&cluster).filter(|&done| done >= 1)
    });
    let (code, took) = cluster.stop_worker_within(0, signal, PATIENCE);
    assert_eq!(code, Some(0), "worker 0's exit after {signal}");
    println!(
        "busy worker, grace {grace} s: {signal} to exit {:.0} ms",
        took.as_secs_f64() * 1e3
    );

    cluster.add_worker();
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(results_of(&run), results_of(&undisturbed));
    assert_eq!(cluster.stored(&id), counts_of(&undisturbed));
    assert_eq!(cluster.reissued(&id), 0, "tasks issued more than once");
    (cluster, id, before)
}

#[test]
fn heartbeats_go_on_while_a_worker_fetches_a_robot_and_builds_its_model() {
    let Some(robot) = paper_robot() else { return };
    // Building the paper's robot takes longer than this lease: a worker silent meanwhile loses
    // its task to the other worker, and the task is issued twice.
    let cluster = Cluster::start_with(2, &["--lease-timeout", "0.2"]);
    let id = cluster.create_run(&format!(
        "--robot {robot} --evaluations 2 --candidates 1 --duration 0.5"
    ));
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(cluster.reissued(&id), 0, "tasks issued more than once");
}
