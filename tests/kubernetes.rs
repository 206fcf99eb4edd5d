//! trot on Kubernetes (deploy/kubernetes/). The manifests, as `kubectl kustomize` renders
//! them (the image named once, in kustomization.yaml), validate strictly against the
//! Kubernetes schemas of two versions (kubernetes-validate --strict) and the ScaledObject
//! against its own schema (KEDA's CRD, which kubernetes-validate lacks), and they agree with
//! each other on ports, slots, graces, metrics and security. The KEDA external scaler the
//! ScaledObject points at answers a real gRPC client, generated from the same
//! externalscaler.proto, as runs are created, progress and finish, on a real coordinator's
//! plaintext probe port, which serves nothing but health and the scaler.
//!
//! The manifest tests need kubectl and the venv deploy/kubernetes/ci-setup.sh installs (CI
//! runs it first); without them they say so and skip, except under CI, where they fail.

use crate::support::{
    Cluster, PATIENCE, Venv, coordinator, free_port, repo_root, skip_unless, temp_dir, trot,
    wait_until,
};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use tokio::runtime::Runtime;
use tonic::Code;
use tonic::transport::Channel;
use tonic_health::pb::HealthCheckRequest;
use tonic_health::pb::health_check_response::ServingStatus;
use tonic_health::pb::health_client::HealthClient;
use tonic_reflection::pb::v1::ServerReflectionRequest;
use tonic_reflection::pb::v1::server_reflection_client::ServerReflectionClient;
use trot_harness::ClientTls;
use trot_proto::externalscaler::external_scaler_client::ExternalScalerClient;
use trot_proto::externalscaler::{GetMetricsRequest, IsActiveResponse, ScaledObjectRef};
use trot_proto::trot_service_client::TrotServiceClient;
use trot_proto::{GetRunRequest, RunState};

/// The metric the coordinator reports, as the ScaledObject's HPA knows it.
const METRIC: &str = "trot-outstanding-candidates";

/// The Kubernetes versions the manifests are held to: the oldest still widely run and the
/// newest kubernetes-validate ships.
const KUBERNETES_VERSIONS: [&str; 2] = ["1.30.0", "1.37.0"];

// --- The manifests ---------------------------------------------------------------------------

fn manifests() -> PathBuf {
    repo_root().join("deploy/kubernetes")
}

/// What `kubectl apply -k deploy/kubernetes/` applies, rendered by `kubectl kustomize` into
/// `folder`, and the example Secrets.
fn kubernetes_files(folder: &Path) -> Vec<PathBuf> {
    vec![
        rendered(&manifests(), folder),
        manifests().join("examples/secrets.yaml"),
    ]
}

/// `kubectl kustomize` of the kustomization in `manifests`, written to a file in `folder`.
fn rendered(manifests: &Path, folder: &Path) -> PathBuf {
    let output = run(Command::new("kubectl").arg("kustomize").arg(manifests));
    assert!(
        output.status.success(),
        "kubectl kustomize: {}",
        text(&output)
    );
    let file = folder.join("rendered.yaml");
    std::fs::write(&file, &output.stdout).expect("writing the rendered manifests");
    file
}

