//! Limits a careless or hostile client cannot pass, each tried against a real coordinator
//! process (and, for the episode cap, a real worker): a worker stream that never says Hello,
//! a Hello with too many slots, many concurrent creates against `--max-runs`, a URDF with too
//! many links, and an episode that runs past the worker's wall-clock cap. Each is refused with
//! an error naming the limit, and none changes what the coordinator holds.

use crate::support::{
    Cluster, PATIENCE, assert_invalid_argument, assert_refused, runtime, temp_dir, trot, within,
};
use std::time::Instant;
use tokio_stream::StreamExt;
use tonic::Code;
use tonic::transport::Channel;
use trot_proto::trot_service_client::TrotServiceClient;
use trot_proto::worker_service_client::WorkerServiceClient;
use trot_proto::{self as proto, coordinator_message, worker_message};
use trot_worker::urdf::MAX_LINKS;

async fn channel(url: &str) -> Channel {
    Channel::from_shared(url.to_string())
        .expect("a valid URL")
        .connect()
        .await
        .expect("connecting to the coordinator")
}

#[test]
fn a_worker_stream_that_never_says_hello_is_ended_with_a_status_saying_so() {
    let cluster = Cluster::start(0);
    let timeout = trot_proto::limits::HELLO_TIMEOUT;
    runtime().block_on(async {
        let mut client = WorkerServiceClient::new(channel(&cluster.url).await);
        let started = Instant::now();
        // A stream that stays open and never sends anything.
        let silent = tokio_stream::pending::<proto::WorkerMessage>();
        let answer = tokio::time::timeout(timeout * 3, client.attach(silent))
            .await
            .unwrap_or_else(|_| panic!("the stream is still open {:?} later", timeout * 3));
        let status = answer.expect_err("a stream without Hello is refused");
        assert_eq!(
            status.code(),
            Code::DeadlineExceeded,
            "{}",
            status.message()
        );
        let seconds = format!("{} s", timeout.as_secs());
        assert!(
            status.message().contains("Hello") && status.message().contains(&seconds),
            "{}",
            status.message()
        );
        assert!(
            started.elapsed() >= timeout,
            "ended after {:?}",
            started.elapsed()
        );
    });
    assert!(cluster.workers().is_empty());
}

/// Opens a worker stream that says `hello` and returns the coordinator's first answer.
async fn say_hello(
    url: &str,
    hello: proto::Hello,
) -> Result<proto::CoordinatorMessage, tonic::Status> {
    let mut client = WorkerServiceClient::new(channel(url).await);
    let hello = proto::WorkerMessage {
        kind: Some(worker_message::Kind::Hello(hello)),
    };
    // The stream stays open after Hello, as a worker's does.
    let messages = tokio_stream::iter([hello]).chain(tokio_stream::pending());
    let answer = async {
        let mut answers = client.attach(messages).await?.into_inner();
        answers.message().await
    };
    let answer = within("the coordinator's answer to Hello", PATIENCE, answer).await?;
    Ok(answer.expect("an answer to Hello"))
}

#[test]
fn a_hello_with_more_slots_than_the_cap_is_refused_naming_the_field_and_range() {
    let cluster = Cluster::start(0);
    let max = trot_proto::limits::MAX_SLOTS;
    let hello = |slots| proto::Hello {
        name: format!("greedy-{slots}"),
        slots,
        protocol_version: trot_proto::PROTOCOL_VERSION,
        version: "test".into(),
        fingerprint: trot_worker::Fingerprint::of_this_build()
            .unwrap()
            .to_string(),
        capabilities: trot_proto::capabilities::Capabilities::rapier().to_vec(),
    };
    let range = format!("1..={max}");
    runtime().block_on(async {
        let status = say_hello(&cluster.url, hello(max + 1))
            .await
            .expect_err("too many slots are refused");
        assert_eq!(status.code(), Code::InvalidArgument, "{}", status.message());
        let message = status.message();
        assert!(
            message.contains(&format!("hello.slots = {}", max + 1)) && message.contains(&range),
            "{message}"
        );
        let welcome = say_hello(&cluster.url, hello(max))
            .await
            .expect("the cap itself is taken");
        assert!(
            matches!(welcome.kind, Some(coordinator_message::Kind::Welcome(_))),
            "{welcome:?}"
        );
    });
    // `trot worker` refuses the same before it dials.
    let output = trot(&[
        "worker",
        "--coordinator",
        &cluster.url,
        "--slots",
        &(max + 1).to_string(),
    ]);
    assert_refused(&output, &["--slots", &range]);
}

/// A CreateRun request for a tiny run of `bundle`.
fn create_request(bundle: proto::Bundle) -> proto::CreateRunRequest {
    proto::CreateRunRequest {
        spec: Some(proto::RunSpec {
            robot: "test".into(),
            evaluations: 2,
            candidates: 2,
            seed: Some(1),
            mutation_scale: 0.1,
            mutation_rule: proto::MutationRule::Paper as i32,
            settings: Some(trot_worker::EpisodeSettings::default().into()),
            ..Default::default()
        }),
        bundle: Some(bundle),
        robot: None,
    }
}

