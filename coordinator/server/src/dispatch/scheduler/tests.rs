//! The scheduler's unit tests: fairness, leases, faults, verification and fences, worker kinds.
use super::*;
use std::collections::BTreeSet;
use trot_proto::task_result;

fn task(run: &str, candidate: u32) -> proto::Task {
    proto::Task {
        run_id: run.into(),
        candidate,
        ..Default::default()
    }
}

type Inbox = mpsc::UnboundedReceiver<Box<proto::CoordinatorMessage>>;

fn dispatched(rx: &mut Inbox) -> Vec<proto::Task> {
    let mut tasks = Vec::new();
    while let Ok(message) = rx.try_recv() {
        if let Some(coordinator_message::Kind::Task(task)) = message.kind {
            tasks.push(task);
        }
    }
    tasks
}

/// The fingerprint of the test workers and of the runs they serve.
const OWN: &str = "own-build";

fn worker(scheduler: &Scheduler, name: &str, slots: u32) -> (u64, Inbox) {
    worker_of(scheduler, name, OWN, slots)
}

fn worker_of(scheduler: &Scheduler, name: &str, fingerprint: &str, slots: u32) -> (u64, Inbox) {
    offering(scheduler, name, fingerprint, &[RAPIER], slots)
}

/// A worker of `fingerprint` that offers `capabilities`, with all its slots free.
fn offering(
    scheduler: &Scheduler,
    name: &str,
    fingerprint: &str,
    capabilities: &[&str],
    slots: u32,
) -> (u64, Inbox) {
    let (outbox, inbox) = mpsc::unbounded_channel();
    let kind = kind_of(fingerprint, capabilities);
    let (key, _) = scheduler.join(name, "test", kind, slots, outbox);
    scheduler.grant(key, slots);
    (key, inbox)
}

fn kind_of(fingerprint: &str, capabilities: &[&str]) -> Kind {
    Kind {
        fingerprint: fingerprint.into(),
        capabilities: Capabilities::from_iter(capabilities.iter().copied()),
    }
}

/// What a run inside the bit-identical contract needs: rapier workers of `fingerprint`.
fn inside(fingerprint: &str) -> Needs {
    Needs {
        requires: Capabilities::rapier(),
        fingerprint: Some(fingerprint.into()),
    }
}

/// What a run outside the contract needs: workers offering `requires`, of any build.
fn outside(requires: &[&str]) -> Needs {
    Needs {
        requires: Capabilities::from_iter(requires.iter().copied()),
        fingerprint: None,
    }
}

fn result(id: u64) -> proto::TaskResult {
    proto::TaskResult {
        task_id: id,
        result: Some(task_result::Result::Outcome(proto::Outcome::default())),
        worker_fault: false,
    }
}

fn fault(id: u64) -> proto::TaskResult {
    proto::TaskResult {
        task_id: id,
        result: Some(task_result::Result::Error("no robot".into())),
        worker_fault: true,
    }
}

#[test]
fn a_task_failing_on_every_worker_is_given_up_with_their_messages() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, mut results) = mpsc::unbounded_channel();
    let mut workers: Vec<(u64, Inbox)> = (0..3)
        .map(|i| worker(&scheduler, &format!("w{i}"), 1))
        .collect();
    scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
    for (attempt, (key, inbox)) in workers.iter_mut().enumerate() {
        let issued = dispatched(inbox);
        assert_eq!(issued.len(), 1, "attempt {attempt}");
        assert!(results.try_recv().is_err());
        scheduler.complete(*key, fault(issued[0].task_id));
    }
    let evaluated = results.try_recv().unwrap();
    assert!(evaluated.given_up);
    let message = evaluated.result.unwrap_err();
    assert!(
        message.contains("failed 3 times on 3 workers") && message.contains("w2: no robot"),
        "{message}"
    );
}

#[test]
fn a_task_is_not_given_again_to_a_worker_that_failed_it_while_another_can_take_it() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, mut results) = mpsc::unbounded_channel();
    let (broken, mut broken_inbox) = worker(&scheduler, "broken", 1);
    let (healthy, mut healthy_inbox) = worker(&scheduler, "healthy", 1);
    scheduler.submit(
        "run",
        &inside(OWN),
        1,
        vec![task("run", 0), task("run", 1)],
        &reply,
    );
    let first = dispatched(&mut broken_inbox);
    let second = dispatched(&mut healthy_inbox);
    scheduler.complete(broken, fault(first[0].task_id));
    // The broken worker asks again while the healthy one is busy: it gets nothing.
    scheduler.grant(broken, 1);
    assert!(dispatched(&mut broken_inbox).is_empty());
    scheduler.complete(healthy, result(second[0].task_id));
    scheduler.grant(healthy, 1);
    let again = dispatched(&mut healthy_inbox);
    assert_eq!(again[0].task_id, first[0].task_id);
    scheduler.complete(healthy, result(again[0].task_id));
    let evaluated: Vec<Evaluated> = std::iter::from_fn(|| results.try_recv().ok()).collect();
    assert!(evaluated.iter().all(|e| !e.given_up && e.result.is_ok()));
    assert_eq!(evaluated.len(), 2);
}

