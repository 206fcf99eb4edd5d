//! The dashboard for real: a coordinator's HTTP port read over plain HTTP (the page public,
//! every data endpoint and the cancel POST refused without the client token), and the page in
//! headless Chromium driven by WebDriver (chromedriver, through fantoccini) while a real run
//! progresses on a real worker: the run appears, its progress advances without a reload, its
//! chart has points, its best gait's replay animates, and cancelling it from the page works
//! with the token; a study's page draws a line per run; a coordinator with no runs, a failed
//! run and a cancelled one render sensibly. It saves a screenshot (its path printed) and prints the page's first-contentful
//! paint, a median of a few loads.
//!
//! The browser tests need Debian's `chromium` and `chromium-driver` (deploy/dashboard/ci-setup.sh
//! installs them): without them they say so and skip, except in CI (`CI` set), where they fail.

use crate::support::{
    Cluster, PATIENCE, TINY_RUN, coordinator, finish_within, free_port, skip_unless, study_id,
    temp_dir, wait_for,
};
use fantoccini::{Client, ClientBuilder, Locator};
use hyper_util::client::legacy::connect::HttpConnector;
use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::Instant;

/// A run long enough to be watched and cancelled: 200 rounds of two 10 s episodes.
const LONG_RUN: &str = "--evaluations 400 --candidates 2 --duration 10";
/// A study of two short runs.
const SMALL_STUDY: &str = "--evaluations 4 --candidates 1,2 --seeds 1 --duration 1";
/// Page loads whose first-contentful paint makes the figure's median.
const PAINT_LOADS: usize = 5;

/// One browser at a time: two cores serve the browser, the coordinator and its worker.
static BROWSER: Mutex<()> = Mutex::new(());

#[test]
fn data_endpoints_and_the_cancel_post_refuse_a_missing_token_while_the_page_is_public() {
    let secrets = temp_dir();
    let token_file = secrets.path().join("client");
    std::fs::write(&token_file, "client-s3cret\n").unwrap();
    let cluster = Cluster::start_from(
        coordinator()
            .http()
            .args(["--client-token-file", token_file.to_str().unwrap()]),
        0,
    );
    let http = cluster.http_url();
    for path in ["/", "/dashboard/app.js", "/dashboard/style.css"] {
        let (status, body) = request(&http, "GET", path, None);
        assert_eq!(status, 200, "GET {path} without a token: {body}");
    }
    assert!(
        request(&http, "GET", "/", None)
            .1
            .contains("<title>trot dashboard</title>")
    );
    let data = [
        ("GET", "/api/session"),
        ("GET", "/api/overview"),
        ("GET", "/api/events"),
        ("GET", "/api/runs/abc"),
        ("GET", "/api/runs/abc/events"),
        ("GET", "/api/runs/abc/replay"),
        ("GET", "/api/studies/abc"),
        ("GET", "/api/studies/abc/events"),
        ("POST", "/api/runs/abc/cancel"),
    ];
    for (method, path) in data {
        for token in [None, Some("guess")] {
            let (status, body) = request(&http, method, path, token);
            assert_eq!(status, 401, "{method} {path} with {token:?}: {body}");
        }
    }
    let (status, body) = request(&http, "GET", "/api/overview", Some("client-s3cret"));
    assert_eq!(status, 200, "{body}");
    let overview: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(overview["runs"], json!([]), "{overview}");
    let (status, body) = request(&http, "POST", "/api/runs/abc/cancel", Some("client-s3cret"));
    assert_eq!(status, 404, "{body}");
    assert!(body.contains("no run with id 'abc'"), "{body}");

    // Without a client token the data is readable by anyone who reaches the port, and so the
    // page is read-only: the cancel POST is refused.
    let open = Cluster::start_from(coordinator().http(), 0);
    let id = open.create_run(TINY_RUN);
    let (status, body) = request(
        &open.http_url(),
        "POST",
        &format!("/api/runs/{id}/cancel"),
        None,
    );
    assert_eq!(status, 403, "{body}");
    assert!(body.contains("read-only"), "{body}");
    assert_ne!(open.run_status(&id)["state"], "cancelled");
}

