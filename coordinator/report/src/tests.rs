//! Reports written for synthetic studies: every file there, images that decode and show
//! something, refusals that leave everything as it was, failed runs set apart.

use super::*;
use std::path::Path;
use trot_worker::trace::Frame;

/// A study of `kind` with three seeds for each of four configurations; the first seed of the
/// second configuration failed.
fn study(kind: StudyKind) -> StudyData {
    let shapes = [
        (1000, 1, 10.0),
        (500, 2, 5.0),
        (250, 4, 2.5),
        (125, 8, 1.25),
    ];
    let configs = shapes
        .iter()
        .enumerate()
        .map(|(i, &(iterations, candidates, duration_s))| {
            let evaluations = iterations * candidates;
            let label = match kind {
                StudyKind::Split => format!("{iterations}x{candidates}"),
                StudyKind::Iterations => format!("{} evaluations", 4000 / (i + 1)),
                StudyKind::Duration => format!("{duration_s} s"),
                StudyKind::Strategies => {
                    ["hill-climber", "adaptive", "restarts (R = 10)", "cma-es"][i].to_string()
                }
            };
            let runs = (0..3)
                .map(|seed| run(i, seed, iterations, candidates))
                .collect();
            ConfigData {
                label,
                evaluations: match kind {
                    StudyKind::Iterations => 4000 / (i as u64 + 1),
                    _ => evaluations as u64,
                },
                candidates,
                duration_s,
                runs,
            }
        })
        .collect();
    StudyData {
        id: "s-1".into(),
        name: "synthetic".into(),
        kind,
        robot: "trotbot".into(),
        requires: vec!["simulator=rapier".into()],
        configs,
        assessment_s: None,
        assessment_starts: None,
        plateau_threshold: plateau::DEFAULT_THRESHOLD,
    }
}