/// What the manifest tests need: kubectl (for kustomize) and the venv.
fn tools() -> Option<PathBuf> {
    let kubectl = Command::new("kubectl")
        .args(["version", "--client"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !skip_unless(
        kubectl,
        "kubectl (deploy/kubernetes/ci-setup.sh installs it)",
    ) {
        return None;
    }
    venv()
}

fn scaled_object_file() -> PathBuf {
    manifests().join("autoscaling/scaledobject.yaml")
}

/// The venv deploy/kubernetes/ci-setup.sh makes (kubernetes-validate, jsonschema, PyYAML).
fn venv() -> Option<PathBuf> {
    let venv = Venv {
        variable: "TROT_KUBERNETES_VENV",
        folder: "kubernetes-venv",
        setup: "deploy/kubernetes/ci-setup.sh",
        holding: "kubernetes-validate",
    };
    venv.find(|venv| venv.join("bin/kubernetes-validate").exists())
}

fn run(command: &mut Command) -> Output {
    command
        .output()
        .unwrap_or_else(|e| panic!("running {command:?}: {e}"))
}

fn text(output: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    )
}

fn kubernetes_validate(venv: &Path, version: &str, files: &[PathBuf]) -> Output {
    run(Command::new(venv.join("bin/kubernetes-validate"))
        .args(["--strict", "-k", version])
        .args(files))
}

fn validate_scaled_object(venv: &Path, file: &Path) -> Output {
    run(Command::new(venv.join("bin/python"))
        .arg(manifests().join("schemas/validate.py"))
        .arg(manifests().join("schemas/scaledobject.json"))
        .arg(file))
}

/// `file` with `from` replaced by `to` (which must occur), written to a temporary folder.
fn altered(file: &Path, from: &str, to: &str, folder: &Path) -> PathBuf {
    let original = std::fs::read_to_string(file).expect("the manifest");
    assert!(original.contains(from), "no {from:?} in {}", file.display());
    let copy = folder.join(file.file_name().expect("a file name"));
    std::fs::write(&copy, original.replacen(from, to, 1)).expect("writing the altered copy");
    copy
}

#[test]
fn the_manifests_validate_strictly_against_kubernetes_1_30_and_1_37() {
    let Some(venv) = tools() else { return };
    let folder = temp_dir();
    let files = kubernetes_files(folder.path());
    for version in KUBERNETES_VERSIONS {
        let output = kubernetes_validate(&venv, version, &files);
        let said = text(&output);
        assert!(output.status.success(), "against {version}: {said}");
        // A kind it has no schema for is only a warning: there must be none.
        assert!(!said.contains("WARN"), "against {version}: {said}");
        for resource in [
            "namespace/trot",
            "service/trot-coordinator",
            "statefulset/trot-coordinator",
            "deployment/trot-worker",
            "poddisruptionbudget/trot-worker",
            "networkpolicy/trot-coordinator",
            "networkpolicy/trot-worker",
            "secret/trot-coordinator",
            "secret/trot-worker",
            "secret/trot-client",
        ] {
            assert!(
                said.contains(&format!("passed for resource {resource} ")),
                "{resource} not validated against {version}: {said}"
            );
        }
    }
}

#[test]
fn strict_validation_refuses_a_field_kubernetes_does_not_define() {
    let Some(venv) = venv() else { return };
    let folder = temp_dir();
    let workers = altered(
        &manifests().join("workers.yaml"),
        "      terminationGracePeriodSeconds: 90\n",
        "      terminationGracePeriodSeconds: 90\n      drainSeconds: 90\n",
        folder.path(),
    );
    let output = kubernetes_validate(&venv, KUBERNETES_VERSIONS[1], &[workers]);
    let said = text(&output);
    assert!(!output.status.success(), "{said}");
    assert!(said.contains("'drainSeconds' was unexpected"), "{said}");
}

#[test]
fn the_scaled_object_validates_against_its_schema_and_bad_ones_are_refused() {
    let Some(venv) = venv() else { return };
    let output = validate_scaled_object(&venv, &scaled_object_file());
    assert!(output.status.success(), "{}", text(&output));
    assert!(
        text(&output).contains("ScaledObject/trot-worker is valid"),
        "{}",
        text(&output)
    );
    for (from, to, named) in [
        (
            "  minReplicaCount: 0\n",
            "  minReplicaCount: 0\n  minReplicas: 0\n",
            "'minReplicas' was unexpected",
        ),
        (
            "        scalerAddress: trot-coordinator.trot.svc.cluster.local:50052\n",
            "",
            "'scalerAddress' is a required property",
        ),
        (
            "metricType: AverageValue",
            "metricType: Average",
            "spec.triggers.0.metricType",
        ),
        (
            "maxReplicaCount: 16",
            "maxReplicaCount: \"16\"",
            "spec.maxReplicaCount",
        ),
    ] {
        let folder = temp_dir();
        let bad = altered(&scaled_object_file(), from, to, folder.path());
        let output = validate_scaled_object(&venv, &bad);
        let said = text(&output);
        assert_eq!(output.status.code(), Some(1), "{to:?} accepted: {said}");
        assert!(said.contains(named), "{to:?}: no {named:?} in: {said}");
    }
}

/// Every document of `files`, as JSON (read by the venv's PyYAML).
fn documents(venv: &Path, files: &[PathBuf]) -> Vec<Value> {
    let output = run(Command::new(venv.join("bin/python"))
        .args([
            "-c",
            "import json, sys, yaml\n\
             docs = [d for f in sys.argv[1:] for d in yaml.safe_load_all(open(f)) if d]\n\
             json.dump(docs, sys.stdout)",
        ])
        .args(files));
    assert!(output.status.success(), "{}", text(&output));
    serde_json::from_slice(&output.stdout).expect("the manifests as JSON")
}

/// The document of `kind` named `name`.
fn find<'a>(documents: &'a [Value], kind: &str, name: &str) -> &'a Value {
    documents
        .iter()
        .find(|d| d["kind"] == kind && d["metadata"]["name"] == name)
        .unwrap_or_else(|| panic!("no {kind} {name}"))
}

