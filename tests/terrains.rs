//! Terrains and robust fitness end to end, with real `trot` workers: a run on rough ground with
//! three conditions a candidate (`--terrain rough:0.03 --conditions 3 --start-yaw 10 --start-offset
//! 0.2`) completes with one evaluation counted per candidate, walks otherwise than the same run on
//! the flat plane, and, its coordinator killed (SIGKILL) mid-run and started again on the same data
//! folder, ends bit for bit as its uninterrupted twin (the conditions derive from the seed and the
//! round alone). A terrain out of range, too many conditions and robust runs on another simulator
//! are refused naming the field (docs/physics.md, "Terrains and robust fitness").

use crate::support::{Cluster, assert_refused, results_of, stored_in, undisturbed};

/// Six rounds of two candidates, each evaluated on three heightfields from perturbed starts.
const ROUGH: &str = "--evaluations 12 --candidates 2 --seed 6 --duration 1 --terrain rough:0.03 \
                     --conditions 3 --start-yaw 10 --start-offset 0.2";
/// The same run on the flat plane from the usual start.
const FLAT: &str = "--evaluations 12 --candidates 2 --seed 6 --duration 1";

#[test]
fn a_rough_terrain_run_of_three_conditions_resumes_bit_identical_to_its_twin() {
    let runs = undisturbed(&[ROUGH, FLAT]);
    let (twin, flat) = (&runs[0], &runs[1]);
    let terrain = &twin["spec"]["settings"]["terrain"];
    assert_eq!(terrain["kind"], "TERRAIN_KIND_ROUGH", "{twin}");
    assert_eq!(terrain["roughness_m"], 0.03);
    assert_eq!(terrain["cell_m"], 0.1, "the default spacing, resolved");
    assert_eq!(twin["spec"]["robustness"]["conditions"], 3);
    assert_eq!(
        twin["evaluations_done"], 13,
        "three episodes a candidate, one evaluation"
    );
    assert_eq!(flat["spec"]["settings"]["terrain"], serde_json::Value::Null);
    assert_ne!(
        results_of(twin),
        results_of(flat),
        "the terrain changed nothing"
    );

    let (cluster, id, run) = Cluster::run_across_a_restart(2, ROUGH, 2, 6);
    assert_eq!(results_of(&run), results_of(twin), "differs from its twin");
    assert_eq!(
        stored_in(cluster.data_folder(), &id),
        (13, 7),
        "every evaluation and every round stored once"
    );
}

#[test]
fn terrains_out_of_range_and_robust_runs_on_another_simulator_are_refused() {
    let cluster = Cluster::start(0);
    // The command line reads a terrain with its ranges checked: a usage error (exit 2).
    let too_rough = cluster.try_create_run("--evaluations 4 --terrain rough:0.5");
    let stderr = String::from_utf8_lossy(&too_rough.stderr);
    assert_eq!(too_rough.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("roughness_m = 0.5: must be in (0, 0.2] m"),
        "{stderr}"
    );
    let too_many = cluster.try_create_run("--evaluations 4 --conditions 17");
    assert_refused(&too_many, &["robustness.conditions = 17", "1..=16"]);
    let bullet =
        cluster.try_create_run("--evaluations 4 --terrain slope:5 --requires simulator=pybullet");
    assert_refused(
        &bullet,
        &[
            "settings.terrain: only trot's rapier worker",
            "simulator=pybullet",
        ],
    );
    let bullet =
        cluster.try_create_run("--evaluations 4 --conditions 3 --requires simulator=pybullet");
    assert_refused(&bullet, &["robustness: only trot's rapier worker"]);
}