fn run(config: usize, seed: u32, iterations: u32, candidates: u32) -> RunData {
    let top = 2.0 - 0.2 * config as f64 + 0.1 * seed as f64;
    let rounds = (1..=iterations.min(50))
        .map(|r| RoundData {
            round: r,
            evaluations: (r * candidates) as u64,
            best_so_far: top * r as f64 / iterations.min(50) as f64,
            mutation_s: 2e-5,
            evaluation_s: 0.05 * candidates as f64 / 4.0_f64.min(candidates as f64),
            selection_s: 3e-6,
            waiting_s: 0.002,
            wall_s: 0.06,
        })
        .collect();
    let failed = config == 1 && seed == 0;
    RunData {
        run_id: format!("r-{config}-{seed}"),
        seed_index: seed,
        seed: 100 + seed as u64,
        state: if failed { "failed" } else { "done" }.into(),
        final_fitness: if failed { f64::NAN } else { top },
        wall_s: 30.0 + config as f64,
        episode_s: 100.0,
        rounds,
        assessed_fitness: None,
        workers: vec![
            format!("worker-{}", seed % 2),
            format!("worker-{}", 2 + config % 2),
        ],
    }
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A PNG that decodes to the size drawn and is not a blank page.
fn assert_png(path: &Path) {
    let image = image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8();
    assert!(
        image.width() >= 800 && image.height() >= 500,
        "{}",
        path.display()
    );
    let inked = image.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    let share = inked as f64 / (image.width() * image.height()) as f64;
    assert!(share > 0.01, "{} is nearly blank ({share})", path.display());
}

fn written(kind: StudyKind) -> (tempfile::TempDir, std::path::PathBuf, Summary) {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("report");
    let summary = write(&study(kind), &out, false, None).unwrap();
    (root, out, summary)
}

#[test]
fn a_report_has_every_file_and_its_plots_draw() {
    for kind in [
        StudyKind::Split,
        StudyKind::Iterations,
        StudyKind::Duration,
        StudyKind::Strategies,
    ] {
        let (_root, out, summary) = written(kind);
        assert_eq!(summary.report, out.join("report.md"));
        for file in ["runs.csv", "rounds.csv", "summary.json", "report.md"] {
            assert!(out.join(file).is_file(), "{kind:?}: no {file}");
        }
        let mut names = vec!["final-distance", "best-so-far", "wall-time", "phases"];
        if kind == StudyKind::Duration {
            names.push("duration");
        }
        if kind == StudyKind::Iterations {
            names.push("plateau");
        }
        let report = read(&out.join("report.md"));
        for name in &names {
            assert_png(&out.join(format!("plots/{name}.png")));
            assert!(
                report.contains(&format!("(plots/{name}.png)")),
                "{name} not embedded"
            );
        }
        let drawn = std::fs::read_dir(out.join("plots")).unwrap().count();
        assert_eq!(drawn, 2 * names.len(), "{kind:?}: plots drawn");
    }
}

#[test]
fn svgs_carry_their_titles_and_axis_labels() {
    let (_root, out, _) = written(StudyKind::Duration);
    for (name, texts) in [
        (
            "final-distance",
            &[
                "Final distance per configuration",
                "final distance (m)",
                "configuration",
                "mean, 95% interval",
            ][..],
        ),
        (
            "best-so-far",
            &[
                "Best distance so far against evaluations",
                "evaluations",
                "best distance so far (m)",
                "10 s (mean of seeds)",
            ],
        ),
        (
            "wall-time",
            &[
                "Wall time against the sequential equivalent",
                "time (s): a run, or the study",
                "sequential equivalent",
                "whole study",
            ],
        ),
        (
            "phases",
            &[
                "Time per round by phase",
                "mean time per round (s)",
                "evaluation",
                "waiting",
            ],
        ),
        (
            "duration",
            &[
                "Walking speed and compute time",
                "walking speed (m/s)",
                "episode duration (s)",
                "mean time per run (s)",
            ],
        ),
    ] {
        let svg = read(&out.join(format!("plots/{name}.svg")));
        for text in texts {
            assert!(svg.contains(text), "{name}.svg lacks '{text}'");
        }
    }
}

#[test]
fn tables_and_summary_hold_every_run() {
    let (_root, out, summary) = written(StudyKind::Split);
    let runs = read(&out.join("runs.csv"));
    let mut lines = runs.lines();
    assert_eq!(
        lines.next().unwrap(),
        "config,seed_index,seed,run_id,state,failed,final_fitness_m,assessed_fitness_m,\
         evaluations,candidates,duration_s,rounds,wall_s,sequential_s,mutation_s,evaluation_s,selection_s,waiting_s"
    );
    assert_eq!(lines.count(), 12);
    assert!(runs.contains("500x2,0,100,r-1-0,failed,true,,,1000,2,"));
    let rounds = read(&out.join("rounds.csv"));
    assert!(rounds.starts_with("config,seed_index,run_id,round,evaluations,best_so_far_m,"));
    assert_eq!(rounds.lines().count(), 1 + 12 * 50);

    let json: serde_json::Value = serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    let first = &json["configs"][0];
    assert_eq!(first["label"], "1000x1");
    assert_eq!(first["final_fitness"]["n"], 3);
    let mean = first["final_fitness"]["mean"].as_f64().unwrap();
    assert!((mean - 2.1).abs() < 1e-12);
    let half = first["final_fitness"]["ci95_half"].as_f64().unwrap();
    assert!((half - 4.302653 * 0.1 / 3f64.sqrt()).abs() < 1e-6);
    assert_eq!(first["seeds"].as_array().unwrap().len(), 3);
    let cluster = &json["cluster"];
    let (wall, sequential) = (
        cluster["wall_s"].as_f64().unwrap(),
        cluster["sequential_s"].as_f64().unwrap(),
    );
    assert!((cluster["speedup"].as_f64().unwrap() - sequential / wall).abs() < 1e-12);
    assert!(summary.table.starts_with("config"));
    assert!(summary.table.contains("2.100 ± 0.248"), "{}", summary.table);
}

#[test]
fn the_workers_counted_are_those_that_evaluated_its_runs_and_the_speed_up_has_no_bound() {
    // Twelve runs named by four workers between them, each run by two (tests.rs's `run`):
    // whoever is connected when the report is written plays no part.
    let mut study = study(StudyKind::Split);
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("report");
    write(&study, &out, false, None).unwrap();
    let json: serde_json::Value = serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    assert_eq!(json["workers"], 4, "{json}");
    assert!(json.get("worker_slots").is_none(), "{json}");
    let markdown = read(&out.join("report.md"));
    assert!(
        markdown.contains("12 runs, evaluated by 4 workers.")
            && markdown.contains("on the cluster, evaluated by 4 workers, for"),
        "{markdown}"
    );
    assert!(markdown.contains("over one worker slot."), "{markdown}");
    assert!(!markdown.contains("(at most"), "{markdown}");

    // One worker serving every run is one, however many runs name it.
    for run in study.configs.iter_mut().flat_map(|c| &mut c.runs) {
        run.workers = vec!["only".into()];
    }
    let again = root.path().join("again");
    write(&study, &again, false, None).unwrap();
    let markdown = read(&again.join("report.md"));
    assert!(markdown.contains("evaluated by 1 worker,"), "{markdown}");
}

#[test]
fn a_failed_run_is_shown_and_left_out_of_the_statistics() {
    let (_root, out, summary) = written(StudyKind::Split);
    let json: serde_json::Value = serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    let second = &json["configs"][1];
    assert_eq!(second["failed"], serde_json::json!(["r-1-0"]));
    assert_eq!(second["final_fitness"]["n"], 2);
    assert_eq!(second["seeds"][0]["final_fitness"], serde_json::Value::Null);
    assert!(
        summary.table.contains("failed, 1.900, 2.000"),
        "{}",
        summary.table
    );
    let report = read(&out.join("report.md"));
    assert!(
        report.contains("Failed runs (no distance), left out of every statistic: `r-1-0` (500x2)")
    );
}

#[test]
fn every_run_failing_still_writes_a_report() {
    let mut all_failed = study(StudyKind::Split);
    for run in all_failed.configs.iter_mut().flat_map(|c| &mut c.runs) {
        run.final_fitness = f64::NAN;
    }
    let root = tempfile::tempdir().unwrap();
    let summary = write(&all_failed, &root.path().join("r"), false, None).unwrap();
    assert!(summary.table.contains("all runs failed"));
    let report = read(&summary.report);
    assert!(report.contains("Every run failed"));
}

#[test]
fn an_existing_folder_is_refused_and_left_untouched() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("report");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("mine.txt"), "keep me").unwrap();
    let error = write(&study(StudyKind::Split), &out, false, None).unwrap_err();
    assert!(matches!(error, ReportError::Exists(_)));
    assert!(error.to_string().contains("--force"), "{error}");
    assert_eq!(read(&out.join("mine.txt")), "keep me");
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 1);
    assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 1);

    write(&study(StudyKind::Split), &out, true, None).unwrap();
    assert!(!out.join("mine.txt").exists() && out.join("report.md").exists());
}