#[test]
fn concurrent_creates_against_max_runs_accept_exactly_that_many() {
    const MAX_RUNS: usize = 3;
    const CREATES: usize = 16;
    let cluster = Cluster::start_with(0, &["--max-runs", &MAX_RUNS.to_string()]);
    let robot = trot_worker::RobotBundle::builtin().expect("the built-in robot");
    let packed = trot_worker::PackedBundle::pack(&robot).expect("the built-in robot packs");
    let request = create_request(proto::Bundle::from(&packed));
    let answers = runtime().block_on(async {
        let client = TrotServiceClient::new(channel(&cluster.url).await)
            .max_encoding_message_size(trot_proto::limits::MAX_MESSAGE_BYTES);
        let calls: Vec<_> = (0..CREATES)
            .map(|_| {
                let mut client = client.clone();
                let request = request.clone();
                tokio::spawn(async move { client.create_run(request).await })
            })
            .collect();
        let mut answers = Vec::new();
        for call in calls {
            answers.push(call.await.expect("a create call"));
        }
        answers
    });
    let accepted = answers.iter().filter(|answer| answer.is_ok()).count();
    for refusal in answers.iter().filter_map(|answer| answer.as_ref().err()) {
        assert_eq!(
            refusal.code(),
            Code::ResourceExhausted,
            "{}",
            refusal.message()
        );
        assert!(
            refusal
                .message()
                .contains(&format!("--max-runs {MAX_RUNS}")),
            "{}",
            refusal.message()
        );
    }
    assert_eq!(
        accepted, MAX_RUNS,
        "accepted {accepted} of {CREATES} creates"
    );
    let listed = crate::support::json_of(&cluster.client(&["run", "list", "--json"]));
    assert_eq!(listed.as_array().map(Vec::len), Some(MAX_RUNS), "{listed}");
}

/// A URDF of `links` links in a chain of revolute joints, the first a box to stand on.
fn chain_urdf(links: usize) -> String {
    let mut urdf = String::from("<robot name=\"chain\">\n");
    for i in 0..links {
        let collision = if i == 0 {
            "<collision><geometry><box size=\"0.2 0.2 0.2\"/></geometry></collision>"
        } else {
            ""
        };
        urdf += &format!(
            "<link name=\"l{i}\"><inertial><mass value=\"0.1\"/><inertia ixx=\"0.001\" \
             iyy=\"0.001\" izz=\"0.001\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial>{collision}\
             </link>\n"
        );
        if i > 0 {
            urdf += &format!(
                "<joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{}\"/><child \
                 link=\"l{i}\"/><axis xyz=\"0 1 0\"/><limit lower=\"-1\" upper=\"1\" \
                 effort=\"1\" velocity=\"1\"/></joint>\n",
                i - 1
            );
        }
    }
    urdf + "</robot>\n"
}

#[test]
fn a_urdf_with_more_links_than_the_cap_is_refused_naming_the_count_and_the_limit() {
    let links = MAX_LINKS + 1;
    let needles = [format!("{links} links"), format!("at most {MAX_LINKS}")];
    let needles: Vec<&str> = needles.iter().map(String::as_str).collect();
    let urdf = chain_urdf(links);

    // Locally, as `trot` loads it.
    let folder = temp_dir();
    std::fs::write(folder.path().join("chain.urdf"), &urdf).unwrap();
    let output = trot(&["robot", "show", folder.path().to_str().unwrap()]);
    assert_refused(&output, &needles);

    // Sent to the coordinator as a bundle, as any client could.
    let cluster = Cluster::start(0);
    let bundle = proto::Bundle {
        files: [
            ("chain.urdf", urdf.into_bytes()),
            ("robot.toml", b"urdf = \"chain.urdf\"\n".to_vec()),
        ]
        .map(|(path, content)| proto::BundleFile {
            path: path.into(),
            content,
        })
        .into(),
    };
    let status = runtime()
        .block_on(async {
            TrotServiceClient::new(channel(&cluster.url).await)
                .max_encoding_message_size(trot_proto::limits::MAX_MESSAGE_BYTES)
                .create_run(create_request(bundle))
                .await
        })
        .expect_err("the bundle is refused");
    assert_invalid_argument(&status, &needles);
    cluster.assert_no_runs();
}

#[test]
fn an_episode_past_the_worker_s_wall_clock_cap_is_a_worker_fault_naming_the_cap() {
    // The worker alone fails the task: without a fault wait it would wait for another worker.
    let mut cluster = Cluster::start_with(0, &["--fault-wait", "0"]);
    cluster.add_worker_with(&["--episode-timeout", "0.2"]);
    // 300 simulated seconds take trotbot well over 0.2 s of wall time.
    let id = cluster.create_run("--evaluations 1 --candidates 1 --duration 300");
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "failed", "{run}");
    let error = run["error"].as_str().expect("the run's error");
    for needle in ["wall-clock", "0.2 s", "--episode-timeout"] {
        assert!(error.contains(needle), "no '{needle}' in {error}");
    }
}
