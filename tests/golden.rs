//! What scripts read from `trot`, held byte for byte: every `--json` output, the files `trot
//! run results` writes, and the text of the status commands, from a deterministic setup (a
//! coordinator and one worker started here, tiny budgets), compared with the files in
//! tests/golden/.
//!
//! Values that differ from one run of the test to the next are normalised, in both the
//! output and nothing else, before comparing:
//! - the ids the test learns (the run's, the study's and its runs', the worker's) become
//!   `<run>`, `<study>`, `<study-run-N>`, `<worker>` wherever they appear, and the worker's
//!   determinism fingerprint (one per build) `<fingerprint>`;
//! - in JSON, the value of every timing key (`TIMING_KEYS`) becomes `"<time>"`, keeping the
//!   line's comma; `run create`'s `state` becomes `"<queued or running>"` (the coordinator
//!   may or may not have started the run by the time it answers);
//! - in history.csv, the columns of seconds (mutation_s to slowest_candidate_s) become
//!   `<time>`; in `run get`'s text, the `last round` line's times do.
//!
//! `TROT_BLESS=1 cargo test --release -p trot --test e2e golden::` rewrites the golden files from
//! what `trot` prints now, instead of comparing; CI leaves it unset, so that a change of
//! output fails the test.

use crate::support::{Cluster, PATIENCE, bless, json_of, repo_root, study_id, temp_dir, trot};
use std::path::{Path, PathBuf};

/// JSON keys whose values are measured durations or ages.
const TIMING_KEYS: [&str; 11] = [
    "mutation",
    "evaluation",
    "selection",
    "waiting",
    "wall",
    "slowest_candidate",
    "wall_time_s",
    "last_heard_s",
    "median_s",
    "min_s",
    "max_s",
];

/// history.csv's columns of seconds, by index.
const HISTORY_TIMING_COLUMNS: std::ops::Range<usize> = 4..10;

/// The outputs captured, by golden file name, and the ids to normalise in them.
#[derive(Default)]
struct Outputs {
    files: Vec<(&'static str, String)>,
    ids: Vec<(String, String)>,
}

impl Outputs {
    fn add(&mut self, name: &'static str, text: String) {
        self.files.push((name, text));
    }