#[test]
fn empty_studies_are_refused_with_a_clear_error() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("report");
    let mut empty = study(StudyKind::Split);
    empty.configs.clear();
    let error = write(&empty, &out, false, None).unwrap_err();
    assert_eq!(
        error.to_string(),
        "study synthetic has no configurations: nothing to report"
    );

    let mut no_runs = study(StudyKind::Split);
    no_runs.configs[2].runs.clear();
    let error = write(&no_runs, &out, false, None).unwrap_err();
    assert_eq!(
        error.to_string(),
        "configuration 250x4 of study synthetic has no runs: nothing to report"
    );
    assert!(error.is_refusal());
    assert!(!out.exists());
}

#[test]
fn the_comparison_is_computed_from_both_sides() {
    let (_root, out, _) = written(StudyKind::Split);
    let report = read(&out.join("report.md"));
    assert!(report.contains("Best configuration here: 1000x1 (2.100 m); paper: 1000x1 (agrees)."));
    // Rounds here take the same time at every M; the paper's grew 1.868 / 0.223 = 8.38x.
    assert!(report.contains("Time per round from 1 to 8 candidates"));
    assert!(
        report.contains("here 1.00x, paper 8.38x (differs)"),
        "{report}"
    );

    let (_root, out, _) = written(StudyKind::Iterations);
    let report = read(&out.join("report.md"));
    assert!(
        report.contains("paper: 4000 evaluations (agrees)"),
        "{report}"
    );
    // The paper's mean at 500 iterations (1.379 m) beats 250's, but 2000's (1.709) falls
    // just short of 1000's (1.7093).
    assert!(report.contains("rise with every larger budget? Here: yes; paper: no."));

    let (_root, out, _) = written(StudyKind::Duration);
    let report = read(&out.join("report.md"));
    assert!(report.contains("Fastest walking here: 1.25 s"), "{report}");
    assert!(report.contains("paper: 1.25 s (0.274 m/s) (agrees)"));
}

