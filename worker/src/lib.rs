//! trot's worker side: everything needed to turn a gait into a distance walked.
//!
//! Layout, in the order data flows through it:
//!
//! - [`manifest`]: `robot.toml`, what a bundle says about its robot beyond the URDF (driven
//!   joints in gait order, gait bounds, motor gains, spawn pose, forward axis), and the defaults
//!   inferred for a bare URDF.
//! - [`urdf`]: reading a URDF with urdf-rs and refusing broken ones (dangling joints, cycles,
//!   missing meshes, mesh paths that escape the bundle) before rapier sees them.
//! - [`bundle_error`]: [`BundleError`], why a bundle was refused, shared by the modules that
//!   read, check, build and pack bundles.
//! - [`bundle`]: a robot bundle on disk (a folder, a `robot.toml`, or a bare URDF) or the
//!   built-in robot, loaded and checked.
//! - [`hull`]: simplifying the convex hulls that collision meshes become.
//! - [`model`]: the rapier template of a loaded robot on its ground, built once and cloned for
//!   every episode.
//! - [`pack`]: a bundle as a content-addressed set of files, shipped to workers by hash.
//! - [`unpacked`]: a packed bundle on disk, one folder per hash holding exactly the files
//!   received, read back and re-hashed before it is used again.
//! - [`gait`]: the gait vector `P = [omega, a_1..a_J, b_1..b_J, c_1..c_J]`, its bounds, its
//!   validation and random draws.
//! - [`envelope`]: a robot's safety envelope (`[safety]`: joint angle limits, caps on the
//!   peak joint speed and acceleration, ramp-in and ramp-out): the one deterministic clamp of a
//!   gait into it, which the coordinator applies before dispatch and `trot export` before
//!   writing, and the ramps episodes and exports play.
//! - [`episode`]: one evaluation: settle, walk the measured window, measure the distance and the
//!   metrics that say whether to trust it.
//! - [`terrain`]: the ground an episode walks on (the flat plane, a slope, a seeded rough
//!   heightfield) and the start perturbations of robust fitness.
//! - [`robust`]: a task's K conditions, one episode each, as one outcome (their mean fitness).
//! - [`playback`]: a gait as servo angles per tick (clamped into the safety envelope if the
//!   robot has one, ramp-in, one period to loop, clamped to the joint limits), for
//!   `trot export`.
//! - [`trace`]: one episode recorded for pictures: side views of the robot and every joint's
//!   angle against time.
//! - [`fingerprint`]: the build's determinism fingerprint (its identity and the bits of its
//!   reference episodes), which workers announce and coordinators match runs against.
//!
//! - [`metrics`]: the worker's Prometheus metrics (episodes, their seconds, slots busy).
//! - [`wire`]: conversions between the wire messages and these types.
//! - [`agent`]: the worker process's session with the coordinator: dial, take candidates,
//!   send the distances back, reconnect when it goes away, stop within a grace. It uses three
//!   private modules: `bundle_cache` (each task's robot model, its bundle fetched by hash
//!   once), `prepare` (readying each task's model off the message loop) and `pool` (the OS
//!   threads, one per slot, that simulate the tasks).
//!
//! Determinism: rapier is built with `enhanced-determinism`, and nothing here reads the clock
//! except to report wall time, so the same robot, gait and settings give the same fitness bit
//! for bit in any process of the same build; builds that may differ are told apart by their
//! [`fingerprint`].

pub mod agent;
pub mod bundle;
mod bundle_cache;
pub mod bundle_error;
pub mod envelope;
pub mod episode;
pub mod fingerprint;
pub mod gait;
pub mod hull;
pub mod manifest;
pub mod metrics;
pub mod model;
pub mod pack;
pub mod playback;
mod pool;
mod prepare;
pub mod robust;
pub mod terrain;
pub mod trace;
pub mod unpacked;
pub mod urdf;
pub mod wire;

pub use bundle::RobotBundle;
pub use bundle_error::BundleError;
pub use envelope::Envelope;
pub use episode::{EpisodeError, EpisodeOutcome, EpisodeSettings, run_episode, run_episode_in};
pub use fingerprint::Fingerprint;
pub use gait::{Gait, GaitBounds, GaitError};
pub use manifest::{Manifest, ManifestError};
pub use model::RobotModel;
pub use pack::PackedBundle;
