//! A short soak: one coordinator, eight small runs of different specs created over 4 s, while
//! for 12 s workers come and go on a seeded schedule (new ones start; others are killed with
//! SIGKILL, stopped with SIGTERM, or hung with SIGSTOP until a SIGCONT a few steps later), and
//! the coordinator itself is killed and restarted once. Then everything is let finish. Every run
//! must succeed with the history and best gait of an undisturbed run of its spec, and the store
//! must hold each of its rounds and evaluations exactly once: nothing lost, nothing twice. It
//! prints the faults it injected (`cargo test --release -p trot --test e2e soak:: -- --nocapture`).

use crate::support::{Cluster, PATIENCE, counts_of, results_of, undisturbed};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::{Duration, Instant};
use trot_harness::Signal;

/// The schedule: a new run at each of the first eight steps, one fault (or none) per step, the
/// coordinator restarted at step `RESTART`.
const SEED: u64 = 2026;
const STEPS: usize = 24;
const RESTART: usize = 6;
const STEP: Duration = Duration::from_millis(500);
const MAX_WORKERS: usize = 4;
const SPECS: [&str; 8] = [
    "--evaluations 900 --candidates 4 --seed 1 --duration 0.1",
    "--evaluations 450 --candidates 1 --seed 2 --duration 0.05",
    "--evaluations 1200 --candidates 8 --seed 3 --duration 0.2",
    "--evaluations 900 --candidates 2 --seed 4 --duration 0.15 --mutation-rule seed-code \
     --mutation-rate 0.5",
    "--evaluations 1350 --candidates 3 --seed 5 --duration 0.1 --settle 0.2",
    "--evaluations 900 --candidates 6 --seed 6 --duration 0.05 --mutation-scale 0.2",
    "--evaluations 750 --candidates 5 --seed 7 --duration 0.2 --step-hz 480",
    "--evaluations 600 --candidates 2 --seed 8 --duration 0.1",
];

#[derive(Default)]
struct Faults {
    joined: usize,
    sigkill: usize,
    sigterm: usize,
    hung: usize,
    coordinator_restarts: usize,
    /// Faults injected while some run was running.
    in_flight: usize,
    /// Of those, worker faults (SIGKILL, SIGTERM, SIGSTOP) and coordinator restarts.
    worker_faults_in_flight: usize,
    restarts_in_flight: usize,
}

impl Faults {
    fn total(&self) -> usize {
        self.joined + self.worker_faults() + self.coordinator_restarts
    }

    fn worker_faults(&self) -> usize {
        self.sigkill + self.sigterm + self.hung
    }
}

#[test]
fn runs_survive_workers_coming_and_going_and_a_coordinator_restart() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let mut faults = Faults::default();
    let started = Instant::now();
    let mut cluster = Cluster::start_with(2, &["--lease-timeout", "0.5"]);
    // Workers running, and workers hung with the step at which they resume.
    let mut up: Vec<usize> = vec![0, 1];
    let mut hung: Vec<(usize, usize)> = Vec::new();
    let mut ids: Vec<String> = Vec::new();
    for step in 0..STEPS {
        if ids.len() < SPECS.len() {
            ids.push(cluster.create_run(SPECS[ids.len()]));
        }
        hung.retain(|&(worker, resume_at)| {
            if resume_at > step {
                return true;
            }
            cluster.signal_worker(worker, Signal::Cont);
            up.push(worker);
            false
        });
        let running = ids
            .iter()
            .filter(|id| cluster.run_status(id)["state"] == "running")
            .count();
        let before = faults.total();
        let worker_faults_before = faults.worker_faults();
        if step == RESTART {
            println!("soak: coordinator killed (SIGKILL) with {running} runs running");
            cluster.restart_coordinator();
            faults.coordinator_restarts += 1;
        } else {
            // Always one worker left running; at most MAX_WORKERS in all.
            let action = if up.len() + hung.len() < 2 {
                0
            } else {
                rng.random_range(0..5)
            };
            match action {
                0 if up.len() + hung.len() < MAX_WORKERS => {
                    up.push(cluster.add_worker());
                    faults.joined += 1;
                }
                1..=3 if up.len() > 1 => {
                    let worker = up.swap_remove(rng.random_range(0..up.len()));
                    match action {
                        1 => {
                            cluster.signal_worker(worker, Signal::Kill);
                            faults.sigkill += 1;
                        }
                        2 => {
                            cluster.signal_worker(worker, Signal::Term);
                            faults.sigterm += 1;
                        }
                        _ => {
                            cluster.signal_worker(worker, Signal::Stop);
                            hung.push((worker, step + rng.random_range(2..5)));
                            faults.hung += 1;
                        }
                    }
                }
                _ => {} // a quiet step
            }
        }
        if running > 0 {
            faults.in_flight += faults.total() - before;
            faults.worker_faults_in_flight += faults.worker_faults() - worker_faults_before;
            if step == RESTART {
                faults.restarts_in_flight += 1;
            }
        }
        std::thread::sleep(STEP);
    }
    // Let everything finish: the hung wake up, and two workers at least.
    for (worker, _) in hung.drain(..) {
        cluster.signal_worker(worker, Signal::Cont);
        up.push(worker);
    }
    while up.len() < 2 {
        up.push(cluster.add_worker());
    }
    let runs: Vec<_> = ids
        .iter()
        .map(|id| (cluster.wait_for_end(id, PATIENCE), cluster.stored(id)))
        .collect();
    let soaked = started.elapsed();
    drop(cluster);

    let expected = undisturbed(&SPECS);
    for ((run, stored), (spec, expected)) in runs.iter().zip(SPECS.iter().zip(&expected)) {
        assert_eq!(run["state"], "succeeded", "{spec}: {run}");
        assert_eq!(results_of(run), results_of(expected), "{spec}");
        assert_eq!(*stored, counts_of(expected), "{spec}: the store");
    }
    let evaluations: u64 = runs.iter().map(|(_, stored)| stored.0).sum();
    println!(
        "soak: {} runs, {evaluations} evaluations in {:.1} s (schedule seed {SEED}); faults: {} \
         workers joined, {} SIGKILL, {} SIGTERM, {} hung (SIGSTOP, SIGCONT 2-4 steps later), {} \
         coordinator SIGKILL and restart; {} of these {} with a run running",
        runs.len(),
        soaked.as_secs_f64(),
        faults.joined,
        faults.sigkill,
        faults.sigterm,
        faults.hung,
        faults.coordinator_restarts,
        faults.in_flight,
        faults.total()
    );
    // The claim is about runs that faults struck: some must have.
    assert!(
        faults.restarts_in_flight == 1 && faults.worker_faults_in_flight > 0,
        "the coordinator restart ({} with runs running) and some worker faults ({} of {}) must \
         strike running runs",
        faults.restarts_in_flight,
        faults.worker_faults_in_flight,
        faults.worker_faults()
    );
}