/// The value of `--flag=VALUE` among a container's arguments.
fn flag<'a>(container: &'a Value, name: &str) -> &'a str {
    let prefix = format!("{name}=");
    container["args"]
        .as_array()
        .expect("args")
        .iter()
        .find_map(|a| a.as_str()?.strip_prefix(&prefix))
        .unwrap_or_else(|| panic!("no {name} in {}", container["args"]))
}

fn flag_number(container: &Value, name: &str) -> f64 {
    number(&Value::String(flag(container, name).into()))
}

fn port_of(address: &str) -> u64 {
    address
        .rsplit_once(':')
        .and_then(|(_, port)| port.trim_end_matches('/').parse().ok())
        .unwrap_or_else(|| panic!("no port in {address}"))
}

fn number(value: &Value) -> f64 {
    match value {
        Value::String(s) => s.parse().unwrap_or_else(|_| panic!("not a number: {s}")),
        other => other
            .as_f64()
            .unwrap_or_else(|| panic!("not a number: {other}")),
    }
}

#[test]
fn the_manifests_agree_on_ports_slots_graces_metrics_and_security() {
    let Some(venv) = tools() else { return };
    let folder = temp_dir();
    let mut files = kubernetes_files(folder.path());
    files.push(scaled_object_file());
    let docs = documents(&venv, &files);
    let service = find(&docs, "Service", "trot-coordinator");
    let coordinator = find(&docs, "StatefulSet", "trot-coordinator");
    let workers = find(&docs, "Deployment", "trot-worker");
    let scaled = find(&docs, "ScaledObject", "trot-worker");
    let namespace = find(&docs, "Namespace", "trot")["metadata"]["name"]
        .as_str()
        .unwrap();
    for doc in &docs {
        if doc["kind"] != "Namespace" && doc["kind"] != "Secret" {
            assert_eq!(
                doc["metadata"]["namespace"], namespace,
                "{}",
                doc["metadata"]
            );
        }
    }

    // The coordinator: one pod, its store on a disk of its own, a headless Service.
    let spec = &coordinator["spec"];
    assert_eq!(spec["replicas"], 1);
    assert_eq!(spec["serviceName"], service["metadata"]["name"]);
    assert_eq!(service["spec"]["clusterIP"], "None");
    let claim = &spec["volumeClaimTemplates"][0]["spec"];
    assert_eq!(claim["accessModes"], serde_json::json!(["ReadWriteOnce"]));
    let pod = &spec["template"]["spec"];
    let container = &pod["containers"][0];
    assert_eq!(flag(container, "--data"), "/data");
    assert!(
        container["volumeMounts"]
            .as_array()
            .unwrap()
            .iter()
            .any(
                |m| m["name"] == spec["volumeClaimTemplates"][0]["metadata"]["name"]
                    && m["mountPath"] == "/data"
            ),
        "the claimed volume is not the data folder"
    );
    // Probes: Kubernetes' gRPC probes on the plaintext probe port the coordinator opens.
    let grpc_port = port_of(flag(container, "--listen"));
    let probe_port = port_of(flag(container, "--probe-listen"));
    let http_port = port_of(flag(container, "--http-listen"));
    for probe in ["startupProbe", "livenessProbe", "readinessProbe"] {
        assert_eq!(container[probe]["grpc"]["port"], probe_port, "{probe}");
    }
    let service_ports: Vec<u64> = service["spec"]["ports"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["port"].as_u64().unwrap())
        .collect();
    assert_eq!(service_ports, [grpc_port, probe_port, http_port]);
    // Metrics: scraped where the pod's annotations say, over TLS (the coordinator has it).
    assert!(flag(container, "--tls-cert").starts_with("/etc/trot/"));
    let annotations = &spec["template"]["metadata"]["annotations"];
    assert_eq!(annotations["prometheus.io/scrape"], "true");
    assert_eq!(annotations["prometheus.io/scheme"], "https");
    assert_eq!(number(&annotations["prometheus.io/port"]) as u64, http_port);
    assert_eq!(annotations["prometheus.io/path"], "/metrics");
    let grace = |pod: &Value, container: &Value| {
        (
            pod["terminationGracePeriodSeconds"].as_f64().unwrap(),
            flag_number(container, "--grace"),
        )
    };
    let (kill_after, coordinator_grace) = grace(pod, container);
    assert!(
        kill_after > coordinator_grace,
        "the coordinator is killed mid-stop"
    );

    // Workers: dial the Service; requests one core per slot; a grace past any episode.
    let pod = &workers["spec"]["template"]["spec"];
    let worker = &pod["containers"][0];
    let service_name = service["metadata"]["name"].as_str().unwrap();
    assert_eq!(
        flag(worker, "--coordinator"),
        format!("https://{service_name}:{grpc_port}")
    );
    let slots = flag_number(worker, "--slots");
    assert_eq!(number(&worker["resources"]["requests"]["cpu"]), slots);
    let (kill_after, worker_grace) = grace(pod, worker);
    let episode_cap = flag_number(worker, "--episode-timeout");
    assert!(
        worker_grace >= episode_cap,
        "an episode can outlast the grace"
    );
    assert!(kill_after > worker_grace, "a draining worker is killed");
    assert!(
        workers["spec"].get("replicas").is_none(),
        "replicas fight the autoscaler"
    );

    // The autoscaler: the worker Deployment, the probe port through the headless Service, the
    // workers' slots as the target.
    let scaled = &scaled["spec"];
    assert_eq!(scaled["scaleTargetRef"]["kind"], "Deployment");
    assert_eq!(
        scaled["scaleTargetRef"]["name"],
        workers["metadata"]["name"]
    );
    let trigger = &scaled["triggers"][0];
    assert_eq!(
        trigger["metadata"]["scalerAddress"],
        format!("{service_name}.{namespace}.svc.cluster.local:{probe_port}")
    );
    assert_eq!(number(&trigger["metadata"]["slotsPerWorker"]), slots);

    // Security: every pod non-root under seccomp, every container read-only and unprivileged,
    // of the image the kustomization names.
    let image = kustomized_image(&venv, &manifests());
    for owner in [coordinator, workers] {
        let pod = &owner["spec"]["template"]["spec"];
        assert_eq!(pod["securityContext"]["runAsNonRoot"], true);
        assert_eq!(pod["securityContext"]["runAsUser"], 10001);
        assert_eq!(
            pod["securityContext"]["seccompProfile"]["type"],
            "RuntimeDefault"
        );
        assert_eq!(pod["automountServiceAccountToken"], false);
        for container in pod["containers"].as_array().unwrap() {
            let context = &container["securityContext"];
            assert_eq!(context["runAsNonRoot"], true);
            assert_eq!(context["readOnlyRootFilesystem"], true);
            assert_eq!(context["allowPrivilegeEscalation"], false);
            assert_eq!(context["capabilities"]["drop"], serde_json::json!(["ALL"]));
            assert_eq!(container["image"], image);
            assert_eq!(container["imagePullPolicy"], "IfNotPresent");
        }
    }

    // The NetworkPolicies select these pods, admit workers to the coordinator's port, and the
    // PodDisruptionBudget guards the workers.
    let labels = |owner: &Value| owner["spec"]["template"]["metadata"]["labels"].clone();
    let policy = find(&docs, "NetworkPolicy", "trot-coordinator");
    assert_eq!(
        policy["spec"]["podSelector"]["matchLabels"],
        labels(coordinator)
    );
    let admitted = &policy["spec"]["ingress"][0];
    assert_eq!(
        admitted["from"][0]["podSelector"]["matchLabels"],
        labels(workers)
    );
    assert_eq!(admitted["ports"][0]["port"], grpc_port);
    assert_eq!(policy["spec"]["ingress"][1]["ports"][0]["port"], probe_port);
    assert_eq!(policy["spec"]["ingress"][2]["ports"][0]["port"], http_port);
    let policy = find(&docs, "NetworkPolicy", "trot-worker");
    assert_eq!(
        policy["spec"]["podSelector"]["matchLabels"],
        labels(workers)
    );
    assert_eq!(
        policy["spec"]["egress"][0]["to"][0]["podSelector"]["matchLabels"],
        labels(coordinator)
    );
    let budget = find(&docs, "PodDisruptionBudget", "trot-worker");
    assert_eq!(budget["spec"]["selector"]["matchLabels"], labels(workers));
}

