//! `trot bench`: one module per measurement, [`run`] dispatches. [`cluster`] also holds what
//! the benches that start local clusters share (the runs they create, the verdict beside a
//! target, the round overhead), and [`process_stats`] what those that measure real processes
//! read from /proc.

mod cluster;
mod coordinator;
mod faults;
mod fingerprint;
mod memory;
mod metrics;
mod process_stats;
mod sim;
mod worker;

use super::runtime;
use crate::cli::BenchCommand;

pub fn run(command: &BenchCommand) -> anyhow::Result<()> {
    match command {
        BenchCommand::Sim(args) => sim::run(args),
        BenchCommand::Fingerprint(args) => fingerprint::run(args),
        BenchCommand::Cluster(args) => runtime()?.block_on(cluster::run(args)),
        BenchCommand::Coordinator(args) => runtime()?.block_on(coordinator::run(args)),
        BenchCommand::Faults(args) => runtime()?.block_on(faults::run(args)),
        BenchCommand::Memory(args) => runtime()?.block_on(memory::run(args)),
        BenchCommand::Metrics(args) => runtime()?.block_on(metrics::run(args)),
        BenchCommand::Worker(args) => runtime()?.block_on(worker::run(args)),
    }
}
