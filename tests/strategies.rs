//! Strategies end to end, with real processes: an adaptive, a restarts and a CMA-ES run whose
//! coordinator is killed (SIGKILL) mid-run and started again on the same data folder end bit
//! for bit as their uninterrupted twins: the same best gait, the same fitness every round, and
//! the same strategy state every round (the adaptive scale, the restarts' current climb, the
//! CMA-ES distribution), read
//! back from the store on resuming (docs/cluster.md, "Strategies"). A strategy's parameter out
//! of range is refused by `trot run create`, naming it.

use crate::support::{
    Cluster, PATIENCE, assert_equal_to_twins, assert_refused, strategy_states, undisturbed,
    wait_until,
};
use serde_json::Value;

const ADAPTIVE: &str = "--evaluations 80 --candidates 4 --seed 9 --duration 2 --strategy adaptive";
/// Two candidates a round and a restart after one flat round, so that the climb restarts.
const RESTARTS: &str =
    "--evaluations 80 --candidates 2 --seed 9 --duration 2 --strategy restarts --restart-after 1";
const CMA_ES: &str = "--evaluations 80 --candidates 4 --seed 9 --duration 2 --strategy cma-es";

#[test]
fn adaptive_restarts_and_cma_es_runs_killed_mid_run_end_as_their_uninterrupted_twins() {
    let twins = undisturbed(&[ADAPTIVE, RESTARTS, CMA_ES]);
    // The twins did what their strategies say: the scale moved, the climb restarted.
    let scales: Vec<f64> = strategy_states(&twins[0])
        .iter()
        .map(|s| s["adaptive"]["scale"].as_f64().expect("an adaptive state"))
        .collect();
    assert_eq!(scales[0], 0.1, "the scale starts at --mutation-scale");
    assert!(
        scales.iter().any(|s| *s != 0.1),
        "the scale never moved: {scales:?}"
    );
    let last = strategy_states(&twins[1]).pop().unwrap();
    assert!(
        last["restarts"]["restarts"]
            .as_u64()
            .expect("a restarts state")
            > 0,
        "the restarts run never restarted: {last}"
    );
    assert_eq!(twins[1]["spec"]["strategy"], "STRATEGY_RESTARTS");
    assert_eq!(twins[1]["spec"]["restart_after"], 1);
    let sigmas: Vec<f64> = strategy_states(&twins[2])
        .iter()
        .map(|s| s["cma"]["sigma"].as_f64().expect("a CMA-ES state"))
        .collect();
    assert!(
        sigmas.iter().any(|s| *s != 0.1),
        "CMA-ES's step size never moved: {sigmas:?}"
    );
    assert_eq!(twins[2]["spec"]["strategy"], "STRATEGY_CMA_ES");

    let mut cluster = Cluster::start(2);
    let ids = [
        cluster.create_run(ADAPTIVE),
        cluster.create_run(RESTARTS),
        cluster.create_run(CMA_ES),
    ];
    wait_until("every run to reach round 3", PATIENCE, || {
        ids.iter()
            .all(|id| cluster.run_status(id)["round"].as_u64().unwrap() >= 3)
    });
    cluster.restart_coordinator();
    for (id, twin) in ids.iter().zip(&twins) {
        let total = twin["total_rounds"].as_u64().unwrap();
        let reloaded = cluster.run_status(id);
        assert_eq!(reloaded["state"], "running", "did not resume: {reloaded}");
        assert!(reloaded["round"].as_u64().unwrap() < total, "{reloaded}");
    }
    let runs: Vec<Value> = ids
        .iter()
        .map(|id| cluster.wait_for_end(id, PATIENCE))
        .collect();
    assert_equal_to_twins(&runs, &twins, cluster.data_folder());
    for (run, twin) in runs.iter().zip(&twins) {
        assert_eq!(
            strategy_states(run),
            strategy_states(twin),
            "strategy states of {}",
            run["id"]
        );
    }
}

#[test]
fn a_restart_after_out_of_range_or_without_restarts_is_refused_naming_it() {
    let cluster = Cluster::start(0);
    let cases: [(&str, &[&str]); 2] = [
        (
            "--evaluations 4 --candidates 2 --strategy adaptive --restart-after 3",
            &["restart_after = 3", "only the restarts strategy takes it"],
        ),
        (
            "--evaluations 4 --candidates 2 --strategy restarts --restart-after 0",
            &["restart_after = 0", "1..=1000000"],
        ),
    ];
    for (spec, needles) in cases {
        assert_refused(&cluster.try_create_run(spec), needles);
    }
    cluster.assert_no_runs();
}