#[test]
fn the_comparison_says_where_the_study_ran_beside_the_paper() {
    let (_root, out, _) = written(StudyKind::Split);
    let report = read(&out.join("report.md"));
    assert!(
        report.contains("this study ran in rapier on robot `trotbot`"),
        "{report}"
    );
    assert!(report.contains("not metres"), "{report}");

    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("report");
    let paper_s = StudyData {
        robot: "urdf-assembly".into(),
        requires: vec!["simulator=pybullet".into()],
        ..study(StudyKind::Split)
    };
    write(&paper_s, &out, false, None).unwrap();
    let report = read(&out.join("report.md"));
    assert!(
        report.contains("this study ran in PyBullet on the paper's robot"),
        "{report}"
    );
    assert!(report.contains("The same simulator and robot"), "{report}");
}

/// A trace of a box with four legs walking 0.5 m in 2 s: eight joints, six frames.
fn trace() -> Trace {
    let times: Vec<f64> = (0..=200).map(|i| i as f64 / 100.0).collect();
    let joints: Vec<String> = (0..8).map(|j| format!("joint_{j}")).collect();
    let wave = |j: usize, lag: f64| -> Vec<f64> {
        times
            .iter()
            .map(|t| 10.0 * (6.0 * t + j as f64 - lag).sin())
            .collect()
    };
    let frames = (0..6)
        .map(|k| {
            let time = k as f64 * 0.4;
            let x = 0.25 * time;
            let body = vec![
                [x - 0.15, 0.12],
                [x + 0.15, 0.12],
                [x + 0.15, 0.2],
                [x - 0.15, 0.2],
            ];
            let leg = |dx: f64| {
                vec![
                    [x + dx, 0.12],
                    [x + dx + 0.02, 0.12],
                    [x + dx + 0.03, 0.0],
                    [x + dx + 0.01, 0.0],
                ]
            };
            Frame {
                time,
                outlines: vec![body, leg(-0.14), leg(0.1)],
                base: [x, 0.16],
            }
        })
        .collect();
    Trace {
        robot: "boxbot".into(),
        target_deg: (0..8).map(|j| wave(j, 0.0)).collect(),
        actual_deg: (0..8).map(|j| wave(j, 0.2)).collect(),
        joints,
        times,
        frames,
        fitness: 0.5,
    }
}

#[test]
fn a_trace_draws_its_filmstrip_and_joint_angles() {
    let dir = tempfile::tempdir().unwrap();
    let drawn = draw_trace(&trace(), dir.path()).unwrap();
    let names: Vec<&str> = drawn.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["filmstrip", "joints"]);
    for (name, texts) in [
        (
            "filmstrip",
            &[
                "Filmstrip: boxbot walks 0.500 m in 2.00 s",
                "t = 0.00 s",
                "t = 2.00 s",
                "forward (m)",
                "up (m)",
            ][..],
        ),
        (
            "joints",
            &[
                "Joint angles: boxbot",
                "joint_0",
                "joint_7",
                "time (s)",
                "angle (deg)",
                "commanded",
                "measured",
            ],
        ),
    ] {
        assert_png(&dir.path().join(format!("{name}.png")));
        let svg = read(&dir.path().join(format!("{name}.svg")));
        for text in texts {
            assert!(svg.contains(text), "{name}.svg lacks '{text}'");
        }
    }
}

#[test]
fn a_trace_without_frames_draws_only_the_joints() {
    let mut still = trace();
    still.frames.clear();
    let dir = tempfile::tempdir().unwrap();
    let drawn = draw_trace(&still, dir.path()).unwrap();
    assert_eq!(drawn.len(), 1);
    assert_eq!(drawn[0].name, "joints");
}

/// The replay of run `r-0-2`'s best gait, which scored `scored_fitness` m (in rapier or not).
fn film(scored_fitness: f64, scored_in_rapier: bool) -> Film {
    Film {
        trace: trace(),
        run_id: "r-0-2".into(),
        scored_fitness,
        scored_in_rapier,
    }
}

