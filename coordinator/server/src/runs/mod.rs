//! Runs and studies as the coordinator holds them: each run's status and its watchers, the
//! registry of runs and studies by id, their rounds read back, what a watcher is sent, pages of
//! runs, the `--max-runs` cap and the work the runs ask of workers. What drives a run through
//! its rounds, and the operations that cross runs, the store and bundles (extend, delete), are
//! the coordinator's ([`crate::coordinator`]).
//!
//! - [`handle`]: a run's status (state, rounds, best gait, phase times) and its watchers; a
//!   finished run keeps its summary only.
//! - [`registry`]: runs and studies by id, in creation order, whole or a page at a time.
//! - [`history`]: a run's rounds, from its status while it runs, from the store once ended.
//! - [`updates`]: what a watch of a run sends: the run whole, then only what changed.
//! - [`listing`]: ListRuns a page at a time, as summaries.
//! - [`study`]: studies, named sets of runs (configurations x seeds) and their status.
//! - [`capacity`]: the `--max-runs` cap, places reserved atomically by concurrent creates.
//! - [`demand`]: the work outstanding for workers, as an autoscaler reads it.

pub mod capacity;
pub mod demand;
pub mod handle;
pub mod history;
pub mod listing;
pub mod registry;
pub mod study;
pub mod updates;
