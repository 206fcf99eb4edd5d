//! The gRPC services, over the state they share.
//!
//! - [`workers`]: `trot.v1.WorkerService`, the workers' stream and bundle fetch;
//! - [`clients`]: `trot.v1.TrotService`, runs and workers for clients.

pub mod clients;
pub mod workers;

use crate::bundles::BundleStore;
use crate::run::Runs;
use crate::scheduler::Scheduler;
use std::path::PathBuf;
use std::sync::Arc;

/// Everything a coordinator holds.
pub struct Coordinator {
    pub runs: Runs,
    pub scheduler: Arc<Scheduler>,
    pub bundles: BundleStore,
}

impl Coordinator {
    /// A coordinator keeping its files (unpacked bundles) under `data`.
    pub fn new(data: PathBuf) -> Arc<Coordinator> {
        Arc::new(Coordinator {
            runs: Runs::default(),
            scheduler: Arc::new(Scheduler::new()),
            bundles: BundleStore::new(data.join("bundles")),
        })
    }
}
