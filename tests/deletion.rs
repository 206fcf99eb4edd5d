//! Data over time, with real coordinator and worker processes: finished runs and studies are
//! deleted (refused while they run, and a study's run on its own), from the store and from
//! every listing, across restarts; a bundle goes with the last run that used it and a shared
//! one stays; an uploaded bundle is deleted only once no run uses it, and then is gone; and `trot backup` copies a running coordinator's store into a file that a
//! coordinator restored from it serves.

use crate::support::{
    Cluster, PATIENCE, TINY_RUN, assert_refused, coordinator, finish_within, json_of, repo_root,
    restore_backup, stdout_of, stored_in, temp_dir, trot_binary, wait_for,
};
use std::path::Path;
use std::process::{Command, Output, Stdio};

/// Asserts that a client command was refused by the coordinator in the state things are in
/// (FAILED_PRECONDITION: exit code 4), with a message containing every `needle`.
fn assert_refused_now(output: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(4), "{stderr}");
    for needle in needles {
        assert!(stderr.contains(needle), "no '{needle}' in: {stderr}");
    }
}

/// The ids of the runs `trot run list --json` lists.
fn listed(cluster: &Cluster) -> Vec<String> {
    let list = json_of(&cluster.client(&["run", "list", "--json"]));
    let runs = list.as_array().expect("a list of runs");
    runs.iter()
        .map(|r| r["id"].as_str().unwrap().to_string())
        .collect()
}

/// The strings `query` selects from the store of the data folder `data`.
fn strings_in(data: &Path, query: &str) -> Vec<String> {
    let store = rusqlite::Connection::open(data.join("trot.sqlite")).expect("the store");
    let mut select = store.prepare(query).expect("a query");
    select
        .query_map([], |r| r.get(0))
        .expect("rows")
        .collect::<Result<_, _>>()
        .expect("strings")
}

#[test]
fn a_run_is_refused_deletion_until_it_ends_then_is_gone_also_after_a_restart() {
    let mut cluster = Cluster::start(0);
    let id = cluster.create_run(TINY_RUN);
    let refused = cluster.client(&["run", "delete", &id]);
    assert_refused_now(&refused, &[&id, "only a finished run can be deleted"]);
    assert!(
        listed(&cluster).contains(&id),
        "a refused delete removed the run"
    );

    cluster.add_worker();
    assert_eq!(cluster.wait_for_end(&id, PATIENCE)["state"], "succeeded");
    let kept = cluster.create_run(TINY_RUN);
    assert_ne!(stored_in(cluster.data_folder(), &id), (0, 0));
    let deleted = stdout_of(&cluster.client(&["run", "delete", &id]));
    assert_eq!(
        deleted,
        format!("deleted run {id}\n"),
        "the bundle is shared"
    );

    let gone = cluster.client(&["run", "get", &id]);
    assert_refused(&gone, &[&format!("no run with id '{id}'")]);
    assert_eq!(listed(&cluster), std::slice::from_ref(&kept));
    assert_eq!(stored_in(cluster.data_folder(), &id), (0, 0));
    let stored = format!("SELECT id FROM runs WHERE id = '{id}'");
    assert!(strings_in(cluster.data_folder(), &stored).is_empty());

    cluster.restart_coordinator();
    assert_refused(&cluster.client(&["run", "get", &id]), &[&id]);
    assert_eq!(listed(&cluster), [kept]);
    let again = cluster.client(&["run", "delete", &id]);
    assert_refused(&again, &[&format!("no run with id '{id}'")]);
}

