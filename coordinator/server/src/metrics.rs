//! The coordinator's Prometheus metrics: one registry (names prefixed `trot_`, OpenMetrics
//! text) and every family in it, held by the [`crate::coordinator::Coordinator`] and served at
//! `/metrics` by [`crate::api::http::metrics`]. docs/operations.md lists them with their meaning.
//!
//! Two kinds. What happens (evaluations committed, tasks re-issued, leases expired, results
//! rejected, rounds committed, and the duration histograms) is counted where it happens, by
//! the scheduler and the runners, on atomics (histograms take a short lock): a round's cost
//! stays a few increments. What *is* (tasks queued and in flight, workers and slots, the
//! store's size, each unfinished run's best fitness and progress) is read when Prometheus
//! scrapes ([`Collector`]), so nothing is kept up to date between scrapes. Cardinality is
//! bounded: the only label with open values is `run`, and only unfinished runs carry it, so a
//! run's series go with the first scrape after it ends.

use prometheus_client::collector::Collector;
use prometheus_client::encoding::{DescriptorEncoder, EncodeMetric};
use prometheus_client::metrics::MetricType;
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::ConstGauge;
use prometheus_client::metrics::histogram::{Histogram, exponential_buckets};
use prometheus_client::registry::{Registry, Unit};
use std::time::Duration;
use trot_proto::RunState;

/// One label, of a bounded set of values.
type Label = [(&'static str, &'static str); 1];

/// Every metric the coordinator counts as things happen, and the registry that serves them
/// with those read at scrape time.
#[derive(Debug)]
pub struct Metrics {
    registry: Registry,
    /// Evaluations committed with their rounds (the store's evaluation rows).
    pub evaluations_completed: Counter,
    /// Committed evaluations whose episode failed (it diverged): they lose their round.
    pub episodes_failed: Counter,
    /// Attempts a worker failed by its own fault (or whose result was refused): the task goes
    /// to another worker.
    pub worker_faults: Counter,
    /// Issues of a task beyond the answers it needs: after a worker was lost, fell silent or
    /// failed it.
    pub tasks_reissued: Counter,
    /// Leases of workers silent past the lease timeout.
    pub leases_expired: Counter,
    /// Results refused as implausible ([`crate::dispatch::outcome_check`]).
    pub rejected_implausible: Counter,
    /// Results for tasks the worker did not hold (or no longer: done elsewhere, cancelled).
    pub rejected_unheld: Counter,
    pub rounds_committed: Counter,
    succeeded: Counter,
    failed: Counter,
    cancelled: Counter,
    /// From dispatch to result, per committed evaluation.
    pub evaluation_seconds: Histogram,
    /// From queueing to the dispatch that produced the result, per committed evaluation.
    pub queue_wait_seconds: Histogram,
    /// The store's commit of one round.
    pub round_commit_seconds: Histogram,
}

impl Default for Metrics {
    fn default() -> Metrics {
        Metrics::new()
    }
}

impl Metrics {
    /// The families, registered, every counter at zero; the scrape-time ones come with
    /// [`Metrics::collect`].
    pub fn new() -> Metrics {
        let mut registry = Registry::with_prefix("trot");
        let mut counter = |name: &str, help: &str| {
            let counter = Counter::default();
            registry.register(name, help, counter.clone());
            counter
        };
        let evaluations_completed = counter(
            "evaluations_completed",
            "Evaluations committed with their rounds (the store's evaluation rows), since start",
        );
        let tasks_reissued = counter(
            "tasks_reissued",
            "Issues of a task beyond the answers it needs: its worker was lost, fell silent or failed it",
        );
        let leases_expired = counter(
            "leases_expired",
            "Leases of workers silent past the lease timeout (their tasks issued again)",
        );
        let rounds_committed = counter("rounds_committed", "Rounds committed to the store");
        let family = |registry: &mut Registry, name: &str, help: &str| {
            let family = Family::<Label, Counter>::default();
            registry.register(name, help, family.clone());
            family
        };
        let failed = family(
            &mut registry,
            "evaluations_failed",
            "Evaluations that failed: cause=episode, a committed candidate whose episode failed \
             (diverged); cause=worker, an attempt failed by the worker's own fault or refused (the task went \
             to another worker)",
        );
        let rejected = family(
            &mut registry,
            "results_rejected",
            "Results refused: reason=implausible (failed the outcome check), reason=unheld (for a \
             task the worker does not hold, or no longer)",
        );
        let ended = family(
            &mut registry,
            "runs_ended",
            "Runs that ended, by final state",
        );
        let mut histogram = |name: &str, help: &str, buckets: Histogram| {
            registry.register_with_unit(name, help, Unit::Seconds, buckets.clone());
            buckets
        };
        let evaluation_seconds = histogram(
            "evaluation_duration",
            "Time from dispatch to result of each committed evaluation",
            Histogram::new(exponential_buckets(0.01, 2.0, 14)),
        );
        let queue_wait_seconds = histogram(
            "queue_wait",
            "Time from queueing to the dispatch that produced each committed evaluation",
            Histogram::new(exponential_buckets(0.0005, 2.0, 18)),
        );
        let round_commit_seconds = histogram(
            "round_commit",
            "Time the store took to commit one round (one SQLite transaction)",
            Histogram::new(exponential_buckets(0.0001, 2.0, 14)),
        );
        Metrics {
            evaluations_completed,
            episodes_failed: failed.get_or_create_owned(&[("cause", "episode")]),
            worker_faults: failed.get_or_create_owned(&[("cause", "worker")]),
            tasks_reissued,
            leases_expired,
            rejected_implausible: rejected.get_or_create_owned(&[("reason", "implausible")]),
            rejected_unheld: rejected.get_or_create_owned(&[("reason", "unheld")]),
            rounds_committed,
            succeeded: ended.get_or_create_owned(&[("state", "succeeded")]),
            failed: ended.get_or_create_owned(&[("state", "failed")]),
            cancelled: ended.get_or_create_owned(&[("state", "cancelled")]),
            evaluation_seconds,
            queue_wait_seconds,
            round_commit_seconds,
            registry,
        }
    }

