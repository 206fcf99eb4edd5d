//! The gRPC codec every trot service and client is generated with: prost's, with small
//! per-stream buffers.
//!
//! tonic gives every call an encode buffer and a decode buffer of 8 KiB, which its
//! bidirectional streams keep for their whole life and, as messages pass through, touch in
//! full. A coordinator holds one worker stream per worker session, so with 10,000 sessions
//! these two buffers alone were 160 MiB of its 513 MiB resident (heaptrack, docs/performance.md,
//! "Coordinator memory"). trot's stream messages (tasks, results, heartbeats) are a few hundred
//! bytes, so [`BUFFER_BYTES`] holds several of them; larger messages (bundles) grow the buffer
//! as prost writes them, as before, and tonic still yields after [`YIELD_THRESHOLD`] bytes.

use prost::Message;
use std::marker::PhantomData;
use tonic::codec::{BufferSettings, Codec};
use tonic_prost::{ProstCodec, ProstDecoder, ProstEncoder};

/// Each call's initial encode and decode buffer, and the step its decode buffer grows by.
pub const BUFFER_BYTES: usize = 1024;
/// Encoded bytes after which a stream hands its buffer to the transport: tonic's default.
pub const YIELD_THRESHOLD: usize = 32 * 1024;

/// prost's codec with [`BUFFER_BYTES`] buffers (named in `build.rs` as the generated code's
/// codec).
#[derive(Debug)]
pub struct LeanCodec<T, U>(PhantomData<(T, U)>);

// By hand: a derived Default would ask the same of the message types.
impl<T, U> Default for LeanCodec<T, U> {
    fn default() -> Self {
        Self(PhantomData)
    }
}

fn settings() -> BufferSettings {
    BufferSettings::new(BUFFER_BYTES, YIELD_THRESHOLD)
}

impl<T, U> Codec for LeanCodec<T, U>
where
    T: Message + Send + 'static,
    U: Message + Default + Send + 'static,
{
    type Encode = T;
    type Decode = U;
    type Encoder = ProstEncoder<T>;
    type Decoder = ProstDecoder<U>;

    fn encoder(&mut self) -> Self::Encoder {
        ProstCodec::<T, U>::raw_encoder(settings())
    }

    fn decoder(&mut self) -> Self::Decoder {
        ProstCodec::<T, U>::raw_decoder(settings())
    }
}