#[test]
fn a_task_is_given_up_after_a_bounded_number_of_faults_in_all() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, mut results) = mpsc::unbounded_channel();
    let (_idle, _idle_inbox) = worker(&scheduler, "never-free", 0);
    scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
    for attempt in 0..MAX_WORKER_FAULTS {
        // A new session each time (two workers reconnecting in turn): never every connected
        // worker failed it, and fewer than GIVE_UP_AFTER_WORKERS different workers did.
        assert!(results.try_recv().is_err(), "given up after {attempt}");
        let (key, mut inbox) = worker(&scheduler, &format!("w{}", attempt % 2), 1);
        let issued = dispatched(&mut inbox);
        scheduler.complete(key, fault(issued[0].task_id));
        scheduler.leave(key);
    }
    let evaluated = results.try_recv().unwrap();
    assert!(evaluated.given_up);
    assert!(
        evaluated
            .result
            .unwrap_err()
            .starts_with(&format!("failed {MAX_WORKER_FAULTS} times")),
    );
}

#[test]
fn an_implausible_outcome_is_the_worker_s_fault_and_goes_to_another_worker() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, mut results) = mpsc::unbounded_channel();
    let (liar, mut liar_inbox) = worker(&scheduler, "liar", 1);
    let (honest, mut honest_inbox) = worker(&scheduler, "honest", 1);
    scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
    let issued = dispatched(&mut liar_inbox);
    let lie = proto::Outcome {
        fitness: f64::INFINITY,
        ..proto::Outcome::default()
    };
    scheduler.complete(
        liar,
        proto::TaskResult {
            task_id: issued[0].task_id,
            result: Some(task_result::Result::Outcome(lie)),
            worker_fault: false,
        },
    );
    assert!(results.try_recv().is_err(), "the lie was accepted");
    let again = dispatched(&mut honest_inbox);
    assert_eq!(again[0].task_id, issued[0].task_id);
    scheduler.complete(honest, result(again[0].task_id));
    let evaluated = results.try_recv().unwrap();
    assert_eq!(
        (evaluated.worker.as_str(), evaluated.attempts),
        ("honest", 2)
    );
}

#[test]
fn runs_take_turns_for_free_slots() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, _results) = mpsc::unbounded_channel();
    scheduler.submit(
        "big",
        &inside(OWN),
        1,
        (0..8).map(|k| task("big", k)).collect(),
        &reply,
    );
    scheduler.submit("small", &inside(OWN), 1, vec![task("small", 0)], &reply);
    let (_, mut inbox) = worker(&scheduler, "w", 4);
    let runs: Vec<String> = dispatched(&mut inbox)
        .into_iter()
        .map(|t| t.run_id)
        .collect();
    assert_eq!(runs, ["big", "small", "big", "big"]);
}

#[test]
fn a_lost_worker_s_tasks_are_issued_again_and_stray_results_ignored() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, mut results) = mpsc::unbounded_channel();
    scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
    let (first, mut first_inbox) = worker(&scheduler, "first", 1);
    let issued = dispatched(&mut first_inbox);
    assert_eq!(issued.len(), 1);
    scheduler.leave(first);

    let (second, mut second_inbox) = worker(&scheduler, "second", 1);
    let again = dispatched(&mut second_inbox);
    assert_eq!(again[0].task_id, issued[0].task_id);

    scheduler.complete(first, result(again[0].task_id)); // not held: ignored
    assert!(results.try_recv().is_err());
    scheduler.complete(second, result(again[0].task_id));
    let evaluated = results.try_recv().unwrap();
    assert_eq!(
        (evaluated.worker.as_str(), evaluated.attempts),
        ("second", 2)
    );
    scheduler.complete(second, result(again[0].task_id)); // duplicate: ignored
    assert!(results.try_recv().is_err());
}

