//! The gRPC services over the [`Coordinator`](crate::coordinator::Coordinator), the only
//! place where its domain errors become gRPC statuses.
//!
//! - [`workers`]: `trot.v1.WorkerService`, the workers' stream and bundle fetch;
//! - [`clients`]: `trot.v1.TrotService`, runs and workers for clients;
//! - [`studies`]: its study calls;
//! - [`backups`]: its Backup call, a copy of the store streamed in chunks;
//! - [`trials`]: its calls on a physical run's trials (list, approve, reject, fitness);
//! - [`scaler`]: `externalscaler.ExternalScaler`, KEDA's external scaler, on the probe port;
//! - [`refusals`]: the status each domain error is answered with.

pub mod backups;
pub mod clients;
mod refusals;
pub mod scaler;
pub mod studies;
pub mod trials;
pub mod workers;
