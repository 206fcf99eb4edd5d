//! Worker capabilities end to end: a real coordinator, real `trot worker` processes (which
//! offer `simulator=rapier`) and a raw worker speaking the protocol from the test that offers
//! `simulator=pybullet` (it stands for the Python evaluator, answering each task with an
//! outcome computed from its gait). Each run goes only to the workers that offer what it
//! requires, a run requiring what no connected worker offers waits saying so, and a run
//! outside the bit-identical contract says it is.

use crate::support::{
    Cluster, PATIENCE, RawWorker, TINY_RUN, assert_refused, json_of, plausible_outcome, wait_for,
    wait_until,
};
use trot_proto::{self as proto, task_result};

/// What the stand-in PyBullet worker offers, and its name.
const PYBULLET: &str = "simulator=pybullet";
const STAND_IN: &str = "pybullet-stand-in";

/// The stand-in's answer: a plausible outcome whose fitness is a function of the gait alone
/// (a deterministic evaluator, though not rapier).
fn stand_in_answer(task: &proto::Task) -> proto::TaskResult {
    let omega = task.gait.as_ref().map_or(0.0, |g| g.omega);
    proto::TaskResult {
        task_id: task.task_id,
        result: Some(task_result::Result::Outcome(proto::Outcome {
            fitness: omega / 100.0,
            ..plausible_outcome(task)
        })),
        worker_fault: false,
    }
}

/// Two rapier workers and the stand-in, all connected.
fn mixed_cluster() -> (Cluster, RawWorker) {
    let cluster = Cluster::start(2);
    let stand_in = RawWorker::offering(
        &cluster.url,
        STAND_IN,
        &[PYBULLET],
        Box::new(stand_in_answer),
    );
    wait_until(
        "two rapier workers and the stand-in to join",
        PATIENCE,
        || cluster.workers().len() == 3,
    );
    (cluster, stand_in)
}

#[test]
fn a_mixed_cluster_keeps_each_run_on_its_own_kind() {
    let (cluster, stand_in) = mixed_cluster();
    let listed = json_of(&cluster.client(&["workers", "--json"]));
    let offered: Vec<(String, serde_json::Value)> = listed
        .as_array()
        .unwrap()
        .iter()
        .map(|w| {
            (
                w["name"].as_str().unwrap().to_string(),
                w["capabilities"].clone(),
            )
        })
        .collect();
    assert!(
        offered.contains(&(STAND_IN.into(), serde_json::json!([PYBULLET])))
            && offered.contains(&(
                "test-worker-0".into(),
                serde_json::json!(["simulator=rapier"])
            )),
        "{listed}"
    );

    let spec = "--evaluations 8 --candidates 4 --duration 1";
    let rapier = cluster.create_run(spec);
    let pybullet = cluster.create_run(&format!("{spec} --requires {PYBULLET}"));
    let rapier = cluster.wait_for_end(&rapier, PATIENCE);
    let pybullet = cluster.wait_for_end(&pybullet, PATIENCE);
    assert_eq!(
        (&rapier["state"], &pybullet["state"]),
        (&"succeeded".into(), &"succeeded".into())
    );

    let workers = |run: &serde_json::Value| -> Vec<String> {
        let names = run["workers"].as_array().unwrap();
        names
            .iter()
            .map(|n| n.as_str().unwrap().to_string())
            .collect()
    };
    assert!(
        workers(&rapier)
            .iter()
            .all(|w| w.starts_with("test-worker-")),
        "a rapier run went to {:?}",
        workers(&rapier)
    );
    assert_eq!(workers(&pybullet), [STAND_IN]);
    assert_eq!(
        stand_in.answered(),
        9,
        "the stand-in answered other runs' tasks"
    );
    assert_eq!(
        (&rapier["spec"]["requires"], &rapier["bit_identical"]),
        (&serde_json::json!(["simulator=rapier"]), &true.into())
    );
    assert_eq!(
        (&pybullet["spec"]["requires"], &pybullet["bit_identical"]),
        (&serde_json::json!([PYBULLET]), &false.into())
    );
    // The stand-in's fitness is its gait's omega / 100: the run's best is one it computed.
    let best = pybullet["best_fitness"].as_f64().unwrap();
    assert_eq!(
        best,
        pybullet["best_gait"]["omega"].as_f64().unwrap() / 100.0
    );
    let text = cluster.client(&["run", "get", pybullet["id"].as_str().unwrap()]);
    let text = String::from_utf8(text.stdout).unwrap();
    assert!(
        text.contains("requires      simulator=pybullet (outside the bit-identical contract"),
        "{text}"
    );
}

#[test]
fn a_run_requiring_what_no_connected_worker_offers_waits_saying_why() {
    let (cluster, _stand_in) = mixed_cluster();
    let id = cluster.create_run(&format!("{TINY_RUN} --requires robot=physical:rig-1"));
    let reason = wait_for("the run to say why it waits", PATIENCE, || {
        let status = cluster.run_status(&id);
        (status["waiting_for_workers"] == true)
            .then(|| status["waiting_reason"].as_str().unwrap().to_string())
    });
    assert_eq!(
        reason,
        "no connected worker offers robot=physical:rig-1; connected workers offer: \
         simulator=pybullet (1); simulator=rapier (2)"
    );
    let status = cluster.run_status(&id);
    assert_eq!(
        (
            &status["round"],
            &status["evaluations_done"],
            &status["workers"]
        ),
        (&0.into(), &0.into(), &serde_json::json!([])),
        "a worker of another kind took its tasks: {status}"
    );
}

#[test]
fn a_malformed_requirement_is_refused_naming_it_before_anything_is_created() {
    let cluster = Cluster::start(0);
    let output = cluster.try_create_run(&format!("{TINY_RUN} --requires Simulator=pybullet"));
    assert_refused(
        &output,
        &["requires: \"Simulator=pybullet\" is not a capability"],
    );
    cluster.assert_no_runs();
}
