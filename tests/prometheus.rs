//! Metrics: the coordinator's `/metrics` (on its HTTP port, behind the client token, plain or
//! TLS) and a worker's (`--metrics-listen`), read with curl and scraped by a real Prometheus
//! server (Debian's `prometheus`, which deploy/prometheus/ci-setup.sh installs), whose query
//! API must then report what the run did: the evaluations and rounds in the store, the episodes
//! the worker simulated, and per-run series only while the run is unfinished. The Grafana
//! dashboard in deploy/grafana must query only metrics a real scrape has.
//!
//! Without curl or prometheus these tests say so and skip, except in CI (`CI` set), where
//! that is a failure.

use crate::support::{
    Cluster, PATIENCE, coordinator, curl_get as get, have, repo_root, temp_dir, trot, wait_for,
    wait_until,
};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use trot_harness::{ClientTls, WorkerConfig};

const TOKEN: &str = "metrics-test-client-token";

/// A coordinator requiring the client token, with its HTTP port; client commands carry the
/// token. `tls`: serving the certificates `trot certs` made in that folder.
fn guarded_cluster(folder: &Path, tls: Option<&Path>) -> Cluster {
    let token = folder.join("client-token");
    std::fs::write(&token, TOKEN).unwrap();
    let token = token.to_str().unwrap().to_string();
    let mut config = coordinator()
        .http()
        .args(["--client-token-file", token.as_str()]);
    let mut client_args = vec!["--token-file".to_string(), token.clone()];
    if let Some(pki) = tls {
        let file = |name: &str| pki.join(name).to_str().unwrap().to_string();
        config = config
            .args([
                "--tls-cert",
                &file("server.pem"),
                "--tls-key",
                &file("server-key.pem"),
            ])
            .tls(ClientTls {
                ca: Some(file("ca.pem").into()),
                ..ClientTls::default()
            });
        client_args.extend(["--tls-ca".to_string(), file("ca.pem")]);
    }
    let mut cluster = Cluster::start_from(config, 0);
    cluster.client_args = client_args;
    cluster
}

/// Asserts the coordinator's `/metrics` at `base` refuses a missing and a wrong token (401,
/// asking for a bearer) and serves OpenMetrics text with the right one.
fn assert_guarded(base: &str, ca: Option<&str>) {
    let url = format!("{base}/metrics");
    for token in [None, Some("wrong-token")] {
        let (code, body) = get(&url, token, ca);
        assert_eq!(code, 401, "token {token:?}: {body}");
        assert!(
            !body.contains("trot_"),
            "metrics leaked without the token: {body}"
        );
    }
    let (code, body) = get(&url, Some(TOKEN), ca);
    assert_eq!(code, 200, "{body}");
    assert!(
        body.contains("# TYPE trot_evaluations_completed counter"),
        "{body}"
    );
    assert!(body.ends_with("# EOF\n"), "{body}");
}

#[test]
fn metrics_refuse_a_missing_or_wrong_token_and_serve_with_the_right_one() {
    if !have("curl", "Debian's curl package") {
        return;
    }
    let folder = temp_dir();
    let cluster = guarded_cluster(folder.path(), None);
    assert!(cluster.http_url().starts_with("http://"));
    assert_guarded(&cluster.http_url(), None);
}

#[test]
fn metrics_over_tls_verify_the_coordinator_and_ask_for_the_token() {
    if !have("curl", "Debian's curl package") {
        return;
    }
    let folder = temp_dir();
    let pki = folder.path().join("pki");
    let made = trot(&["certs", "--out", pki.to_str().unwrap()]);
    assert!(made.status.success(), "{made:?}");
    let cluster = guarded_cluster(folder.path(), Some(&pki));
    let base = cluster.http_url();
    assert!(base.starts_with("https://"), "{base}");
    let ca = pki.join("ca.pem");
    assert_guarded(&base, Some(ca.to_str().unwrap()));
    // A client that does not trust the CA cannot verify the coordinator.
    let untrusted = Command::new("curl")
        .args(["-sS", "--max-time", "10", &format!("{base}/metrics")])
        .output()
        .unwrap();
    assert!(!untrusted.status.success(), "{untrusted:?}");
}

/// A Prometheus server of this test: its own config, storage and loopback port; killed when
/// dropped.
struct Prometheus {
    child: Child,
    url: String,
    config: PathBuf,
}

/// A Prometheus config scraping every 250 ms the coordinator's HTTP port `coordinator` with the
/// client token in `token_file` (as a bearer header), and the worker metrics ports `workers`.
fn scrape_config(coordinator: &str, token_file: &Path, workers: &[String]) -> String {
    let mut config = format!(
        "global:\n  scrape_interval: 250ms\n  scrape_timeout: 200ms\n\
         scrape_configs:\n  - job_name: trot-coordinator\n    authorization:\n      \
         credentials_file: {}\n    static_configs:\n      - targets: ['{coordinator}']\n",
        token_file.display()
    );
    if !workers.is_empty() {
        let targets: Vec<String> = workers.iter().map(|w| format!("'{w}'")).collect();
        config.push_str(&format!(
            "  - job_name: trot-worker\n    static_configs:\n      - targets: [{}]\n",
            targets.join(", ")
        ));
    }
    config
}

