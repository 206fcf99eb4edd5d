//! The coordinator: everything it holds (runs, studies, the scheduler, bundles, the store, its
//! build's determinism fingerprint, computed when it opens, which its runs inside the
//! bit-identical contract require of their workers unless pinned to another) and its lifecycle on a data folder: open it, restore its
//! runs and resume the unfinished ones, start new ones, and refuse what it cannot take (more
//! runs than `--max-runs`, reserved atomically by [`crate::runs::capacity`]; a bad bundle) with a
//! domain error that the services answer as a gRPC status.

pub mod deletion;
pub mod extension;
pub mod runner;

use crate::coordinator::runner::{ResumePoint, Runner};
use crate::dispatch::scheduler::Scheduler;
use crate::dispatch::worker_kinds::Needs;
use crate::metrics::{Metrics, Reading, RunProgress};
use crate::physical::trials::{Gate, Gates, Policy};
use crate::runs::capacity::{AtCapacity, Reservation, RunCapacity};
use crate::runs::handle::{RunHandle, Runs};
use crate::runs::study::Studies;
use crate::search::champion::Champion;
use crate::search::climb::Climber;
use crate::spec::{self, Search, SpecError};
use crate::storage::bundles::{Accepted, BundleClaim, BundleStore, Unavailable};
use crate::storage::data_folder::{DataFolder, FolderError};
use crate::storage::snapshot::{self, Snapshot, SnapshotError};
use crate::storage::store::{Store, StoreError};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tracing::Instrument;
use trot_proto::states::is_finished;
use trot_proto::{self as proto, RunState};
use trot_worker::bundle::BUILTIN_NAME;
use trot_worker::fingerprint::FingerprintError;
use trot_worker::{BundleError, Fingerprint, PackedBundle, RobotBundle};

/// Everything a coordinator holds.
pub struct Coordinator {
    pub runs: Runs,
    pub studies: Studies,
    pub scheduler: Arc<Scheduler>,
    pub bundles: BundleStore,
    pub store: Arc<Store>,
    /// Most runs that may be unfinished at once (`--max-runs`), reserved atomically.
    pub capacity: RunCapacity,
    /// This build's determinism fingerprint, computed at start-up: runs inside the
    /// bit-identical contract not pinned to another are served only by workers that announce
    /// it.
    pub fingerprint: Fingerprint,
    /// Its Prometheus metrics, counted by the scheduler and the runners, the rest read from
    /// here at each scrape ([`Coordinator::metrics_reading`]).
    pub metrics: Arc<Metrics>,
    /// The trial gates of the physical runs it drives, for the operator's calls.
    pub trials: Gates,
    /// Claimed while the coordinator lives: one coordinator per data folder.
    folder: DataFolder,
}

/// A bundle accepted for a create, claimed (no removal takes it) until the create's run is
/// recorded: keep it until then.
pub struct ClaimedBundle {
    pub hash: String,
    pub accepted: Arc<Accepted>,
    _claim: BundleClaim,
}

