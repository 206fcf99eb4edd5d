//! Studies end to end on real processes: `trot study split` on a coordinator with workers
//! writes a complete report, a tiny `trot study strategies` completes with paired seeds and a
//! report naming each strategy, its configurations start from the same initial gait per seed
//! index, the study outlives a coordinator restart (its report, written again after a worker
//! left, counts the workers that evaluated it), and one SIGKILLed mid-study finishes as if
//! undisturbed, its follower carrying on; a local-cluster study; and bad studies
//! (duplicates, budgets that do not divide, an existing output folder, an unknown id) are
//! refused with nothing created or overwritten. Budgets are tiny: the report's contents are
//! checked in the report module's own tests.

use crate::support::{
    Cluster, PATIENCE, assert_refused, finish_within, json_of, results_of, study_id, temp_dir,
    trot_binary, undisturbed, wait_for,
};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;
use trot_harness::Signal;

/// How long a study may take to show in `trot study list` or to say it waits.
const PROMPTLY: Duration = Duration::from_secs(20);

/// The budget of a split study of three configurations, two seeds, short episodes.
const SPLIT: &str = "--evaluations 8 --candidates 1,2,4 --seeds 2 --duration 0.5";

/// Starts `trot study split` with `budget` (its options, separated by spaces) and `extra`
/// arguments, following on `cluster`, stderr piped; returns it and the study's id.
fn split_in_background(
    cluster: &Cluster,
    budget: &str,
    extra: &[&str],
) -> (std::process::Child, String) {
    let follower = Command::new(trot_binary())
        .args(["study", "split"])
        .args(budget.split_whitespace())
        .args(extra)
        .args(["--coordinator", &cluster.url])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    (follower, first_study(cluster))
}

/// The id of the first study `trot study list` shows, once there is one.
fn first_study(cluster: &Cluster) -> String {
    wait_for("a study in `trot study list`", PROMPTLY, || {
        let listed = String::from_utf8(cluster.client(&["study", "list"]).stdout).unwrap();
        let line = listed.lines().nth(1)?;
        Some(line.split_whitespace().next()?.to_string())
    })
}

