//! The wire's limits, defined once for every side: the coordinator's server, the `trot`
//! client and the worker's client all configure their gRPC codecs with
//! [`MAX_MESSAGE_BYTES`], and the coordinator and the worker check bundles against
//! [`MAX_BUNDLE_BYTES`] and [`MAX_BUNDLE_FILES`], so that a bundle one side accepts the others
//! can send and receive.
//! A worker's stream must say Hello within [`HELLO_TIMEOUT`] and announce at most
//! [`MAX_SLOTS`] slots, which `trot worker --slots` checks too. ListRuns answers pages of
//! [`DEFAULT_PAGE_SIZE`] runs unless asked for another size, of at most [`MAX_PAGE_SIZE`].
//! A Hello offers, and a run requires, at most [`MAX_CAPABILITIES`] capabilities of at most
//! [`MAX_CAPABILITY_BYTES`] each ([`crate::capabilities`]).

use std::time::Duration;

/// Largest packed robot bundle accepted (bytes), so that a bad request cannot exhaust memory.
pub const MAX_BUNDLE_BYTES: usize = 64 << 20;

/// Most files in a packed robot bundle: far more than a robot's URDF and meshes, few enough
/// that checking a bundle's paths (sorted, each against its neighbour) stays a matter of
/// milliseconds. Checked before any path is.
pub const MAX_BUNDLE_FILES: usize = 10_000;

/// Largest gRPC message accepted or sent (bytes): a bundle of [`MAX_BUNDLE_BYTES`] and its
/// envelope (the request's spec, the file paths and protobuf framing).
pub const MAX_MESSAGE_BYTES: usize = MAX_BUNDLE_BYTES + (1 << 20);

/// How long the coordinator holds a worker stream open waiting for its first message, Hello:
/// then the stream ends with DEADLINE_EXCEEDED saying so, so that a peer that never speaks
/// holds nothing for long. Generous for a worker dialling over a slow link.
pub const HELLO_TIMEOUT: Duration = Duration::from_secs(5);

/// Most slots (episodes at once) a worker may announce in its Hello: far more than any one
/// machine's cores, few enough that a careless or hostile Hello cannot make the coordinator
/// hand one peer its whole queue.
pub const MAX_SLOTS: u32 = 1024;

/// Runs in a ListRuns page whose request leaves `page_size` at 0.
pub const DEFAULT_PAGE_SIZE: u32 = 100;

/// Most runs in one ListRuns page (a larger `page_size` is refused): a page of summaries stays
/// far below [`MAX_MESSAGE_BYTES`] and costs the coordinator a bounded amount of work.
pub const MAX_PAGE_SIZE: u32 = 1000;

/// Most capabilities a worker may offer in its Hello, and most requirements a run may state
/// (RunSpec.requires): far more than a simulator, a robot and a few options need, few enough
/// that matching a run to a worker stays a handful of comparisons.
pub const MAX_CAPABILITIES: usize = 32;

/// Longest capability or requirement, `key=value`, in bytes.
pub const MAX_CAPABILITY_BYTES: usize = 128;

/// The longest worker name a Hello may carry (bytes): names are logged, listed and stored with
/// every evaluation.
pub const MAX_WORKER_NAME_BYTES: usize = 128;
/// The longest build version a Hello may carry (bytes): an SDK evaluator names its package and
/// its simulator, as `trot_evaluator.pybullet 0.1.0 pybullet 3.2.7`.
pub const MAX_WORKER_VERSION_BYTES: usize = 256;
