//! The paper's two open questions end to end, on real processes with tiny budgets (the fit and
//! the front are checked on synthetic curves in the report crate's own tests): an iterations
//! study's report states the plateau; a duration study assesses each run's best gait on a long
//! window from perturbed starts with one assessment run per distinct gait, a warm start from it,
//! its report names the efficient durations beside the paper's estimate, and reporting it again
//! reuses those runs.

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

#[test]
fn an_iterations_study_s_report_states_the_plateau() {
    let cluster = Cluster::start(2);
    let out = temp_dir();
    let report = out.path().join("report");
    let args = "iterations --evaluations 12,24 --seeds 2 --duration 0.5";
    conducted(&cluster, args, &report);
    let markdown = std::fs::read_to_string(report.join("report.md")).unwrap();
    assert!(markdown.contains("## The plateau"), "{markdown}");
    assert!(
        markdown.contains("**Plateau** (24 evaluations")
            || markdown.contains("**No plateau within 25 evaluations** (24 evaluations)"),
        "{markdown}"
    );
    assert!(report.join("plots/plateau.png").is_file());
    let summary = std::fs::read_to_string(report.join("summary.json")).unwrap();
    assert!(summary.contains("\"plateau\""), "{summary}");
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
