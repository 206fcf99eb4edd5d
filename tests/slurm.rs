//! deploy/slurm/ for real: trot.sbatch submitted to a Slurm cluster on this machine (slurmctld
//! and slurmd on one node, started by deploy/slurm/ci-setup.sh), running the `trot` under test.
//! A submitted study finishes, its report written, and submitting it again finds it done; a
//! job's worker has the job's --cpus-per-task as its slots, and its coordinator's HTTP port
//! serves metrics with the job's CA and client token (read with curl). A job sent USR1 mid-study (as
//! `--signal=B:USR1@...` does before a time limit) drains its workers, copies its store to the
//! job folder and exits 75 (FAILED, to Slurm); submitted again it resumes from that copy and
//! its runs end equal to their twins on an undisturbed local cluster, each evaluation stored
//! once; so do those of a job requeued mid-study (SIGTERM to all its processes, then a
//! restart). Skips, saying so, without Slurm (under CI, which has it, fails). Without Slurm
//! too: `trot store` copies a running coordinator's folder and refuses what it cannot copy.

use crate::support::{
    Cluster, Ended, JobFolder, PATIENCE, assert_equal_to_twins, assert_refused, coordinator,
    curl_get, have, json_of, requeue, restore_backup, signal_batch_shell, slurm_available,
    temp_dir, trot, undisturbed, wait_for,
};
use std::path::Path;
use std::time::Instant;
use tempfile::TempDir;

/// A study of two runs, short enough for the tests (the brief's budget).
const STUDY: &str = "split --evaluations 24 --candidates 1,4 --seeds 1 --duration 10";
/// A longer one, so that a signal finds it running; and its runs, as `trot run create` takes
/// them.
const LONGER: &str = "split --evaluations 48 --candidates 1,4 --seeds 1 --duration 10";
const LONGER_RUNS: [&str; 2] = [
    "--evaluations 48 --candidates 1 --seed 1 --duration 10",
    "--evaluations 48 --candidates 4 --seed 1 --duration 10",
];
/// The evaluations of LONGER: each run's initial gait and its budget.
const LONGER_EVALUATIONS: u64 = 2 * (1 + 48);

/// How long a job may take, queued behind the other test's included.
const JOB_PATIENCE: std::time::Duration = std::time::Duration::from_secs(300);

