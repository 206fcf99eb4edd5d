//! trot's coordinator: it holds each run's best gait and farms every round's candidates out to
//! the workers connected to it.
//!
//! Layout, by concept, each folder's `//!` saying what lives in it. Dependencies point down this
//! list (a folder uses only those below it; `.ci/import-cycles` checks it in CI):
//! - [`api`]: the edges: gRPC services, the server that runs them (health, reflection, the
//!   probe port), the HTTP port (metrics, dashboard) and TLS; domain errors become statuses here.
//! - [`coordinator`]: [`coordinator::Coordinator`], everything below on a data folder: opened,
//!   its runs restored and resumed, new ones started and driven through their rounds (the
//!   runner), extended and deleted, what it cannot take refused.
//! - [`physical`]: a physical run's trials and the operator's part in them.
//! - [`runs`]: runs and studies as held in memory: status and watchers, registry, history,
//!   updates, listings, the `--max-runs` cap, the work they ask of workers.
//! - [`dispatch`]: the scheduler (one fair queue, sessions, leases), worker kinds, outcome
//!   checks, verification and fences.
//! - [`storage`]: the SQLite store, its snapshots and backups, the data folder, robot bundles.
//! - [`search`]: the bit-identity core, synchronous and free of tokio: random streams, mutation,
//!   strategies, the champion, a robust run's conditions.
//! - [`spec`]: run specifications, defaulted and checked field by field before anything is
//!   created.
//! - [`metrics`]: the Prometheus metrics, counted where things happen (scheduler, runners) and
//!   read from the coordinator at each scrape.
//! - [`pause_points`]: test-only places where an end-to-end test holds the coordinator to play a
//!   race in a chosen order; off unless a test's environment turns them on.

pub mod api;
pub mod coordinator;
pub mod dispatch;
pub mod metrics;
pub mod pause_points;
pub mod physical;
pub mod runs;
pub mod search;
pub mod spec;
pub mod storage;
