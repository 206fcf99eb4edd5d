//! trot's coordinator: it holds each run's best gait and farms every round's candidates out to
//! the workers connected to it.
//!
//! Layout:
//! - [`climb`]: the hill-climber of the paper (Algorithm 1): candidate k of round r drawn from
//!   its own RNG stream, the paper's mutation rule and the seed code's, greedy selection.
//! - [`champion`]: noisy fitness, the champion re-evaluated each round and selected against by
//!   the mean of its evaluations.
//! - [`strategy`]: how a round's fitness becomes the next round's candidates: the paper's
//!   hill-climber, adaptive mutation (one-fifth rule), restarts, CMA-ES; their state stored per
//!   round.
//! - [`conditions`]: a robust run's K conditions per round (terrain seeds, start yaws and
//!   offsets), drawn from the run's seed, the same for every candidate of the round.
//! - [`spec`]: run specifications, checked field by field before anything is created.
//! - [`run`]: a run's status (state, rounds, best gait, phase times) and its watchers; a
//!   finished run keeps its summary only.
//! - [`run_history`]: a run's rounds, from its status while it runs, from the store once ended.
//! - [`run_updates`]: what a watch of a run sends: the run whole, then only what changed.
//! - [`listing`]: ListRuns a page at a time, as summaries.
//! - [`study`]: studies, named sets of runs (configurations x seeds) and their status.
//! - [`runner`]: drives one run through its rounds, a state machine from queued to done.
//! - [`trials`]: a physical run's trials, between its runner and the scheduler: each waits on
//!   the operator (approval, fitness) as the run says, invalid ones are repeated, and every
//!   change is stored at once, so that a restart never performs a trial again.
//! - [`extension`]: a succeeded run given more evaluations (ExtendRun), going on from its last
//!   round to end as one run of the total budget would.
//! - [`registry`]: runs and studies by id, in creation order, whole or a page at a time.
//! - [`scheduler`]: the one queue all runs share, served fairly; worker sessions, their free
//!   slots and the tasks leased to them; each run served only by workers of the kind it needs.
//! - [`worker_kinds`]: workers' kinds (determinism fingerprint and capabilities) and what a
//!   run needs of them: the one place where workers are matched to runs, and the index of ready
//!   workers by kind.
//! - [`outcome_check`]: every outcome a worker reports checked before it counts (finite, no
//!   farther than the top speed allows, the episode's step count).
//! - [`verification`]: verified runs (`replicas` > 1): a candidate's answers compared bit for
//!   bit, counted once enough different workers agree.
//! - [`fences`]: workers fenced off every task after disagreeing in a verified run, by name
//!   and fingerprint, until cleared or the coordinator restarts.
//! - [`store`]: the SQLite file that keeps runs, rounds and evaluations across restarts, its
//!   append-only schema migrations, deletions and copies (online backups).
//! - [`deletion`]: finished runs and studies deleted from the store and the registry, and the
//!   bundles no run uses any more removed.
//! - [`snapshot`]: a copy of the running store for `trot backup`, staged in the data folder.
//! - [`bundles`]: robot bundles by content hash, for workers to fetch, held in memory up to a
//!   cap of bytes ([`byte_lru`]) and read back from the data folder past it; those no run uses
//!   removed.
//! - [`data_folder`]: the data folder, checked writable and locked: one coordinator each.
//! - [`capacity`]: the `--max-runs` cap, places reserved atomically by concurrent creates.
//! - [`demand`]: the work outstanding for workers, as an autoscaler reads it: the candidates
//!   of unfinished runs, over the slots of one worker.
//! - [`coordinator`]: [`coordinator::Coordinator`], all of the above on a data folder: opened,
//!   its runs restored and resumed, new ones started, what it cannot take refused.
//! - [`service`]: the gRPC services (workers', clients' and KEDA's external scaler), where
//!   domain errors become statuses.
//! - [`server`]: [`server::serve`] runs them all, with health and reflection, on a listener
//!   (and health and the external scaler on a plaintext probe listener, if given) until a
//!   shutdown signal, so tests start it on port 0.
//! - [`metrics`]: the Prometheus metrics, counted where things happen (scheduler, runners)
//!   and read from the coordinator at each scrape; per-run series for unfinished runs only.
//! - [`http`]: the HTTP port (`--http-listen`), behind the client token, plain text or TLS:
//!   `/metrics` ([`http::metrics`], also what a worker's `--metrics-listen` serves) and the live
//!   dashboard ([`http::dashboard`]: its page, JSON views, event streams and the replay of a
//!   run's best gait).

pub mod bundles;
pub mod byte_lru;
pub mod capacity;
pub mod champion;
pub mod climb;
pub mod conditions;
pub mod coordinator;
pub mod data_folder;
pub mod deletion;
pub mod demand;
pub mod extension;
pub mod fences;
pub mod http;
pub mod listing;
pub mod metrics;
pub mod outcome_check;
pub mod registry;
pub mod run;
pub mod run_history;
pub mod run_updates;
pub mod runner;
pub mod scheduler;
pub mod server;
pub mod service;
pub mod snapshot;
pub mod spec;
pub mod store;
pub mod strategy;
pub mod study;
pub mod trials;
pub mod verification;
pub mod worker_kinds;