#[test]
fn re_issues_expired_leases_faults_and_refused_results_are_counted() {
    let metrics = Arc::new(Metrics::new());
    let scheduler = Scheduler::new(Duration::from_millis(10), metrics.clone());
    let (reply, _results) = mpsc::unbounded_channel();
    scheduler.submit(
        "run",
        &inside(OWN),
        1,
        vec![task("run", 0), task("run", 1)],
        &reply,
    );
    let (first, mut first_inbox) = worker(&scheduler, "first", 2);
    let issued = dispatched(&mut first_inbox);
    assert_eq!(metrics.tasks_reissued.get(), 0);
    std::thread::sleep(Duration::from_millis(20));
    scheduler.expire_silent();
    assert_eq!(metrics.leases_expired.get(), 2);
    let (second, mut second_inbox) = worker(&scheduler, "second", 2);
    let again = dispatched(&mut second_inbox);
    assert_eq!(again.len(), 2);
    assert_eq!(metrics.tasks_reissued.get(), 2);
    scheduler.complete(second, fault(again[0].task_id));
    assert_eq!(metrics.worker_faults.get(), 1);
    let mut implausible = result(again[1].task_id);
    if let Some(task_result::Result::Outcome(outcome)) = &mut implausible.result {
        outcome.fitness = f64::INFINITY;
    }
    scheduler.complete(second, implausible);
    assert_eq!(metrics.rejected_implausible.get(), 1);
    assert_eq!(metrics.worker_faults.get(), 2);
    scheduler.leave(first);
    scheduler.complete(first, result(issued[0].task_id));
    assert_eq!(metrics.rejected_unheld.get(), 1);
}

#[test]
fn a_batch_of_results_counts_each_one_held_ignores_the_rest_and_frees_its_slots() {
    let metrics = Arc::new(Metrics::new());
    let scheduler = Scheduler::new(Duration::from_secs(10), metrics.clone());
    let (reply, mut results) = mpsc::unbounded_channel();
    let tasks = (0..6).map(|k| task("run", k)).collect();
    scheduler.submit("run", &inside(OWN), 1, tasks, &reply);
    let (key, mut inbox) = worker(&scheduler, "batcher", 3);
    let issued = dispatched(&mut inbox);
    assert_eq!(issued.len(), 3);
    let unheld = issued.iter().map(|t| t.task_id).max().unwrap() + 1000;
    let batch = vec![
        result(issued[0].task_id),
        result(unheld),
        result(issued[1].task_id),
        result(issued[2].task_id),
    ];
    scheduler.finish(key, batch, 2);
    assert_eq!(metrics.rejected_unheld.get(), 1);
    let mut settled: Vec<u32> = std::iter::from_fn(|| results.try_recv().ok())
        .map(|e: Evaluated| e.candidate)
        .collect();
    settled.sort();
    let mut expected: Vec<u32> = issued.iter().map(|t| t.candidate).collect();
    expected.sort();
    assert_eq!(settled, expected);
    // The batch freed two slots: two of the queued tasks go out, not the third.
    assert_eq!(dispatched(&mut inbox).len(), 2);
}

#[test]
fn the_load_counts_queued_tasks_leases_and_busy_slots() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, _results) = mpsc::unbounded_channel();
    scheduler.submit(
        "run",
        &inside(OWN),
        1,
        (0..5).map(|k| task("run", k)).collect(),
        &reply,
    );
    let (_, _inbox) = worker(&scheduler, "w", 3);
    let (outbox, _idle) = mpsc::unbounded_channel();
    scheduler.join("idle", "test", kind_of(OWN, &[RAPIER]), 4, outbox);
    let load = scheduler.load();
    assert_eq!(
        load,
        Load {
            tasks_queued: 2,
            tasks_in_flight: 3,
            workers: 2,
            workers_silent: 0,
            workers_fenced: 0,
            slots: 7,
            slots_busy: 7,
        }
    );
}

#[test]
fn a_silent_worker_s_late_result_counts_once_if_first() {
    let scheduler = Scheduler::new(Duration::from_millis(10), Arc::default());
    let (reply, mut results) = mpsc::unbounded_channel();
    scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
    let (sleepy, mut sleepy_inbox) = worker(&scheduler, "sleepy", 1);
    let issued = dispatched(&mut sleepy_inbox);
    std::thread::sleep(Duration::from_millis(20));
    let (awake, mut awake_inbox) = worker(&scheduler, "awake", 1);
    scheduler.expire_silent();
    let again = dispatched(&mut awake_inbox);
    assert_eq!(again[0].task_id, issued[0].task_id);
    // The silent worker wakes and answers first: its result wins, the other is dropped.
    scheduler.touch(sleepy);
    scheduler.complete(sleepy, result(issued[0].task_id));
    scheduler.complete(awake, result(issued[0].task_id));
    assert_eq!(results.try_recv().unwrap().worker, "sleepy");
    assert!(results.try_recv().is_err());
}

#[test]
fn a_silent_worker_that_speaks_again_is_given_queued_work_at_once() {
    let scheduler = Scheduler::new(Duration::from_millis(10), Arc::default());
    let (reply, _results) = mpsc::unbounded_channel();
    let (sleepy, mut inbox) = worker(&scheduler, "sleepy", 2);
    scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
    let first = dispatched(&mut inbox);
    std::thread::sleep(Duration::from_millis(20));
    scheduler.expire_silent();
    scheduler.submit("run", &inside(OWN), 1, vec![task("run", 1)], &reply);
    assert!(
        dispatched(&mut inbox).is_empty(),
        "a silent worker got work"
    );
    // Any message wakes it: its free slot takes the new task (it still holds the first).
    scheduler.touch(sleepy);
    let again = dispatched(&mut inbox);
    assert_eq!(again.len(), 1);
    assert_ne!(again[0].task_id, first[0].task_id);
    assert_eq!(again[0].candidate, 1);
}

