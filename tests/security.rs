//! Who may talk to a coordinator: bearer tokens for workers and clients (an unauthenticated
//! call is refused and changes nothing), no listening beyond loopback without being told
//! `--insecure`, and a cap on unfinished runs.

use crate::support::{
    Cluster, PATIENCE, TINY_RUN, coordinator, json_of, output_within, temp_dir, trot, trot_binary,
};
use std::time::Duration;
use trot_harness::ClientTls;

fn refused_with(output: &std::process::Output, code: i32, needle: &str) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(code), "{stderr}");
    assert!(stderr.contains(needle), "no '{needle}' in {stderr}");
}

#[test]
fn tokens_keep_out_workers_and_clients_without_them() {
    let secrets = temp_dir();
    let file = |name: &str, token: &str| {
        let path = secrets.path().join(name);
        std::fs::write(&path, format!("{token}\n")).unwrap();
        path.to_string_lossy().into_owned()
    };
    let (workers, clients, wrong) = (
        file("w", "worker-s3cret"),
        file("c", "client-s3cret"),
        file("x", "guess"),
    );
    let mut cluster = Cluster::start_with(
        0,
        &[
            "--worker-token-file",
            &workers,
            "--client-token-file",
            &clients,
        ],
    );
    cluster.add_worker_with(&["--token-file", &workers]);
    let intruder = cluster.add_worker();

    refused_with(
        &cluster.try_create_run(TINY_RUN),
        4,
        "a bearer token is required",
    );
    refused_with(
        &cluster.client(&["run", "list"]),
        4,
        "a bearer token is required",
    );
    cluster.client_args = vec!["--token-file".into(), wrong];
    refused_with(&cluster.try_create_run(TINY_RUN), 4, "wrong bearer token");

    cluster.client_args = vec!["--token-file".into(), clients.clone()];
    let id = cluster.create_run(TINY_RUN);
    assert_eq!(cluster.wait_for_end(&id, PATIENCE)["state"], "succeeded");
    // Deleting and backing up need the token too; the refused delete deleted nothing.
    cluster.client_args.clear();
    let needle = "a bearer token is required";
    refused_with(&cluster.client(&["run", "delete", &id]), 4, needle);
    let backup = secrets.path().join("backup.sqlite");
    let backup = backup.to_str().unwrap();
    refused_with(&cluster.client(&["backup", "--out", backup]), 4, needle);
    assert!(!std::path::Path::new(backup).exists());
    cluster.client_args = vec!["--token-file".into(), clients];
    let runs = json_of(&cluster.client(&["run", "list", "--json"]));
    assert_eq!(runs.as_array().unwrap().len(), 1, "{runs}");
    let listed = json_of(&cluster.client(&["workers", "--json"]));
    assert_eq!(listed.as_array().unwrap().len(), 1, "{listed}");
    assert_eq!(listed[0]["name"], "test-worker-0");
    // The worker without a token was refused and gave up, rather than retrying for ever.
    assert_ne!(cluster.worker_exit_code(intruder), Some(0));
}

#[test]
fn a_coordinator_does_not_listen_beyond_loopback_unless_told() {
    let data = temp_dir();
    let output = output_within(
        std::process::Command::new(trot_binary())
            .args(["coordinator", "--listen", "0.0.0.0:0", "--data"])
            .arg(data.path()),
        "the coordinator to refuse 0.0.0.0",
        Duration::from_secs(20),
    );
    refused_with(&output, 3, "not a loopback address");
    // The HTTP port (metrics, dashboard) follows the same rule, the gRPC port on loopback.
    let output = output_within(
        std::process::Command::new(trot_binary())
            .args(["coordinator", "--listen", "127.0.0.1:0"])
            .args(["--http-listen", "0.0.0.0:0", "--data"])
            .arg(data.path()),
        "the coordinator to refuse an HTTP port on 0.0.0.0",
        Duration::from_secs(20),
    );
    refused_with(&output, 3, "refusing to listen on 0.0.0.0:");
    // So does the probe port (health and the external scaler, plain text, no token).
    let output = output_within(
        std::process::Command::new(trot_binary())
            .args(["coordinator", "--listen", "127.0.0.1:0"])
            .args(["--probe-listen", "0.0.0.0:0", "--data"])
            .arg(data.path()),
        "the coordinator to refuse a probe port on 0.0.0.0",
        Duration::from_secs(20),
    );
    refused_with(&output, 3, "refusing to listen on 0.0.0.0:");
}

#[test]
fn unfinished_runs_are_capped() {
    let cluster = Cluster::start_with(0, &["--max-runs", "1"]);
    cluster.create_run("--evaluations 2 --candidates 2");
    let output = cluster.try_create_run("--evaluations 2 --candidates 2");
    refused_with(&output, 4, "--max-runs 1");
}

/// The files `trot certs` makes: a CA, a server certificate it signed for 127.0.0.1 and
/// localhost, and a client certificate it signed.
struct Pki {
    ca: String,
    cert: String,
    key: String,
    client_cert: String,
    client_key: String,
}

