//! A coordinator refuses a store it could not write to, at start and naming the folder or
//! file, rather than failing at its first commit, and a data folder another coordinator is
//! using; and the refusal leaves the store intact. Without `--data` its store goes to the
//! user's data folder, or to a `./trot-data` its working folder already holds, with a warning.
//! (Corrupt, foreign and newer stores are refused in the store's unit tests.)
//!
//! Permissions do not bind root, so when the tests run as root the refused coordinator runs
//! as the unprivileged user `nobody` through `setpriv` (util-linux); without it the test
//! skips, saying so (under CI it fails).

use crate::support::{Cluster, PATIENCE, output_within, skip_unless, trot_binary, wait_until};
use std::os::unix::fs::PermissionsExt;
use std::path::Path;
use std::process::{Command, Output};

/// How long a coordinator may take to refuse its data folder (one that takes longer serves).
const REFUSAL: std::time::Duration = std::time::Duration::from_secs(20);

/// `trot` run as a user whom the permissions bind: this user, or `nobody` if this is root.
/// None if root cannot switch to `nobody` here (no setpriv, or the binary is out of reach).
fn unprivileged_trot() -> Option<Command> {
    use std::os::unix::fs::MetadataExt;
    let root = std::fs::metadata("/proc/self").is_ok_and(|m| m.uid() == 0);
    if !root {
        return Some(Command::new(trot_binary()));
    }
    let command = || {
        let mut command = Command::new("setpriv");
        command
            .args(["--reuid=65534", "--regid=65534", "--clear-groups", "--"])
            .arg(trot_binary());
        command
    };
    let usable = command()
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    usable.then(command)
}

fn coordinator_on(mut trot: Command, data: &Path) -> Output {
    trot.args(["coordinator", "--listen", "127.0.0.1:0", "--data"])
        .arg(data);
    output_within(&mut trot, "the coordinator to be refused", REFUSAL)
}

fn chmod(path: &Path, mode: u32) {
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode)).unwrap();
}

fn assert_refused(output: &Output, needle: &str) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_ne!(output.status.code(), Some(0), "{stderr}");
    assert!(stderr.contains(needle), "no '{needle}' in {stderr}");
}

#[test]
fn a_data_folder_or_store_it_cannot_write_is_refused_and_left_intact() {
    if !skip_unless(
        unprivileged_trot().is_some(),
        "a user whom permissions bind: running as root, setpriv (util-linux) to run trot as nobody",
    ) {
        return;
    }
    let mut cluster = Cluster::start(0);
    let id = cluster.create_run("--evaluations 2 --candidates 2");
    assert_eq!(cluster.terminate_coordinator(), Some(0));
    let data = cluster.data_folder().to_path_buf();
    let store = data.join("trot.sqlite");
    let before = std::fs::read(&store).unwrap();
    // Everyone may read and enter, nobody but root may write.
    chmod(&data, 0o755);
    chmod(&store, 0o644);

    let output = coordinator_on(unprivileged_trot().unwrap(), &data);
    assert_refused(&output, "is not writable");
    assert_refused(&output, &data.display().to_string());

    // A writable folder with a read-only store: SQLite would open it read-only.
    chmod(&data, 0o777);
    let output = coordinator_on(unprivileged_trot().unwrap(), &data);
    assert_refused(&output, "trot.sqlite is read-only");

    assert_eq!(std::fs::read(&store).unwrap(), before, "the store changed");
    chmod(&data, 0o755);
    cluster.restart_coordinator();
    let run = crate::support::json_of(&cluster.client(&["run", "get", &id, "--json"]));
    assert_eq!(run["state"], "running", "{run}");
}

#[test]
fn a_data_folder_in_use_by_another_coordinator_is_refused() {
    let cluster = Cluster::start(0);
    let id = cluster.create_run("--evaluations 2 --candidates 2");
    let output = coordinator_on(Command::new(trot_binary()), cluster.data_folder());
    assert_refused(&output, "another coordinator is using the data folder");
    // The first one is unharmed.
    let run = crate::support::json_of(&cluster.client(&["run", "get", &id, "--json"]));
    assert_eq!(run["id"], id.as_str());
}

/// Starts `trot coordinator` without `--data` in `working` (its working folder) with HOME and
/// XDG_DATA_HOME under `user`; returns its stderr once its store is open (it has written its
/// listen file) and it has been stopped.
fn coordinator_without_data(working: &Path, user: &Path) -> String {
    let listen_file = user.join("listen");
    let mut child = Command::new(trot_binary())
        .args(["coordinator", "--listen", "127.0.0.1:0", "--listen-file"])
        .arg(&listen_file)
        .current_dir(working)
        .env("HOME", user.join("home"))
        .env("XDG_DATA_HOME", user.join("xdg"))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("starting trot coordinator");
    wait_until("the coordinator to be ready", PATIENCE, || {
        listen_file.exists() || child.try_wait().unwrap().is_some()
    });
    child.kill().ok();
    let output = child.wait_with_output().unwrap();
    assert!(listen_file.exists(), "the coordinator exited: {output:?}");
    String::from_utf8_lossy(&output.stderr).into_owned()
}

#[test]
fn without_data_the_store_goes_to_the_user_s_data_folder_not_the_working_folder() {
    let user = crate::support::temp_dir();
    let working = crate::support::temp_dir();
    let stderr = coordinator_without_data(working.path(), user.path());
    assert!(
        user.path().join("xdg/trot/trot.sqlite").is_file(),
        "no store in XDG_DATA_HOME/trot: {stderr}"
    );
    assert_eq!(
        std::fs::read_dir(working.path()).unwrap().count(),
        0,
        "the working folder was written to"
    );
    assert!(!stderr.contains("warning"), "{stderr}");
}

#[test]
fn without_data_a_trot_data_in_the_working_folder_is_used_with_a_warning() {
    let user = crate::support::temp_dir();
    let working = crate::support::temp_dir();
    std::fs::create_dir(working.path().join("trot-data")).unwrap();
    let stderr = coordinator_without_data(working.path(), user.path());
    assert!(
        working.path().join("trot-data/trot.sqlite").is_file(),
        "the store is not in ./trot-data: {stderr}"
    );
    assert!(
        !user.path().join("xdg/trot").exists(),
        "a second store was made"
    );
    let xdg = user.path().join("xdg/trot");
    for needle in ["warning: using ./trot-data", &xdg.display().to_string()] {
        assert!(stderr.contains(needle), "no '{needle}' in {stderr}");
    }
}
