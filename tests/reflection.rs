//! A run's status read by a client that has none of trot's code: no CLI, no generated types,
//! no .proto file. It learns the API from the coordinator's standard gRPC server reflection
//! (grpc.reflection.v1), builds the GetRun request and reads the Run from the descriptors it
//! was sent, and checks standard health. Stock tools such as grpcurl and grpcui work exactly
//! this way, so this proves they can inspect a live cluster. Older stock clients (Python's
//! grpcio-reflection among them) speak only reflection v1alpha: a v1alpha client lists the
//! services and resolves trot.v1's file by symbol and by name.

use crate::support::{Cluster, PATIENCE, within};
use prost::Message;
use prost_reflect::prost_types::FileDescriptorProto;
use prost_reflect::{DescriptorPool, DynamicMessage, MessageDescriptor, Value};
use std::time::Duration;
use tonic::codec::{Codec, DecodeBuf, Decoder, EncodeBuf, Encoder, Streaming};
use tonic::codegen::http::uri::PathAndQuery;
use tonic::transport::Channel;
use tonic::{Request, Status};
use tonic_health::pb::HealthCheckRequest;
use tonic_health::pb::health_check_response::ServingStatus;
use tonic_health::pb::health_client::HealthClient;
use tonic_reflection::pb::v1::server_reflection_client::ServerReflectionClient;
use tonic_reflection::pb::v1::server_reflection_request::MessageRequest;
use tonic_reflection::pb::v1::server_reflection_response::MessageResponse;
use tonic_reflection::pb::v1::{ServerReflectionRequest, ServerReflectionResponse};

#[test]
fn a_generic_client_reads_a_run_through_reflection() {
    let cluster = Cluster::start(1);
    let id = cluster.create_run("--evaluations 4 --candidates 2 --duration 0.5");
    cluster.wait_for_end(&id, Duration::from_secs(60));
    let runtime = tokio::runtime::Runtime::new().expect("a tokio runtime");
    runtime.block_on(read_generically(&cluster.url, &id));
}

async fn read_generically(url: &str, id: &str) {
    let channel = Channel::from_shared(url.to_string())
        .expect("a valid URL")
        .connect()
        .await
        .expect("connecting to the coordinator");

    let health = HealthClient::new(channel.clone())
        .check(HealthCheckRequest {
            service: String::new(),
        })
        .await
        .expect("a health check")
        .into_inner();
    assert_eq!(health.status(), ServingStatus::Serving);

    // One reflection stream, as grpcurl opens: list the services, then fetch the file that
    // declares TrotService (with its dependencies, if it had any).
    let requests = [
        MessageRequest::ListServices(String::new()),
        MessageRequest::FileContainingSymbol("trot.v1.TrotService".to_string()),
    ]
    .map(|request| ServerReflectionRequest {
        host: String::new(),
        message_request: Some(request),
    });
    let mut responses = ServerReflectionClient::new(channel.clone())
        .server_reflection_info(tokio_stream::iter(requests))
        .await
        .expect("a reflection stream")
        .into_inner();

    let services = match next_response(&mut responses).await {
        MessageResponse::ListServicesResponse(list) => list.service,
        other => panic!("expected a service list, got {other:?}"),
    };
    let names: Vec<&str> = services
        .iter()
        .map(|service| service.name.as_str())
        .collect();
    for expected in ["trot.v1.TrotService", "grpc.health.v1.Health"] {
        assert!(
            names.contains(&expected),
            "{expected} missing from {names:?}"
        );
    }

    let files = match next_response(&mut responses).await {
        MessageResponse::FileDescriptorResponse(files) => files.file_descriptor_proto,
        other => panic!("expected file descriptors, got {other:?}"),
    };
    let mut pool = DescriptorPool::new();
    pool.add_file_descriptor_protos(
        files
            .iter()
            .map(|bytes| FileDescriptorProto::decode(bytes.as_slice()).expect("a file descriptor")),
    )
    .expect("consistent file descriptors");

    let service = pool
        .get_service_by_name("trot.v1.TrotService")
        .expect("TrotService described");
    let get_run = service
        .methods()
        .find(|method| method.name() == "GetRun")
        .expect("GetRun described");
    let mut request = DynamicMessage::new(get_run.input());
    request.set_field_by_name("id", Value::String(id.to_string()));
    let path = PathAndQuery::try_from(format!("/{}/{}", service.full_name(), get_run.name()))
        .expect("a method path");
    let mut grpc = tonic::client::Grpc::new(channel);
    grpc.ready().await.expect("the channel ready");
    let run = grpc
        .unary(Request::new(request), path, DynamicCodec(get_run.output()))
        .await
        .expect("GetRun")
        .into_inner();

    let field = |name: &str| {
        run.get_field_by_name(name)
            .unwrap_or_else(|| panic!("Run has no field {name}"))
            .into_owned()
    };
    assert_eq!(field("id").as_str(), Some(id));
    let state_kind = get_run
        .output()
        .get_field_by_name("state")
        .expect("a state field")
        .kind();
    let state = state_kind
        .as_enum()
        .and_then(|states| states.get_value(field("state").as_enum_number()?))
        .expect("a RunState value");
    assert_eq!(state.name(), "RUN_STATE_SUCCEEDED");
    assert_eq!(field("round"), field("total_rounds"));
    assert_eq!(field("total_rounds").as_u32(), Some(2));
    assert_eq!(field("evaluations_done").as_u64(), Some(5));
    assert_eq!(field("rounds").as_list().map(<[Value]>::len), Some(3));
}