#[test]
fn the_replay_goes_gzip_compressed_to_a_client_that_accepts_it_and_plain_to_one_that_does_not() {
    let mut cluster = Cluster::start_from(coordinator().http(), 0);
    cluster.add_worker();
    let id = cluster.create_run(TINY_RUN);
    assert_eq!(cluster.wait_for_end(&id, PATIENCE)["state"], "succeeded");
    let http = cluster.http_url();
    let path = format!("/api/runs/{id}/replay");
    let (status, plain_head, plain) = exchange(&http, "GET", &path, None, "");
    assert_eq!(status, 200, "{plain_head}");
    assert!(
        !plain_head.to_ascii_lowercase().contains("content-encoding"),
        "{plain_head}"
    );
    let replay: Value = serde_json::from_slice(&plain).expect("the replay as JSON");
    assert_eq!(replay["available"], true, "{replay}");
    let (status, gzip_head, gzip) =
        exchange(&http, "GET", &path, None, "Accept-Encoding: gzip\r\n");
    assert_eq!(status, 200, "{gzip_head}");
    assert!(
        gzip_head
            .to_ascii_lowercase()
            .contains("content-encoding: gzip"),
        "{gzip_head}"
    );
    eprintln!(
        "replay of a `{}` run: {} bytes plain, {} gzip",
        TINY_RUN,
        plain.len(),
        gzip.len()
    );
    assert!(
        gzip.len() * 2 < plain.len(),
        "{} bytes compressed against {} plain",
        gzip.len(),
        plain.len()
    );
}

/// Four rounds of two 1 s candidates after the initial gait, each round on its own ground and
/// start: the best is found after round 0, so its replay needs that round's condition.
const PERTURBED_RUN: &str = "--evaluations 8 --candidates 2 --duration 1 --seed 3 \
                             --start-yaw 20 --start-offset 0.2";

#[test]
fn a_rough_or_sloped_run_from_a_turned_start_is_replayed_walking_its_scored_distance() {
    let mut cluster = Cluster::start_from(coordinator().http(), 0);
    cluster.add_worker();
    for terrain in ["rough:0.03", "slope:8"] {
        let id = cluster.create_run(&format!("{PERTURBED_RUN} --terrain {terrain}"));
        let run = cluster.wait_for_end(&id, PATIENCE);
        assert_eq!(run["state"], "succeeded", "{run}");
        let rounds = run["rounds"].as_array().expect("the run's rounds");
        let found = rounds.iter().rev().find(|r| r["improved"] == true);
        assert_ne!(
            found.map(|r| &r["round"]),
            Some(&json!(0)),
            "{terrain}: {run}"
        );
        let path = format!("/api/runs/{id}/replay");
        let (status, body) = request(&cluster.http_url(), "GET", &path, None);
        assert_eq!(status, 200, "{body}");
        let replay: Value = serde_json::from_str(&body).expect("the replay as JSON");
        assert_eq!(replay["available"], true, "{replay}");
        assert_eq!(
            replay["trace"]["fitness"], run["best_fitness"],
            "{terrain}: the replay walked otherwise than the run scored"
        );
    }
}