    /// Adds the gauges of the [`Reading`] that `read` takes at each scrape (None: nothing
    /// to report, the coordinator is gone).
    pub fn collect(&mut self, read: impl Fn() -> Option<Reading> + Send + Sync + 'static) {
        self.registry
            .register_collector(Box::new(Scraped(Box::new(read))));
    }

    /// A run ended in `state`.
    pub fn run_ended(&self, state: RunState) {
        match state {
            RunState::Succeeded => self.succeeded.inc(),
            RunState::Failed => self.failed.inc(),
            RunState::Cancelled => self.cancelled.inc(),
            RunState::Queued | RunState::Running | RunState::Unspecified => 0,
        };
    }

    /// A committed evaluation's times: from dispatch to result, and its wait in the queue.
    pub fn evaluated(&self, took: Duration, waited: Duration) {
        self.evaluations_completed.inc();
        self.evaluation_seconds.observe(took.as_secs_f64());
        self.queue_wait_seconds.observe(waited.as_secs_f64());
    }
}

impl AsRef<Registry> for Metrics {
    fn as_ref(&self) -> &Registry {
        &self.registry
    }
}

/// How much work is queued and leased, and the workers' slots, as metrics report them (the
/// scheduler counts it, [`crate::dispatch::scheduler::Scheduler::load`]).
#[derive(Debug, Default, Clone, PartialEq)]
pub struct Load {
    pub tasks_queued: u64,
    pub tasks_in_flight: u64,
    pub workers: u64,
    pub workers_silent: u64,
    pub workers_fenced: u64,
    pub slots: u64,
    pub slots_busy: u64,
}

/// What the coordinator is doing, read at a scrape.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct Reading {
    /// The scheduler's queue, leases and workers.
    pub load: Load,
    pub store_bytes: u64,
    /// The unfinished runs.
    pub runs: Vec<RunProgress>,
}

/// An unfinished run's standing.
#[derive(Debug, Clone, PartialEq)]
pub struct RunProgress {
    pub id: String,
    /// The best fitness so far, once its initial round is in.
    pub best_fitness: Option<f64>,
    /// Rounds committed after the initial gait's, as `Run.round` counts them.
    pub rounds_done: u64,
    /// Rounds after the initial gait's in all (`Run.total_rounds`).
    pub rounds_total: u64,
}

/// The gauges read at a scrape, from a [`Reading`] taken then.
struct Scraped(Box<dyn Fn() -> Option<Reading> + Send + Sync>);

impl std::fmt::Debug for Scraped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Scraped")
    }
}

impl Collector for Scraped {
    fn encode(&self, encoder: DescriptorEncoder) -> Result<(), std::fmt::Error> {
        match (self.0)() {
            Some(reading) => encode_reading(&reading, encoder),
            None => Ok(()),
        }
    }
}

/// A per-run gauge: its name, help, unit, and its value for a run (None: not shown).
type PerRun = (
    &'static str,
    &'static str,
    Option<Unit>,
    fn(&RunProgress) -> Option<f64>,
);

