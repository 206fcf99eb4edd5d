//! Physical runs: runs whose every task is a trial on a real robot, performed by an evaluator
//! beside it and, if the run asks, approved and measured by an operator (docs/physical.md).
//!
//! - [`trials`]: a physical run's trials, between its runner and the scheduler: each waits on
//!   the operator (approval, fitness) as the run says, invalid ones are repeated, and every
//!   change is stored at once.

pub mod trials;