#[test]
fn tasks_go_to_the_workers_that_have_waited_longest_not_the_lowest_numbered() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, _results) = mpsc::unbounded_channel();
    let mut workers: Vec<(u64, Inbox)> = (0..4)
        .map(|i| worker(&scheduler, &format!("w{i}"), 1))
        .collect();
    // w0 and w1 take a task each, answer and ask again: now w2 and w3 have waited longest.
    scheduler.submit(
        "run",
        &inside(OWN),
        1,
        vec![task("run", 0), task("run", 1)],
        &reply,
    );
    for (key, inbox) in workers.iter_mut().take(2) {
        let issued = dispatched(inbox);
        scheduler.complete(*key, result(issued[0].task_id));
        scheduler.grant(*key, 1);
    }
    scheduler.submit(
        "run",
        &inside(OWN),
        1,
        vec![task("run", 2), task("run", 3)],
        &reply,
    );
    let counts: Vec<usize> = workers
        .iter_mut()
        .map(|(_, inbox)| dispatched(inbox).len())
        .collect();
    assert_eq!(counts, [0, 0, 1, 1]);
}

#[test]
fn a_round_of_the_largest_allowed_size_is_issued_once_each_and_every_result_arrives() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, mut results) = mpsc::unbounded_channel();
    let candidates = crate::spec::limits::MAX_CANDIDATES;
    let mut workers: Vec<(u64, Inbox)> = (0..100)
        .map(|i| worker(&scheduler, &format!("w{i}"), 7))
        .collect();
    scheduler.submit(
        "big",
        &inside(OWN),
        1,
        (0..candidates).map(|k| task("big", k)).collect(),
        &reply,
    );
    let mut issued = std::collections::BTreeSet::new();
    while issued.len() < candidates as usize {
        let before = issued.len();
        for (key, inbox) in workers.iter_mut() {
            for t in dispatched(inbox) {
                assert!(
                    issued.insert(t.candidate),
                    "candidate {} issued twice",
                    t.candidate
                );
                scheduler.complete(*key, result(t.task_id));
                scheduler.grant(*key, 1);
            }
        }
        assert!(issued.len() > before, "stalled at {before} of {candidates}");
    }
    let evaluated: Vec<Evaluated> = std::iter::from_fn(|| results.try_recv().ok()).collect();
    assert_eq!(evaluated.len(), candidates as usize);
    assert!(
        evaluated
            .iter()
            .all(|e| e.result.is_ok() && e.attempts == 1)
    );
}

#[test]
fn a_handed_back_task_is_issued_again_without_counting_an_attempt() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, mut results) = mpsc::unbounded_channel();
    scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
    let (leaving, mut leaving_inbox) = worker(&scheduler, "leaving", 1);
    let issued = dispatched(&mut leaving_inbox);
    let (staying, mut staying_inbox) = worker(&scheduler, "staying", 1);
    scheduler.hand_back(leaving, &[issued[0].task_id]);
    let again = dispatched(&mut staying_inbox);
    assert_eq!(again[0].task_id, issued[0].task_id);
    scheduler.complete(staying, result(again[0].task_id));
    let evaluated = results.try_recv().unwrap();
    assert_eq!(
        (
            evaluated.worker.as_str(),
            evaluated.attempts,
            evaluated.given_up
        ),
        ("staying", 1, false)
    );
    // Handing back frees no slot: the leaving worker is given nothing more.
    scheduler.submit("run", &inside(OWN), 1, vec![task("run", 1)], &reply);
    assert!(dispatched(&mut leaving_inbox).is_empty());
}

#[test]
fn a_stopping_scheduler_says_goodbye_closes_streams_and_issues_nothing_more() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, mut results) = mpsc::unbounded_channel();
    scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
    let (_, mut inbox) = worker(&scheduler, "w", 1);
    assert_eq!(dispatched(&mut inbox).len(), 1);
    scheduler.stop();
    let goodbye = inbox.try_recv().unwrap();
    assert!(matches!(
        goodbye.kind,
        Some(coordinator_message::Kind::Goodbye(_))
    ));
    assert!(matches!(
        inbox.try_recv(),
        Err(mpsc::error::TryRecvError::Disconnected)
    ));
    assert!(scheduler.workers(OWN).is_empty());
    let (_, mut late_inbox) = worker(&scheduler, "late", 1);
    scheduler.submit("run", &inside(OWN), 1, vec![task("run", 1)], &reply);
    assert!(dispatched(&mut late_inbox).is_empty());
    assert!(results.try_recv().is_err());
}

