//! The paper's two open questions end to end, on real processes with tiny budgets (the fit and
//! the front are checked on synthetic curves in the report crate's own tests): an iterations
//! study's report states a plateau where its setup leaves the curves flat, and none where they
//! rise and the threshold is vanishingly small; a duration study assesses each run's best gait
//! on a long window from perturbed starts with one assessment run per distinct gait, a warm
//! start from it, its report names the efficient durations beside the paper's estimate, and
//! reporting it again reuses those runs.

use crate::support::{Cluster, json_of, study_id, temp_dir};
use std::path::Path;
use std::process::Output;

/// `trot study ARGS --out REPORT` on `cluster`, asserted to succeed.
fn conducted(cluster: &Cluster, args: &str, report: &Path) -> Output {
    let mut all = vec!["study"];
    all.extend(args.split_whitespace());
    all.extend(["--out", report.to_str().expect("a UTF-8 path")]);
    let output = cluster.client(&all);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    output
}

/// An iterations study of budgets 12 and 24 (two seeds, 0.5 s episodes) with `extra` options,
/// on two workers: its report.md and every run's status.
fn iterations_study(extra: &str) -> (String, Vec<serde_json::Value>) {
    let cluster = Cluster::start(2);
    let out = temp_dir();
    let report = out.path().join("report");
    let args = format!("iterations --evaluations 12,24 --seeds 2 --duration 0.5 {extra}");
    let output = conducted(&cluster, &args, &report);
    let study = json_of(&cluster.client(&["study", "get", &study_id(&output.stderr), "--json"]));
    let runs = study["runs"]
        .as_array()
        .expect("the study's runs")
        .iter()
        .map(|r| cluster.run_status(r["id"].as_str().expect("a run id")))
        .collect();
    let markdown = std::fs::read_to_string(report.join("report.md")).unwrap();
    assert!(markdown.contains("## The plateau"), "{markdown}");
    assert!(report.join("plots/plateau.png").is_file());
    let summary = std::fs::read_to_string(report.join("summary.json")).unwrap();
    assert!(summary.contains("\"plateau\""), "{summary}");
    (markdown, runs)
}

/// A run's best-so-far distance after each round, round 0 first.
fn best_so_far(run: &serde_json::Value) -> Vec<f64> {
    run["rounds"]
        .as_array()
        .expect("rounds")
        .iter()
        .map(|r| r["best_fitness"].as_f64().expect("a best fitness"))
        .collect()
}

#[test]
fn an_iterations_study_whose_gaits_never_change_reports_a_plateau() {
    // The seed code's rule mutates each parameter with this probability: in effect never, so
    // every candidate is its parent and every best-so-far curve is flat, below any threshold.
    let (markdown, runs) = iterations_study("--mutation-rule seed-code --mutation-rate 1e-300");
    for run in &runs {
        let curve = best_so_far(run);
        assert!(curve.iter().all(|d| *d == curve[0]), "not flat: {curve:?}");
        assert_ne!(curve[0], 0.0, "a robot that did not move has no threshold");
    }
    assert!(
        markdown.contains("**Plateau** (24 evaluations, the largest budget)"),
        "{markdown}"
    );
}

#[test]
fn an_iterations_study_whose_runs_improve_reports_no_plateau_at_a_vanishing_threshold() {
    // A threshold of 1e-300 of the final distance per 1,000 evaluations: a fitted curve that
    // rises at all (its gain above 0) falls that low only after ~650 of its time constants,
    // which are at least 1/200 of the 24-evaluation span: far past the budget.
    let (markdown, runs) = iterations_study("--plateau-threshold 1e-300");
    for run in &runs {
        let curve = best_so_far(run);
        assert!(curve.last() > curve.first(), "never improved: {curve:?}");
    }
    assert!(
        markdown.contains("**No plateau within 25 evaluations** (24 evaluations)"),
        "{markdown}"
    );
}

#[test]
fn a_duration_study_assesses_each_best_gait_on_the_long_window_from_perturbed_starts_and_names_the_efficient_durations()
 {
    let cluster = Cluster::start(2);
    let out = temp_dir();
    let report = out.path().join("report");
    let args = "duration --durations 0.5,1 --evaluations 4 --seeds 2 --assess-duration 3 \
                --assess-starts 2 --assess-yaw 20 --assess-offset 0.1";
    let output = conducted(&cluster, args, &report);
    let id = study_id(&output.stderr);
    let study = json_of(&cluster.client(&["study", "get", &id, "--json"]));
    assert_eq!(study["assessment_duration"], 3.0, "{study}");
    let members: Vec<String> = study["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["id"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(members.len(), 4);
    let runs = json_of(&cluster.client(&["run", "list", "--json"]));
    let runs = runs.as_array().unwrap();
    let assessments: Vec<&serde_json::Value> = runs
        .iter()
        .filter(|r| !members.contains(&r["id"].as_str().unwrap().to_string()))
        .collect();
    let trained: Vec<serde_json::Value> = members.iter().map(|m| cluster.run_status(m)).collect();
    let mut gaits: Vec<String> = trained.iter().map(|t| t["best_gait"].to_string()).collect();
    gaits.sort();
    gaits.dedup();
    assert_eq!(
        assessments.len(),
        gaits.len(),
        "one assessment run per distinct best gait: {runs:?}"
    );
    for (member, trained) in members.iter().zip(&trained) {
        let assessment = assessments
            .iter()
            .find(|a| a["spec"]["initial_gait"] == trained["best_gait"])
            .unwrap_or_else(|| panic!("no assessment run of {member}'s best gait"));
        assert_eq!(assessment["state"], "succeeded", "{assessment}");
        assert_eq!(assessment["spec"]["settings"]["duration"], 3.0);
        assert_eq!(assessment["spec"]["evaluations"], 1);
        assert_eq!(assessment["spec"]["seed"], trained["spec"]["seed"]);
        let starts = &assessment["spec"]["robustness"];
        assert_eq!(starts["conditions"], 2, "perturbed starts: {assessment}");
        assert_eq!(starts["yaw_deg"], 20.0, "{assessment}");
        assert_eq!(starts["offset_m"], 0.1, "{assessment}");
    }
    let markdown = std::fs::read_to_string(report.join("report.md")).unwrap();
    for needle in [
        "## The Pareto duration",
        "**Efficient durations**: ",
        "Paper's estimate: around 20 s or more",
        "3 s-window speed (m/s)",
        "on a 3 s window from 2 perturbed starts (each turned by up to 20 degrees",
    ] {
        assert!(markdown.contains(needle), "no {needle} in {markdown}");
    }
    assert!(report.join("plots/pareto.png").is_file());

    // Reporting it again waits for the same assessment runs instead of creating others.
    let again = out.path().join("again");
    conducted(&cluster, &format!("report {id}"), &again);
    let listed = json_of(&cluster.client(&["run", "list", "--json"]));
    assert_eq!(
        listed.as_array().unwrap().len(),
        members.len() + assessments.len(),
        "{listed}"
    );
    let first = std::fs::read_to_string(report.join("runs.csv")).unwrap();
    let second = std::fs::read_to_string(again.join("runs.csv")).unwrap();
    assert_eq!(first, second, "the same assessed distances");
}