#[test]
fn a_progressing_run_shows_live_in_the_browser_with_its_chart_and_replay_and_cancels_with_the_token()
 {
    let Some(browser) = Browser::start() else {
        return;
    };
    let secrets = temp_dir();
    let token_file = secrets.path().join("client");
    std::fs::write(&token_file, "client-s3cret\n").unwrap();
    let token_path = token_file.to_str().unwrap();
    let mut cluster = Cluster::start_from(
        coordinator()
            .http()
            .args(["--client-token-file", token_path]),
        0,
    );
    cluster.client_args = vec!["--token-file".into(), token_path.into()];
    cluster.add_worker_from(&trot_harness::WorkerConfig::new("browser-worker", 2));
    let page = format!("{}/", cluster.http_url());

    // The page asks for the token once, then shows the (empty) coordinator.
    browser.goto(&page);
    browser.wait_for_js(
        "the token form",
        "return !document.getElementById('token-form').hidden;",
    );
    browser.type_into("#token-input", "client-s3cret");
    browser.click("#token-submit");
    browser.wait_for_text("#no-runs", "No runs yet");
    browser.wait_for_js(
        "the worker listed",
        "return document.querySelector('[data-worker=\"browser-worker\"]') !== null;",
    );

    let id = cluster.create_run(LONG_RUN);
    // No reload from here on: the marker set on this page would be gone.
    browser.js("window.trotMarker = 'same page'; return null;");
    let row = format!("[data-run=\"{id}\"]");
    let first = browser.wait_for_js(
        "the run's row with evaluations done",
        &format!("const r = document.querySelector('{row}'); return r && Number(r.dataset.evaluations) > 0 ? Number(r.dataset.evaluations) : null;"),
    );
    let later = browser.wait_for_js(
        "the run's progress to advance",
        &format!("const r = document.querySelector('{row}'); return r && Number(r.dataset.evaluations) > {first} ? Number(r.dataset.evaluations) : null;"),
    );
    assert!(later.as_f64() > first.as_f64(), "{first} then {later}");
    assert_eq!(
        browser.js("return window.trotMarker;"),
        json!("same page"),
        "the page was reloaded"
    );

    // The run's page: its chart gains points as rounds commit, and its best gait moves.
    browser.click(&format!("{row} a"));
    let points = browser.wait_for_js(
        "the chart's points",
        "const c = document.getElementById('best-chart'); return c && c.querySelectorAll('circle.point').length >= 2 ? c.querySelectorAll('circle.point').length : null;",
    );
    browser.wait_for_js(
        "more points",
        &format!("return document.querySelectorAll('#best-chart circle.point').length > {points};"),
    );
    let frame = browser.wait_for_js(
        "the replay's first frame",
        "const f = document.getElementById('replay-frame'); return f && f.dataset.frame !== undefined ? Number(f.dataset.frame) : null;",
    );
    browser.wait_for_js(
        "the replay to move on to another frame",
        &format!("const f = document.getElementById('replay-frame'); return f && Number(f.dataset.frame) !== {frame};"),
    );
    let lines = browser.js("return document.querySelectorAll('#joint-chart polyline').length;");
    assert!(lines.as_u64() >= Some(2), "joint angle lines: {lines}");
    let rounds = browser.js("return document.querySelectorAll('#rounds tr[data-round]').length;");
    assert!(rounds.as_u64() >= Some(2), "rounds table rows: {rounds}");
    let shot = browser.screenshot("dashboard-run.png");
    println!("dashboard screenshot: {}", shot.display());

    // The figure: the page's first-contentful paint, loaded afresh (the token stays in the tab).
    let mut paints: Vec<f64> = (0..PAINT_LOADS)
        .map(|_| {
            browser.goto(&page);
            browser
                .wait_for_js(
                    "the first-contentful-paint entry",
                    "const p = performance.getEntriesByName('first-contentful-paint')[0]; return p ? p.startTime : null;",
                )
                .as_f64()
                .expect("a number of milliseconds")
        })
        .collect();
    paints.sort_by(f64::total_cmp);
    println!(
        "dashboard first-contentful-paint (headless Chromium, loopback): median {:.0} ms of {PAINT_LOADS} loads, {:.0}-{:.0} ms (target: under 1000 ms)",
        paints[PAINT_LOADS / 2],
        paints[0],
        paints[PAINT_LOADS - 1]
    );

    // Cancelled from the page, with the token: the run ends cancelled and shows so.
    browser.goto(&format!("{page}#/run/{id}"));
    browser.wait_for_js(
        "the cancel button",
        "return document.getElementById('cancel-run') !== null;",
    );
    browser.click("#cancel-run");
    browser.wait_for_text("#run-state", "cancelled");
    assert_eq!(cluster.run_status(&id)["state"], "cancelled");
    assert_eq!(
        browser.js("return document.getElementById('cancel-run');"),
        Value::Null
    );

    // A study: its page lists its runs and draws a best-so-far line for each.
    let report = temp_dir();
    let study = cluster.split_study(SMALL_STUDY, &report.path().join("report"));
    assert!(study.status.success(), "{study:?}");
    let study = study_id(&study.stderr);
    browser.goto(&format!("{page}#/study/{study}"));
    browser.wait_for_text("#study-state", "succeeded");
    browser.wait_for_js(
        "a line per run in the study's chart",
        "return document.querySelectorAll('#study-chart polyline').length === 2 && document.querySelectorAll('#study-runs tr[data-run]').length === 2;",
    );
}

