//! trot clusters on this machine, as real processes of the `trot` binary: one `trot coordinator`
//! and the `trot worker` processes dialling it. `trot up` and `trot study` without
//! `--coordinator` (their local cluster), `trot bench cluster`, `trot bench faults` and the
//! end-to-end tests all start their clusters here, so that there is one way to do it.
//!
//! The coordinator's bound address is read from the file its `--listen-file` names, never from
//! its log; it is ready when its standard health service (grpc.health.v1) answers SERVING for
//! the client service. Every process is killed when its handle is dropped.
//!
//! Layout:
//! - [`cluster`]: [`Cluster`], a coordinator and its workers, with the faults the tests and
//!   benches inject (restarts, signals);
//! - [`coordinator`]: [`CoordinatorConfig`] and the coordinator process;
//! - [`worker`]: [`WorkerConfig`] and a worker process;
//! - `process`: what the two processes share: killed when dropped, signalled and waited for;
//! - [`listen_file`]: the file a coordinator writes its bound address to, both sides;
//! - [`readiness`]: waiting for the listen file and for SERVING;
//! - [`log_tail`]: the last lines a captured coordinator logged, for error messages;
//! - [`signal`]: the signals sent to processes;
//! - [`error`]: what can go wrong, as [`HarnessError`].

pub mod cluster;
pub mod coordinator;
pub mod error;
pub mod listen_file;
pub mod log_tail;
mod process;
pub mod readiness;
pub mod signal;
pub mod worker;

pub use cluster::Cluster;
pub use coordinator::{CoordinatorConfig, Log};
pub use error::HarnessError;
pub use signal::Signal;
pub use trot_proto::dial::ClientTls;
pub use worker::WorkerConfig;