impl Prometheus {
    /// Starts Prometheus in `folder` scraping the coordinator at `coordinator` (with the client
    /// token from `token_file`); returns once it is ready.
    fn start(folder: &Path, coordinator: &str, token_file: &Path) -> Prometheus {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .unwrap()
            .port();
        let config = folder.join("prometheus.yml");
        std::fs::write(&config, scrape_config(coordinator, token_file, &[])).unwrap();
        let child = Command::new("prometheus")
            .arg(format!("--config.file={}", config.display()))
            .arg(format!("--web.listen-address=127.0.0.1:{port}"))
            .arg(format!(
                "--storage.tsdb.path={}",
                folder.join("tsdb").display()
            ))
            .arg("--web.enable-lifecycle")
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(folder.join("prometheus.log")).unwrap())
            .spawn()
            .expect("starting prometheus");
        let prometheus = Prometheus {
            child,
            url: format!("http://127.0.0.1:{port}"),
            config,
        };
        let ready = format!("{}/-/ready", prometheus.url);
        wait_until("Prometheus to be ready", PATIENCE, || {
            Command::new("curl")
                .args(["-sf", "--max-time", "2", &ready])
                .output()
                .is_ok_and(|o| o.status.success())
        });
        prometheus
    }

    /// Adds the worker targets `workers` and has Prometheus reload its config.
    fn scrape_workers(&self, coordinator: &str, token_file: &Path, workers: &[String]) {
        std::fs::write(
            &self.config,
            scrape_config(coordinator, token_file, workers),
        )
        .unwrap();
        let reload = Command::new("curl")
            .args(["-sSf", "-X", "POST", &format!("{}/-/reload", self.url)])
            .output()
            .unwrap();
        assert!(reload.status.success(), "{reload:?}");
    }

    /// The samples of the instant query `query`: each series' labels and value.
    fn query(&self, query: &str) -> Vec<(serde_json::Value, f64)> {
        let output = Command::new("curl")
            .args(["-sS", "--max-time", "5", "-G"])
            .arg(format!("{}/api/v1/query", self.url))
            .args(["--data-urlencode", &format!("query={query}")])
            .output()
            .unwrap();
        let answer: serde_json::Value =
            serde_json::from_slice(&output.stdout).unwrap_or_else(|e| panic!("{e}: {output:?}"));
        assert_eq!(answer["status"], "success", "{query}: {answer}");
        answer["data"]["result"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| {
                let value = s["value"][1].as_str().unwrap().parse().unwrap();
                (s["metric"].clone(), value)
            })
            .collect()
    }

    /// Waits until `query` has exactly one series, of value `value`.
    fn wait_for_value(&self, query: &str, value: f64) {
        wait_until(
            &format!("Prometheus to say {query} = {value}"),
            PATIENCE,
            || {
                let samples = self.query(query);
                samples.len() == 1 && samples[0].1 == value
            },
        );
    }
}

impl Drop for Prometheus {
    fn drop(&mut self) {
        self.child.kill().ok();
        self.child.wait().ok();
    }
}

#[test]
fn prometheus_scrapes_a_run_and_its_series_match_the_store_and_the_worker() {
    if !have("curl", "Debian's curl package")
        || !have("prometheus", "deploy/prometheus/ci-setup.sh")
    {
        return;
    }
    let folder = temp_dir();
    let mut cluster = guarded_cluster(folder.path(), None);
    let token_file = folder.path().join("client-token");
    let coordinator = cluster.http_url().trim_start_matches("http://").to_string();
    let prometheus = Prometheus::start(folder.path(), &coordinator, &token_file);
    prometheus.wait_for_value("up{job=\"trot-coordinator\"}", 1.0);

    // No worker yet: the run waits, its series are there, its task queued.
    let id = cluster.create_run("--evaluations 24 --candidates 2 --duration 1");
    let run = format!("{{run=\"{id}\"}}");
    prometheus.wait_for_value(&format!("trot_run_rounds_total{run}"), 12.0);
    prometheus.wait_for_value(&format!("trot_run_progress_ratio{run}"), 0.0);
    prometheus.wait_for_value("trot_runs_unfinished", 1.0);
    prometheus.wait_for_value("trot_tasks_queued", 1.0);

    let worker = cluster.add_worker_from(&WorkerConfig::new("scraped", 2).metrics());
    let address = cluster.worker_metrics_address(worker).to_string();
    prometheus.scrape_workers(&coordinator, &token_file, &[address]);
    let status = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(status["state"], "succeeded", "{status}");

    let (evaluations, rounds) = cluster.stored(&id);
    assert_eq!(evaluations, status["evaluations_done"].as_u64().unwrap());
    assert_eq!((evaluations, rounds), (25, 13));
    let by_worker = cluster.stored_by(&id, "scraped");
    assert_eq!(by_worker, evaluations);
    prometheus.wait_for_value("trot_evaluations_completed_total", evaluations as f64);
    prometheus.wait_for_value("trot_rounds_committed_total", rounds as f64);
    prometheus.wait_for_value("trot_evaluation_duration_seconds_count", evaluations as f64);
    prometheus.wait_for_value("trot_runs_ended_total{state=\"succeeded\"}", 1.0);
    prometheus.wait_for_value("trot_workers_connected", 1.0);
    prometheus.wait_for_value("trot_slots_connected", 2.0);
    prometheus.wait_for_value("up{job=\"trot-worker\"}", 1.0);
    prometheus.wait_for_value("trot_worker_episodes_total", by_worker as f64);
    prometheus.wait_for_value(
        "trot_worker_episode_duration_seconds_count",
        by_worker as f64,
    );
    prometheus.wait_for_value("trot_worker_slots", 2.0);
    prometheus.wait_for_value("trot_worker_slots_busy", 0.0);
    // The run has ended: its series are gone, the run counted as ended.
    prometheus.wait_for_value("trot_runs_unfinished", 0.0);
    let series = format!("{{__name__=~\"trot_run_.+\", run=\"{id}\"}}");
    wait_until("the ended run's series to go", PATIENCE, || {
        prometheus.query(&series).is_empty()
    });
}

