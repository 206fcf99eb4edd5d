//! Faults, with real processes: a coordinator killed with SIGKILL in the middle of a run and
//! started again on the same data folder resumes the run from its last committed round, and
//! the run ends exactly as an undisturbed one; finished runs survive restarts.

use serde_json::Value;
use std::time::Duration;
use trot_tests::Cluster;

const PATIENCE: Duration = Duration::from_secs(120);
const SPEC: [&str; 8] = [
    "--evaluations",
    "120",
    "--candidates",
    "4",
    "--seed",
    "9",
    "--duration",
    "5",
];

fn results_of(run: &Value) -> (Value, Value, Vec<(Value, Value, Value)>) {
    let rounds = run["rounds"]
        .as_array()
        .expect("rounds")
        .iter()
        .map(|r| {
            (
                r["best_fitness"].clone(),
                r["round_best"].clone(),
                r["improved"].clone(),
            )
        })
        .collect();
    (
        run["best_gait"].clone(),
        run["best_fitness"].clone(),
        rounds,
    )
}

#[test]
fn a_coordinator_killed_mid_run_resumes_to_the_same_result() {
    let undisturbed = {
        let cluster = Cluster::start(2);
        let id = cluster.create_run(&SPEC);
        cluster.wait_for_end(&id, PATIENCE)
    };
    assert_eq!(undisturbed["state"], "succeeded");
    let total = undisturbed["total_rounds"].as_u64().unwrap();

    let mut cluster = Cluster::start(2);
    let id = cluster.create_run(&SPEC);
    let mut killed_at = 0;
    for _ in 0..2000 {
        let round = cluster.run_status(&id)["round"].as_u64().unwrap();
        if round >= 3 {
            killed_at = round;
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(
        (3..total).contains(&killed_at),
        "killed at round {killed_at} of {total}"
    );
    cluster.restart_coordinator();
    let reloaded = cluster.run_status(&id);
    assert_eq!(
        reloaded["state"], "running",
        "the run did not resume: {reloaded}"
    );
    assert!(reloaded["round"].as_u64().unwrap() < total);
    let resumed = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(resumed["state"], "succeeded", "{resumed}");
    assert_eq!(resumed["evaluations_done"], undisturbed["evaluations_done"]);
    assert_eq!(results_of(&resumed), results_of(&undisturbed));

    cluster.restart_coordinator();
    let after = cluster.run_status(&id);
    assert_eq!(after["state"], "succeeded");
    assert_eq!(results_of(&after), results_of(&undisturbed));
}