/// Why a coordinator cannot open its data folder.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    #[error(transparent)]
    Folder(#[from] FolderError),
    #[error("opening the store {}", path.display())]
    Store { path: PathBuf, source: StoreError },
    /// The store opened but its runs or studies could not be read.
    #[error(transparent)]
    Load(StoreError),
    #[error("computing this build's determinism fingerprint: {0}")]
    Fingerprint(#[from] FingerprintError),
}

/// Why a stored unfinished run cannot resume: it fails with this as its error, and the
/// coordinator opens with the other runs.
#[derive(Debug, thiserror::Error)]
pub enum Unresumable {
    #[error("its spec is refused on resuming: {0}")]
    Spec(SpecError),
    /// Its bundle is missing from the data folder, or does not hash as it did when received.
    #[error("its robot bundle {hash} cannot be reopened: {source}")]
    Bundle {
        hash: String,
        source: Box<BundleError>,
    },
}

/// A robot bundle sent or named by a client that the coordinator did not accept.
#[derive(Debug, thiserror::Error)]
pub enum BundleRefused {
    #[error("bundle and robot: both given; give the robot's files or a reference to it, not both")]
    Both,
    #[error(
        "robot: neither builtin nor bundle_hash is set (or leave robot unset for {BUILTIN_NAME})"
    )]
    NoReference,
    #[error("robot.builtin = {0:?}: the built-in robot is {BUILTIN_NAME:?}")]
    UnknownBuiltin(String),
    #[error(
        "robot.bundle_hash: this coordinator holds no bundle with hash {0} (upload it with \
         UploadBundle, or send its files)"
    )]
    NotHeld(String),
    /// A bundle named by hash that is in the data folder but does not read back.
    #[error("robot.bundle_hash: {0}")]
    Damaged(Unavailable),
    /// An uploaded bundle the store could not record.
    #[error("the store could not record the uploaded bundle: {0}")]
    Unrecorded(StoreError),
    /// Its size or paths are wrong (the message names the bundle).
    #[error("{0}")]
    Malformed(BundleError),
    /// It unpacks, but is not a robot that builds.
    #[error("bundle: {0}")]
    NotARobot(BundleError),
    /// The task checking it was lost (the coordinator is shutting down).
    #[error("{0}")]
    Interrupted(tokio::task::JoinError),
}