/// Answers `task` with an outcome of the final height `height` (the test tasks' zero
/// settings leave every other field one value that passes the outcome check).
fn answer(scheduler: &Scheduler, worker: u64, task: &proto::Task, height: f64) {
    let outcome = proto::Outcome {
        final_height: height,
        ..proto::Outcome::default()
    };
    let result = proto::TaskResult {
        task_id: task.task_id,
        result: Some(task_result::Result::Outcome(outcome)),
        worker_fault: false,
    };
    scheduler.complete(worker, result);
}

fn info(scheduler: &Scheduler, name: &str) -> proto::WorkerInfo {
    let workers = scheduler.workers(OWN);
    workers.into_iter().find(|w| w.name == name).unwrap()
}

#[test]
fn a_verified_task_goes_to_two_workers_at_once_and_counts_when_they_agree() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, mut results) = mpsc::unbounded_channel();
    let (a, mut a_inbox) = worker(&scheduler, "a", 2);
    let (b, mut b_inbox) = worker(&scheduler, "b", 2);
    scheduler.submit("run", &inside(OWN), 2, vec![task("run", 0)], &reply);
    let (to_a, to_b) = (dispatched(&mut a_inbox), dispatched(&mut b_inbox));
    assert_eq!((to_a.len(), to_b.len()), (1, 1), "not once to each worker");
    assert_eq!(to_a[0].task_id, to_b[0].task_id);
    answer(&scheduler, a, &to_a[0], 0.5);
    assert!(results.try_recv().is_err(), "counted on one answer");
    answer(&scheduler, b, &to_b[0], 0.5);
    let evaluated = results.try_recv().unwrap();
    assert_eq!(evaluated.result.unwrap().final_height, 0.5);
    assert_eq!(
        (
            evaluated.worker.as_str(),
            evaluated.confirmed_by,
            evaluated.attempts
        ),
        ("a", vec!["b".to_string()], 2)
    );
    assert!(scheduler.workers(OWN).iter().all(|w| !w.fenced));
}

#[test]
fn a_third_worker_decides_and_the_dissenter_is_fenced_off_every_run_until_cleared() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, mut results) = mpsc::unbounded_channel();
    let (liar, mut liar_inbox) = worker(&scheduler, "liar", 2);
    let (a, mut a_inbox) = worker(&scheduler, "a", 1);
    scheduler.submit("run", &inside(OWN), 2, vec![task("run", 0)], &reply);
    scheduler.submit("run", &inside(OWN), 2, vec![task("run", 1)], &reply);
    let (lied, first) = (dispatched(&mut liar_inbox), dispatched(&mut a_inbox));
    assert_eq!((lied.len(), first.len()), (2, 1));
    assert_eq!(lied[0].task_id, first[0].task_id);
    answer(&scheduler, liar, &lied[0], 9.0);
    answer(&scheduler, a, &first[0], 0.5);
    let (b, mut b_inbox) = worker(&scheduler, "b", 1);
    let third = dispatched(&mut b_inbox);
    assert_eq!(third[0].task_id, lied[0].task_id);
    answer(&scheduler, b, &third[0], 0.5);
    let evaluated = results.try_recv().unwrap();
    assert_eq!(
        (evaluated.worker.as_str(), evaluated.confirmed_by),
        ("a", vec!["b".to_string()])
    );

    // The liar is fenced: its other task is withdrawn (it is told to skip it) and goes to
    // the honest workers, and it gets nothing of another run.
    let fenced = info(&scheduler, "liar");
    assert!(fenced.fenced);
    assert_eq!(
        fenced.fence_reason,
        "disagreed with a and b on candidate 0 of round 0 of run run: final_height = 9.0 \
         where they found 0.5"
    );
    let skipped = liar_inbox.try_recv().unwrap();
    assert!(matches!(
        skipped.kind,
        Some(coordinator_message::Kind::Cancel(c)) if c.task_ids == [lied[1].task_id]
    ));
    answer(&scheduler, liar, &lied[1], 9.0); // withdrawn: ignored
    scheduler.submit("other", &inside(OWN), 1, vec![task("other", 0)], &reply);
    let mut evaluated = Vec::new();
    for _ in 0..4 {
        scheduler.grant(liar, 2);
        scheduler.grant(a, 1);
        scheduler.grant(b, 1);
        assert!(
            dispatched(&mut liar_inbox).is_empty(),
            "a fenced worker got work"
        );
        for (key, inbox) in [(a, &mut a_inbox), (b, &mut b_inbox)] {
            for t in dispatched(inbox) {
                answer(&scheduler, key, &t, 0.5);
            }
        }
        evaluated.extend(std::iter::from_fn(|| results.try_recv().ok()));
    }
    let runs: Vec<(&str, usize)> = evaluated
        .iter()
        .map(|e| (e.worker.as_str(), e.confirmed_by.len()))
        .collect();
    assert_eq!(runs.len(), 2, "{evaluated:?}");
    assert!(runs.iter().all(|(w, _)| *w != "liar"));
    assert_eq!(runs.iter().map(|(_, c)| c).sum::<usize>(), 1);

    // A new session of the same worker is fenced too, until the fence is cleared: of a
    // task wanting three workers, the honest two take theirs and it waits for a third.
    scheduler.leave(liar);
    let (_again, mut again_inbox) = worker(&scheduler, "liar", 1);
    assert!(info(&scheduler, "liar").fenced);
    // The fence holds the name and the fingerprint: the same name of another build is not
    // fenced.
    let (_other_build, _) = worker_of(&scheduler, "liar", "other-build", 1);
    let listed = scheduler.workers(OWN);
    let fenced: Vec<(&str, bool)> = listed
        .iter()
        .filter(|w| w.name == "liar")
        .map(|w| (w.fingerprint.as_str(), w.fenced))
        .collect();
    assert_eq!(fenced, [(OWN, true), ("other-build", false)]);
    scheduler.submit("third", &inside(OWN), 3, vec![task("third", 0)], &reply);
    assert!(dispatched(&mut again_inbox).is_empty());
    assert_eq!(
        scheduler.unserved("third"),
        Some(Unserved::Answered {
            replicas: 3,
            serving: 3,
            fenced: 1
        })
    );
    let cleared = scheduler.unfence(&Unfence::Named("liar".into())).unwrap();
    assert_eq!(cleared.len(), 1);
    assert!(!info(&scheduler, "liar").fenced);
    assert_eq!(
        dispatched(&mut again_inbox).len(),
        1,
        "not given work once cleared"
    );
}

