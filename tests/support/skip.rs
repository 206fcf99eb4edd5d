//! The one rule for a test that needs what a machine may lack (the paper's robot in ../shared,
//! Docker, Slurm, root, a venv, a tool): on a developer's machine it says so and skips; under
//! CI, whose setup scripts install all of it first (.ci/run), it fails instead, so that a
//! missing service can never pass for a green run.
//!
//! The worker's integration tests (worker/tests/common) include this very file, so that both
//! test crates follow one rule; it therefore uses nothing of the rest of tests/support.

use std::fmt::Display;
use std::io::Write;

/// The variable naming a file to which every skip appends a line (.ci/run sets it, and counts
/// the lines at its end).
const SKIPS_FILE: &str = "TROT_TEST_SKIPS";

/// Whether this process runs under CI: `CI` set to anything but empty, `0` or `false` (CI
/// runners set `CI=true`; .ci/run exports `CI=1`).
pub fn under_ci() -> bool {
    means_ci(std::env::var_os("CI").as_deref())
}

/// Whether a value of `CI` means CI.
fn means_ci(value: Option<&std::ffi::OsStr>) -> bool {
    value.is_some_and(|value| {
        let value = value.to_string_lossy().trim().to_ascii_lowercase();
        !matches!(value.as_str(), "" | "0" | "false")
    })
}

/// Whether the test may go on: `available`. If not, the test skips ([`skip`]), saying it needs
/// `needs`; under CI it fails.
pub fn skip_unless(available: bool, needs: impl Display) -> bool {
    if !available {
        skip(needs);
    }
    available
}

/// Skips the calling test, which needs `needs`: a line `skipped: TEST: needs NEEDS` on stderr
/// (past the test harness's capture, so that it shows for a passing test too) and in the file
/// `TROT_TEST_SKIPS` names, if set. Under CI it panics with that reason instead of returning.
pub fn skip(needs: impl Display) {
    let line = format!("skipped: {}: needs {needs}", test_name());
    record(&line);
    assert!(
        !under_ci(),
        "{line}; under CI (CI={}) no test may skip",
        std::env::var("CI").unwrap_or_default()
    );
    // Straight to stderr: the harness captures only print! and eprint!.
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// The running test's name: libtest names each test's thread after it.
fn test_name() -> String {
    std::thread::current()
        .name()
        .unwrap_or("a test outside the test harness")
        .to_string()
}

/// Appends `line` to the file `TROT_TEST_SKIPS` names, if it names one.
fn record(line: &str) {
    let Some(path) = std::env::var_os(SKIPS_FILE) else {
        return;
    };
    let appended = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .and_then(|mut file| writeln!(file, "{line}"));
    if let Err(error) = appended {
        panic!(
            "recording a skip in {} ({SKIPS_FILE}): {error}",
            std::path::Path::new(&path).display()
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::process::Command;

    /// Set for the probe's process alone, by the test that runs it.
    const PROBE: &str = "TROT_TEST_SKIP_PROBE";

    #[test]
    fn ci_is_any_value_of_the_variable_but_empty_0_or_false() {
        let ci = |value: Option<&str>| means_ci(value.map(std::ffi::OsStr::new));
        for value in ["1", "true", "TRUE", "yes", "woodpecker"] {
            assert!(ci(Some(value)), "{value}");
        }
        for value in [None, Some(""), Some("0"), Some("false"), Some(" False ")] {
            assert!(!ci(value), "{value:?}");
        }
    }

    /// This test binary's name for the probe below (its module path without the crate).
    fn probe_name() -> String {
        let module = module_path!();
        let within = module.split_once("::").map_or(module, |(_, rest)| rest);
        format!("{within}::probe")
    }

    /// Runs the probe in a process of its own, with `CI` set to `ci`.
    fn probe_under(ci: &str) -> std::process::Output {
        Command::new(std::env::current_exe().expect("this test binary"))
            .args([&probe_name(), "--exact", "--ignored", "--test-threads=1"])
            .env("CI", ci)
            .env(PROBE, "1")
            .env_remove(SKIPS_FILE)
            .output()
            .expect("running the probe")
    }

    #[test]
    fn a_test_that_skips_passes_saying_so_but_fails_under_ci() {
        let here = probe_under("0");
        let said = String::from_utf8_lossy(&here.stderr);
        assert!(here.status.success(), "{here:?}");
        let line = format!("skipped: {}: needs nothing but the probe", probe_name());
        assert!(said.contains(&line), "no {line:?} in: {said}");

        let ci = probe_under("true");
        let said = String::from_utf8_lossy(&ci.stdout);
        assert!(!ci.status.success(), "the probe passed under CI: {ci:?}");
        assert!(
            said.contains("under CI (CI=true) no test may skip"),
            "{said}"
        );
    }

    /// Skips when [`PROBE`] is set (by the test above, in a process of its own); ignored
    /// otherwise.
    #[test]
    #[ignore = "run by a_test_that_skips_passes_saying_so_but_fails_under_ci"]
    fn probe() {
        if std::env::var_os(PROBE).is_some() {
            skip("nothing but the probe");
        }
    }
}
