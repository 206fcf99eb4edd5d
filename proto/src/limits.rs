//! The wire's size limits, defined once for every side: the coordinator's server, the `trot`
//! client and the worker's client all configure their gRPC codecs with
//! [`MAX_MESSAGE_BYTES`], and the coordinator and the worker check bundles against
//! [`MAX_BUNDLE_BYTES`], so that a bundle one side accepts the others can send and receive.

/// Largest packed robot bundle accepted (bytes), so that a bad request cannot exhaust memory.
pub const MAX_BUNDLE_BYTES: usize = 64 << 20;

/// Largest gRPC message accepted or sent (bytes): a bundle of [`MAX_BUNDLE_BYTES`] and its
/// envelope (the request's spec, the file paths and protobuf framing).
pub const MAX_MESSAGE_BYTES: usize = MAX_BUNDLE_BYTES + (1 << 20);