/// The image the kustomization in `manifests` names: `newName:newTag` of its `trot` entry.
fn kustomized_image(venv: &Path, manifests: &Path) -> String {
    let kustomization = documents(venv, &[manifests.join("kustomization.yaml")]);
    let images = kustomization[0]["images"].as_array().expect("images");
    assert_eq!(images.len(), 1, "{images:?}");
    assert_eq!(images[0]["name"], "trot", "{images:?}");
    format!(
        "{}:{}",
        images[0]["newName"].as_str().expect("newName"),
        images[0]["newTag"].as_str().expect("newTag")
    )
}

#[test]
fn the_image_is_named_once_in_the_kustomization_and_every_container_takes_it() {
    let Some(venv) = tools() else { return };
    let folder = temp_dir();
    let copy = folder.path().join("kubernetes");
    std::fs::create_dir(&copy).unwrap();
    for entry in std::fs::read_dir(manifests()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "yaml") {
            std::fs::copy(&path, copy.join(path.file_name().unwrap())).unwrap();
        }
    }
    let kustomization = copy.join("kustomization.yaml");
    let text = std::fs::read_to_string(&kustomization).unwrap();
    let renamed = text
        .replace(
            "    newName: trot\n",
            "    newName: registry.example.com/trot\n",
        )
        .replace("    newTag: latest\n", "    newTag: \"0.1.0\"\n");
    assert_ne!(renamed, text, "no newName and newTag to set in {text}");
    std::fs::write(&kustomization, renamed).unwrap();

    let docs = documents(&venv, &[rendered(&copy, folder.path())]);
    let images: Vec<&Value> = docs
        .iter()
        .filter_map(|d| d["spec"]["template"]["spec"]["containers"].as_array())
        .flatten()
        .map(|c| &c["image"])
        .collect();
    assert_eq!(
        images.len(),
        2,
        "the coordinator's and the workers' containers"
    );
    for image in images {
        assert_eq!(image, "registry.example.com/trot:0.1.0");
    }
}

