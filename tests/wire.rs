//! Bytes that are not a valid message: a request that does not decode, and one larger than
//! the coordinator's message limit, sent as raw gRPC frames to a real coordinator. Each is
//! refused with a status that says what is wrong, and nothing is created.

use crate::support::Cluster;
use tonic::codec::{Codec, DecodeBuf, Decoder, EncodeBuf, Encoder};
use tonic::{Request, Status};

/// Sends raw bytes and receives raw bytes: a codec that lets a test put anything on the wire.
#[derive(Clone, Default)]
struct RawCodec;

impl Codec for RawCodec {
    type Encode = Vec<u8>;
    type Decode = Vec<u8>;
    type Encoder = RawCodec;
    type Decoder = RawCodec;

    fn encoder(&mut self) -> Self::Encoder {
        RawCodec
    }

    fn decoder(&mut self) -> Self::Decoder {
        RawCodec
    }
}

impl Encoder for RawCodec {
    type Item = Vec<u8>;
    type Error = Status;

    fn encode(&mut self, item: Vec<u8>, dst: &mut EncodeBuf<'_>) -> Result<(), Status> {
        use bytes::BufMut;
        dst.put_slice(&item);
        Ok(())
    }
}

impl Decoder for RawCodec {
    type Item = Vec<u8>;
    type Error = Status;

    fn decode(&mut self, src: &mut DecodeBuf<'_>) -> Result<Option<Vec<u8>>, Status> {
        use bytes::Buf;
        Ok(Some(src.copy_to_bytes(src.remaining()).to_vec()))
    }
}

/// Calls `method` of `trot.v1.TrotService` with `body` as the request's bytes.
fn call_raw(url: &str, method: &str, body: Vec<u8>) -> Result<Vec<u8>, Status> {
    let runtime = tokio::runtime::Runtime::new().unwrap();
    runtime.block_on(async {
        let channel = tonic::transport::Endpoint::from_shared(url.to_string())
            .unwrap()
            .connect()
            .await
            .expect("the coordinator");
        let mut client = tonic::client::Grpc::new(channel).max_encoding_message_size(usize::MAX);
        client.ready().await.expect("a ready channel");
        let path = format!("/trot.v1.TrotService/{method}").parse().unwrap();
        client
            .unary(Request::new(body), path, RawCodec)
            .await
            .map(|response| response.into_inner())
    })
}

#[test]
fn a_request_that_does_not_decode_is_refused_and_creates_nothing() {
    let cluster = Cluster::start(0);
    // Field 1 (spec), length-delimited, with a length running past the end of the message.
    let malformed = vec![0x0a, 0xff, 0xff, 0x03, 0x01];
    let status = call_raw(&cluster.url, "CreateRun", malformed).expect_err("a refusal");
    assert!(
        status.message().contains("decode"),
        "{:?}: {}",
        status.code(),
        status.message()
    );
    // A field of an unknown wire type.
    let status = call_raw(&cluster.url, "CreateStudy", vec![0x0f, 0x00]).expect_err("a refusal");
    assert!(status.message().contains("decode"), "{}", status.message());
    cluster.assert_no_runs();
    // The coordinator is unharmed: a well-formed call still answers.
    let listed = call_raw(&cluster.url, "ListRuns", Vec::new()).expect("an answer");
    assert!(listed.is_empty(), "{listed:?}");
}

#[test]
fn a_request_over_the_message_limit_is_refused_and_creates_nothing() {
    let cluster = Cluster::start(0);
    let limit = trot_proto::limits::MAX_MESSAGE_BYTES;
    // A bundle file (field 2 of CreateRunRequest) padded past the limit, so the request is
    // well-formed but too large.
    let padding = limit + 1024;
    let mut oversized = vec![0x12];
    let mut length = padding as u64;
    while length >= 0x80 {
        oversized.push((length as u8) | 0x80);
        length >>= 7;
    }
    oversized.push(length as u8);
    oversized.resize(oversized.len() + padding, 0);
    let status = call_raw(&cluster.url, "CreateRun", oversized).expect_err("a refusal");
    assert_eq!(
        status.code(),
        tonic::Code::OutOfRange,
        "{}",
        status.message()
    );
    assert!(
        status.message().contains("too large") && status.message().contains(&limit.to_string()),
        "{}",
        status.message()
    );
    cluster.assert_no_runs();
}