#[test]
fn a_v1alpha_reflection_client_lists_the_services_and_resolves_trot_files() {
    let cluster = Cluster::start(0);
    let runtime = tokio::runtime::Runtime::new().expect("a tokio runtime");
    runtime.block_on(reflect_v1alpha(&cluster.url));
}

async fn reflect_v1alpha(url: &str) {
    use tonic_reflection::pb::v1alpha::server_reflection_client::ServerReflectionClient;
    use tonic_reflection::pb::v1alpha::server_reflection_request::MessageRequest;
    use tonic_reflection::pb::v1alpha::server_reflection_response::MessageResponse;
    use tonic_reflection::pb::v1alpha::{ServerReflectionRequest, ServerReflectionResponse};

    let channel = Channel::from_shared(url.to_string())
        .expect("a valid URL")
        .connect()
        .await
        .expect("connecting to the coordinator");
    let requests = [
        MessageRequest::ListServices(String::new()),
        MessageRequest::FileContainingSymbol("trot.v1.TrotService".to_string()),
        MessageRequest::FileByFilename("trot/v1/trot.proto".to_string()),
    ]
    .map(|request| ServerReflectionRequest {
        host: String::new(),
        message_request: Some(request),
    });
    let mut responses = ServerReflectionClient::new(channel)
        .server_reflection_info(tokio_stream::iter(requests))
        .await
        .expect("a v1alpha reflection stream (UNIMPLEMENTED if not served)")
        .into_inner();
    let mut next = async || -> MessageResponse {
        let response: Option<ServerReflectionResponse> =
            within("a reflection response", PATIENCE, responses.message())
                .await
                .expect("a reflection response");
        response
            .and_then(|response| response.message_response)
            .expect("the stream answers every request")
    };

    let names: Vec<String> = match next().await {
        MessageResponse::ListServicesResponse(list) => list
            .service
            .into_iter()
            .map(|service| service.name)
            .collect(),
        other => panic!("expected a service list, got {other:?}"),
    };
    for expected in [
        "trot.v1.TrotService",
        "trot.v1.WorkerService",
        "grpc.health.v1.Health",
    ] {
        assert!(
            names.iter().any(|name| name == expected),
            "{expected} missing from {names:?}"
        );
    }

    for request in ["by symbol", "by file name"] {
        let files = match next().await {
            MessageResponse::FileDescriptorResponse(files) => files.file_descriptor_proto,
            other => panic!("expected file descriptors {request}, got {other:?}"),
        };
        let mut pool = DescriptorPool::new();
        pool.add_file_descriptor_protos(files.iter().map(|bytes| {
            FileDescriptorProto::decode(bytes.as_slice()).expect("a file descriptor")
        }))
        .expect("consistent file descriptors");
        let get_run = pool
            .get_service_by_name("trot.v1.TrotService")
            .and_then(|service| service.methods().find(|method| method.name() == "GetRun"))
            .unwrap_or_else(|| panic!("TrotService.GetRun not described {request}"));
        assert_eq!(get_run.input().full_name(), "trot.v1.GetRunRequest");
        assert_eq!(get_run.output().full_name(), "trot.v1.Run");
    }
}

async fn next_response(responses: &mut Streaming<ServerReflectionResponse>) -> MessageResponse {
    within("a reflection response", PATIENCE, responses.message())
        .await
        .expect("a reflection response")
        .and_then(|response| response.message_response)
        .expect("the stream answers every request")
}

/// Encodes any dynamic message and decodes dynamic messages of one type: a codec for a
/// client that has descriptors instead of generated types.
#[derive(Clone)]
struct DynamicCodec(MessageDescriptor);

impl Codec for DynamicCodec {
    type Encode = DynamicMessage;
    type Decode = DynamicMessage;
    type Encoder = DynamicCodec;
    type Decoder = DynamicCodec;

    fn encoder(&mut self) -> Self::Encoder {
        self.clone()
    }

    fn decoder(&mut self) -> Self::Decoder {
        self.clone()
    }
}

impl Encoder for DynamicCodec {
    type Item = DynamicMessage;
    type Error = Status;

    fn encode(&mut self, item: DynamicMessage, dst: &mut EncodeBuf<'_>) -> Result<(), Status> {
        item.encode(dst)
            .map_err(|error| Status::internal(error.to_string()))
    }
}

impl Decoder for DynamicCodec {
    type Item = DynamicMessage;
    type Error = Status;

    fn decode(&mut self, src: &mut DecodeBuf<'_>) -> Result<Option<DynamicMessage>, Status> {
        DynamicMessage::decode(self.0.clone(), src)
            .map(Some)
            .map_err(|error| Status::internal(error.to_string()))
    }
}
