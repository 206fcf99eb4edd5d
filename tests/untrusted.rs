//! Workers that are not to be trusted, beside a healthy one: a raw client of the worker
//! protocol that fails every task it is given, and one that lies about its results (an
//! infinite or NaN fitness, one no robot could walk, a wrong step count, a metric out of
//! range). Each is the lowest-numbered worker, the one dispatch prefers, and each run must
//! still end exactly as its twin on a cluster of healthy workers; so must a run that a broken
//! worker alone serves at first, until a healthy one joins.

use crate::support::{
    Answer, Cluster, PATIENCE, RawWorker, plausible_outcome, results_of, undisturbed, wait_until,
};
use std::sync::atomic::{AtomicUsize, Ordering};
use trot_proto::{self as proto, task_result};

const SPEC: &str = "--evaluations 20 --candidates 2 --seed 5 --duration 1";

#[test]
fn a_worker_failing_every_task_cannot_fail_a_run_a_healthy_worker_can_finish() {
    let broken = |task: &proto::Task| proto::TaskResult {
        task_id: task.task_id,
        result: Some(task_result::Result::Error("this worker is broken".into())),
        worker_fault: true,
    };
    let answered = run_beside_a_healthy_worker(Box::new(broken));
    assert!(
        answered >= 3,
        "the broken worker answered only {answered} tasks"
    );
}

#[test]
fn a_broken_worker_alone_when_a_run_starts_cannot_fail_it_a_healthy_worker_joining_later_finishes_it()
 {
    let broken = |task: &proto::Task| proto::TaskResult {
        task_id: task.task_id,
        result: Some(task_result::Result::Error("this worker is broken".into())),
        worker_fault: true,
    };
    let twin = undisturbed(&[SPEC]).remove(0);
    let mut cluster = Cluster::start(0);
    let raw = RawWorker::start(&cluster.url, "raw-worker", Box::new(broken));
    wait_until("the broken worker to join", PATIENCE, || {
        cluster.workers().len() == 1
    });
    let id = cluster.create_run(SPEC);
    wait_until(
        "the run to wait for a worker that has not failed it",
        PATIENCE,
        || {
            let run = cluster.run_status(&id);
            assert_ne!(
                run["state"], "failed",
                "one broken worker failed the run: {run}"
            );
            run["waiting_reason"]
                .as_str()
                .is_some_and(|r| r.contains("failed on every connected worker"))
        },
    );
    cluster.add_worker();
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(results_of(&run), results_of(&twin));
    assert!(raw.answered() >= 1, "the broken worker was never tried");
}

#[test]
fn a_lying_worker_s_results_are_refused_and_the_run_ends_as_its_twin() {
    let lies = AtomicUsize::new(0);
    let liar = move |task: &proto::Task| {
        // Each lie alone would win its round, and break nothing else.
        let honest_looking = plausible_outcome(task);
        let outcome = match lies.fetch_add(1, Ordering::SeqCst) % LIES {
            0 => proto::Outcome {
                fitness: f64::INFINITY,
                ..honest_looking
            },
            1 => proto::Outcome {
                fitness: f64::NAN,
                ..honest_looking
            },
            2 => proto::Outcome {
                fitness: 1e6,
                ..honest_looking
            },
            3 => proto::Outcome {
                steps: honest_looking.steps + 1,
                ..honest_looking
            },
            _ => proto::Outcome {
                tracking_rms_deg: -1.0,
                ..honest_looking
            },
        };
        proto::TaskResult {
            task_id: task.task_id,
            result: Some(task_result::Result::Outcome(outcome)),
            worker_fault: false,
        }
    };
    let answered = run_beside_a_healthy_worker(Box::new(liar));
    assert!(
        answered >= LIES,
        "the liar answered only {answered} tasks: not every lie was told"
    );
}

/// The kinds of lie the liar tells, in turn.
const LIES: usize = 5;

/// Runs SPEC on a cluster of a raw worker answering with `answer` (joined first, so that it is
/// offered every task first) and one healthy worker; asserts that the run ends as its twin on
/// a healthy cluster; returns how many tasks the raw worker answered.
fn run_beside_a_healthy_worker(answer: Answer) -> usize {
    let twin = undisturbed(&[SPEC]).remove(0);
    let mut cluster = Cluster::start(0);
    let raw = RawWorker::start(&cluster.url, "raw-worker", answer);
    wait_until("the raw worker to join", PATIENCE, || {
        cluster.workers().len() == 1
    });
    cluster.add_worker();
    wait_until("the healthy worker to join", PATIENCE, || {
        cluster.workers().len() == 2
    });
    let id = cluster.create_run(SPEC);
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(results_of(&run), results_of(&twin));
    raw.answered()
}