    /// Stdout of a command that must succeed.
    fn add_stdout(&mut self, name: &'static str, output: &std::process::Output) {
        assert!(
            output.status.success(),
            "{name}: trot failed: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        self.add(name, String::from_utf8(output.stdout.clone()).unwrap());
    }

    fn id(&mut self, id: &str, placeholder: String) {
        assert!(!id.is_empty(), "an empty id for {placeholder}");
        self.ids.push((id.to_string(), placeholder));
    }

    fn normalised(&self, name: &str, text: &str) -> String {
        let mut text = text.to_string();
        for (id, placeholder) in &self.ids {
            text = text.replace(id, placeholder);
        }
        let lines = text.split_inclusive('\n').map(|line| {
            if name.ends_with(".json") {
                json_line(name, line)
            } else if name.ends_with(".csv") {
                history_line(line)
            } else {
                text_line(line)
            }
        });
        lines.collect()
    }
}

/// A pretty-printed JSON line with a timing value (or `run create`'s state) replaced.
fn json_line(name: &str, line: &str) -> String {
    let indent = line.len() - line.trim_start().len();
    let Some((key, rest)) = line.trim_start().split_once("\": ") else {
        return line.to_string();
    };
    let key = key.trim_start_matches('"');
    let placeholder = if TIMING_KEYS.contains(&key) {
        "\"<time>\""
    } else if key == "state" && name == "run-create.json" {
        let state = rest.trim_end().trim_end_matches(',');
        assert!(
            ["\"queued\"", "\"running\""].contains(&state),
            "a new run is {state}"
        );
        "\"<queued or running>\""
    } else {
        return line.to_string();
    };
    let comma = if rest.trim_end().ends_with(',') {
        ","
    } else {
        ""
    };
    let newline = if line.ends_with('\n') { "\n" } else { "" };
    format!(
        "{}\"{key}\": {placeholder}{comma}{newline}",
        &line[..indent]
    )
}

/// A history.csv row with its columns of seconds replaced (the header is kept).
fn history_line(line: &str) -> String {
    if line.starts_with("round,") {
        return line.to_string();
    }
    let fields: Vec<&str> = line.trim_end_matches('\n').split(',').collect();
    let fields: Vec<&str> = fields
        .iter()
        .enumerate()
        .map(|(i, field)| {
            if HISTORY_TIMING_COLUMNS.contains(&i) {
                "<time>"
            } else {
                field
            }
        })
        .collect();
    fields.join(",") + "\n"
}

/// A text line, with `run get`'s times of the last round replaced.
fn text_line(line: &str) -> String {
    if line.starts_with("last round    ") {
        "last round    <times>\n".to_string()
    } else {
        line.to_string()
    }
}

fn golden_folder() -> PathBuf {
    repo_root().join("tests/golden")
}

/// `trot eval`, `trot robot show` and `trot bench sim`: no cluster needed.
fn capture_offline(outputs: &mut Outputs) {
    outputs.add_stdout(
        "eval.json",
        &trot(&[
            "eval",
            "--random-gait",
            "--seed",
            "1",
            "--duration",
            "0.5",
            "--json",
        ]),
    );
    outputs.add_stdout("robot-show.json", &trot(&["robot", "show", "--json"]));
    outputs.add_stdout("robot-show.txt", &trot(&["robot", "show"]));
    outputs.add_stdout(
        "bench-sim.json",
        &trot(&[
            "bench",
            "sim",
            "--robot",
            "builtin:trotbot",
            "--evaluations",
            "2",
            "--duration",
            "0.5",
            "--json",
        ]),
    );
}

/// A run created on a coordinator without workers (so that nothing has happened to it when
/// `run create` answers), then run to its end by one worker; its status, list and results.
fn capture_run(cluster: &mut Cluster, outputs: &mut Outputs, out: &Path) {
    let created = cluster.try_create_run("--evaluations 4 --candidates 2 --duration 0.5 --json");
    let id = json_of(&created)["id"].as_str().unwrap().to_string();
    outputs.id(&id, "<run>".into());
    outputs.add_stdout("run-create.json", &created);
    cluster.add_worker();
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    outputs.add_stdout(
        "run-get.json",
        &cluster.client(&["run", "get", &id, "--json"]),
    );
    outputs.add_stdout("run-get.txt", &cluster.client(&["run", "get", &id]));
    outputs.add_stdout("run-list.json", &cluster.client(&["run", "list", "--json"]));
    outputs.add_stdout("run-list.txt", &cluster.client(&["run", "list"]));
    let workers = cluster.workers();
    assert_eq!(workers.len(), 1, "{workers:?}");
    outputs.id(workers[0]["id"].as_str().unwrap(), "<worker>".into());
    // The build's fingerprint differs from build to build (target, versions).
    let fingerprint = workers[0]["fingerprint"].as_str().unwrap();
    outputs.id(fingerprint, "<fingerprint>".into());
    outputs.add_stdout("workers.json", &cluster.client(&["workers", "--json"]));
    let results = out.join("results");
    let written = cluster.client(&["run", "results", &id, "--out", results.to_str().unwrap()]);
    assert!(written.status.success());
    for (name, file) in [
        ("results-run.json", "run.json"),
        ("results-history.csv", "history.csv"),
        ("results-best-gait.json", "best-gait.json"),
    ] {
        outputs.add(name, std::fs::read_to_string(results.join(file)).unwrap());
    }
}

/// A split study of two configurations and one seed, followed to its report; its status.
fn capture_study(cluster: &Cluster, outputs: &mut Outputs, out: &Path) {
    let report = out.join("report");
    let conducted = cluster.split_study(
        "--evaluations 4 --candidates 1,2 --seeds 1 --duration 0.5",
        &report,
    );
    assert!(
        conducted.status.success(),
        "{}",
        String::from_utf8_lossy(&conducted.stderr)
    );
    let id = study_id(&conducted.stderr);
    outputs.id(&id, "<study>".into());
    let status = cluster.client(&["study", "get", &id, "--json"]);
    for (n, run) in json_of(&status)["runs"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        outputs.id(
            run["id"].as_str().unwrap(),
            format!("<study-run-{}>", n + 1),
        );
    }
    outputs.add_stdout("study-get.json", &status);
    outputs.add_stdout("study-get.txt", &cluster.client(&["study", "get", &id]));
    outputs.add_stdout("study-list.txt", &cluster.client(&["study", "list"]));
}

#[test]
fn every_json_output_and_status_text_is_unchanged_byte_for_byte() {
    let mut outputs = Outputs::default();
    capture_offline(&mut outputs);
    let mut cluster = Cluster::start(0);
    let out = temp_dir();
    capture_run(&mut cluster, &mut outputs, out.path());
    capture_study(&cluster, &mut outputs, out.path());

    let folder = golden_folder();
    if bless() {
        std::fs::create_dir_all(&folder).unwrap();
    }
    let mut changed = Vec::new();
    for (name, text) in &outputs.files {
        let normalised = outputs.normalised(name, text);
        let path = folder.join(name);
        if bless() {
            std::fs::write(&path, &normalised).unwrap();
            continue;
        }
        let golden = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("{}: {e} (TROT_BLESS=1 writes it)", path.display()));
        if golden != normalised {
            eprintln!("--- {name}: expected\n{golden}--- {name}: got\n{normalised}");
            changed.push(*name);
        }
    }
    assert!(
        changed.is_empty(),
        "output differs from tests/golden/ in {changed:?} (see above; TROT_BLESS=1 rewrites \
         the golden files if the change is meant)"
    );
}