// --- The external scaler ---------------------------------------------------------------------

/// A coordinator with no workers yet, its probe port on a free loopback port; returns the
/// cluster and the probe port's URL.
fn cluster_with_probe_port() -> (Cluster, String) {
    let probe = format!("127.0.0.1:{}", free_port());
    let cluster = Cluster::start_with(0, &["--probe-listen", &probe]);
    (cluster, format!("http://{probe}"))
}

async fn channel(url: &str) -> Channel {
    Channel::from_shared(url.to_string())
        .expect("a URL")
        .connect()
        .await
        .unwrap_or_else(|e| panic!("connecting to {url}: {e}"))
}

/// The ScaledObject KEDA names in every call, with the ScaledObject's trigger metadata.
fn scaled_object(slots_per_worker: Option<&str>) -> ScaledObjectRef {
    ScaledObjectRef {
        name: "trot-worker".into(),
        namespace: "trot".into(),
        scaler_metadata: slots_per_worker
            .map(|slots| [("slotsPerWorker".to_string(), slots.to_string())].into())
            .unwrap_or_default(),
    }
}

/// What KEDA reads: IsActive, and the metric's value (its integer and float forms agree).
async fn observe(scaler: &mut ExternalScalerClient<Channel>) -> (bool, u64) {
    let active = scaler
        .is_active(scaled_object(Some("2")))
        .await
        .expect("IsActive")
        .into_inner()
        .result;
    let metrics = scaler
        .get_metrics(GetMetricsRequest {
            scaled_object_ref: Some(scaled_object(Some("2"))),
            metric_name: METRIC.into(),
        })
        .await
        .expect("GetMetrics")
        .into_inner()
        .metric_values;
    assert_eq!(metrics.len(), 1, "{metrics:?}");
    assert_eq!(metrics[0].metric_name, METRIC);
    assert_eq!(
        metrics[0].metric_value as f64,
        metrics[0].metric_value_float
    );
    (
        active,
        u64::try_from(metrics[0].metric_value).expect("not negative"),
    )
}