/// The sample names (`name` before its labels) of an OpenMetrics text.
fn sample_names(text: &str) -> BTreeSet<String> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty())
        .map(|l| l.split(['{', ' ']).next().unwrap().to_string())
        .collect()
}

/// Every PromQL expression in a Grafana dashboard (its panels' and variables' queries).
fn expressions(value: &serde_json::Value, found: &mut Vec<String>) {
    match value {
        serde_json::Value::Object(map) => {
            for (key, value) in map {
                match (key.as_str(), value) {
                    ("expr" | "query", serde_json::Value::String(expr)) => found.push(expr.clone()),
                    _ => expressions(value, found),
                }
            }
        }
        serde_json::Value::Array(items) => items.iter().for_each(|v| expressions(v, found)),
        _ => {}
    }
}

#[test]
fn the_grafana_dashboard_queries_only_metrics_a_real_scrape_has() {
    if !have("curl", "Debian's curl package") {
        return;
    }
    let path = repo_root().join("deploy/grafana/trot-dashboard.json");
    let dashboard: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).expect("valid JSON");
    let mut queries = Vec::new();
    expressions(&dashboard, &mut queries);
    assert!(queries.len() >= 10, "{queries:?}");

    // A coordinator with a run under way (long enough to be caught past its initial round)
    // and its worker's metrics.
    let folder = temp_dir();
    let mut cluster = guarded_cluster(folder.path(), None);
    let worker = cluster.add_worker_from(&WorkerConfig::new("scraped", 1).metrics());
    let worker_url = format!("http://{}/metrics", cluster.worker_metrics_address(worker));
    let id = cluster.create_run("--evaluations 4000 --candidates 2 --duration 1");
    let coordinator_url = format!("{}/metrics", cluster.http_url());
    let best = format!("trot_run_best_fitness_meters{{run=\"{id}\"}}");
    let scraped = wait_for("the run's best fitness in a scrape", PATIENCE, || {
        let (_, text) = get(&coordinator_url, Some(TOKEN), None);
        text.contains(&best).then_some(text)
    });
    assert_eq!(cluster.run_status(&id)["state"], "running");
    let (code, worker_text) = get(&worker_url, None, None);
    assert_eq!(code, 200, "{worker_text}");
    let names: BTreeSet<String> = sample_names(&scraped)
        .into_iter()
        .chain(sample_names(&worker_text))
        .collect();
    let mut queried = BTreeSet::new();
    for query in &queries {
        let mut rest = query.as_str();
        while let Some(at) = rest.find("trot_") {
            let name: String = rest[at..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            rest = &rest[at + name.len()..];
            queried.insert(name);
        }
    }
    let missing: Vec<&String> = queried.iter().filter(|n| !names.contains(*n)).collect();
    assert!(
        missing.is_empty(),
        "queried but not scraped: {missing:?}; scraped: {names:?}"
    );
}

#[test]
fn a_worker_refuses_to_serve_metrics_beyond_loopback_without_insecure() {
    let cache = temp_dir();
    let output = trot(&[
        "worker",
        "--coordinator",
        "http://127.0.0.1:9",
        "--cache",
        cache.path().to_str().unwrap(),
        "--metrics-listen",
        "0.0.0.0:0",
    ]);
    crate::support::assert_refused(
        &output,
        &["refusing to serve metrics on 0.0.0.0:", "--insecure"],
    );
}
