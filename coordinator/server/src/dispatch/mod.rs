//! Dispatch: a run's tasks out to workers and their answers back. The one queue all runs share,
//! worker sessions and their leases, which workers may serve which run, every outcome checked,
//! verified runs' answers compared, and the workers fenced off for disagreeing.
//!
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

pub mod fences;
pub mod outcome_check;
pub mod scheduler;
pub mod verification;
pub mod worker_kinds;