/// The next answer StreamIsActive pushes, within [`PATIENCE`].
async fn pushed(activity: &mut tonic::Streaming<IsActiveResponse>) -> bool {
    tokio::time::timeout(PATIENCE, activity.message())
        .await
        .expect("StreamIsActive pushed nothing in time")
        .expect("the stream")
        .expect("an answer, not the stream's end")
        .result
}

/// The candidates per round of each of `runs` that is unfinished now, and whether `watched`
/// is mid-run (past its round 0, not ended).
async fn unfinished(
    client: &mut TrotServiceClient<Channel>,
    runs: &[(&str, u64)],
    watched: &str,
) -> (u64, bool) {
    let mut outstanding = 0;
    let mut mid_run = false;
    for (id, candidates) in runs {
        let run = client
            .get_run(GetRunRequest { id: id.to_string() })
            .await
            .expect("GetRun")
            .into_inner();
        let ended = matches!(
            run.state(),
            RunState::Succeeded | RunState::Failed | RunState::Cancelled
        );
        if !ended {
            outstanding += candidates;
            mid_run |= *id == watched && run.round >= 1;
        }
    }
    (outstanding, mid_run)
}

#[test]
fn the_probe_port_holds_a_bounded_number_of_activity_streams_and_frees_a_closed_one() {
    use trot_coordinator::api::service::scaler::MAX_ACTIVITY_STREAMS;
    let (_cluster, probe) = cluster_with_probe_port();
    let runtime = Runtime::new().expect("a runtime");
    let mut scaler = ExternalScalerClient::new(runtime.block_on(channel(&probe)));
    let mut open: Vec<_> = (0..MAX_ACTIVITY_STREAMS)
        .map(|i| {
            runtime
                .block_on(scaler.stream_is_active(scaled_object(Some("2"))))
                .unwrap_or_else(|e| panic!("stream {i}: {e}"))
                .into_inner()
        })
        .collect();
    let refused = runtime
        .block_on(scaler.stream_is_active(scaled_object(Some("2"))))
        .expect_err("one stream past the cap");
    assert_eq!(
        refused.code(),
        tonic::Code::ResourceExhausted,
        "{refused:?}"
    );
    assert!(
        refused.message().contains("StreamIsActive"),
        "{}",
        refused.message()
    );
    drop(open.pop());
    wait_until("a closed stream to free its place", PATIENCE, || {
        runtime
            .block_on(scaler.stream_is_active(scaled_object(Some("2"))))
            .map(|stream| open.push(stream.into_inner()))
            .is_ok()
    });
}