/// report.md of `study` written with `film`.
fn report_with(study: &StudyData, film: &Film) -> String {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("report");
    let summary = write(study, &out, false, Some(film)).unwrap();
    assert_png(&out.join("plots/filmstrip.png"));
    read(&summary.report)
}

#[test]
fn a_report_shows_the_best_gait_when_given_its_trace() {
    let report = report_with(&study(StudyKind::Split), &film(0.5, true));
    assert!(report.contains("## The best run's gait"));
    assert!(report.contains("(plots/filmstrip.png)") && report.contains("(plots/joints.png)"));
    assert!(
        report.contains(
            "Run `r-0-2`'s best gait, replayed in rapier exactly as it was scored: it walks \
             0.500 m, bit for bit the distance it scored."
        ),
        "{report}"
    );
}

#[test]
fn a_replay_that_walks_otherwise_than_rapier_scored_says_so() {
    let report = report_with(&study(StudyKind::Split), &film(0.75, true));
    assert!(
        report.contains("walks 0.500 m, not the 0.750 m it scored")
            && report.contains("does not reproduce the workers' episodes bit for bit"),
        "{report}"
    );
    assert!(!report.contains("exactly as it was scored"), "{report}");
}

#[test]
fn the_best_gait_of_a_study_another_simulator_scored_is_shown_as_a_rapier_replay() {
    let bullet = StudyData {
        requires: vec!["simulator=pybullet".into()],
        ..study(StudyKind::Split)
    };
    let report = report_with(&bullet, &film(1.965, false));
    assert!(
        report.contains(
            "a rapier replay of a gait scored in PyBullet, so its distance differs (0.500 m \
             here, 1.965 m scored)"
        ),
        "{report}"
    );
    assert!(!report.contains("exactly as it was scored"), "{report}");
}

#[test]
fn a_strategies_report_names_each_strategy_with_its_paired_difference() {
    let (_root, out, _) = written(StudyKind::Strategies);
    let summary: serde_json::Value =
        serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    let configs = summary["configs"].as_array().unwrap();
    assert!(configs[0].get("paired_vs_first").is_none());
    // Config 3 walks 0.6 m less than config 0 on every seed: a paired difference of -0.6
    // with no spread; config 1 failed on seed 0, so it has two pairs.
    let cma = &configs[3]["paired_vs_first"];
    assert!((cma["mean"].as_f64().unwrap() + 0.6).abs() < 1e-12, "{cma}");
    assert_eq!(cma["n"], 3);
    assert_eq!(configs[1]["paired_vs_first"]["n"], 2);
    let report = read(&out.join("report.md"));
    assert!(report.contains("## Strategies, seed by seed"), "{report}");
    for name in ["hill-climber", "adaptive", "restarts (R = 10)", "cma-es"] {
        assert!(report.contains(name), "{name} not named");
    }
    assert!(
        report.contains("cma-es against hill-climber: -0.600"),
        "{report}"
    );
    assert!(
        report.contains("shorter, the interval excludes 0"),
        "{report}"
    );
}

/// An iterations study of one 10,000-evaluation configuration whose three seeds climb along
/// `a - 1.5 exp(-n / tau)` with tau 1000, 1200 and 1400 evaluations: each seed's gain per 1,000
/// evaluations falls to 5% of its final distance at tau ln(1500 / (tau 0.05 a)).
fn saturating_study() -> (StudyData, Vec<f64>) {
    let mut study = study(StudyKind::Iterations);
    study.configs.truncate(1);
    let config = &mut study.configs[0];
    config.label = "10000 evaluations".into();
    config.evaluations = 10_000;
    let mut expected = Vec::new();
    for (seed, run) in config.runs.iter_mut().enumerate() {
        let tau = 1000.0 + 200.0 * seed as f64;
        let a = 2.0 + 0.1 * seed as f64;
        let f = |n: f64| a - 1.5 * (-n / tau).exp();
        let template = run.rounds[0].clone();
        run.rounds = (0..=10_000u32)
            .map(|r| RoundData {
                round: r,
                evaluations: 1 + u64::from(r),
                best_so_far: f(1.0 + f64::from(r)),
                ..template.clone()
            })
            .collect();
        run.final_fitness = f(10_001.0);
        run.state = "done".into();
        expected.push(tau * (1000.0 * 1.5 / tau / (0.05 * run.final_fitness)).ln());
    }
    (study, expected)
}