#[test]
fn a_verified_task_with_one_worker_waits_for_a_second() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, mut results) = mpsc::unbounded_channel();
    let (only, mut inbox) = worker(&scheduler, "only", 2);
    scheduler.submit("run", &inside(OWN), 2, vec![task("run", 0)], &reply);
    let issued = dispatched(&mut inbox);
    assert_eq!(issued.len(), 1, "given twice to one worker");
    answer(&scheduler, only, &issued[0], 0.5);
    scheduler.grant(only, 1);
    assert!(dispatched(&mut inbox).is_empty());
    assert_eq!(
        scheduler.unserved("run").unwrap().to_string(),
        "a task needs another worker (2 different ones must answer each candidate): of the \
         1 connected workers of the run's fingerprint, 0 are fenced and the others already \
         answered it or hold it"
    );
    assert!(results.try_recv().is_err());
    let (second, mut second_inbox) = worker(&scheduler, "second", 1);
    let issued = dispatched(&mut second_inbox);
    answer(&scheduler, second, &issued[0], 0.5);
    assert_eq!(results.try_recv().unwrap().confirmed_by, ["second"]);
}

#[test]
fn a_run_whose_only_workers_of_its_fingerprint_are_fenced_waits_saying_so() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, mut results) = mpsc::unbounded_channel();
    let (liar, mut liar_inbox) = worker(&scheduler, "liar", 1);
    let (a, mut a_inbox) = worker(&scheduler, "a", 1);
    scheduler.submit("run", &inside(OWN), 2, vec![task("run", 0)], &reply);
    answer(&scheduler, liar, &dispatched(&mut liar_inbox)[0], 9.0);
    answer(&scheduler, a, &dispatched(&mut a_inbox)[0], 0.5);
    let (b, mut b_inbox) = worker(&scheduler, "b", 1);
    answer(&scheduler, b, &dispatched(&mut b_inbox)[0], 0.5);
    assert!(results.try_recv().is_ok());
    scheduler.leave(a);
    scheduler.leave(b);
    let (_foreign, _) = worker_of(&scheduler, "foreign", "other-build", 1);
    scheduler.submit("plain", &inside(OWN), 1, vec![task("plain", 0)], &reply);
    assert_eq!(
        scheduler.unserved("plain").unwrap().to_string(),
        "every connected worker of the run's fingerprint is fenced (1; `trot workers \
         unfence` clears them)"
    );
}

