//! Noisy fitness end to end, with real `trot` workers: a run that re-evaluates its champion
//! twice a round (`--reevaluate-champion 2`) completes, every round records the champion's
//! mean and evaluation count after its selection, the re-evaluations are stored beside the
//! candidates and counted apart from them, and the run, its coordinator killed (SIGKILL)
//! mid-run and started again on the same data folder, ends bit for bit as its uninterrupted
//! twin, champion means included (docs/cluster.md, "Noisy fitness"). rapier's episodes are
//! deterministic, so here a champion's mean is its one fitness: the test holds the plumbing
//! and the resume, not the statistics (the selection rule's unit tests do).

use crate::support::{Cluster, assert_refused, results_of, stored_in, undisturbed};
use serde_json::Value;

/// Twelve rounds of two candidates, the champion evaluated twice more each round.
const NOISY: &str = "--evaluations 24 --candidates 2 --seed 4 --duration 1 --reevaluate-champion 2";

/// Every round's champion (mean and evaluations), as `trot run get --json` shows it.
fn champions(run: &Value) -> Vec<Value> {
    run["rounds"]
        .as_array()
        .expect("rounds")
        .iter()
        .map(|round| round["champion"].clone())
        .collect()
}

#[test]
fn a_run_re_evaluating_its_champion_records_its_mean_and_resumes_bit_identical() {
    let twin = undisturbed(&[NOISY]).remove(0);
    assert_eq!(twin["spec"]["champion_reevaluations"], 2);
    let rounds = twin["rounds"].as_array().unwrap();
    assert_eq!(rounds.len(), 13);
    for (i, round) in rounds.iter().enumerate() {
        let champion = &round["champion"];
        assert_eq!(
            champion["mean"], round["best_fitness"],
            "round {i}: {round}"
        );
        let evaluations = champion["evaluations"].as_u64().expect("evaluations");
        if i == 0 || round["improved"] == true {
            assert_eq!(evaluations, 1, "round {i}: a new champion: {round}");
        } else {
            let before = rounds[i - 1]["champion"]["evaluations"].as_u64().unwrap();
            assert_eq!(evaluations, before + 2, "round {i}: two more: {round}");
        }
    }
    assert!(
        champions(&twin)
            .iter()
            .any(|c| c["evaluations"].as_u64() > Some(1)),
        "no champion held a round: {twin}"
    );
    assert_eq!(
        twin["champion_reevaluations_done"], 24,
        "2 in each of 12 rounds"
    );
    assert_eq!(
        twin["evaluations_done"], 25,
        "the re-evaluations counted apart"
    );

    let (cluster, id, run) = Cluster::run_across_a_restart(2, NOISY, 3, 12);
    assert_eq!(results_of(&run), results_of(&twin), "differs from its twin");
    assert_eq!(champions(&run), champions(&twin), "champions differ");
    assert_eq!(
        run["champion_reevaluations_done"],
        twin["champion_reevaluations_done"]
    );
    assert_eq!(
        stored_in(cluster.data_folder(), &id),
        (25 + 24, 13),
        "every evaluation and re-evaluation, and every round, stored once"
    );

    let refused = cluster.try_create_run(
        "--evaluations 8 --candidates 2 --strategy adaptive --reevaluate-champion 2",
    );
    assert_refused(
        &refused,
        &["champion_reevaluations = 2", "STRATEGY_ADAPTIVE"],
    );
}
