//! Where two features meet, played in one chosen order every time with the coordinator's
//! test-only pause points (`trot_coordinator::pause_points`): an extension against a deletion
//! of the same run, in both orders, and a cancel that arrives as a run's last round commits.

use crate::support::{
    Cluster, PATIENCE, TINY_RUN, coordinator, counts_of, finish_within, wait_until,
};
use std::path::Path;
use std::process::{Child, Output};
use std::time::Duration;
use trot_coordinator::pause_points::{
    CANCEL_REQUESTED, DELETE_LOCKED, DIR_ENV, EXTEND_CHECKED, LAST_ROUND_COMMITTED, PAUSE_ENV,
};

/// How long an operation that must wait for another is given to show that it does not: on a
/// build without the serialization it ends within milliseconds.
const HELD_OFF: Duration = Duration::from_secs(5);

/// A cluster of one worker whose coordinator pauses at `point`, reporting to `pauses`.
fn paused_at(point: &str, pauses: &Path) -> Cluster {
    Cluster::start_from(
        coordinator()
            .env(DIR_ENV, pauses.display().to_string())
            .env(PAUSE_ENV, point),
        1,
    )
}

fn wait_to_reach(pauses: &Path, point: &str) {
    let reached = pauses.join(format!("{point}.reached"));
    wait_until(&format!("the coordinator at {point}"), PATIENCE, || {
        reached.exists()
    });
}

fn release(pauses: &Path, point: &str) {
    std::fs::write(pauses.join(format!("{point}.go")), b"").expect("releasing a pause point");
}

/// How the client `child` ended, if within [`HELD_OFF`]; `None` if it is still waiting.
fn ended_early(child: &mut Child) -> Option<std::process::ExitStatus> {
    let deadline = std::time::Instant::now() + HELD_OFF;
    while std::time::Instant::now() < deadline {
        if let Some(status) = child.try_wait().expect("polling a client") {
            return Some(status);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    None
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

fn succeeded_run(cluster: &Cluster) -> String {
    let id = cluster.create_run(TINY_RUN);
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    id
}

/// What two clients did when `first` was held at `point` and `second` started meanwhile:
/// their outputs, and whether `second` ended while `first` was still held (it must not).
struct Race {
    first: Output,
    second: Output,
    second_went_ahead: bool,
}

fn race(cluster: &Cluster, pauses: &Path, point: &str, first: &[&str], second: &[&str]) -> Race {
    let held = cluster.spawn_client(first);
    wait_to_reach(pauses, point);
    let mut waiting = cluster.spawn_client(second);
    let second_went_ahead = ended_early(&mut waiting).is_some();
    release(pauses, point);
    Race {
        first: finish_within(held, first[1], PATIENCE),
        second: finish_within(waiting, second[1], PATIENCE),
        second_went_ahead,
    }
}

#[test]
fn a_delete_waits_for_an_extension_of_its_run_and_is_then_refused() {
    let pauses = tempfile::tempdir().unwrap();
    let cluster = paused_at(EXTEND_CHECKED, pauses.path());
    let id = succeeded_run(&cluster);
    let extend = ["run", "extend", &id, "--evaluations", "2"];
    let race = race(
        &cluster,
        pauses.path(),
        EXTEND_CHECKED,
        &extend,
        &["run", "delete", &id],
    );
    let (extended, deleted) = (&race.first, &race.second);
    assert!(
        !race.second_went_ahead,
        "the delete went ahead while the run was being extended: {}",
        stderr(deleted)
    );
    assert!(extended.status.success(), "{}", stderr(extended));
    assert_eq!(deleted.status.code(), Some(4), "{}", stderr(deleted));
    assert!(
        stderr(deleted).contains("only a finished run can be deleted"),
        "{}",
        stderr(deleted)
    );
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(run["spec"]["evaluations"], 4, "{run}");
    assert_eq!(
        cluster.stored(&id),
        counts_of(&run),
        "every round stored once"
    );
}

#[test]
fn an_extension_waits_for_a_delete_of_its_run_and_finds_no_run_even_after_a_restart() {
    let pauses = tempfile::tempdir().unwrap();
    let mut cluster = paused_at(DELETE_LOCKED, pauses.path());
    let id = succeeded_run(&cluster);
    let extend = ["run", "extend", &id, "--evaluations", "2"];
    let race = race(
        &cluster,
        pauses.path(),
        DELETE_LOCKED,
        &["run", "delete", &id],
        &extend,
    );
    let (deleted, extended) = (&race.first, &race.second);
    assert!(
        !race.second_went_ahead,
        "the extension went ahead while its run was being deleted: {}",
        stderr(extended)
    );
    assert!(deleted.status.success(), "{}", stderr(deleted));
    assert!(!extended.status.success(), "the deleted run was extended");
    assert!(
        stderr(extended).contains(&format!("no run with id '{id}'")),
        "{}",
        stderr(extended)
    );
    cluster.restart_coordinator();
    let get = cluster.client(&["run", "get", &id]);
    assert!(!get.status.success(), "the deleted run came back");
    assert_eq!(cluster.stored(&id), (0, 0), "its rounds stay deleted");
}

#[test]
fn a_cancel_as_the_last_round_commits_leaves_the_run_succeeded_and_extendable() {
    let pauses = tempfile::tempdir().unwrap();
    let cluster = paused_at(LAST_ROUND_COMMITTED, pauses.path());
    let id = cluster.create_run(TINY_RUN);
    wait_to_reach(pauses.path(), LAST_ROUND_COMMITTED);
    // A cancel answers once its run has ended: it is released after the run took it.
    let cancel = cluster.spawn_client(&["run", "cancel", &id]);
    wait_to_reach(pauses.path(), CANCEL_REQUESTED);
    release(pauses.path(), LAST_ROUND_COMMITTED);
    let cancel = finish_within(cancel, "run cancel", PATIENCE);
    assert!(cancel.status.success(), "{}", stderr(&cancel));
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(
        run["state"], "succeeded",
        "its last round was committed: {run}"
    );
    let extend = cluster.client(&["run", "extend", &id, "--evaluations", "2"]);
    assert!(extend.status.success(), "{}", stderr(&extend));
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(
        run["state"], "succeeded",
        "the extension was cancelled: {run}"
    );
    assert_eq!(run["round"], 2, "{run}");
}