#[test]
fn a_study_is_refused_deletion_while_it_runs_and_its_deletion_takes_every_run() {
    let mut cluster = Cluster::start(0);
    let report = temp_dir();
    let out = report.path().join("report");
    let study = Command::new(trot_binary())
        .args([
            "study",
            "split",
            "--evaluations",
            "2",
            "--candidates",
            "1,2",
        ])
        .args([
            "--seeds",
            "1",
            "--duration",
            "0.5",
            "--coordinator",
            &cluster.url,
        ])
        .arg("--out")
        .arg(&out)
        .current_dir(repo_root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starting the study");
    let data = cluster.data_folder().to_path_buf();
    let study_id = wait_for("the study to be stored", PATIENCE, || {
        strings_in(&data, "SELECT id FROM studies").pop()
    });
    let members = strings_in(&data, "SELECT run_id FROM study_runs ORDER BY config");
    assert_eq!(members.len(), 2, "{members:?}");
    let refused = cluster.client(&["study", "delete", &study_id]);
    assert_refused_now(
        &refused,
        &[&study_id, "only a finished study can be deleted"],
    );

    cluster.add_worker();
    let ended = finish_within(study, "the study", PATIENCE);
    assert!(
        ended.status.success(),
        "{}",
        String::from_utf8_lossy(&ended.stderr)
    );
    let alone = cluster.client(&["run", "delete", &members[0]]);
    assert_refused_now(
        &alone,
        &[&members[0], &format!("belongs to study {study_id}")],
    );

    let deleted = stdout_of(&cluster.client(&["study", "delete", &study_id]));
    assert!(
        deleted.starts_with(&format!(
            "deleted study {study_id} and its 2 runs: {} {}\n",
            members[0], members[1]
        )),
        "{deleted}"
    );
    assert!(deleted.contains("removed bundle"), "{deleted}");
    let gone = cluster.client(&["study", "get", &study_id]);
    assert_refused(&gone, &[&format!("no study with id '{study_id}'")]);
    for run in &members {
        assert_refused(&cluster.client(&["run", "get", run]), &[run]);
        assert_eq!(stored_in(&data, run), (0, 0));
    }
    assert!(listed(&cluster).is_empty());
    for table in ["studies", "study_runs", "runs"] {
        let rows = strings_in(
            &data,
            &format!("SELECT CAST(COUNT(*) AS TEXT) FROM {table}"),
        );
        assert_eq!(rows, ["0"], "{table}");
    }
}

/// Copies the folder `from` into `to`, files and subfolders.
fn copy_folder(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_folder(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

#[test]
fn a_bundle_goes_with_the_last_run_that_used_it_and_orphans_are_swept_on_restart() {
    let mut cluster = Cluster::start(1);
    let robots = temp_dir();
    let other = robots.path().join("trotbot-with-notes");
    copy_folder(&repo_root().join("robots/trotbot"), &other);
    // The same robot, but other bytes: a bundle of its own.
    let urdf = other.join("trotbot.urdf");
    let text = std::fs::read_to_string(&urdf).unwrap();
    let text = text.replace("</robot>", "<!-- a copy of trotbot -->\n</robot>");
    std::fs::write(&urdf, text).unwrap();
    let shared = [cluster.create_run(TINY_RUN), cluster.create_run(TINY_RUN)];
    let own = cluster.create_run(&format!("{TINY_RUN} --robot {}", other.display()));
    let mut hashes = Vec::new();
    for id in shared.iter().chain([&own]) {
        let run = cluster.wait_for_end(id, PATIENCE);
        assert_eq!(run["state"], "succeeded", "{run}");
        hashes.push(run["bundle_hash"].as_str().unwrap().to_string());
    }
    let (shared_hash, own_hash) = (hashes[0].clone(), hashes[2].clone());
    assert_eq!(hashes[1], shared_hash);
    assert_ne!(own_hash, shared_hash);
    let bundles = cluster.data_folder().join("bundles");
    assert!(bundles.join(&own_hash).is_dir() && bundles.join(&shared_hash).is_dir());

    let deleted = stdout_of(&cluster.client(&["run", "delete", &own]));
    assert!(
        deleted.contains(&format!("removed bundle {own_hash}")),
        "{deleted}"
    );
    assert!(
        !bundles.join(&own_hash).exists(),
        "the unused bundle stayed"
    );
    let deleted = stdout_of(&cluster.client(&["run", "delete", &shared[0]]));
    assert!(!deleted.contains("removed bundle"), "{deleted}");
    assert!(bundles.join(&shared_hash).is_dir(), "a bundle in use went");
    assert_eq!(cluster.run_status(&shared[1])["state"], "succeeded");

    // A bundle no stored run names (as a deletion stopped before removing it leaves one).
    let orphan = bundles.join("0".repeat(64));
    copy_folder(&bundles.join(&shared_hash), &orphan);
    cluster.restart_coordinator();
    assert!(!orphan.exists(), "the orphaned bundle was not swept");
    assert!(
        bundles.join(&shared_hash).is_dir(),
        "the sweep took a bundle in use"
    );
    // The shared bundle still serves: a new run of the same robot succeeds.
    let again = cluster.create_run(TINY_RUN);
    assert_eq!(cluster.wait_for_end(&again, PATIENCE)["state"], "succeeded");
}

#[test]
fn an_uploaded_bundle_is_refused_deletion_while_a_run_uses_it_then_is_gone() {
    let cluster = Cluster::start(1);
    let trotbot = repo_root().join("robots/trotbot");
    let trotbot = trotbot.to_str().expect("a UTF-8 path");
    let uploaded = stdout_of(&cluster.client(&["robot", "upload", trotbot]));
    let hash = uploaded
        .split_whitespace()
        .next()
        .expect("a hash")
        .to_string();
    let listed = json_of(&cluster.client(&["robot", "list", "--json"]));
    assert_eq!(listed[0]["hash"], hash.as_str(), "{listed}");
    assert_eq!(listed[0]["robot"], "trotbot", "{listed}");
    // The built-in robot's files, packed by the run's create: the same bundle.
    let run = cluster.create_run(TINY_RUN);
    let ended = cluster.wait_for_end(&run, PATIENCE);
    assert_eq!(ended["bundle_hash"], hash.as_str(), "{ended}");

    let refused = cluster.client(&["robot", "delete", &hash]);
    assert_refused_now(
        &refused,
        &[&hash, &format!("run {run}"), "delete them first"],
    );
    let bundles = cluster.data_folder().join("bundles");
    assert!(
        bundles.join(&hash).is_dir(),
        "a refused deletion removed files"
    );
    let deleted = stdout_of(&cluster.client(&["run", "delete", &run]));
    assert!(!deleted.contains("removed bundle"), "{deleted}");
    assert!(
        bundles.join(&hash).is_dir(),
        "an uploaded bundle went with its run"
    );

    let deleted = stdout_of(&cluster.client(&["robot", "delete", &hash]));
    assert!(
        deleted.contains(&format!("removed bundle {hash}")),
        "{deleted}"
    );
    assert!(
        !bundles.join(&hash).exists(),
        "the deleted bundle's files stayed"
    );
    let listed = json_of(&cluster.client(&["robot", "list", "--json"]));
    assert_eq!(listed, serde_json::json!([]));
    let again = cluster.client(&["robot", "delete", &hash]);
    assert_refused(&again, &["no uploaded bundle", &hash]);
}

#[test]
fn a_backup_taken_while_a_run_progresses_restores_to_a_coordinator_serving_its_runs() {
    let cluster = Cluster::start(1);
    let done = cluster.create_run(TINY_RUN);
    let finished = cluster.wait_for_end(&done, PATIENCE);
    let long = cluster.create_run("--evaluations 400 --candidates 1 --duration 0.5");
    cluster.wait_for_round(&long, 3);
    let files = temp_dir();
    let backup = files.path().join("trot-backup.sqlite");
    let before = cluster.run_status(&long)["round"].as_u64().unwrap();
    let said = stdout_of(&cluster.client(&["backup", "--out", backup.to_str().unwrap()]));
    let after = cluster.run_status(&long)["round"].as_u64().unwrap();
    assert!(said.starts_with("backed up 2 runs ("), "{said}");
    assert!(
        after < 400,
        "the run ended before the backup was done: {after}"
    );

    let written = std::fs::read(&backup).unwrap();
    let again = cluster.client(&["backup", "--out", backup.to_str().unwrap()]);
    assert_refused(&again, &["exists", "--force"]);
    assert_eq!(
        std::fs::read(&backup).unwrap(),
        written,
        "a refused backup wrote"
    );
    let leftovers: Vec<_> = std::fs::read_dir(files.path()).unwrap().collect();
    assert_eq!(leftovers.len(), 1, "files beside the backup: {leftovers:?}");
    assert!(
        !cluster
            .data_folder()
            .join("snapshots")
            .read_dir()
            .unwrap()
            .any(|_| true)
    );

    // Restored into a data folder beside the bundles (copied as files: docs/store.md).
    let restored = files.path().join("restored");
    restore_backup(&backup, &restored);
    let (evaluations, rounds) = stored_in(&restored, &long);
    assert_eq!(evaluations, rounds, "the copy holds part of a round");
    assert!(
        (before + 1..=after + 1).contains(&rounds),
        "the copy holds {rounds} rounds of {long}: it was taken between rounds {before} and \
         {after}"
    );
    copy_folder(
        &cluster.data_folder().join("bundles"),
        &restored.join("bundles"),
    );
    let copy = Cluster::start_from(coordinator().data(&restored), 0);
    let served = copy.run_status(&done);
    assert_eq!(served["rounds"], finished["rounds"]);
    assert_eq!(served["best_gait"], finished["best_gait"]);
    assert_eq!(served["state"], "succeeded");
    let resumed = copy.run_status(&long);
    assert_eq!(resumed["round"].as_u64().unwrap() + 1, rounds, "{resumed}");
    assert_ne!(resumed["state"], "failed", "{resumed}");

    let forced = cluster.client(&["backup", "--out", backup.to_str().unwrap(), "--force"]);
    assert!(stdout_of(&forced).starts_with("backed up 2 runs ("));
    assert_ne!(
        std::fs::read(&backup).unwrap(),
        written,
        "--force kept the old backup"
    );
}