#[test]
fn an_empty_coordinator_a_failed_run_and_a_cancelled_run_render_sensibly_read_only() {
    let Some(browser) = Browser::start() else {
        return;
    };
    let mut cluster = Cluster::start_from(coordinator().http(), 0);
    let page = format!("{}/", cluster.http_url());
    browser.goto(&page);
    browser.wait_for_text("#no-runs", "No runs yet");
    browser.wait_for_text("#view", "No worker is connected");

    // Queued with no worker, read-only without a client token, then cancelled with the CLI.
    let waiting = cluster.create_run(TINY_RUN);
    browser.goto(&format!("{page}#/run/{waiting}"));
    browser.wait_for_text("#run-error", "no worker is connected");
    browser.wait_for_text("#run-actions", "Read-only");
    browser.wait_for_text("#no-replay", "no replay yet");
    let cancelled = cluster.client(&["run", "cancel", &waiting]);
    assert!(cancelled.status.success(), "{cancelled:?}");
    browser.wait_for_text("#run-state", "cancelled");

    // Failed: every worker is unable to store the robot.
    let caches = temp_dir();
    for _ in 0..3 {
        cluster.add_worker_unable_to_cache(caches.path());
    }
    let failing = cluster.create_run(TINY_RUN);
    assert_eq!(cluster.wait_for_end(&failing, PATIENCE)["state"], "failed");
    browser.goto(&format!("{page}#/run/{failing}"));
    browser.wait_for_text("#run-state", "failed");
    browser.wait_for_text("#run-error", "failed 3 times on 3 workers");
    browser.wait_for_text("#rounds", "No round committed yet");

    browser.goto(&page);
    for (id, state) in [(&waiting, "cancelled"), (&failing, "failed")] {
        browser.wait_for_js(
            &format!("run {id} listed as {state}"),
            &format!("const r = document.querySelector('[data-run=\"{id}\"]'); return r && r.dataset.state === '{state}';"),
        );
    }
    browser.wait_for_text("#view", "failed 3 times");
}