#[test]
fn a_worker_of_another_fingerprint_takes_no_task_and_the_run_says_why() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, mut results) = mpsc::unbounded_channel();
    scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
    assert_eq!(scheduler.unserved("run"), Some(Unserved::NoWorker));
    let (_, mut foreign_inbox) = worker_of(&scheduler, "foreign", "other-build", 2);
    assert!(dispatched(&mut foreign_inbox).is_empty());
    let unserved = scheduler.unserved("run").unwrap();
    assert_eq!(
        unserved.to_string(),
        "no connected worker has the run's fingerprint own-build: 1 of other builds that \
         offer what it requires are connected (`trot workers` shows their fingerprints)"
    );
    let listed = scheduler.workers(OWN);
    assert_eq!(
        (
            listed[0].fingerprint.as_str(),
            listed[0].fingerprint_mismatch
        ),
        ("other-build", true)
    );
    let (own, mut own_inbox) = worker(&scheduler, "own", 1);
    assert_eq!(scheduler.unserved("run"), None);
    let issued = dispatched(&mut own_inbox);
    scheduler.complete(own, result(issued[0].task_id));
    assert_eq!(results.try_recv().unwrap().worker, "own");
    assert!(dispatched(&mut foreign_inbox).is_empty());
    assert!(!scheduler.workers(OWN)[1].fingerprint_mismatch);
}

#[test]
fn a_pinned_run_goes_only_to_workers_of_its_fingerprint() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, _results) = mpsc::unbounded_channel();
    let (_, mut own_inbox) = worker(&scheduler, "own", 4);
    let (_, mut foreign_inbox) = worker_of(&scheduler, "foreign", "other-build", 4);
    scheduler.submit(
        "pinned",
        &inside("other-build"),
        1,
        (0..2).map(|k| task("pinned", k)).collect(),
        &reply,
    );
    scheduler.submit(
        "plain",
        &inside(OWN),
        1,
        (0..2).map(|k| task("plain", k)).collect(),
        &reply,
    );
    let runs = |inbox: &mut Inbox| -> Vec<String> {
        dispatched(inbox).into_iter().map(|t| t.run_id).collect()
    };
    assert_eq!(runs(&mut foreign_inbox), ["pinned", "pinned"]);
    assert_eq!(runs(&mut own_inbox), ["plain", "plain"]);
}

#[test]
fn a_task_failed_by_its_only_worker_waits_saying_so_and_a_healthy_worker_joining_finishes_it() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, mut results) = mpsc::unbounded_channel();
    let (_, _foreign_inbox) = worker_of(&scheduler, "foreign", "other-build", 1);
    let (liar, mut liar_inbox) = worker(&scheduler, "liar", 1);
    scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
    let issued = dispatched(&mut liar_inbox);
    scheduler.complete(liar, fault(issued[0].task_id));
    scheduler.expire_silent();
    assert!(
        results.try_recv().is_err(),
        "one bad worker alone failed the run"
    );
    assert_eq!(
        scheduler.unserved("run"),
        Some(Unserved::FailedOnEvery {
            failed: 1,
            give_up: GIVE_UP_AFTER_WORKERS,
            wait_s: DEFAULT_FAULT_WAIT.as_secs(),
        })
    );
    assert!(
        dispatched(&mut liar_inbox).is_empty(),
        "given again to the worker that failed it"
    );
    let (healthy, mut healthy_inbox) = worker(&scheduler, "healthy", 1);
    let issued = dispatched(&mut healthy_inbox);
    assert_eq!(issued.len(), 1);
    scheduler.complete(healthy, result(issued[0].task_id));
    let evaluated = results.try_recv().unwrap();
    assert!(evaluated.result.is_ok() && !evaluated.given_up);
    assert_eq!(evaluated.worker, "healthy");
}

#[test]
fn a_task_every_connected_worker_failed_is_given_up_after_the_fault_wait() {
    let scheduler =
        Scheduler::new(Duration::from_secs(10), Arc::default()).with_fault_wait(Duration::ZERO);
    let (reply, mut results) = mpsc::unbounded_channel();
    let (own, mut own_inbox) = worker(&scheduler, "own", 1);
    scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
    let issued = dispatched(&mut own_inbox);
    scheduler.complete(own, fault(issued[0].task_id));
    let evaluated = results.try_recv().unwrap();
    assert!(evaluated.given_up);
    assert!(
        evaluated
            .result
            .unwrap_err()
            .starts_with("failed 1 times on 1 workers"),
        "its message names its failures"
    );
}

#[test]
fn a_task_waiting_for_another_worker_is_given_up_once_the_sweep_finds_it_past_its_wait() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default())
        .with_fault_wait(Duration::from_millis(1));
    let (reply, mut results) = mpsc::unbounded_channel();
    let (own, mut own_inbox) = worker(&scheduler, "own", 1);
    scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
    let issued = dispatched(&mut own_inbox);
    scheduler.complete(own, fault(issued[0].task_id));
    let waited = std::time::Instant::now();
    while waited.elapsed() < Duration::from_millis(2) {
        std::hint::spin_loop();
    }
    scheduler.expire_silent();
    let evaluated = results.try_recv().expect("given up by the sweep");
    assert!(evaluated.given_up);
}

