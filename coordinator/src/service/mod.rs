//! The gRPC services, over the state they share.
//!
//! - [`workers`]: `trot.v1.WorkerService`, the workers' stream and bundle fetch;
//! - [`clients`]: `trot.v1.TrotService`, runs and workers for clients.

pub mod clients;
pub mod workers;

use crate::bundles::BundleStore;
use crate::climb::{Climber, Mutation};
use crate::run::{RunHandle, Runs, is_finished};
use crate::runner::Runner;
use crate::scheduler::Scheduler;
use crate::spec;
use crate::store::Store;
use anyhow::Context;
use std::path::Path;
use std::sync::Arc;
use trot_proto as proto;

/// Everything a coordinator holds.
pub struct Coordinator {
    pub runs: Runs,
    pub scheduler: Arc<Scheduler>,
    pub bundles: BundleStore,
    pub store: Arc<Store>,
    /// Most runs that may be unfinished at once.
    pub max_runs: usize,
}

impl Coordinator {
    /// Opens the coordinator kept in the folder `data` (made if missing): its store
    /// (`trot.sqlite`) and unpacked bundles (`bundles/`). Every run is loaded; unfinished ones
    /// resume from their last committed round. Workers silent for `lease_timeout` lose their
    /// leases. Call within a tokio runtime.
    pub fn open(
        data: &Path,
        lease_timeout: std::time::Duration,
        max_runs: usize,
    ) -> anyhow::Result<Arc<Coordinator>> {
        std::fs::create_dir_all(data).with_context(|| format!("creating {}", data.display()))?;
        let path = data.join("trot.sqlite");
        let store =
            Store::open(&path).with_context(|| format!("opening the store {}", path.display()))?;
        let coordinator = Arc::new(Coordinator {
            runs: Runs::default(),
            scheduler: Arc::new(Scheduler::new(lease_timeout)),
            bundles: BundleStore::new(data.join("bundles")),
            store: Arc::new(store),
            max_runs,
        });
        for run in coordinator.store.load_runs()? {
            coordinator.restore(run)?;
        }
        let scheduler = Arc::downgrade(&coordinator.scheduler);
        let period = coordinator.scheduler.heartbeat_interval();
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(period);
            loop {
                tick.tick().await;
                let Some(scheduler) = scheduler.upgrade() else {
                    return;
                };
                scheduler.expire_silent();
            }
        });
        Ok(coordinator)
    }

    /// Starts driving a new or resumed run.
    pub fn start(&self, run: Arc<RunHandle>, bounds: trot_worker::GaitBounds, mutation: Mutation) {
        let status = run.status();
        let spec = status.spec.clone().unwrap_or_default();
        let resume = status.rounds.last().map(|last| {
            let best = status.best_gait.clone().unwrap_or_default().into();
            (last.round, best, last.best_fitness)
        });
        let runner = Runner {
            run,
            scheduler: self.scheduler.clone(),
            store: self.store.clone(),
            climber: Climber {
                bounds,
                mutation,
                scale: spec.mutation_scale,
                seed: spec.seed,
            },
            rounds: spec::rounds(&spec),
            spec,
            bundle_hash: status.bundle_hash,
            resume,
        };
        tokio::spawn(runner.drive());
    }

    fn restore(&self, run: proto::Run) -> anyhow::Result<()> {
        let handle = RunHandle::new(run.clone());
        self.runs.insert(handle.clone());
        if is_finished(&run) {
            return Ok(());
        }
        let spec = run.spec.clone().unwrap_or_default();
        let mutation =
            spec::check(&spec).map_err(|s| anyhow::anyhow!("run {}: {}", run.id, s.message()))?;
        let accepted = self
            .bundles
            .reopen(&run.bundle_hash)
            .with_context(|| format!("run {}: its robot bundle", run.id))?;
        tracing::info!(run = %run.id, round = run.round, "resuming");
        self.start(handle, accepted.bounds.clone(), mutation);
        Ok(())
    }
}
