//! The gRPC services, over the state they share.
//!
//! - [`workers`]: `trot.v1.WorkerService`, the workers' stream and bundle fetch;
//! - [`clients`]: `trot.v1.TrotService`, runs and workers for clients;
//! - [`studies`]: its study calls.

pub mod clients;
pub mod studies;
pub mod workers;

use crate::bundles::{Accepted, BundleStore};
use crate::climb::{Climber, Mutation};
use crate::run::{RunHandle, Runs, is_finished};
use crate::runner::Runner;
use crate::scheduler::Scheduler;
use crate::spec;
use crate::store::Store;
use crate::study::{Member, Studies, StudyRecord};
use anyhow::Context;
use std::path::Path;
use std::sync::Arc;
use tonic::Status;
use trot_proto::{self as proto, RunState};
use trot_worker::PackedBundle;

/// Everything a coordinator holds.
pub struct Coordinator {
    pub runs: Runs,
    pub studies: Studies,
    pub scheduler: Arc<Scheduler>,
    pub bundles: BundleStore,
    pub store: Arc<Store>,
    /// Most runs that may be unfinished at once.
    pub max_runs: usize,
    /// Held while the coordinator lives: one coordinator per data folder.
    _lock: std::fs::File,
}

/// Refuses a data folder this process cannot write to, before anything is opened in it:
/// SQLite would otherwise open the store read-only and fail at the first commit.
fn check_writable(data: &Path) -> anyhow::Result<()> {
    let probe = data.join(format!(".trot-write-check-{}", std::process::id()));
    std::fs::write(&probe, b"")
        .and_then(|()| std::fs::remove_file(&probe))
        .with_context(|| {
            format!(
                "the data folder {} is not writable by this user (the coordinator keeps its \
                 store and robot bundles there)",
                data.display()
            )
        })
}

/// Takes the data folder's lock (`DATA/lock`), refusing a folder another coordinator holds:
/// two would resume the same runs and commit their rounds twice. The operating system drops
/// the lock when the process ends, however it ends.
fn lock_folder(data: &Path) -> anyhow::Result<std::fs::File> {
    let path = data.join("lock");
    // Opened for reading when it exists: a lock needs no write access to the file.
    let file = match std::fs::File::open(&path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => std::fs::File::create(&path),
        opened => opened,
    }
    .with_context(|| format!("opening the lock file {}", path.display()))?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => anyhow::bail!(
            "another coordinator is using the data folder {} (it holds {}): stop it, or give \
             this one another --data",
            data.display(),
            path.display()
        ),
        Err(std::fs::TryLockError::Error(e)) => {
            Err(e).with_context(|| format!("locking {}", path.display()))
        }
    }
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
        check_writable(data)?;
        let lock = lock_folder(data)?;
        let path = data.join("trot.sqlite");
        let store =
            Store::open(&path).with_context(|| format!("opening the store {}", path.display()))?;
        let coordinator = Arc::new(Coordinator {
            runs: Runs::default(),
            studies: Studies::default(),
            scheduler: Arc::new(Scheduler::new(lease_timeout)),
            bundles: BundleStore::new(data.join("bundles")),
            store: Arc::new(store),
            max_runs,
            _lock: lock,
        });
        for run in coordinator.store.load_runs()? {
            coordinator.restore(run)?;
        }
        for study in coordinator.store.load_studies()? {
            let record = Arc::new(StudyRecord {
                id: study.id,
                spec: study.spec,
                bundle_hash: study.bundle_hash,
                runs: study
                    .runs
                    .into_iter()
                    .map(|(run_id, config, seed_index)| Member {
                        run_id,
                        config,
                        seed_index,
                    })
                    .collect(),
            });
            coordinator.studies.insert(&record.id, record.clone());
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

    /// Refuses `more` new runs if they would take the unfinished runs past `max_runs`.
    #[allow(clippy::result_large_err)]
    pub fn check_capacity(&self, more: usize) -> Result<(), Status> {
        let unfinished = self
            .runs
            .list()
            .iter()
            .filter(|r| !r.peek(is_finished))
            .count();
        if unfinished + more > self.max_runs {
            return Err(Status::resource_exhausted(format!(
                "{unfinished} runs are unfinished and {more} more were asked for; this \
                 coordinator takes at most {max} at once (--max-runs {max}): wait for some to end \
                 or cancel them",
                max = self.max_runs
            )));
        }
        Ok(())
    }

    /// Checks, unpacks and loads a robot bundle sent by a client; returns its hash.
    pub async fn accept_bundle(
        self: &Arc<Self>,
        bundle: Option<proto::Bundle>,
    ) -> Result<(String, Arc<Accepted>), Status> {
        let bundle = bundle
            .ok_or_else(|| Status::invalid_argument("bundle: missing (the robot's files)"))?;
        let packed = PackedBundle::from(bundle);
        packed
            .check(None)
            .map_err(|e| Status::invalid_argument(e.to_string()))?;
        let coordinator = self.clone();
        tokio::task::spawn_blocking(move || coordinator.bundles.accept(packed))
            .await
            .map_err(|e| Status::internal(e.to_string()))?
            .map_err(|e| Status::invalid_argument(format!("bundle: {e}")))
    }

    /// A new run's first status, under a fresh random id.
    pub fn new_run(spec: proto::RunSpec, bundle_hash: &str) -> Arc<RunHandle> {
        RunHandle::new(proto::Run {
            id: uuid::Uuid::new_v4().simple().to_string()[..12].to_string(),
            total_rounds: spec::rounds(&spec),
            spec: Some(spec),
            bundle_hash: bundle_hash.to_string(),
            state: RunState::Queued as i32,
            best_fitness: f64::NEG_INFINITY,
            ..Default::default()
        })
    }

    /// Lists a new run (already in the store) and starts driving it.
    pub fn launch(&self, run: Arc<RunHandle>, accepted: &Accepted, mutation: Mutation) {
        self.runs.insert(&run.id, run.clone());
        self.start(run, accepted.bounds.clone(), mutation);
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
        self.runs.insert(&handle.id, handle.clone());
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
