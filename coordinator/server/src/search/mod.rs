//! The search: how a run's candidates are drawn and its best gait chosen. Synchronous and free
//! of tokio: given a run's seed, spec and fitness values, everything here is a pure function, the
//! core of the bit-identity contract (docs/reliability.md).
//!
//! - [`climb`]: the paper's Algorithm 1: candidate k of round r drawn from its own RNG stream,
//!   the paper's mutation rule and the seed code's, greedy selection.
//! - [`champion`]: noisy fitness, the champion re-evaluated each round and selected against by
//!   the mean of its evaluations.
//! - [`strategy`]: how a round's fitness becomes the next round's candidates: the paper's
//!   hill-climber, adaptive mutation (one-fifth rule), restarts, CMA-ES; their state stored per
//!   round.
//! - [`conditions`]: a robust run's K conditions per round (terrain seeds, start yaws and
//!   offsets), drawn from the run's seed, the same for every candidate of the round.

pub mod champion;
pub mod climb;
pub mod conditions;
pub mod strategy;