fn certificates(dir: &std::path::Path) -> Pki {
    let out = dir.join("pki");
    let output = trot(&["certs", "--out", out.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(0), "{output:?}");
    let file = |name: &str| out.join(name).to_string_lossy().into_owned();
    Pki {
        ca: file("ca.pem"),
        cert: file("server.pem"),
        key: file("server-key.pem"),
        client_cert: file("client.pem"),
        client_key: file("client-key.pem"),
    }
}

/// A coordinator serving TLS with certificates `trot certs` made in `dir`, no workers yet.
fn tls_cluster(dir: &std::path::Path) -> (Pki, Cluster) {
    let pki = certificates(dir);
    let config = coordinator()
        .args(["--tls-cert", &pki.cert, "--tls-key", &pki.key])
        .tls(ClientTls {
            ca: Some(pki.ca.clone().into()),
            ..ClientTls::default()
        });
    let cluster = Cluster::start_from(config, 0);
    (pki, cluster)
}

#[test]
fn certs_keeps_keys_and_tokens_private_and_never_replaces_them() {
    use std::os::unix::fs::PermissionsExt;
    let files = temp_dir();
    let pki = certificates(files.path());
    let out = files.path().join("pki");
    for private in [
        "ca-key.pem",
        "server-key.pem",
        "client-key.pem",
        "worker-token",
        "client-token",
    ] {
        let mode = std::fs::metadata(out.join(private))
            .unwrap()
            .permissions()
            .mode();
        assert_eq!(mode & 0o777, 0o600, "{private}: mode {mode:o}");
    }
    let tokens: Vec<String> = ["worker-token", "client-token"]
        .iter()
        .map(|t| std::fs::read_to_string(out.join(t)).unwrap())
        .collect();
    assert_ne!(tokens[0], tokens[1], "the two tokens must differ");
    assert_eq!(tokens[0].trim().len(), 64, "{}", tokens[0]);
    let ca_before = std::fs::read(&pki.ca).unwrap();
    refused_with(
        &trot(&["certs", "--out", out.to_str().unwrap()]),
        3,
        "ca.pem exists",
    );
    assert_eq!(
        std::fs::read(&pki.ca).unwrap(),
        ca_before,
        "the CA was replaced"
    );
}

#[test]
fn health_exits_0_only_while_the_coordinator_serves() {
    let files = temp_dir();
    let (pki, mut cluster) = tls_cluster(files.path());
    let health = |extra: &[&str]| {
        let mut args = vec!["health", "--coordinator", &cluster.url];
        args.extend_from_slice(extra);
        trot(&args)
    };
    let serving = health(&["--tls-ca", &pki.ca]);
    assert_eq!(serving.status.code(), Some(0), "{serving:?}");
    assert!(String::from_utf8_lossy(&serving.stdout).contains("SERVING"));
    // Without the CA its certificate cannot be verified: not healthy, as far as a probe knows.
    assert_eq!(health(&[]).status.code(), Some(1));
    let url = cluster.url.clone();
    assert_eq!(cluster.terminate_coordinator(), Some(0));
    let gone = trot(&[
        "health",
        "--coordinator",
        &url,
        "--tls-ca",
        &pki.ca,
        "--timeout",
        "2",
    ]);
    refused_with(&gone, 1, "no coordinator at");
}

#[test]
fn tls_carries_a_run_and_clients_verify_the_coordinator() {
    let files = temp_dir();
    let (pki, mut cluster) = tls_cluster(files.path());
    assert!(cluster.url.starts_with("https://"), "{}", cluster.url);
    cluster.add_worker_with(&["--tls-ca", &pki.ca]);
    cluster.client_args = vec!["--tls-ca".into(), pki.ca.clone()];
    let id = cluster.create_run(TINY_RUN);
    assert_eq!(cluster.wait_for_end(&id, PATIENCE)["state"], "succeeded");
    cluster.client_args.clear();
    // Without the CA the coordinator's certificate cannot be verified; plain text is refused.
    assert_ne!(cluster.client(&["run", "list"]).status.code(), Some(0));
    let plain = cluster.url.replace("https://", "http://");
    let output = trot(&["run", "list", "--coordinator", &plain]);
    assert_ne!(output.status.code(), Some(0));
}

#[test]
fn with_client_certificates_required_only_holders_get_in() {
    let files = temp_dir();
    let pki = certificates(files.path());
    let config = coordinator()
        .args([
            "--tls-cert",
            &pki.cert,
            "--tls-key",
            &pki.key,
            "--tls-client-ca",
            &pki.ca,
        ])
        .tls(ClientTls {
            ca: Some(pki.ca.clone().into()),
            cert: Some(pki.client_cert.clone().into()),
            key: Some(pki.client_key.clone().into()),
        });
    let mut cluster = Cluster::start_from(config, 0);
    let holder = [
        "--tls-ca",
        &pki.ca,
        "--tls-cert",
        &pki.client_cert,
        "--tls-key",
        &pki.client_key,
    ];
    cluster.add_worker_with(&holder);
    cluster.add_worker_with(&["--tls-ca", &pki.ca]);
    cluster.client_args = vec!["--tls-ca".into(), pki.ca.clone()];
    assert_ne!(cluster.client(&["run", "list"]).status.code(), Some(0));
    cluster.client_args = holder.iter().map(|a| a.to_string()).collect();
    let id = cluster.create_run(TINY_RUN);
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded");
    assert_eq!(
        run["workers"],
        serde_json::json!(["test-worker-0"]),
        "{run}"
    );
    let listed = json_of(&cluster.client(&["workers", "--json"]));
    // The worker without a certificate never got in (it keeps retrying, as for an outage).
    assert_eq!(listed.as_array().unwrap().len(), 1, "{listed}");
}
