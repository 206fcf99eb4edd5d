//! The coordinator's edges: the gRPC services (workers', clients' and KEDA's external scaler)
//! and the HTTP port (metrics and the dashboard). Domain errors become gRPC statuses and HTTP
//! answers here, and nowhere else.
//!
//! - [`server`]: [`server::serve`] runs the gRPC services, with health and reflection, on a
//!   listener (and health and the external scaler on a plaintext probe listener, if given) until
//!   a shutdown signal, so tests start it on port 0.
//! - [`service`]: the gRPC services, where domain errors become statuses.
//! - [`http`]: the HTTP port (`--http-listen`), behind the client token, plain text or TLS:
//!   `/metrics` ([`http::metrics`], also what a worker's `--metrics-listen` serves) and the live
//!   dashboard ([`http::dashboard`]: its page, JSON views, event streams and the replay of a
//!   run's best gait).

pub mod http;
pub mod server;
pub mod service;