#[test]
fn the_external_scaler_follows_runs_as_they_are_created_progress_and_finish() {
    let (mut cluster, probe) = cluster_with_probe_port();
    let runtime = Runtime::new().expect("a runtime");
    let mut scaler = ExternalScalerClient::new(runtime.block_on(channel(&probe)));
    let mut runs = TrotServiceClient::new(runtime.block_on(channel(&cluster.url)));
    let mut activity = runtime
        .block_on(scaler.stream_is_active(scaled_object(Some("2"))))
        .expect("StreamIsActive")
        .into_inner();

    // Idle: nothing to do.
    assert!(!runtime.block_on(pushed(&mut activity)), "idle, yet active");
    assert_eq!(runtime.block_on(observe(&mut scaler)), (false, 0));
    let spec = runtime
        .block_on(scaler.get_metric_spec(scaled_object(Some("2"))))
        .expect("GetMetricSpec")
        .into_inner()
        .metric_specs;
    assert_eq!(spec.len(), 1, "{spec:?}");
    assert_eq!(spec[0].metric_name, METRIC);
    assert_eq!((spec[0].target_size, spec[0].target_size_float), (2, 2.0));

    // Created: two runs, held in round 0 until a worker comes; each counts its candidates.
    let long = cluster.create_run("--evaluations 40 --candidates 2 --duration 20");
    let short = cluster.create_run("--evaluations 3 --candidates 3 --duration 1");
    assert!(runtime.block_on(pushed(&mut activity)), "a run was created");
    assert_eq!(runtime.block_on(observe(&mut scaler)), (true, 5));

    // Progress: as a worker takes the runs through their rounds, the metric always lies
    // between what the runs unfinished before and after reading it count (exactly that, when
    // none ended in between): it never falls at a round's end.
    cluster.add_worker();
    let watched = [(long.as_str(), 2), (short.as_str(), 3)];
    let mid_run = runtime.block_on(async {
        let mut mid_run = 0;
        let deadline = tokio::time::Instant::now() + PATIENCE;
        loop {
            let (before, mid_before) = unfinished(&mut runs, &watched, &long).await;
            let (active, outstanding) = observe(&mut scaler).await;
            let (after, mid_after) = unfinished(&mut runs, &watched, &long).await;
            assert!(
                (after..=before).contains(&outstanding),
                "{outstanding} outstanding, while the unfinished runs counted {before} before \
                 and {after} after"
            );
            assert!(active || after == 0, "inactive with {after} outstanding");
            assert!(!active || before > 0, "active with nothing outstanding");
            mid_run += usize::from(mid_before && mid_after);
            if before == 0 {
                return mid_run;
            }
            assert!(
                tokio::time::Instant::now() < deadline,
                "the runs did not end"
            );
            tokio::time::sleep(std::time::Duration::from_millis(5)).await;
        }
    });
    assert!(mid_run > 0, "never saw the long run between its rounds");
    for id in [&long, &short] {
        assert_eq!(cluster.run_status(id)["state"], "succeeded");
    }

    // Finished: idle again, and pushed so.
    assert!(!runtime.block_on(pushed(&mut activity)), "every run ended");
    assert_eq!(runtime.block_on(observe(&mut scaler)), (false, 0));

    // A cancelled run counts until it is cancelled.
    let cancelled = cluster.create_run("--evaluations 400 --candidates 4 --duration 20");
    assert!(runtime.block_on(pushed(&mut activity)), "a run was created");
    assert_eq!(runtime.block_on(observe(&mut scaler)), (true, 4));
    let output = cluster.client(&["run", "cancel", &cancelled]);
    assert!(output.status.success(), "{output:?}");
    assert!(
        !runtime.block_on(pushed(&mut activity)),
        "the run was cancelled"
    );
    assert_eq!(runtime.block_on(observe(&mut scaler)), (false, 0));
}

#[test]
fn the_external_scaler_refuses_a_missing_target_and_an_unknown_metric() {
    let (_cluster, probe) = cluster_with_probe_port();
    let runtime = Runtime::new().expect("a runtime");
    let mut scaler = ExternalScalerClient::new(runtime.block_on(channel(&probe)));
    for (slots, named) in [
        (None, "scalerMetadata.slotsPerWorker: missing"),
        (Some("0"), "scalerMetadata.slotsPerWorker = \"0\""),
        (Some("two"), "must be a whole number in 1..=1024"),
    ] {
        let refused = runtime
            .block_on(scaler.get_metric_spec(scaled_object(slots)))
            .expect_err("a spec without a usable target");
        assert_eq!(refused.code(), Code::InvalidArgument, "{refused:?}");
        assert!(refused.message().contains(named), "{refused:?}");
    }
    let refused = runtime
        .block_on(scaler.get_metrics(GetMetricsRequest {
            scaled_object_ref: Some(scaled_object(Some("2"))),
            metric_name: "queue-length".into(),
        }))
        .expect_err("an unknown metric");
    assert_eq!(refused.code(), Code::NotFound, "{refused:?}");
    assert!(
        refused.message().contains("'queue-length'") && refused.message().contains(METRIC),
        "{refused:?}"
    );
}