/// Writes `reading` as gauges (names prefixed by the registry).
fn encode_reading(
    reading: &Reading,
    mut encoder: DescriptorEncoder,
) -> Result<(), std::fmt::Error> {
    let load = &reading.load;
    let gauges = [
        (
            "tasks_queued",
            "Tasks waiting for a worker's slot",
            load.tasks_queued,
        ),
        (
            "tasks_in_flight",
            "Leases held by workers (a verified task has several)",
            load.tasks_in_flight,
        ),
        (
            "workers_connected",
            "Worker sessions connected",
            load.workers,
        ),
        (
            "workers_silent",
            "Connected workers silent past the lease timeout",
            load.workers_silent,
        ),
        (
            "workers_fenced",
            "Connected workers fenced off after disagreeing in a verified run",
            load.workers_fenced,
        ),
        (
            "slots_connected",
            "Slots of the connected workers",
            load.slots,
        ),
        (
            "slots_busy",
            "Slots of the connected workers not free for a task",
            load.slots_busy,
        ),
        (
            "runs_unfinished",
            "Runs queued or running",
            reading.runs.len() as u64,
        ),
    ];
    for (name, help, value) in gauges {
        let metric =
            encoder.encode_descriptor(name, &format!("{help}."), None, MetricType::Gauge)?;
        ConstGauge::new(value as i64).encode(metric)?;
    }
    let store = encoder.encode_descriptor(
        "store_size",
        "The store's SQLite file and its write-ahead log.",
        Some(&Unit::Bytes),
        MetricType::Gauge,
    )?;
    ConstGauge::new(reading.store_bytes as i64).encode(store)?;
    let per_run: [PerRun; 4] = [
        (
            "run_best_fitness",
            "An unfinished run's best fitness so far (distance walked)",
            Some(Unit::Other("meters".into())),
            |r| r.best_fitness,
        ),
        (
            "run_rounds_done",
            "An unfinished run's rounds committed after its initial gait's (Run.round)",
            None,
            |r| Some(r.rounds_done as f64),
        ),
        (
            "run_rounds_total",
            "An unfinished run's rounds after its initial gait's in all (Run.total_rounds)",
            None,
            |r| Some(r.rounds_total as f64),
        ),
        (
            "run_progress",
            "An unfinished run's rounds done over its rounds in all",
            Some(Unit::Other("ratio".into())),
            |r| Some(r.rounds_done as f64 / r.rounds_total.max(1) as f64),
        ),
    ];
    for (name, help, unit, value) in per_run {
        let help = format!("{help}.");
        let mut family =
            encoder.encode_descriptor(name, &help, unit.as_ref(), MetricType::Gauge)?;
        for run in &reading.runs {
            if let Some(value) = value(run) {
                let labels = [("run", run.id.as_str())];
                ConstGauge::new(value).encode(family.encode_family(&labels)?)?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    fn scrape(metrics: &Metrics) -> String {
        let mut text = String::new();
        prometheus_client::encoding::text::encode(&mut text, metrics.as_ref()).unwrap();
        text
    }

    fn run(id: &str, round: u64) -> RunProgress {
        RunProgress {
            id: id.into(),
            best_fitness: Some(1.5),
            rounds_done: round,
            rounds_total: 4,
        }
    }

    #[test]
    fn a_scrape_shows_counts_and_unfinished_runs_only_while_they_are_unfinished() {
        let runs = Arc::new(Mutex::new(vec![run("a", 1), run("b", 3)]));
        let mut metrics = Metrics::new();
        let reading = runs.clone();
        metrics.collect(move || {
            Some(Reading {
                load: Load {
                    tasks_queued: 7,
                    ..Load::default()
                },
                store_bytes: 4096,
                runs: reading.lock().unwrap().clone(),
            })
        });
        metrics.evaluated(Duration::from_millis(300), Duration::from_millis(2));
        metrics.run_ended(RunState::Cancelled);
        let text = scrape(&metrics);
        for line in [
            "trot_evaluations_completed_total 1",
            "trot_evaluation_duration_seconds_count 1",
            "trot_queue_wait_seconds_count 1",
            "trot_runs_ended_total{state=\"cancelled\"} 1",
            "trot_runs_ended_total{state=\"failed\"} 0",
            "trot_tasks_queued 7",
            "trot_store_size_bytes 4096",
            "trot_runs_unfinished 2",
            "trot_run_best_fitness_meters{run=\"a\"} 1.5",
            "trot_run_rounds_done{run=\"b\"} 3.0",
            "trot_run_rounds_total{run=\"b\"} 4.0",
            "trot_run_progress_ratio{run=\"a\"} 0.25",
        ] {
            assert!(text.lines().any(|l| l == line), "no line {line} in\n{text}");
        }
        assert!(text.ends_with("# EOF\n"));
        runs.lock().unwrap().remove(0);
        let text = scrape(&metrics);
        assert!(!text.contains("run=\"a\""), "run a still shown:\n{text}");
        assert!(text.contains("trot_run_rounds_done{run=\"b\"} 3.0"));
    }
}