#[test]
fn an_iterations_report_states_the_plateau_where_the_curves_flatten() {
    let (data, expected) = saturating_study();
    let summary = summary::summarise(&data).unwrap();
    let plateau = summary.configs[0].plateau.as_ref().expect("a plateau");
    assert_eq!(plateau.reached(), (3, 3));
    for (seed, at) in plateau.seeds.iter().zip(&expected) {
        let found = seed.plateau_evaluations.unwrap();
        assert!((found - at).abs() < 5.0, "{found} vs {at}");
    }
    let mean = expected.iter().sum::<f64>() / 3.0;
    let stated = plateau.evaluations.as_ref().unwrap();
    assert!(
        (stated.mean - mean).abs() < 5.0,
        "{} vs {mean}",
        stated.mean
    );
    assert!(stated.ci95_half.unwrap() > 0.0);

    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("report");
    let started = std::time::Instant::now();
    write(&data, &out, false, None).unwrap();
    assert!(
        started.elapsed().as_secs() < 20,
        "a 10,000-round report is slow"
    );
    let report = read(&out.join("report.md"));
    let (lo, hi) = stated.ci95();
    let sentence = format!(
        "falls below 5.0% of the final distance at {:.0} [{lo:.0}, {hi:.0}] evaluations",
        stated.mean
    );
    assert!(report.contains("## The plateau"), "{report}");
    assert!(report.contains(&sentence), "{sentence} not in {report}");
    assert_png(&out.join("plots/plateau.png"));
    // Steps through their changes only: the smooth curves keep every round, but a 10,000-round
    // SVG stays a few megabytes at most.
    let svg = std::fs::metadata(out.join("plots/best-so-far.svg"))
        .unwrap()
        .len();
    assert!(svg < 4_000_000, "best-so-far.svg is {svg} bytes");

    // A stricter threshold is not reached within the budget.
    let strict = StudyData {
        plateau_threshold: 0.000_01,
        ..data
    };
    let summary = summary::summarise(&strict).unwrap();
    let plateau = summary.configs[0].plateau.as_ref().unwrap();
    assert_eq!(plateau.reached(), (0, 3));
    assert!(answers::plateau(&summary).contains("No plateau within 10001 evaluations"));
}

#[test]
fn an_assessed_duration_report_names_the_efficient_durations_and_the_starts() {
    let mut data = study(StudyKind::Duration);
    data.assessment_s = Some(60.0);
    data.assessment_starts = Some(AssessmentStarts {
        count: 3,
        yaw_deg: 10.0,
        offset_m: 0.05,
    });
    // Long-window distance per configuration (10, 5, 2.5, 1.25 s) and training CPU seconds:
    // 5 s walks as fast as 10 s for less compute; 1.25 s is cheapest; 2.5 s is dominated by
    // 5 s, which is both cheaper and faster here.
    let long = [6.5, 6.0, 2.0, 3.0];
    let cpu = [400.0, 200.0, 250.0, 100.0];
    for (i, config) in data.configs.iter_mut().enumerate() {
        for run in &mut config.runs {
            run.assessed_fitness = Some(long[i] + 0.01 * run.seed_index as f64);
            run.episode_s = cpu[i] + run.seed_index as f64;
        }
    }
    let summary = summary::summarise(&data).unwrap();
    let pareto = summary.pareto.as_ref().expect("a front");
    let efficient: Vec<&str> = pareto.front().iter().map(|p| p.label.as_str()).collect();
    assert_eq!(efficient, ["1.25 s", "5 s", "10 s"]);

    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("report");
    write(&data, &out, false, None).unwrap();
    let report = read(&out.join("report.md"));
    assert!(
        report.contains("**Efficient durations**: 1.25 s, 5 s, 10 s (cheapest first)"),
        "{report}"
    );
    assert!(report.contains("around 20 s or more (differs"), "{report}");
    assert!(
        report.contains("on a 60 s window from 3 perturbed starts (each turned by up to 10"),
        "{report}"
    );
    assert_png(&out.join("plots/pareto.png"));
    assert!(read(&out.join("runs.csv")).contains("assessed_fitness_m"));
}