#[test]
fn a_worker_that_reconnects_counts_once_among_the_different_workers_that_failed_a_task() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, mut results) = mpsc::unbounded_channel();
    scheduler.submit("run", &inside(OWN), 1, vec![task("run", 0)], &reply);
    for _ in 0..GIVE_UP_AFTER_WORKERS {
        let (key, mut inbox) = worker(&scheduler, "same", 1);
        let issued = dispatched(&mut inbox);
        scheduler.complete(key, fault(issued[0].task_id));
        scheduler.leave(key);
    }
    assert!(
        results.try_recv().is_err(),
        "one worker reconnecting counted as {GIVE_UP_AFTER_WORKERS} workers"
    );
}

#[test]
fn a_mixed_fleet_keeps_each_run_on_its_own_kind() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, _results) = mpsc::unbounded_channel();
    let (_, mut rapier_a) = worker(&scheduler, "rapier-a", 4);
    let (_, mut rapier_b) = worker(&scheduler, "rapier-b", 4);
    let (_, mut pybullet) = offering(
        &scheduler,
        "pybullet",
        "py-build",
        &["simulator=pybullet"],
        4,
    );
    let (_, mut rig) = offering(
        &scheduler,
        "rig",
        "rig-build",
        &["robot=physical:rig", "simulator=none"],
        4,
    );
    let tasks = |run: &str, n: u32| (0..n).map(|k| task(run, k)).collect::<Vec<_>>();
    scheduler.submit("sim", &inside(OWN), 1, tasks("sim", 6), &reply);
    let bullet = outside(&["simulator=pybullet"]);
    scheduler.submit("bullet", &bullet, 1, tasks("bullet", 3), &reply);
    scheduler.submit(
        "real",
        &outside(&["robot=physical:rig"]),
        1,
        tasks("real", 2),
        &reply,
    );
    let runs = |inbox: &mut Inbox| -> BTreeSet<String> {
        dispatched(inbox).into_iter().map(|t| t.run_id).collect()
    };
    let only = |run: &str| BTreeSet::from([run.to_string()]);
    assert_eq!(runs(&mut rapier_a), only("sim"));
    assert_eq!(runs(&mut rapier_b), only("sim"), "not spread over both");
    assert_eq!(runs(&mut pybullet), only("bullet"));
    assert_eq!(runs(&mut rig), only("real"));
    let listed = scheduler.workers(OWN);
    let offered: Vec<(&str, &[String], bool)> = listed
        .iter()
        .map(|w| {
            (
                w.name.as_str(),
                w.capabilities.as_slice(),
                w.fingerprint_mismatch,
            )
        })
        .collect();
    assert_eq!(
        offered[2..],
        [
            ("pybullet", &["simulator=pybullet".to_string()][..], false),
            (
                "rig",
                &[
                    "robot=physical:rig".to_string(),
                    "simulator=none".to_string()
                ][..],
                false
            )
        ]
    );
    assert_eq!(offered[0].1, [RAPIER]);
}

#[test]
fn a_run_needing_what_no_worker_offers_waits_saying_so_and_starts_when_one_joins() {
    let scheduler = Scheduler::new(Duration::from_secs(10), Arc::default());
    let (reply, mut results) = mpsc::unbounded_channel();
    let (_, mut rapier_a) = worker(&scheduler, "rapier-a", 1);
    let (_, _rapier_b) = worker(&scheduler, "rapier-b", 1);
    let bullet = outside(&["simulator=pybullet"]);
    scheduler.submit("bullet", &bullet, 1, vec![task("bullet", 0)], &reply);
    assert!(dispatched(&mut rapier_a).is_empty());
    assert_eq!(
        scheduler.unserved("bullet").unwrap().to_string(),
        "no connected worker offers simulator=pybullet; connected workers offer: \
         simulator=rapier (2)"
    );
    // Each requirement offered, but by different workers: none serves the run.
    let (_, _gpu) = offering(&scheduler, "gpu", "g", &["gpu=cuda"], 1);
    let both = outside(&["gpu=cuda", "simulator=pybullet"]);
    scheduler.submit("both", &both, 1, vec![task("both", 0)], &reply);
    let (key, mut inbox) = offering(
        &scheduler,
        "pybullet",
        "py-build",
        &["simulator=pybullet"],
        1,
    );
    assert_eq!(
        scheduler.unserved("both").unwrap().to_string(),
        "no connected worker offers gpu=cuda, simulator=pybullet together; connected workers \
         offer: gpu=cuda (1); simulator=pybullet (1); simulator=rapier (2)"
    );
    assert_eq!(scheduler.unserved("bullet"), None);
    let issued = dispatched(&mut inbox);
    assert_eq!(issued[0].run_id, "bullet");
    scheduler.complete(key, result(issued[0].task_id));
    assert_eq!(results.try_recv().unwrap().worker, "pybullet");
}