impl Coordinator {
    /// Opens the coordinator kept in the folder `data` (made if missing): its store
    /// (`trot.sqlite`) and the bundles it received (`bundles/`, at most `bundle_cache_bytes`
    /// of them held in memory). Every run is loaded; unfinished ones resume from their last
    /// committed round, or fail if their bundle is missing or damaged. Workers silent for
    /// `lease_timeout` lose their leases; a task every connected worker has failed waits
    /// `fault_wait` for another. Call within a tokio runtime.
    pub fn open(
        data: &Path,
        lease_timeout: std::time::Duration,
        fault_wait: std::time::Duration,
        max_runs: usize,
        bundle_cache_bytes: usize,
    ) -> Result<Arc<Coordinator>, OpenError> {
        let fingerprint = Fingerprint::of_this_build()?;
        let folder = DataFolder::claim(data)?;
        let path = folder.store();
        let store = Store::open(&path).map_err(|source| OpenError::Store { path, source })?;
        let coordinator = Arc::new_cyclic(|this: &std::sync::Weak<Coordinator>| {
            let mut metrics = Metrics::new();
            let this = this.clone();
            metrics.collect(move || this.upgrade().map(|c| c.metrics_reading()));
            let metrics = Arc::new(metrics);
            Coordinator {
                runs: Runs::default(),
                studies: Studies::default(),
                scheduler: Arc::new(
                    Scheduler::new(lease_timeout, metrics.clone()).with_fault_wait(fault_wait),
                ),
                bundles: BundleStore::new(folder.bundles(), bundle_cache_bytes),
                store: Arc::new(store),
                capacity: RunCapacity::new(max_runs),
                fingerprint,
                metrics,
                trials: Gates::default(),
                folder,
            }
        });
        coordinator.sweep();
        for run in coordinator.store.load_runs().map_err(OpenError::Load)? {
            coordinator.restore(run);
        }
        for study in coordinator.store.load_studies().map_err(OpenError::Load)? {
            let study = Arc::new(study);
            coordinator.studies.insert(&study.id, study.clone());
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

    /// Reserves places for `more` new runs, or refuses if they would take the unfinished runs
    /// past `--max-runs`; [`Coordinator::launch`] turns the places into runs.
    pub fn reserve(&self, more: usize) -> Result<Reservation<'_>, AtCapacity> {
        self.capacity.reserve(&self.runs, more)
    }

    /// The robot of a create, claimed until the run that will name it is recorded: the files
    /// sent (checked, unpacked and loaded), the bundle a reference names, or, with neither,
    /// the built-in robot.
    pub async fn robot_bundle(
        self: &Arc<Self>,
        bundle: Option<proto::Bundle>,
        robot: Option<proto::RobotRef>,
    ) -> Result<ClaimedBundle, BundleRefused> {
        use proto::robot_ref::Robot;
        match (bundle, robot.map(|r| r.robot)) {
            (Some(_), Some(_)) => Err(BundleRefused::Both),
            (Some(bundle), None) => self.accept_bundle(PackedBundle::from(bundle)).await,
            (None, Some(None)) => Err(BundleRefused::NoReference),
            (None, None) => self.accept_builtin(BUILTIN_NAME).await,
            (None, Some(Some(Robot::Builtin(name)))) => self.accept_builtin(&name).await,
            (None, Some(Some(Robot::BundleHash(hash)))) => {
                let claim = self.bundles.claim().await;
                let accepted = self.fetch_bundle(hash.clone()).await.map_err(|e| match e {
                    Unavailable::Unknown(hash) => BundleRefused::NotHeld(hash),
                    other => BundleRefused::Damaged(other),
                })?;
                Ok(ClaimedBundle {
                    hash,
                    accepted,
                    _claim: claim,
                })
            }
        }
    }

    /// Keeps an uploaded bundle (checked as a create's) and records it in the store, so that
    /// it stays across restarts and deletions; answers its hash, robot and size.
    pub async fn upload_bundle(
        self: &Arc<Self>,
        bundle: proto::Bundle,
    ) -> Result<proto::UploadBundleResponse, BundleRefused> {
        let claimed = self.accept_bundle(PackedBundle::from(bundle)).await?;
        let upload = proto::UploadBundleResponse {
            hash: claimed.hash.clone(),
            robot: claimed.accepted.robot.clone(),
            size: claimed.accepted.packed.size() as u64,
        };
        self.store
            .record_upload(&upload)
            .map_err(BundleRefused::Unrecorded)?;
        tracing::info!(bundle = %upload.hash, robot = %upload.robot, "bundle uploaded");
        Ok(upload)
    }

    /// The robot compiled in under `name`, packed and accepted as a sent bundle would be.
    async fn accept_builtin(self: &Arc<Self>, name: &str) -> Result<ClaimedBundle, BundleRefused> {
        if name != BUILTIN_NAME {
            return Err(BundleRefused::UnknownBuiltin(name.to_string()));
        }
        let packed = RobotBundle::builtin()
            .and_then(|robot| PackedBundle::pack(&robot))
            .map_err(BundleRefused::NotARobot)?;
        self.accept_bundle(packed).await
    }

    /// Checks, unpacks and loads a robot bundle, claimed until the run that will name it is
    /// recorded. Its checks (paths, sizes, the file count) and its loading run on a blocking
    /// thread: a bundle of many files cannot hold up the runtime's threads meanwhile.
    async fn accept_bundle(
        self: &Arc<Self>,
        packed: PackedBundle,
    ) -> Result<ClaimedBundle, BundleRefused> {
        let claim = self.bundles.claim().await;
        let coordinator = self.clone();
        let (hash, accepted) = tokio::task::spawn_blocking(move || {
            packed.check(None).map_err(BundleRefused::Malformed)?;
            coordinator
                .bundles
                .accept(packed)
                .map_err(BundleRefused::NotARobot)
        })
        .await
        .map_err(BundleRefused::Interrupted)??;
        Ok(ClaimedBundle {
            hash,
            accepted,
            _claim: claim,
        })
    }

    /// A consistent copy of the store, taken while runs go on, in a folder of its own that
    /// goes when the copy is dropped.
    pub async fn snapshot(self: &Arc<Self>) -> Result<Snapshot, SnapshotError> {
        let (store, snapshots) = (self.folder.store(), self.folder.snapshots());
        tokio::task::spawn_blocking(move || snapshot::take(&store, &snapshots))
            .await
            .map_err(|_| SnapshotError::Interrupted)?
    }

    /// On opening: removes the copies of the store that a backup left unsent, and the bundles
    /// no stored run or study names (a deletion stopped before removing its bundle). What
    /// cannot be removed is logged and stays.
    fn sweep(&self) {
        if let Err(e) = snapshot::clear_leftovers(&self.folder.snapshots()) {
            tracing::warn!("removing the unsent backups: {e}");
        }
        let swept = self
            .store
            .bundles_in_use()
            .map_err(|e| e.to_string())
            .and_then(|in_use| self.bundles.sweep(&in_use).map_err(|e| e.to_string()));
        match swept {
            Ok(removed) => {
                for hash in removed {
                    tracing::info!(bundle = %hash, "bundle removed: no stored run uses it");
                }
            }
            Err(e) => tracing::warn!("sweeping unused bundles: {e}"),
        }
    }

    /// The bundle of `hash` for a worker: from memory, or read back from the data folder.
    pub async fn fetch_bundle(
        self: &Arc<Self>,
        hash: String,
    ) -> Result<Arc<Accepted>, Unavailable> {
        let coordinator = self.clone();
        let reading = hash.clone();
        tokio::task::spawn_blocking(move || coordinator.bundles.fetch(&reading))
            .await
            .map_err(|_| Unavailable::Interrupted(hash))?
    }

    /// A new run's first status, under a fresh random id.
    pub fn new_run(spec: proto::RunSpec, bundle_hash: &str) -> Arc<RunHandle> {
        RunHandle::new(proto::Run {
            id: uuid::Uuid::new_v4().simple().to_string()[..12].to_string(),
            total_rounds: spec::rounds(&spec),
            bit_identical: spec::bit_identical(&spec),
            spec: Some(spec),
            bundle_hash: bundle_hash.to_string(),
            state: RunState::Queued as i32,
            best_fitness: f64::NEG_INFINITY,
            ..Default::default()
        })
    }

    /// Lists new runs (already in the store) in the places reserved for them and starts
    /// driving them, each with its search.
    pub fn launch(
        &self,
        reservation: Reservation<'_>,
        runs: Vec<(Arc<RunHandle>, Search)>,
        accepted: &Accepted,
    ) {
        let handles: Vec<Arc<RunHandle>> = runs.iter().map(|(run, _)| run.clone()).collect();
        reservation.admit(&self.runs, &handles);
        for (run, search) in runs {
            self.start(run, accepted, search);
        }
    }

    /// Starts driving a new or resumed run.
    fn start(&self, run: Arc<RunHandle>, accepted: &Accepted, search: Search) {
        let status = run.status();
        let spec = status.spec.clone().unwrap_or_default();
        let resume = status.rounds.last().map(|last| ResumePoint {
            round: last.round,
            best: status.best_gait.clone().unwrap_or_default().into(),
            best_fitness: last.best_fitness,
            strategy_state: last.strategy_state.clone(),
            champion: (last.champion_evaluations > 0).then_some(Champion {
                mean: last.champion_mean,
                evaluations: last.champion_evaluations,
            }),
        });
        let needs = self.needs(&spec);
        let trials = Policy::of(&spec).map(|policy| {
            let gate = Gate::new(
                run.clone(),
                self.scheduler.clone(),
                self.store.clone(),
                needs.clone(),
                policy,
            );
            self.trials.insert(gate.clone());
            gate
        });
        let runner = Runner {
            run,
            scheduler: self.scheduler.clone(),
            store: self.store.clone(),
            metrics: self.metrics.clone(),
            climber: Climber {
                bounds: accepted.bounds.clone(),
                mutation: search.mutation,
                scale: spec.mutation_scale,
                seed: spec.seed(),
            },
            strategy: search.strategy,
            envelope: accepted.envelope.clone(),
            rounds: spec::rounds(&spec),
            needs,
            spec,
            bundle_hash: status.bundle_hash,
            resume,
            trials,
        };
        // Every line a run's runner logs carries its id; a round's lines the round too.
        let span = tracing::info_span!("run", run = %runner.run.id);
        tokio::spawn(runner.drive().instrument(span));
    }

    /// What a run of `spec` needs of its workers: every capability it requires, and the
    /// fingerprint of its pin, or else, for a run inside the bit-identical contract, this
    /// coordinator's own (a run outside it is served by workers of any build).
    fn needs(&self, spec: &proto::RunSpec) -> Needs {
        let requires = spec::requirements(spec);
        let fingerprint = match spec.worker_fingerprint.as_str() {
            "" if requires.bit_identical() => Some(self.fingerprint.to_string()),
            "" => None,
            pinned => Some(pinned.to_string()),
        };
        Needs {
            requires,
            fingerprint,
        }
    }

    /// What the metrics read at a scrape: the scheduler's load, the store's size on disk (its
    /// file and write-ahead log) and where each unfinished run stands.
    pub fn metrics_reading(&self) -> Reading {
        let store = self.folder.store();
        let mut wal = store.clone().into_os_string();
        wal.push("-wal");
        let bytes = |path: &Path| std::fs::metadata(path).map_or(0, |m| m.len());
        let runs = self
            .runs
            .list()
            .iter()
            .filter_map(|run| {
                run.peek(|r| {
                    (!is_finished(r)).then(|| RunProgress {
                        id: r.id.clone(),
                        best_fitness: (!r.rounds.is_empty()).then_some(r.best_fitness),
                        rounds_done: u64::from(r.round),
                        rounds_total: u64::from(r.total_rounds),
                    })
                })
            })
            .collect();
        Reading {
            load: self.scheduler.load(),
            store_bytes: bytes(&store) + bytes(Path::new(&wal)),
            runs,
        }
    }

    /// The connected workers, each marked if its fingerprint is not this coordinator's.
    pub fn workers(&self) -> Vec<proto::WorkerInfo> {
        self.scheduler.workers(self.fingerprint.as_str())
    }

    /// Lists a stored run and, if it is unfinished, resumes it; a run that cannot resume fails
    /// with the reason as its error, and the others go on. A spec stored before runs stated
    /// their requirements reads as requiring the default, as every run then did.
    fn restore(&self, mut run: proto::Run) {
        if let Some(spec) = run.spec.as_mut() {
            spec.requires = spec::requirements(spec).to_vec();
            run.bit_identical = spec::bit_identical(spec);
        }
        let handle = RunHandle::new(run.clone());
        self.runs.insert(&handle.id, handle.clone());
        if is_finished(&run) {
            return;
        }
        match self.resumable(&run) {
            Ok((accepted, search)) => {
                tracing::info!(run = %run.id, round = run.round, "resuming");
                self.start(handle, &accepted, search);
            }
            Err(why) => {
                tracing::error!(run = %run.id, "cannot resume: {why}");
                let error = match self
                    .store
                    .set_state(&run.id, RunState::Failed, &why.to_string())
                {
                    Ok(()) => why.to_string(),
                    Err(e) => format!("{why} (and the store could not record the end: {e})"),
                };
                handle.end(RunState::Failed, error);
            }
        }
    }

    /// What a stored unfinished run needs to resume: its bundle, reopened, and its search.
    fn resumable(&self, run: &proto::Run) -> Result<(Arc<Accepted>, Search), Unresumable> {
        let spec = run.spec.clone().unwrap_or_default();
        let search = spec::check(&spec).map_err(Unresumable::Spec)?;
        let accepted =
            self.bundles
                .reopen(&run.bundle_hash)
                .map_err(|source| Unresumable::Bundle {
                    hash: run.bundle_hash.clone(),
                    source: Box::new(source),
                })?;
        Ok((accepted, search))
    }
}
