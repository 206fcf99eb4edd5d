//! The worker's Prometheus metrics (names prefixed `trot_worker_`): the episodes it simulated
//! and how long each took, and its slots, busy or not. The simulation threads count them as
//! episodes start and end (atomics, and a short lock for the histogram); `trot worker
//! --metrics-listen` serves them. docs/operations.md lists them.

use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::{Histogram, exponential_buckets};
use prometheus_client::registry::{Registry, Unit};
use std::time::Instant;

#[derive(Debug)]
pub struct WorkerMetrics {
    registry: Registry,
    episodes: Counter,
    episode_seconds: Histogram,
    slots_busy: Gauge,
}

impl WorkerMetrics {
    /// The metrics of a worker of `slots` simulation threads, nothing simulated yet.
    pub fn new(slots: u32) -> WorkerMetrics {
        let mut registry = Registry::with_prefix("trot_worker");
        let episodes = Counter::default();
        registry.register(
            "episodes",
            "Episodes simulated (whatever their result; tasks skipped as cancelled excluded)",
            episodes.clone(),
        );
        let episode_seconds = Histogram::new(exponential_buckets(0.01, 2.0, 14));
        registry.register_with_unit(
            "episode_duration",
            "Wall time of each episode simulated",
            Unit::Seconds,
            episode_seconds.clone(),
        );
        let slots_busy = Gauge::default();
        registry.register(
            "slots_busy",
            "Slots simulating an episode now",
            slots_busy.clone(),
        );
        let total = Gauge::<i64>::default();
        total.set(i64::from(slots));
        registry.register("slots", "Slots (simulation threads) of this worker", total);
        WorkerMetrics {
            registry,
            episodes,
            episode_seconds,
            slots_busy,
        }
    }

    /// Runs `episode` on a slot, counting it busy meanwhile, then the episode and its time.
    pub fn episode<T>(&self, episode: impl FnOnce() -> T) -> T {
        self.slots_busy.inc();
        let started = Instant::now();
        let outcome = episode();
        self.episode_seconds
            .observe(started.elapsed().as_secs_f64());
        self.episodes.inc();
        self.slots_busy.dec();
        outcome
    }
}

impl AsRef<Registry> for WorkerMetrics {
    fn as_ref(&self) -> &Registry {
        &self.registry
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_episode_is_counted_with_its_slot_busy_while_it_runs() {
        let metrics = WorkerMetrics::new(3);
        let busy_inside = metrics.episode(|| metrics.slots_busy.get());
        assert_eq!(busy_inside, 1);
        let mut text = String::new();
        prometheus_client::encoding::text::encode(&mut text, &metrics.registry).unwrap();
        for line in [
            "trot_worker_episodes_total 1",
            "trot_worker_episode_duration_seconds_count 1",
            "trot_worker_slots_busy 0",
            "trot_worker_slots 3",
        ] {
            assert!(text.lines().any(|l| l == line), "no line {line} in\n{text}");
        }
    }
}