#[test]
fn a_stream_of_activity_ends_with_the_coordinator_instead_of_holding_it_for_its_grace() {
    let probe = format!("127.0.0.1:{}", free_port());
    let mut cluster = Cluster::start_with(0, &["--probe-listen", &probe, "--grace", "60"]);
    let runtime = Runtime::new().expect("a runtime");
    let mut scaler =
        ExternalScalerClient::new(runtime.block_on(channel(&format!("http://{probe}"))));
    let mut activity = runtime
        .block_on(scaler.stream_is_active(scaled_object(Some("2"))))
        .expect("StreamIsActive")
        .into_inner();
    assert!(!runtime.block_on(pushed(&mut activity)), "idle, yet active");
    // Well within the 60 s grace: the stream ended when the stop began, and did not keep the
    // coordinator waiting for it.
    let (code, _) = cluster.terminate_coordinator_within(std::time::Duration::from_secs(20));
    assert_eq!(code, Some(0));
    let ended =
        runtime.block_on(async { tokio::time::timeout(PATIENCE, activity.message()).await });
    assert!(
        matches!(ended, Ok(Ok(None)) | Ok(Err(_))),
        "the stream outlived its coordinator: {ended:?}"
    );
}

#[test]
fn the_probe_port_serves_health_and_the_scaler_in_plain_text_and_nothing_else() {
    // A coordinator as deploy/kubernetes runs it: TLS and both tokens on its main port.
    let files = temp_dir();
    let pki = files.path().join("pki");
    let made = trot(&["certs", "--out", pki.to_str().unwrap()]);
    assert!(made.status.success(), "{made:?}");
    let file = |name: &str| pki.join(name).to_string_lossy().into_owned();
    let probe = format!("127.0.0.1:{}", free_port());
    let config = coordinator()
        .args([
            "--tls-cert",
            &file("server.pem"),
            "--tls-key",
            &file("server-key.pem"),
        ])
        .args(["--worker-token-file", &file("worker-token")])
        .args(["--client-token-file", &file("client-token")])
        .args(["--probe-listen", &probe])
        .tls(ClientTls {
            ca: Some(file("ca.pem").into()),
            ..ClientTls::default()
        });
    let _cluster = Cluster::start_from(config, 0);
    let runtime = Runtime::new().expect("a runtime");
    runtime.block_on(async {
        // Plain text, no token: what the kubelet's gRPC probes and KEDA can do.
        let channel = channel(&format!("http://{probe}")).await;
        let mut health = HealthClient::new(channel.clone());
        for service in ["", "trot.v1.TrotService"] {
            let status = health
                .check(HealthCheckRequest {
                    service: service.into(),
                })
                .await
                .unwrap_or_else(|e| panic!("health of {service:?}: {e}"))
                .into_inner()
                .status();
            assert_eq!(status, ServingStatus::Serving, "health of {service:?}");
        }
        let mut scaler = ExternalScalerClient::new(channel.clone());
        assert_eq!(observe(&mut scaler).await, (false, 0));
        // Runs, workers and reflection are not there, token or not.
        let runs = TrotServiceClient::new(channel.clone())
            .list_runs(trot_proto::ListRunsRequest::default())
            .await
            .expect_err("runs on the probe port");
        assert_eq!(runs.code(), Code::Unimplemented, "{runs:?}");
        let bundles = trot_proto::worker_service_client::WorkerServiceClient::new(channel.clone())
            .fetch_bundle(trot_proto::FetchBundleRequest::default())
            .await
            .expect_err("bundles on the probe port");
        assert_eq!(bundles.code(), Code::Unimplemented, "{bundles:?}");
        let reflection = ServerReflectionClient::new(channel)
            .server_reflection_info(tokio_stream::empty::<ServerReflectionRequest>())
            .await
            .expect_err("reflection on the probe port");
        assert_eq!(reflection.code(), Code::Unimplemented, "{reflection:?}");
    });
}