#[test]
fn a_study_submitted_with_sbatch_finishes_writes_its_report_and_is_not_run_again() {
    if !slurm_available() {
        return;
    }
    let scratch = temp_dir();
    let job = JobFolder::new(scratch.path().join("job"));
    let id = job.submit(STUDY, 2);
    let ended = job.wait_for_end(&id, JOB_PATIENCE);
    assert_eq!(
        (ended.state.as_str(), ended.exit_code.as_str()),
        ("COMPLETED", "0:0"),
        "{}",
        ended.output
    );
    for file in ["report.md", "runs.csv", "rounds.csv", "summary.json"] {
        assert!(
            job.report().join(file).exists(),
            "no {file}: {}",
            ended.output
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(job.report().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["workers"], 1, "one worker on one node: {summary}");
    assert_eq!(
        runs_column(&job.backup(), "state"),
        ["RUN_STATE_SUCCEEDED"; 2],
        "the backed-up store"
    );

    let again = job.submit(STUDY, 2);
    let ended = job.wait_for_end(&again, JOB_PATIENCE);
    assert_eq!(ended.exit_code, "0:0", "{}", ended.output);
    assert!(
        ended.output.contains("the study is done") && !ended.output.contains("coordinator ready"),
        "{}",
        ended.output
    );
}

/// The text column `column` of every run in the store of the data folder `data`.
fn runs_column(data: &Path, column: &str) -> Vec<String> {
    rusqlite::Connection::open(data.join("trot.sqlite"))
        .unwrap()
        .prepare(&format!("SELECT {column} FROM runs ORDER BY rowid"))
        .unwrap()
        .query_map([], |r| r.get(0))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap()
}

/// A job of LONGER on a new job folder (in a scratch folder), once its coordinator has 10 of
/// its study's evaluations and the study still runs, its worker's slots asserted to be the
/// job's --cpus-per-task: the scratch folder, the job folder, the job's id and the study's.
fn a_job_mid_study() -> (TempDir, JobFolder, String, String) {
    let scratch = temp_dir();
    let job = JobFolder::new(scratch.path().join("job"));
    // One CPU per task, where a worker left to its default would take the machine's cores.
    let id = job.submit(LONGER, 1);
    let url = job.coordinator_url(&id, JOB_PATIENCE);
    let study = wait_for("the study on the job's coordinator", PATIENCE, || {
        let listed = String::from_utf8(job.client(&url, &["study", "list"]).stdout).ok()?;
        let line = listed.lines().nth(1)?;
        Some(line.split_whitespace().next()?.to_string())
    });
    let status = wait_for("10 of the study's evaluations", PATIENCE, || {
        let status = job.answer(&url, &["study", "get", &study, "--json"])?;
        (status["evaluations_done"].as_u64()? >= 10).then_some(status)
    });
    assert_eq!(status["state"], "running", "interrupted too late: {status}");
    let workers = job
        .answer(&url, &["workers", "--json"])
        .expect("the job's workers");
    assert_eq!(
        workers[0]["slots"], 1,
        "the worker's slots are not --cpus-per-task: {workers}"
    );
    let http = std::fs::read_to_string(job.path.join("http")).expect("the job's HTTP URL");
    let token = std::fs::read_to_string(job.cert("client-token")).unwrap();
    let metrics = format!("{}/metrics", http.trim());
    let (code, body) = curl_get(&metrics, Some(token.trim()), Some(&job.cert("ca.pem")));
    assert_eq!(code, 200, "{metrics}: {body}");
    assert!(
        body.contains("# TYPE trot_workers_connected gauge"),
        "{body}"
    );
    (scratch, job, id, study)
}

/// Asserts that the job's final copy of its store opens as a data folder whose runs of
/// `study` (of LONGER) ended equal to their undisturbed twins, each evaluation stored once.
fn assert_copy_equal_to_twins(job: &JobFolder, scratch: &Path, study: &str) {
    let data = scratch.join("restored");
    restore_backup(&job.backup(), &data);
    let cluster = Cluster::start_from(coordinator().data(&data), 0);
    let runs: Vec<serde_json::Value> = json_of(&cluster.client(&["study", "get", study, "--json"]))
        ["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| cluster.run_status(r["id"].as_str().unwrap()))
        .collect();
    let twins = undisturbed(&LONGER_RUNS);
    let stored = assert_equal_to_twins(&runs, &twins, &data);
    eprintln!(
        "runs equal to their twins: {} of {}; evaluations stored {stored} of {LONGER_EVALUATIONS} \
         (lost: {})",
        runs.len(),
        twins.len(),
        LONGER_EVALUATIONS - stored
    );
}

/// Asserts that job `id` ended completed, having resumed `study`, and wrote the report.
fn assert_resumed_to_the_end(job: &JobFolder, id: &str, study: &str) -> Ended {
    let ended = job.wait_for_end(id, JOB_PATIENCE);
    assert_eq!(
        (ended.state.as_str(), ended.exit_code.as_str()),
        ("COMPLETED", "0:0"),
        "{}",
        ended.output
    );
    assert!(
        ended.output.contains(&format!("resuming study {study}")),
        "{}",
        ended.output
    );
    assert!(job.report().join("report.md").exists(), "{}", ended.output);
    ended
}

#[test]
fn a_job_sent_usr1_mid_study_drains_and_its_resubmission_ends_equal_to_its_twins() {
    if !slurm_available() || !have("curl", "Debian's curl package") {
        return;
    }
    let (scratch, job, first, study) = a_job_mid_study();

    let signalled = Instant::now();
    signal_batch_shell(&first, "USR1");
    let ended = job.wait_for_end(&first, JOB_PATIENCE);
    let to_end = signalled.elapsed();
    // Drained, which Slurm can only call FAILED (deploy/slurm/README.md says so).
    assert_eq!(
        (ended.state.as_str(), ended.exit_code.as_str()),
        ("FAILED", "75:0"),
        "not drained: {}",
        ended.output
    );
    let drained = ended
        .output
        .lines()
        .find_map(|l| {
            l.split_once("workers drained in ")?
                .1
                .strip_suffix(" after USR1")
        })
        .unwrap_or_else(|| panic!("no drain in: {}", ended.output));
    assert!(drained.ends_with("(exit status 0)"), "{drained}");
    eprintln!(
        "Slurm USR1 to the workers' exit: {drained} (the job script's measure); to the job's \
         end: {:.2} s",
        to_end.as_secs_f64()
    );
    assert!(!job.report().exists(), "a report before the study's end");
    let stored_mid_study = rusqlite::Connection::open(job.backup().join("trot.sqlite"))
        .unwrap()
        .query_row("SELECT COUNT(*) FROM evaluations", [], |r| {
            r.get::<_, i64>(0)
        })
        .unwrap() as u64;
    assert!(
        (10..LONGER_EVALUATIONS).contains(&stored_mid_study),
        "the copy holds {stored_mid_study} evaluations"
    );

    let second = job.submit(LONGER, 1);
    assert_resumed_to_the_end(&job, &second, &study);
    assert_copy_equal_to_twins(&job, scratch.path(), &study);
}

#[test]
fn a_job_requeued_mid_study_resumes_from_its_copy_and_ends_equal_to_its_twins() {
    if !slurm_available() || !have("curl", "Debian's curl package") {
        return;
    }
    let (scratch, job, id, study) = a_job_mid_study();
    // Slurm sends SIGTERM to every process of the job, then starts it again on its own.
    requeue(&id);
    let ended = assert_resumed_to_the_end(&job, &id, &study);
    for said in ["TERM: draining the workers", "(restart 1)", "restored "] {
        assert!(
            ended.output.contains(said),
            "no {said:?} in: {}",
            ended.output
        );
    }
    assert_copy_equal_to_twins(&job, scratch.path(), &study);
}

#[test]
fn trot_store_copies_a_running_coordinators_folder_and_refuses_what_it_cannot_copy() {
    let scratch = temp_dir();
    let path = |name: &str| scratch.path().join(name).to_string_lossy().into_owned();
    let empty = path("empty");
    std::fs::create_dir(&empty).unwrap();
    let output = trot(&["store", "backup", "--data", &empty, "--to", &path("copy")]);
    assert_refused(&output, &["holds no store", &empty]);
    assert!(!scratch.path().join("copy/trot.sqlite").exists());

    let cluster = Cluster::start(0);
    let run = cluster.create_run("--evaluations 2 --candidates 2 --duration 1");
    let data = cluster.data_folder().to_string_lossy().into_owned();
    let output = trot(&["store", "backup", "--data", &data, "--to", &path("copy")]);
    assert!(output.status.success(), "{output:?}");
    let output = trot(&["store", "restore", "--from", &path("copy"), "--data", &data]);
    assert_refused(&output, &["another coordinator is using", &data]);

    restore_backup(
        scratch.path().join("copy").as_path(),
        scratch.path().join("restored").as_path(),
    );
    assert_eq!(runs_column(&scratch.path().join("restored"), "id"), [run]);
    let output = trot(&[
        "store",
        "restore",
        "--from",
        &path("copy"),
        "--data",
        &path("restored"),
    ]);
    assert_refused(&output, &["already holds a store", &path("restored")]);
}
