//! Clean stops, with real processes: a coordinator SIGTERMed while two workers are busy exits 0
//! within its grace and, started again on its folder, ends its run as its undisturbed twin
//! did; a busy worker told to stop (SIGTERM, or SIGUSR1 as Slurm sends it before a time limit)
//! exits 0 after finishing its episode within its grace, or hands the episode back when the
//! grace is shorter, and either way the run ends as its twin with no task issued twice. And a
//! worker keeps sending heartbeats while it fetches a robot and builds its model (the paper's
//! robot with a body mesh that takes seconds to build), so it keeps its leases meanwhile.

use crate::support::{
    Cluster, PATIENCE, counts_of, paper_robot, repo_root, results_of, temp_dir, undisturbed,
    wait_for, worker_name,
};
use std::path::{Path, PathBuf};
use std::time::Duration;
use trot_harness::Signal;

/// Short episodes on two busy workers.
const SPEC: &str = "--evaluations 120 --candidates 4 --seed 9 --duration 5";

/// One candidate a round, of episodes that take a second or two to simulate.
const LONG: &str = "--evaluations 3 --candidates 1 --seed 4 --duration 150";

/// The coordinator's grace in the test.
const GRACE: Duration = Duration::from_secs(3);
/// What a stop may take beyond its grace: 1 s for work still in progress on the runtime, and
/// slack for a loaded machine.
const MARGIN: Duration = Duration::from_secs(2);

#[test]
fn a_coordinator_sigtermed_with_busy_workers_exits_0_within_its_grace_and_resumes_to_the_same_result()
 {
    let undisturbed = undisturbed(&[SPEC]).remove(0);
    let grace = GRACE.as_secs().to_string();
    let mut cluster = Cluster::start_with(2, &["--grace", &grace]);
    let id = cluster.create_run(SPEC);
    cluster.wait_for_round(&id, 3);
    let (code, took) = cluster.terminate_coordinator_within(GRACE + MARGIN);
    assert_eq!(code, Some(0), "the coordinator's exit after SIGTERM");
    println!(
        "coordinator with 2 busy workers: SIGTERM to exit {:.0} ms",
        took.as_secs_f64() * 1e3
    );

    // The workers dial again by themselves: the run can only end through them.
    cluster.restart_coordinator();
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(results_of(&run), results_of(&undisturbed));
    assert_eq!(cluster.stored(&id), counts_of(&undisturbed));
}

#[test]
fn a_busy_worker_sigtermed_finishes_its_episode_within_its_grace_then_exits_0() {
    let (cluster, id, before) = stop_worker_mid_episode(Signal::Term, Duration::from_secs(30));
    // Its episode's result was sent and committed: one more evaluation than when it stopped.
    assert_eq!(cluster.stored_by(&id, &worker_name(0)), before + 1);
}

#[test]
fn a_busy_worker_sigusr1ed_with_a_grace_shorter_than_its_episode_hands_it_back_then_exits_0() {
    let (cluster, id, before) = stop_worker_mid_episode(Signal::Usr1, Duration::from_millis(50));
    // Its episode went to the other worker: nothing more from it after the signal.
    assert_eq!(cluster.stored_by(&id, &worker_name(0)), before);
}

