//! Physical runs (docs/physical.md), with a real coordinator and a real `trot-evaluator`
//! process serving tests/python/hardware_standin.py, a STAND-IN FOR HARDWARE (noisy fitness, a
//! log line per trial it performs, every 4th trial reported invalid): trials wait for the
//! operator's approval and the stand-in performs nothing before it, invalid trials come back as
//! new attempts and no trial is performed twice; the operator's typed fitness is what the
//! round records; a coordinator killed mid-round and restarted never repeats a done trial; and
//! an unknown trial, one in the wrong state, a bad fitness and trials on a run that is not
//! physical are refused with clear errors and exit codes.
//!
//! The stand-in needs the venv deploy/python/ci-setup.sh makes; without it those tests say so
//! and skip, except under CI, where they fail.

use crate::support::{
    Cluster, PATIENCE, SdkFleet, SdkWorker, assert_refused, json_of, sdk_venv, temp_dir, wait_for,
    wait_until,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Output;

/// The stand-in for hardware, as `trot-evaluator` names it.
const STANDIN: &str = "hardware_standin:evaluate";
/// What the stand-in offers, and what its runs require.
const ROBOT: &str = "robot=physical:standin";

/// A stand-in for hardware serving a cluster: the cluster, the stand-in's worker and the log of
/// the trials it performed.
struct Rig {
    cluster: Cluster,
    log: PathBuf,
    _worker: SdkWorker,
    _fleet: SdkFleet,
    _folder: tempfile::TempDir,
}

/// A coordinator and one stand-in worker (one slot), every `invalid_every`-th trial it
/// performs invalid (0: none); None if the venv is missing.
fn rig(invalid_every: u32) -> Option<Rig> {
    let venv = sdk_venv()?;
    let cluster = Cluster::start(0);
    let folder = temp_dir();
    let log = folder.path().join("performed.log");
    let fleet = SdkFleet::new(venv, &cluster.url);
    let every = invalid_every.to_string();
    let mut worker = fleet.start(
        "standin",
        STANDIN,
        &["--capability", ROBOT],
        &[
            ("TROT_STANDIN_LOG", log.to_str().expect("a UTF-8 path")),
            ("TROT_STANDIN_INVALID_EVERY", &every),
        ],
    );
    worker.wait_until_listed(&cluster);
    Some(Rig {
        cluster,
        log,
        _worker: worker,
        _fleet: fleet,
        _folder: folder,
    })
}

/// One trial the stand-in performed, as it logged it.
#[derive(Debug, Clone, PartialEq)]
struct Performed {
    run: String,
    round: u32,
    candidate: u32,
    valid: bool,
}

/// What the stand-in logged performing, in order.
fn performed(log: &Path) -> Vec<Performed> {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    text.lines()
        .map(|line| {
            let fields: Vec<&str> = line.split(' ').collect();
            assert_eq!(fields.len(), 6, "a log line of six fields: {line}");
            Performed {
                run: fields[0].to_string(),
                round: fields[1].parse().expect("a round"),
                candidate: fields[2].parse().expect("a candidate"),
                valid: fields[4] == "valid",
            }
        })
        .collect()
}

/// Asserts that the stand-in performed every (round, candidate) of `run` validly exactly once,
/// and that those are the ones `expected`; returns how many invalid trials it performed.
fn assert_each_valid_once(log: &Path, run: &str, expected: &[(u32, u32)]) -> usize {
    let lines = performed(log);
    let mut valid: BTreeMap<(u32, u32), usize> = BTreeMap::new();
    for p in lines.iter().filter(|p| p.run == run && p.valid) {
        *valid.entry((p.round, p.candidate)).or_default() += 1;
    }
    let once: BTreeMap<(u32, u32), usize> = expected.iter().map(|&k| (k, 1)).collect();
    assert_eq!(
        valid, once,
        "valid trials performed, by (round, candidate): {lines:?}"
    );
    lines.iter().filter(|p| p.run == run && !p.valid).count()
}

/// `trot trial list RUN [--state STATE] --json`.
fn trials(cluster: &Cluster, run: &str, state: Option<&str>) -> Vec<serde_json::Value> {
    let mut args = vec!["trial", "list", run, "--json"];
    if let Some(state) = state {
        args.extend(["--state", state]);
    }
    let listed = json_of(&cluster.client(&args));
    listed.as_array().expect("a list of trials").clone()
}

/// Runs `trot trial ARGS` and asserts that it succeeded.
fn trial(cluster: &Cluster, args: &[&str]) -> Output {
    let mut all = vec!["trial"];
    all.extend_from_slice(args);
    let output = cluster.client(&all);
    assert!(
        output.status.success(),
        "trot trial {args:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

/// Waits until trial `id` is listed in `state`.
fn wait_for_state(cluster: &Cluster, run: &str, id: &str, state: &str) {
    wait_until(&format!("trial {id} to be {state}"), PATIENCE, || {
        trials(cluster, run, Some(state))
            .iter()
            .any(|t| t["id"] == id)
    });
}

/// Waits until the run's status counts `count` trials waiting for the operator's `what`
/// (`approval` or `fitness`).
fn wait_for_waiting(cluster: &Cluster, run: &str, what: &str, count: u64) {
    let field = format!("awaiting_{what}");
    wait_until(
        &format!("run {run} to show {count} trials awaiting {what}"),
        PATIENCE,
        || cluster.run_status(run)["trials"][&field] == count,
    );
}

/// Whether the run has ended: succeeded, failed or cancelled.
fn ended(status: &serde_json::Value) -> bool {
    let state = status["state"].as_str().unwrap_or_default();
    ["succeeded", "failed", "cancelled"].contains(&state)
}

/// Approves every trial of `run` that waits for approval, except those `decide` answers
/// with a reason to reject them, until the run ends; returns its final status. It acts only
/// while the run's status counts trials waiting for approval: a restarted coordinator's
/// store lists them before the resumed run has issued their round again.
fn operate_until_end(
    cluster: &Cluster,
    run: &str,
    decide: impl Fn(&str) -> Option<&'static str>,
) -> serde_json::Value {
    wait_for(&format!("run {run} to end"), PATIENCE, || {
        let status = cluster.run_status(run);
        if ended(&status) {
            return Some(status);
        }
        if status["trials"]["awaiting_approval"] == 0 {
            return None;
        }
        for waiting in trials(cluster, run, Some("awaiting-approval")) {
            let id = waiting["id"].as_str().expect("a trial id");
            match decide(id) {
                Some(reason) => trial(cluster, &["reject", id, "--reason", reason]),
                None => trial(cluster, &["approve", id]),
            };
        }
        None
    })
}

#[test]
fn trials_wait_for_approval_invalid_ones_are_repeated_and_none_is_performed_twice() {
    let Some(rig) = rig(4) else { return };
    let cluster = &rig.cluster;
    let spec = format!("--evaluations 6 --candidates 2 --duration 1 --requires {ROBOT} --approval");
    let run = cluster.create_run(&spec);
    let initial = format!("{run}-0-0-1");
    wait_for_state(cluster, &run, &initial, "awaiting-approval");
    wait_for_waiting(cluster, &run, "approval", 1);
    let status = cluster.run_status(&run);
    assert_eq!(status["bit_identical"], false, "{status}");
    assert!(
        performed(&rig.log).is_empty(),
        "the stand-in performed a trial before any was approved"
    );
    // Round 1's candidate 1 is rejected: it fails, and the robot never performs it.
    let rejected = format!("{run}-1-1-1");
    let status = operate_until_end(cluster, &run, |id| {
        (id == rejected).then_some("the mat is being cleaned")
    });
    assert_eq!(status["state"], "succeeded", "{status}");
    // One evaluation per candidate (the initial gait's included), whatever its attempts.
    assert_eq!(status["evaluations_done"], 7, "{status}");
    assert_eq!(
        status["workers"],
        serde_json::json!(["standin"]),
        "{status}"
    );
    assert_eq!(status["trials"]["awaiting_approval"], 0, "{status}");
    let candidates: Vec<(u32, u32)> = [(0, 0), (1, 0), (2, 0), (2, 1), (3, 0), (3, 1)].into();
    let invalid = assert_each_valid_once(&rig.log, &run, &candidates);
    assert!(invalid >= 1, "every 4th trial is invalid: none was");
    let listed = trials(cluster, &run, None);
    let in_state = |state: &str| listed.iter().filter(|t| t["state"] == state).count();
    assert_eq!(in_state("invalid"), invalid, "{listed:?}");
    assert_eq!(in_state("done"), candidates.len(), "{listed:?}");
    assert_eq!(in_state("rejected"), 1, "{listed:?}");
    assert_eq!(listed.len(), invalid + candidates.len() + 1, "{listed:?}");
    for t in listed.iter().filter(|t| t["state"] == "invalid") {
        let next = format!(
            "{run}-{}-{}-{}",
            t["round"],
            t["candidate"],
            t["attempt"].as_u64().unwrap() + 1
        );
        assert!(
            listed.iter().any(|l| l["id"] == next.as_str()),
            "invalid trial {} has no next attempt {next}",
            t["id"]
        );
        assert_eq!(t["reason"], "the stand-in fell off the mat", "{t}");
    }
    let refused = listed
        .iter()
        .find(|t| t["id"] == rejected.as_str())
        .unwrap();
    assert_eq!(refused["reason"], "the mat is being cleaned", "{refused}");
    assert_eq!(
        cluster.failed_evaluations(&run),
        1,
        "the rejected candidate"
    );
}

#[test]
fn an_operator_s_typed_fitness_is_what_the_round_records() {
    let Some(rig) = rig(0) else { return };
    let cluster = &rig.cluster;
    let spec = format!(
        "--evaluations 2 --candidates 2 --duration 1 --requires {ROBOT} --operator-fitness"
    );
    let run = cluster.create_run(&spec);
    let typed = |id: &str| -> Option<&'static str> {
        match id.strip_prefix(&format!("{run}-"))? {
            "0-0-1" => Some("1.25"),
            "1-0-1" => Some("-0.5"),
            "1-1-2" => Some("4.75"),
            _ => None,
        }
    };
    wait_for_state(cluster, &run, &format!("{run}-0-0-1"), "awaiting-fitness");
    wait_for_waiting(cluster, &run, "fitness", 1);
    // The operator types each fitness; round 1's candidate 1 is first marked invalid (the
    // tape slipped), and its second attempt wins.
    let status = wait_for(&format!("run {run} to end"), PATIENCE, || {
        let status = cluster.run_status(&run);
        if ended(&status) {
            return Some(status);
        }
        for waiting in trials(cluster, &run, Some("awaiting-fitness")) {
            let id = waiting["id"].as_str().expect("a trial id");
            match typed(id) {
                Some(value) => trial(cluster, &["fitness", id, value]),
                None => trial(
                    cluster,
                    &["fitness", id, "--invalid", "--reason", "the tape slipped"],
                ),
            };
        }
        None
    });
    assert_eq!(status["state"], "succeeded", "{status}");
    assert_eq!(status["best_fitness"], 4.75, "{status}");
    let rounds = status["rounds"].as_array().expect("rounds");
    assert_eq!(rounds[0]["round_best"], 1.25, "{status}");
    assert_eq!(rounds[1]["round_best"], 4.75, "{status}");
    let listed = trials(cluster, &run, None);
    let winner = listed
        .iter()
        .find(|t| t["id"] == format!("{run}-1-1-2").as_str())
        .expect("the winning trial");
    assert_eq!(winner["fitness"], 4.75, "{winner}");
    assert_ne!(winner["evaluator_fitness"], 4.75, "{winner}");
    assert_eq!(status["best_gait"], winner["gait"], "{status}");
    let invalid = listed
        .iter()
        .find(|t| t["id"] == format!("{run}-1-1-1").as_str())
        .expect("the invalid trial");
    assert_eq!(invalid["state"], "invalid", "{invalid}");
    assert_eq!(invalid["reason"], "the tape slipped", "{invalid}");
}

#[test]
fn a_coordinator_killed_mid_round_never_repeats_a_done_trial() {
    let Some(mut rig) = rig(0) else { return };
    let spec = format!("--evaluations 4 --candidates 2 --duration 1 --requires {ROBOT} --approval");
    let run = rig.cluster.create_run(&spec);
    let initial = format!("{run}-0-0-1");
    wait_for_state(&rig.cluster, &run, &initial, "awaiting-approval");
    wait_for_waiting(&rig.cluster, &run, "approval", 1);
    trial(&rig.cluster, &["approve", &initial]);
    // Round 1 waits for approval: approve one of its two candidates, and kill the coordinator
    // once that trial is done and the other still waits.
    let first = format!("{run}-1-0-1");
    let second = format!("{run}-1-1-1");
    wait_for_state(&rig.cluster, &run, &first, "awaiting-approval");
    wait_for_waiting(&rig.cluster, &run, "approval", 2);
    trial(&rig.cluster, &["approve", &first]);
    wait_for_state(&rig.cluster, &run, &first, "done");
    rig.cluster.restart_coordinator();
    wait_for_state(&rig.cluster, &run, &second, "awaiting-approval");
    let done = trials(&rig.cluster, &run, Some("done"));
    assert_eq!(done.len(), 2, "round 0's and {first}: {done:?}");
    let status = operate_until_end(&rig.cluster, &run, |_| None);
    assert_eq!(status["state"], "succeeded", "{status}");
    assert_eq!(status["evaluations_done"], 5, "{status}");
    let candidates = [(0, 0), (1, 0), (1, 1), (2, 0), (2, 1)];
    assert_each_valid_once(&rig.log, &run, &candidates);
}

#[test]
fn unknown_trials_wrong_states_bad_fitness_and_trials_off_a_physical_run_are_refused() {
    // No worker: with approval, a trial waits for the operator whether or not one is connected.
    let cluster = Cluster::start(0);
    let spec = format!("--evaluations 2 --candidates 2 --duration 1 --requires {ROBOT} --approval");
    let run = cluster.create_run(&spec);
    let initial = format!("{run}-0-0-1");
    wait_for_state(&cluster, &run, &initial, "awaiting-approval");
    wait_for_waiting(&cluster, &run, "approval", 1);
    let client = |args: &[&str]| {
        let mut all = vec!["trial"];
        all.extend_from_slice(args);
        cluster.client(&all)
    };
    let unknown = format!("{run}-0-0-9");
    for id in [unknown.as_str(), "not-a-trial", "0123456789ab-0-0-1"] {
        assert_refused(&client(&["approve", id]), &["no trial with id", id]);
    }
    assert_refused(&client(&["list", "0123456789ab"]), &["no run with id"]);
    let early = client(&["fitness", &initial, "1.5"]);
    assert_eq!(early.status.code(), Some(4), "{early:?}");
    let stderr = String::from_utf8_lossy(&early.stderr);
    assert!(
        stderr.contains(&format!(
            "trial {initial} is awaiting-approval: only a trial awaiting-fitness can be given a fitness"
        )),
        "{stderr}"
    );
    assert_refused(
        &client(&["fitness", &initial, "NaN"]),
        &["fitness = NaN: must be a finite number"],
    );
    assert_refused(
        &client(&["reject", &initial, "--reason", " "]),
        &["reason: give a reason"],
    );
    let rejected = client(&["reject", &initial, "--reason", "the battery is flat"]);
    assert!(rejected.status.success(), "{rejected:?}");
    let status = cluster.wait_for_end(&run, PATIENCE);
    assert_eq!(status["state"], "failed", "{status}");
    assert_eq!(
        status["error"],
        "the initial gait failed: was rejected by the operator: the battery is flat",
        "{status}"
    );
    let late = client(&["approve", &initial]);
    assert_eq!(late.status.code(), Some(4), "{late:?}");
    let stderr = String::from_utf8_lossy(&late.stderr);
    assert!(
        stderr.contains(&format!(
            "trial {initial} is rejected, and its run has ended"
        )),
        "{stderr}"
    );
    assert_refused(
        &cluster.try_create_run("--evaluations 2 --candidates 2 --approval"),
        &["trials: only a physical run", "simulator=rapier"],
    );
}