fn files_in(folder: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(folder)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn a_tiny_strategies_study_completes_and_its_report_names_each_strategy() {
    let cluster = Cluster::start(2);
    let out = temp_dir();
    let report = out.path().join("report");
    let output = cluster.client(&[
        "study",
        "strategies",
        "--strategies",
        "hill-climber,cma-es",
        "--evaluations",
        "8",
        "--candidates",
        "4",
        "--seeds",
        "2",
        "--duration",
        "0.5",
        "--out",
        report.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let id = study_id(&output.stderr);
    let study = json_of(&cluster.client(&["study", "get", &id, "--json"]));
    assert_eq!(study["state"], "succeeded", "{study}");
    assert_eq!(study["kind"], "strategies");
    // Paired seeds: the same seeds, so the same initial gait, in both configurations.
    let runs = study["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 4);
    for seed_index in 0..2 {
        let specs: Vec<serde_json::Value> = runs
            .iter()
            .filter(|r| r["seed_index"] == seed_index)
            .map(|r| cluster.run_status(r["id"].as_str().unwrap()))
            .collect();
        assert_eq!(specs[0]["spec"]["seed"], specs[1]["spec"]["seed"]);
        assert_eq!(
            specs[0]["rounds"][0]["best_fitness"],
            specs[1]["rounds"][0]["best_fitness"]
        );
    }
    let markdown = std::fs::read_to_string(report.join("report.md")).unwrap();
    for name in [
        "hill-climber",
        "cma-es",
        "## Strategies, seed by seed",
        "minus hill-climber",
    ] {
        assert!(markdown.contains(name), "no {name} in {markdown}");
    }
    let summary = std::fs::read_to_string(report.join("summary.json")).unwrap();
    assert!(summary.contains("paired_vs_first"), "{summary}");
    assert!(files_in(&report.join("plots")).contains(&"best-so-far.svg".to_string()));
}

#[test]
fn a_split_study_runs_on_the_cluster_writes_its_report_outlives_a_restart_and_counts_its_workers() {
    let mut cluster = Cluster::start(2);
    let out = temp_dir();
    let report = out.path().join("report");
    let output = cluster.split_study(SPLIT, &report);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let stdout = String::from_utf8_lossy(&output.stdout);
    for label in ["8x1", "4x2", "2x4", "report:"] {
        assert!(stdout.contains(label), "no {label} in {stdout}");
    }
    let id = study_id(&output.stderr);
    for file in [
        "report.md",
        "rounds.csv",
        "runs.csv",
        "summary.json",
        "plots",
    ] {
        assert!(files_in(&report).contains(&file.to_string()), "no {file}");
    }
    let plots = files_in(&report.join("plots"));
    assert!(plots.iter().any(|p| p.ends_with(".svg")), "{plots:?}");
    assert!(plots.iter().any(|p| p.ends_with(".png")), "{plots:?}");
    assert!(plots.iter().any(|p| p.contains("filmstrip")), "{plots:?}");
    let runs_csv = std::fs::read_to_string(report.join("runs.csv")).unwrap();
    assert_eq!(runs_csv.lines().count(), 1 + 6, "{runs_csv}");

    let study = json_of(&cluster.client(&["study", "get", &id, "--json"]));
    assert_eq!(study["state"], "succeeded", "{study}");
    assert_eq!(study["evaluations_done"], study["evaluations_total"]);
    assert_eq!(study["runs"].as_array().unwrap().len(), 6);
    // Common random numbers: one initial gait per seed index, whatever the configuration.
    let initial = |run: &serde_json::Value| {
        let status = cluster.run_status(run["id"].as_str().unwrap());
        status["rounds"][0]["best_fitness"].clone()
    };
    for seed_index in 0..2 {
        let firsts: Vec<_> = study["runs"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|r| r["seed_index"] == seed_index)
            .map(initial)
            .collect();
        assert_eq!(firsts.len(), 3);
        assert!(firsts.iter().all(|f| *f == firsts[0]), "{firsts:?}");
    }

    // The same folder again is refused and left as it was; --force replaces it.
    let before = std::fs::read(report.join("report.md")).unwrap();
    let again = cluster.client(&["study", "report", &id, "--out", report.to_str().unwrap()]);
    assert_refused(&again, &["exists", "--force"]);
    assert_eq!(std::fs::read(report.join("report.md")).unwrap(), before);

    cluster.restart_coordinator();
    let after = json_of(&cluster.client(&["study", "get", &id, "--json"]));
    assert_eq!(after, study);
    // The report counts the workers that evaluated the study (the store's), not those still
    // connected: one of the two is gone before it is written again.
    let served: std::collections::BTreeSet<String> = study["runs"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| {
            let status = cluster.run_status(r["id"].as_str().unwrap());
            let names = status["workers"].as_array().unwrap().clone();
            names.into_iter().map(|n| n.as_str().unwrap().to_string())
        })
        .collect();
    assert_eq!(
        served.len(),
        2,
        "both workers evaluated the study: {served:?}"
    );
    cluster.signal_worker(1, Signal::Kill);
    wait_for("the killed worker to leave", PATIENCE, || {
        (cluster.workers().len() == 1).then_some(())
    });
    let forced = cluster.client(&[
        "study",
        "report",
        &id,
        "--out",
        report.to_str().unwrap(),
        "--force",
    ]);
    assert!(
        forced.status.success(),
        "{}",
        String::from_utf8_lossy(&forced.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["workers"], 2, "{summary}");
    let markdown = std::fs::read_to_string(report.join("report.md")).unwrap();
    assert!(markdown.contains("evaluated by 2 workers"), "{markdown}");
}

#[test]
fn bad_studies_are_refused_and_create_nothing() {
    let cluster = Cluster::start(0);
    let refused = |extra: &[&str], needles: &[&str]| {
        let mut args = vec!["study", "split"];
        args.extend_from_slice(extra);
        assert_refused(&cluster.client(&args), needles);
    };
    refused(
        &["--candidates", "2,2", "--evaluations", "8"],
        &["configs[1] (4x2)", "duplicate"],
    );
    refused(
        &["--candidates", "1,3", "--evaluations", "8"],
        &[
            "configs[1]",
            "not a multiple of candidates = 3",
            "try 6 or 9",
        ],
    );
    refused(&["--seeds", "0"], &["seeds = 0"]);
    let output = cluster.client(&["study", "get", "nope"]);
    assert_ne!(output.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&output.stderr).contains("no study with id 'nope'"));
    let empty = cluster.client(&["study", "duration", "--durations", ""]);
    assert_ne!(empty.status.code(), Some(0));
    cluster.assert_no_runs();
    let existing = temp_dir();
    assert_refused(
        &cluster.split_study(SPLIT, existing.path()),
        &["exists", "--force"],
    );
    cluster.assert_no_runs();
}

#[test]
fn a_study_waits_for_workers_and_cancelling_it_ends_every_run() {
    let cluster = Cluster::start(0);
    let (follower, id) = split_in_background(&cluster, SPLIT, &[]);
    let waiting = wait_for("the study to say it waits for workers", PROMPTLY, || {
        let study = json_of(&cluster.client(&["study", "get", &id, "--json"]));
        (study["waiting_for_workers"] == true).then_some(study)
    });
    assert_eq!(waiting["evaluations_done"], 0);
    let cancelled = cluster.client(&["study", "cancel", &id]);
    assert!(String::from_utf8_lossy(&cancelled.stdout).contains("cancelled"));
    let output = finish_within(follower, "the cancelled study's follower", PROMPTLY);
    assert_ne!(output.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&output.stderr).contains("ended cancelled"));
    let study = json_of(&cluster.client(&["study", "get", &id, "--json"]));
    for run in study["runs"].as_array().unwrap() {
        assert_eq!(run["state"], "cancelled", "{study}");
    }
}

#[test]
fn a_study_whose_coordinator_is_killed_mid_study_ends_as_if_undisturbed() {
    let mut cluster = Cluster::start(2);
    let out = temp_dir();
    let report = out.path().join("report");
    let (follower, id) = split_in_background(
        &cluster,
        "--evaluations 24 --candidates 1,4 --seeds 1 --duration 10",
        &["--out", report.to_str().unwrap()],
    );
    let status = wait_for("10 of the study's evaluations", PATIENCE, || {
        let status = json_of(&cluster.client(&["study", "get", &id, "--json"]));
        (status["evaluations_done"].as_u64().unwrap() >= 10).then_some(status)
    });
    assert_eq!(status["state"], "running", "killed too late: {status}");
    let runs = status["runs"].as_array().unwrap().clone();
    cluster.restart_coordinator();
    let output = finish_within(follower, "the study's follower", PATIENCE);
    assert!(
        output.status.success(),
        "the follower gave up: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(report.join("report.md").exists());
    // The study's two runs, alone.
    let references = undisturbed(&[
        "--evaluations 24 --candidates 1 --seed 1 --duration 10",
        "--evaluations 24 --candidates 4 --seed 1 --duration 10",
    ]);
    for (run, reference) in runs.iter().zip(&references) {
        let id = run["id"].as_str().unwrap();
        let status = cluster.run_status(id);
        assert_eq!(results_of(&status), results_of(reference), "run {id}");
        let rounds = status["total_rounds"].as_u64().unwrap() + 1;
        assert_eq!(
            cluster.stored(id),
            (25, rounds),
            "run {id}: stored once each"
        );
    }
}

#[test]
fn a_failed_study_still_gets_its_report_and_a_cancelled_one_is_refused() {
    let mut cluster = Cluster::start(0);
    // Workers that cannot store the robot they are sent: every run fails.
    let caches = temp_dir();
    for _ in 0..3 {
        cluster.add_worker_unable_to_cache(caches.path());
    }
    let out = temp_dir();
    let report = out.path().join("report");
    let output = cluster.split_study(
        "--evaluations 2 --candidates 1,2 --seeds 1 --duration 1",
        &report,
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_ne!(output.status.code(), Some(0), "{stderr}");
    assert!(stderr.contains("ended failed"), "{stderr}");
    let markdown = std::fs::read_to_string(report.join("report.md")).unwrap();
    assert!(markdown.contains("failed"), "{markdown}");

    let cancelled = Cluster::start(0);
    let (follower, other) = split_in_background(&cancelled, SPLIT, &[]);
    cancelled.client(&["study", "cancel", &other]);
    finish_within(follower, "the cancelled study's follower", PROMPTLY);
    let refused = cancelled.client(&["study", "report", &other, "--out", report.to_str().unwrap()]);
    assert_refused(&refused, &["is cancelled", "its budget"]);
}

#[test]
fn a_study_on_a_local_cluster_needs_nothing_but_the_binary() {
    let folder = temp_dir();
    let study = Command::new(trot_binary())
        .args([
            "study",
            "iterations",
            "--evaluations",
            "2,4",
            "--seeds",
            "1",
            "--workers",
            "1",
            "--duration",
            "0.5",
            "--out",
            "report",
        ])
        .current_dir(folder.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let output = finish_within(
        study,
        "`trot study iterations` on a local cluster",
        PATIENCE,
    );
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(folder.path().join("report/report.md").exists());
    assert!(folder.path().join("trot-results/data/trot.sqlite").exists());
}