#[test]
fn a_local_cluster_prints_its_dashboard_url_and_serves_the_page_read_only() {
    let folder = temp_dir();
    let mut study = Command::new(crate::support::trot_binary())
        .args([
            "study",
            "split",
            "--evaluations",
            "4",
            "--candidates",
            "1,2",
        ])
        .args([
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
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Its stderr read line by line on a thread, so that the study never waits on the pipe.
    let (said, lines) = std::sync::mpsc::channel();
    let stderr = BufReader::new(study.stderr.take().unwrap());
    std::thread::spawn(move || {
        for line in stderr.lines().map_while(Result::ok) {
            if said.send(line).is_err() {
                return;
            }
        }
    });
    let url = wait_for("the study's `dashboard: URL` line", PATIENCE, || {
        lines
            .try_recv()
            .ok()?
            .strip_prefix("dashboard: ")
            .map(str::to_string)
    });
    assert!(url.starts_with("http://127.0.0.1:"), "{url}");
    let base = url.trim_end_matches('/');
    let (status, page) = request(base, "GET", "/", None);
    assert_eq!(status, 200, "{page}");
    assert!(page.contains("<title>trot dashboard</title>"), "{page}");
    let (status, session) = request(base, "GET", "/api/session", None);
    assert_eq!(
        (status, session.contains("\"read_only\":true")),
        (200, true),
        "{session}"
    );
    let ended = finish_within(study, "the study on a local cluster", PATIENCE);
    let rest: Vec<String> = lines.try_iter().collect();
    assert!(ended.status.success(), "{}", rest.join("\n"));
}

/// `method path` on the HTTP port at `base` (`http://host:port`), with `token` as a bearer
/// header if given: the status code and the body. The connection is closed after the answer
/// (or after the first bytes of an event stream's).
fn request(base: &str, method: &str, path: &str, token: Option<&str>) -> (u16, String) {
    let (status, _, body) = exchange(base, method, path, token, "");
    (status, String::from_utf8_lossy(&body).into_owned())
}

/// As [`request`], with `extra` header lines (each ending in CRLF): the status code, the
/// header block and the body's bytes as sent.
fn exchange(
    base: &str,
    method: &str,
    path: &str,
    token: Option<&str>,
    extra: &str,
) -> (u16, String, Vec<u8>) {
    let address = base.trim_start_matches("http://");
    let mut stream = TcpStream::connect(address).expect("the HTTP port");
    stream.set_read_timeout(Some(PATIENCE)).unwrap();
    let auth = token.map_or(String::new(), |t| format!("Authorization: Bearer {t}\r\n"));
    write!(
        stream,
        "{method} {path} HTTP/1.1\r\nHost: {address}\r\n{auth}{extra}Content-Length: 0\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut answer = Vec::new();
    stream.read_to_end(&mut answer).expect("an answer");
    let split = answer
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .map_or(answer.len(), |at| at + 4);
    let head = String::from_utf8_lossy(&answer[..split]).into_owned();
    let status = head
        .split_whitespace()
        .nth(1)
        .and_then(|code| code.parse().ok())
        .unwrap_or_else(|| panic!("no status line in: {head}"));
    (status, head, answer[split..].to_vec())
}

/// Headless Chromium under chromedriver, on a free port, through one WebDriver session.
struct Browser {
    client: Option<Client>,
    driver: Child,
    runtime: tokio::runtime::Runtime,
    _turn: std::sync::MutexGuard<'static, ()>,
}

impl Browser {
    /// The browser, or None once the test skips where chromium or chromedriver is missing
    /// ([`skip_unless`]: under CI that fails the test).
    fn start() -> Option<Browser> {
        let missing: Vec<&str> = ["chromium", "chromedriver"]
            .into_iter()
            .filter(|tool| {
                !Command::new(tool)
                    .arg("--version")
                    .output()
                    .is_ok_and(|o| o.status.success())
            })
            .collect();
        let needs = format!(
            "{} (Debian's chromium and chromium-driver; deploy/dashboard/ci-setup.sh installs them)",
            missing.join(" and ")
        );
        if !skip_unless(missing.is_empty(), needs) {
            return None;
        }
        let turn = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
        let port = free_port();
        let driver = Command::new("chromedriver")
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("starting chromedriver");
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .expect("a runtime for WebDriver");
        let mut capabilities = serde_json::Map::new();
        capabilities.insert(
            "goog:chromeOptions".into(),
            json!({"args": ["--headless", "--no-sandbox", "--disable-gpu", "--window-size=1280,1400"]}),
        );
        let url = format!("http://127.0.0.1:{port}");
        let client = wait_for("chromedriver to open a session", PATIENCE, || {
            runtime
                .block_on(
                    ClientBuilder::new(HttpConnector::new())
                        .capabilities(capabilities.clone())
                        .connect(&url),
                )
                .ok()
        });
        Some(Browser {
            client: Some(client),
            driver,
            runtime,
            _turn: turn,
        })
    }

    fn client(&self) -> &Client {
        self.client.as_ref().expect("an open session")
    }

    fn goto(&self, url: &str) {
        self.runtime
            .block_on(self.client().goto(url))
            .unwrap_or_else(|e| panic!("opening {url}: {e}"));
    }

    /// Runs `script` (a function body) in the page and returns what it returned.
    fn js(&self, script: &str) -> Value {
        self.runtime
            .block_on(self.client().execute(script, Vec::new()))
            .unwrap_or_else(|e| panic!("running {script}: {e}"))
    }

    /// Runs `script` until it returns neither null nor false; returns that value.
    fn wait_for_js(&self, what: &str, script: &str) -> Value {
        wait_for(what, PATIENCE, || {
            let value = self.js(script);
            (!value.is_null() && value != Value::Bool(false)).then_some(value)
        })
    }

    /// Waits until the element `css` shows `text` (case-insensitively).
    fn wait_for_text(&self, css: &str, text: &str) {
        let script = format!(
            "const e = document.querySelector({}); return e && e.textContent.toLowerCase().includes({});",
            json!(css),
            json!(text.to_lowercase())
        );
        self.wait_for_js(&format!("'{text}' in {css}"), &script);
    }

    /// Clicks the element `css` finds. A live page re-renders its rows as rounds commit, so
    /// an element found just before a re-render is stale: it is found again, within PATIENCE.
    fn click(&self, css: &str) {
        let deadline = Instant::now() + PATIENCE;
        loop {
            let clicked = self.runtime.block_on(async {
                let element = self.client().find(Locator::Css(css)).await?;
                element.click().await
            });
            match clicked {
                Ok(()) => return,
                Err(e) if e.is_stale_element_reference() && Instant::now() < deadline => {}
                Err(e) => panic!("clicking {css}: {e}"),
            }
        }
    }

    fn type_into(&self, css: &str, text: &str) {
        self.runtime
            .block_on(async {
                let element = self.client().find(Locator::Css(css)).await?;
                element.send_keys(text).await
            })
            .unwrap_or_else(|e| panic!("typing into {css}: {e}"));
    }

    /// Saves a screenshot of the page under the tests' target folder; returns its path.
    fn screenshot(&self, name: &str) -> PathBuf {
        let png = self
            .runtime
            .block_on(self.client().screenshot())
            .expect("a screenshot");
        let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
        std::fs::write(&path, png).expect("writing the screenshot");
        path
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        if let Some(client) = self.client.take() {
            self.runtime.block_on(client.close()).ok();
        }
        self.driver.kill().ok();
        self.driver.wait().ok();
    }
}
