//! Structured logs: with `--log-format json` every line a coordinator and a worker write is one
//! JSON object, and one run's story can be followed across both logs by its spans: the
//! coordinator's lines of a run carry its id (and a round's the round), the worker's lines of a
//! task carry the run, round, candidate and task id inside the worker's span, and the tasks the
//! coordinator issued are the tasks the worker evaluated.

use crate::support::{Cluster, PATIENCE, TINY_RUN, coordinator, temp_dir};
use std::collections::BTreeSet;
use trot_harness::{Log, WorkerConfig};

const LOG_FILTER: &str = "trot_coordinator=debug,trot_worker=debug";

/// Every line of `log` as JSON; fails the test on a line that is not.
fn lines_of(log: &std::path::Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(log)
        .unwrap()
        .lines()
        .map(|line| serde_json::from_str(line).unwrap_or_else(|e| panic!("not JSON ({e}): {line}")))
        .collect()
}

/// The field `key` of the span named `span` that `line` is in, if any.
fn span_field<'a>(
    line: &'a serde_json::Value,
    span: &str,
    key: &str,
) -> Option<&'a serde_json::Value> {
    line["spans"]
        .as_array()?
        .iter()
        .find(|s| s["name"] == span)?
        .get(key)
}

#[test]
fn json_logs_let_a_run_be_followed_from_coordinator_to_worker() {
    let folder = temp_dir();
    let (coordinator_log, worker_log) = (folder.path().join("c.log"), folder.path().join("w.log"));
    let config = coordinator()
        .args(["--log-format", "json"])
        .env("RUST_LOG", LOG_FILTER)
        .log(Log::File(coordinator_log.clone()));
    let mut cluster = Cluster::start_from(config, 0);
    cluster.add_worker_from(
        &WorkerConfig::new("logged", 1)
            .args(["--log-format", "json"])
            .env("RUST_LOG", LOG_FILTER)
            .log_file(&worker_log),
    );
    let id = cluster.create_run(TINY_RUN);
    assert_eq!(cluster.wait_for_end(&id, PATIENCE)["state"], "succeeded");
    drop(cluster);

    let coordinator_lines = lines_of(&coordinator_log);
    let committed: Vec<&serde_json::Value> = coordinator_lines
        .iter()
        .filter(|l| l["fields"]["message"] == "round committed")
        .collect();
    assert_eq!(committed.len(), 2, "rounds 0 and 1 committed");
    for line in &committed {
        assert_eq!(
            span_field(line, "run", "run"),
            Some(&id.clone().into()),
            "{line}"
        );
    }
    let issued: BTreeSet<String> = coordinator_lines
        .iter()
        .filter(|l| l["fields"]["message"] == "task issued")
        .inspect(|l| {
            assert_eq!(l["fields"]["run"], id.as_str(), "{l}");
            assert_eq!(l["fields"]["worker"], "logged", "{l}");
        })
        .map(|l| l["fields"]["task"].as_str().unwrap().to_string())
        .collect();
    let evaluated: BTreeSet<String> = lines_of(&worker_log)
        .iter()
        .filter(|l| l["fields"]["message"] == "evaluated")
        .inspect(|l| {
            assert_eq!(
                span_field(l, "worker", "worker"),
                Some(&"logged".into()),
                "{l}"
            );
            assert_eq!(
                span_field(l, "task", "run"),
                Some(&id.clone().into()),
                "{l}"
            );
            assert!(span_field(l, "task", "round").is_some(), "{l}");
        })
        .map(|l| {
            span_field(l, "task", "task")
                .unwrap()
                .as_str()
                .unwrap()
                .to_string()
        })
        .collect();
    assert_eq!(issued.len(), 3, "the initial gait and two candidates");
    assert_eq!(
        issued, evaluated,
        "the tasks issued are the tasks the worker evaluated"
    );
}
