//! trot's end-to-end tests: real `trot` processes (coordinators, workers, client commands) on
//! loopback, and the real services the deploy recipes name. One test binary, so that the
//! shared support code is compiled and the binary linked once (each file its own binary took
//! most of CI's test build); run one file's tests with a filter, for example
//! `cargo test --release -p trot --test e2e cluster::`.
//!
//! Layout, one module per concern:
//! - [`support`]: the `trot` binary under test, clusters of it, raw protocol clients, bounded
//!   waits, the Python venvs and the services (Slurm, Compose) tests drive;
//! - runs and the cluster: [`cluster`], [`study`], [`open_questions`] (the plateau and the
//!   Pareto duration), [`strategies`], [`continuing`],
//!   [`fingerprint`], [`verified`], [`untrusted`], [`bundles`], [`capabilities`], [`envelope`]
//!   (the safety envelope of a physical robot), [`noisy`] (noisy fitness: the champion
//!   re-evaluated), [`terrains`] (rough ground and robust fitness), [`export`], [`evaluators`]
//!   (the Python SDK's workers), [`physical`] (a real robot's trials, with a stand-in for
//!   hardware);
//! - faults and stops: [`faults`], [`stopping`], [`netns`], [`soak`], [`store`], [`deletion`],
//!   [`seams`] (two features meeting in a chosen order: extend and delete, cancel and commit);
//! - the API's edges: [`api`], [`reflection`], [`limits`], [`listings`], [`wire`],
//!   [`security`], [`cli`], [`golden`];
//! - operations: [`logs`], [`prometheus`], [`dashboard`];
//! - deploy recipes: [`compose`], [`kubernetes`], [`slurm`], [`systemd`].

mod support;

mod api;
mod bundles;
mod capabilities;
mod cli;
mod cluster;
mod compose;
mod continuing;
mod dashboard;
mod deletion;
mod envelope;
mod evaluators;
mod export;
mod faults;
mod fingerprint;
mod golden;
mod kubernetes;
mod limits;
mod listings;
mod logs;
mod netns;
mod noisy;
mod open_questions;
mod physical;
mod prometheus;
mod reflection;
mod seams;
mod security;
mod slurm;
mod soak;
mod stopping;
mod store;
mod strategies;
mod study;
mod systemd;
mod terrains;
mod untrusted;
mod verified;
mod wire;