/// Runs LONG on worker 0 (its grace `grace`) alone; once it has just taken a new task, stops
/// it with `signal` and asserts that it exits 0 within its grace. Then a second worker finishes the run,
/// which must end as its undisturbed twin with no task issued twice (a task handed back is no
/// fault and no attempt). Returns the cluster, the run and the evaluations worker 0 had done
/// when it was stopped.
fn stop_worker_mid_episode(signal: Signal, grace: Duration) -> (Cluster, String, u64) {
    let undisturbed = undisturbed(&[LONG]).remove(0);
    let mut cluster = Cluster::start(0);
    cluster.add_worker_with(&["--grace", &grace.as_secs_f64().to_string()]);
    let id = cluster.create_run(LONG);
    // The moment its count of evaluations goes up, it has just taken the next task, whose
    // episode takes far longer than it takes to send the signal.
    let evaluations = |cluster: &Cluster| {
        let workers = cluster.workers();
        workers
            .first()
            .map(|w| w["evaluations"].as_u64().unwrap_or(0))
    };
    let before = wait_for("worker 0 to finish round 0", PATIENCE, || {
        evaluations(&cluster).filter(|&done| done >= 1)
    });
    let (code, took) = cluster.stop_worker_within(0, signal, grace + MARGIN);
    assert_eq!(code, Some(0), "worker 0's exit after {signal}");
    println!(
        "busy worker, grace {grace:?}: {signal} to exit {:.0} ms",
        took.as_secs_f64() * 1e3
    );

    cluster.add_worker();
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(results_of(&run), results_of(&undisturbed));
    assert_eq!(cluster.stored(&id), counts_of(&undisturbed));
    assert_eq!(cluster.reissued(&id), 0, "tasks issued more than once");
    (cluster, id, before)
}

#[test]
fn heartbeats_go_on_while_a_worker_fetches_a_robot_and_builds_its_model() {
    if paper_robot().is_none() {
        return;
    }
    let folder = temp_dir();
    let robot = slow_robot(folder.path());
    // Its model takes seconds to build, longer than this lease: a worker silent meanwhile
    // loses its task to the other worker, and the task is issued twice.
    let cluster = Cluster::start_with(2, &["--lease-timeout", "1"]);
    let robot = robot.to_str().expect("a UTF-8 path");
    let id = cluster.create_run(&format!(
        "--robot {robot} --evaluations 2 --candidates 1 --duration 0.5"
    ));
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(cluster.reissued(&id), 0, "tasks issued more than once");
}

/// The paper's robot, written into `folder`, with its body's collision mesh replaced by one
/// of 400,000 random triangles (20 MB) within the body's bounds, whose hull takes seconds to
/// build; returns the robot's folder.
fn slow_robot(folder: &Path) -> PathBuf {
    const BODY: &str = "base-combined-v1.stl";
    let paper = repo_root().join("../shared/robots/urdf-assembly");
    let meshes = folder.join("meshes");
    std::fs::create_dir(&meshes).unwrap();
    for entry in std::fs::read_dir(paper.join("meshes")).unwrap() {
        let path = entry.unwrap().path();
        if !path.ends_with(BODY) {
            std::fs::copy(&path, meshes.join(path.file_name().unwrap())).unwrap();
        }
    }
    std::fs::copy(
        paper.join("urdf-assembly.urdf"),
        folder.join("urdf-assembly.urdf"),
    )
    .unwrap();
    let manifest = std::fs::read_to_string(repo_root().join("robots/urdf-assembly/robot.toml"))
        .unwrap()
        .lines()
        .map(|line| match line.starts_with("urdf = ") {
            true => "urdf = \"urdf-assembly.urdf\"".to_string(),
            false => line.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(folder.join("robot.toml"), manifest).unwrap();
    std::fs::write(meshes.join(BODY), random_stl(400_000, [100.0, 25.0, 150.0])).unwrap();
    folder.to_path_buf()
}

/// A binary STL of `triangles` triangles whose corners are drawn uniformly (from a fixed
/// xorshift sequence) in the box of half-extents `half` (mm, as the paper's meshes are).
fn random_stl(triangles: u32, half: [f32; 3]) -> Vec<u8> {
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut uniform = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
    };
    let mut stl = vec![0; 80];
    stl.extend(triangles.to_le_bytes());
    for _ in 0..triangles {
        stl.extend([0u8; 12]); // the normal, unused
        for _ in 0..3 {
            for h in half {
                stl.extend((uniform() * h).to_le_bytes());
            }
        }
        stl.extend([0u8; 2]);
    }
    stl
}
