//! Structured logs: with `--log-format json` every line a coordinator and a worker write is one
//! JSON object, and one run's story can be followed across both logs by its spans: the
//! coordinator's lines of a run carry its id (and a round's the round), the worker's lines of a
//! task carry the run, round, candidate and task id inside the worker's span, and the tasks the
//! coordinator issued are the tasks the worker evaluated.

use std::collections::BTreeSet;
use std::process::{Child, Command, Stdio};
mod support;
use support::{PATIENCE, TINY_RUN, json_of, temp_dir, trot, trot_binary, wait_for};

const LOG_FILTER: &str = "trot_coordinator=debug,trot_worker=debug";

fn start(args: &[&str], log: &std::path::Path) -> Child {
    Command::new(trot_binary())
        .args(args)
        .args(["--log-format", "json"])
        .env("RUST_LOG", LOG_FILTER)
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(log).unwrap())
        .spawn()
        .unwrap()
}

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
    let listen = folder.path().join("listen");
    let data = folder.path().join("data");
    let mut coordinator = start(
        &[
            "coordinator",
            "--listen",
            "127.0.0.1:0",
            "--listen-file",
            listen.to_str().unwrap(),
            "--data",
            data.to_str().unwrap(),
        ],
        &coordinator_log,
    );
    let url = wait_for("the coordinator's listen file", PATIENCE, || {
        let address = std::fs::read_to_string(&listen).ok()?;
        (address.ends_with('\n')).then(|| format!("http://{}", address.trim()))
    });
    let mut worker = start(
        &[
            "worker",
            "--coordinator",
            &url,
            "--slots",
            "1",
            "--name",
            "logged",
        ],
        &worker_log,
    );
    let mut create = vec!["run", "create", "--coordinator", &url];
    create.extend(TINY_RUN.split_whitespace());
    let created = trot(&create);
    assert!(created.status.success(), "{created:?}");
    let id = String::from_utf8(created.stdout)
        .unwrap()
        .trim()
        .to_string();
    wait_for("the run to succeed", PATIENCE, || {
        let run = json_of(&trot(&["run", "get", &id, "--json", "--coordinator", &url]));
        (run["state"] == "succeeded").then_some(())
    });
    for child in [&mut worker, &mut coordinator] {
        child.kill().unwrap();
        child.wait().unwrap();
    }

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
