//! deploy/systemd/'s units: `systemd-analyze verify` accepts them without a warning (an
//! unknown or misspelt key is only a warning to systemd, so any output fails here), every
//! flag their ExecStart passes is one `trot` has, each loads only the secrets its service
//! needs and reads an environment file, the coordinator serves its HTTP port, stopping drains
//! (SIGTERM, a stop timeout longer than the drain's grace) and the hardening options are
//! there. Without
//! systemd-analyze the verify test skips, saying so (under CI, which has it, it fails).

use crate::support::{repo_root, skip_unless, temp_dir, trot, trot_binary};
use std::collections::HashMap;
use std::process::Command;

const UNITS: [&str; 2] = ["trot-coordinator.service", "trot-worker@.service"];
const HARDENING: [&str; 6] = [
    "NoNewPrivileges=yes",
    "ProtectSystem=strict",
    "ProtectHome=yes",
    "PrivateTmp=yes",
    "DynamicUser=yes",
    "CapabilityBoundingSet=",
];

fn unit_text(name: &str) -> String {
    std::fs::read_to_string(repo_root().join("deploy/systemd").join(name)).unwrap()
}

/// The unit's `Key=value` lines (continuations joined), without comments.
fn keys(text: &str) -> Vec<(String, String)> {
    let joined = text.replace("\\\n", " ");
    joined
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('['))
        .filter_map(|l| l.split_once('='))
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .collect()
}

#[test]
fn systemd_accepts_the_units_without_a_warning() {
    let probe = Command::new("systemd-analyze").arg("--version").output();
    if !skip_unless(
        probe.is_ok_and(|p| p.status.success()),
        "systemd-analyze (systemd's package)",
    ) {
        return;
    }
    let folder = temp_dir();
    let mut paths = Vec::new();
    for unit in UNITS {
        // The one change: the binary where this test's build is, since verify checks it exists.
        let text = unit_text(unit).replace("/usr/local/bin/trot", trot_binary().to_str().unwrap());
        let path = folder.path().join(unit);
        std::fs::write(&path, text).unwrap();
        paths.push(path);
    }
    let output = Command::new("systemd-analyze")
        .arg("verify")
        .args(&paths)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{said}");
    assert!(said.trim().is_empty(), "systemd-analyze warned: {said}");
}

#[test]
fn every_flag_the_units_pass_is_one_trot_has() {
    for unit in UNITS {
        let keys: HashMap<String, String> = keys(&unit_text(unit)).into_iter().collect();
        let exec = &keys["ExecStart"];
        let mut words = exec.split_whitespace();
        assert_eq!(words.next(), Some("/usr/local/bin/trot"), "{unit}");
        let command = words.next().unwrap();
        let help = String::from_utf8(trot(&[command, "--help"]).stdout).unwrap();
        for flag in exec.split_whitespace().filter(|w| w.starts_with("--")) {
            assert!(
                help.contains(flag),
                "{unit}: `trot {command}` has no {flag}"
            );
        }
    }
}

#[test]
fn the_units_drain_on_stop_and_are_hardened() {
    for unit in UNITS {
        let text = unit_text(unit);
        let keys: HashMap<String, String> = keys(&text).into_iter().collect();
        assert_eq!(keys["KillSignal"], "SIGTERM", "{unit}");
        let grace: f64 = keys["ExecStart"]
            .split("--grace ")
            .nth(1)
            .and_then(|rest| rest.split_whitespace().next())
            .and_then(|g| g.parse().ok())
            .unwrap_or_else(|| panic!("{unit}: no --grace"));
        let timeout: f64 = keys["TimeoutStopSec"].parse().unwrap();
        assert!(
            timeout > grace,
            "{unit}: TimeoutStopSec {timeout} <= --grace {grace}"
        );
        assert_eq!(keys["Restart"], "on-failure", "{unit}");
        for option in HARDENING {
            assert!(text.lines().any(|l| l == option), "{unit}: no {option}");
        }
    }
}

#[test]
fn each_unit_loads_only_its_secrets_reads_an_environment_file_and_the_coordinator_serves_http() {
    for (unit, secrets, environment) in [
        (
            "trot-coordinator.service",
            &[
                "server.pem",
                "server-key.pem",
                "worker-token",
                "client-token",
            ][..],
            "-/etc/trot/coordinator.env",
        ),
        (
            "trot-worker@.service",
            &["ca.pem", "worker-token"][..],
            "/etc/trot/worker.env",
        ),
    ] {
        let keys = keys(&unit_text(unit));
        let loaded: Vec<String> = keys
            .iter()
            .filter(|(k, _)| k == "LoadCredential")
            .map(|(_, v)| v.clone())
            .collect();
        let expected: Vec<String> = secrets
            .iter()
            .map(|name| format!("{name}:/etc/trot/{name}"))
            .collect();
        assert_eq!(loaded, expected, "{unit}");
        let files: Vec<&str> = keys
            .iter()
            .filter(|(k, _)| k == "EnvironmentFile")
            .map(|(_, v)| v.as_str())
            .collect();
        assert_eq!(files, [environment], "{unit}");
    }
    let keys: HashMap<String, String> = keys(&unit_text(UNITS[0])).into_iter().collect();
    let exec = &keys["ExecStart"];
    assert!(
        exec.contains("--http-listen ${TROT_HTTP_LISTEN}") && exec.contains("--tls-cert "),
        "{exec}"
    );
    assert!(
        keys["Environment"].contains("TROT_HTTP_LISTEN=0.0.0.0:9090"),
        "{}",
        keys["Environment"]
    );
}
