//! Robot bundles with real processes. The coordinator keeps a bundle exactly as received, from
//! any client (here a raw gRPC client with a hand-written manifest), so that it resumes its run
//! after a restart; a stored bundle that is missing or damaged fails only its own run; a
//! received manifest that points out of its bundle is refused and leaves nothing on disk. A
//! worker's cache is its user's own: a cached bundle is re-hashed before use, and one that was
//! tampered with or is a link is fetched again, so the run ends as its twin. The coordinator
//! holds only so many bundles in memory; one that has left it is still served, from its data
//! folder.

use crate::support::{Cluster, PATIENCE, TINY_RUN, results_of, temp_dir, undisturbed, wait_until};
use std::process::{Child, Command};
use std::time::Duration;
use trot_proto::{self as proto, trot_service_client::TrotServiceClient};
use trot_worker::{EpisodeSettings, PackedBundle, RobotBundle};

const MANIFEST: &str = include_str!("../robots/trotbot/robot.toml");
const URDF: &str = include_str!("../robots/trotbot/trotbot.urdf");

/// trotbot as a client other than trot's CLI may send it: the manifest as written by hand
/// (comments and all) with `./` before its URDF and `manifest_edit` applied, and a file the
/// robot does not read, holding `notes`.
fn hand_made_trotbot(manifest_edit: impl Fn(String) -> String, notes: &str) -> proto::Bundle {
    let manifest =
        manifest_edit(MANIFEST.replace("urdf = \"trotbot.urdf\"", "urdf = \"./trotbot.urdf\""));
    let file = |path: &str, content: &[u8]| proto::BundleFile {
        path: path.into(),
        content: content.to_vec(),
    };
    proto::Bundle {
        files: vec![
            file("robot.toml", manifest.as_bytes()),
            file("trotbot.urdf", URDF.as_bytes()),
            file("docs/NOTES.txt", notes.as_bytes()),
        ],
    }
}

/// A run of `evaluations` candidates in rounds of two, of 1 s episodes.
fn spec(evaluations: u64) -> proto::RunSpec {
    proto::RunSpec {
        robot: "trotbot".into(),
        evaluations,
        candidates: 2,
        seed: Some(7),
        mutation_scale: 0.1,
        mutation_rule: proto::MutationRule::Paper as i32,
        settings: Some(
            EpisodeSettings {
                duration: 1.0,
                ..Default::default()
            }
            .into(),
        ),
        ..Default::default()
    }
}

/// Creates a run through a raw client of the trot-proto API (no CLI); returns its id.
fn create_raw(
    url: &str,
    spec: proto::RunSpec,
    bundle: proto::Bundle,
) -> Result<String, tonic::Status> {
    let runtime = tokio::runtime::Runtime::new().expect("a tokio runtime");
    runtime.block_on(async {
        let mut client = TrotServiceClient::connect(url.to_string())
            .await
            .expect("the coordinator");
        let request = proto::CreateRunRequest {
            spec: Some(spec),
            bundle: Some(bundle),
            robot: None,
        };
        Ok(client.create_run(request).await?.into_inner().id)
    })
}

fn hash_of(bundle: &proto::Bundle) -> String {
    PackedBundle::from(bundle.clone()).hash()
}

#[test]
fn a_bundle_from_another_client_is_kept_as_received_and_its_run_resumes_after_a_restart() {
    // No worker yet: the run is still unfinished when the coordinator restarts.
    let mut cluster = Cluster::start(0);
    let bundle = hand_made_trotbot(|m| m, "sent by hand");
    let id = create_raw(&cluster.url, spec(8), bundle.clone()).expect("the run is accepted");
    cluster.restart_coordinator();
    cluster.add_worker();
    let resumed = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(resumed["state"], "succeeded", "{resumed}");

    let kept =
        PackedBundle::read_unpacked(&cluster.data_folder().join("bundles"), &hash_of(&bundle));
    assert_eq!(
        kept.expect("the bundle as received"),
        PackedBundle::from(bundle.clone())
    );
    let twin = create_raw(&cluster.url, spec(8), bundle).expect("the twin is accepted");
    let twin = cluster.wait_for_end(&twin, PATIENCE);
    assert_eq!(results_of(&resumed), results_of(&twin));
}

#[test]
fn a_run_whose_stored_bundle_is_missing_or_damaged_fails_naming_it_and_the_others_resume() {
    let mut cluster = Cluster::start(0);
    let [healthy, missing, damaged] = ["a", "b", "c"].map(|notes| {
        let bundle = hand_made_trotbot(|m| m, notes);
        let id = create_raw(&cluster.url, spec(2), bundle.clone()).expect("a run");
        (id, hash_of(&bundle))
    });
    let bundles = cluster.data_folder().join("bundles");
    std::fs::remove_dir_all(bundles.join(&missing.1)).unwrap();
    std::fs::write(bundles.join(&damaged.1).join("docs/NOTES.txt"), "changed").unwrap();
    cluster.restart_coordinator();

    for ((id, hash), problem) in [(&missing, "No such file"), (&damaged, "does not match")] {
        let run = cluster.run_status(id);
        assert_eq!(run["state"], "failed", "{run}");
        let error = run["error"].as_str().unwrap();
        for needle in [hash.as_str(), "cannot be reopened", problem] {
            assert!(error.contains(needle), "no '{needle}' in: {error}");
        }
    }
    cluster.add_worker();
    let run = cluster.wait_for_end(&healthy.0, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
}

#[test]
fn a_bundle_evicted_from_the_coordinator_s_memory_is_still_served_to_a_worker() {
    // Room in memory for one of these bundles only: accepting the second evicts the first.
    let mut cluster = Cluster::start_with(0, &["--bundle-cache-mib", "1"]);
    let padding = "x".repeat(700 << 10);
    let runs = ["first", "second"].map(|tag| {
        let bundle = hand_made_trotbot(|m| m, &format!("{tag} {padding}"));
        create_raw(&cluster.url, spec(2), bundle).expect("the run is accepted")
    });
    // The worker joins after both were accepted, so it fetches the first bundle once it has
    // left the coordinator's memory.
    cluster.add_worker();
    for id in &runs {
        let run = cluster.wait_for_end(id, PATIENCE);
        assert_eq!(run["state"], "succeeded", "{run}");
    }
}

#[test]
fn a_received_manifest_pointing_out_of_its_bundle_is_refused_and_leaves_nothing() {
    let cluster = Cluster::start(0);
    for outside in ["../x.urdf", "/etc/passwd"] {
        let point_out = |m: String| m.replace("./trotbot.urdf", outside);
        let refusal = create_raw(&cluster.url, spec(2), hand_made_trotbot(point_out, ""))
            .expect_err("a refusal");
        assert_eq!(refusal.code(), tonic::Code::InvalidArgument, "{refusal:?}");
        let named = format!("urdf = \"{outside}\" points outside the bundle");
        assert!(refusal.message().contains(&named), "{}", refusal.message());
    }
    let unknown_joint = |m: String| m.replace("\"fl_hip\"", "\"no_such_joint\"");
    let refusal = create_raw(&cluster.url, spec(2), hand_made_trotbot(unknown_joint, ""))
        .expect_err("a refusal");
    assert!(refusal.message().contains("no_such_joint"), "{refusal:?}");

    let bundles = cluster.data_folder().join("bundles");
    let left: Vec<_> = std::fs::read_dir(&bundles)
        .map(|entries| entries.map(|e| e.unwrap().file_name()).collect())
        .unwrap_or_default();
    assert!(
        left.is_empty(),
        "left under {}: {left:?}",
        bundles.display()
    );
    cluster.assert_no_runs();
}

#[test]
fn the_paper_robot_read_in_place_is_packed_whole_and_its_run_ends() {
    let Some(robot) = crate::support::paper_robot() else {
        return;
    };
    // Its manifest names a URDF outside its folder (`../../../shared/...`): the CLI packs that
    // file into the bundle, so the manifest received names one inside it.
    let cluster = Cluster::start(1);
    let id = cluster.create_run(&format!("--robot {robot} {TINY_RUN}"));
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    let hash = run["bundle_hash"].as_str().unwrap();
    let kept = PackedBundle::read_unpacked(&cluster.data_folder().join("bundles"), hash);
    let manifest = &kept.expect("the bundle as received").files;
    let manifest = manifest.iter().find(|(p, _)| p == "robot.toml").unwrap();
    let manifest = String::from_utf8_lossy(&manifest.1);
    assert!(
        manifest.contains("urdf = \"urdf-assembly.urdf\""),
        "{manifest}"
    );
}

/// trotbot as `trot run create --robot robots/trotbot` sends it, unpacked into `cache` as a
/// worker would, with weaker motors written into its manifest: a bundle that builds and
/// walks, but not as the hash says.
fn plant_weak_trotbot(cache: &std::path::Path) -> std::path::PathBuf {
    let packed = PackedBundle::pack(&RobotBundle::builtin().unwrap()).unwrap();
    let folder = packed.unpack(cache).unwrap();
    let manifest = folder.join("robot.toml");
    let text = std::fs::read_to_string(&manifest).unwrap();
    assert!(text.contains("max_force = 20.0"), "{text}");
    std::fs::write(
        &manifest,
        text.replace("max_force = 20.0", "max_force = 2.0"),
    )
    .unwrap();
    folder
}

/// Runs TINY_RUN on trotbot on one worker whose cache is `cache`, and asserts it ends as its
/// twin on a fresh cluster.
fn assert_runs_as_its_twin_with_cache(cache: &std::path::Path) {
    let twin = undisturbed(&[TINY_RUN]).remove(0);
    let mut cluster = Cluster::start(0);
    cluster.add_worker_with(&["--cache", cache.to_str().unwrap()]);
    let id = cluster.create_run(TINY_RUN);
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(results_of(&run), results_of(&twin));
}

#[test]
fn a_tampered_cached_bundle_is_fetched_again_and_the_run_ends_as_its_twin() {
    let cache = temp_dir();
    plant_weak_trotbot(cache.path());
    assert_runs_as_its_twin_with_cache(cache.path());
}

#[test]
fn a_link_in_the_worker_cache_is_refused_and_its_target_left_alone() {
    let elsewhere = temp_dir();
    let planted = plant_weak_trotbot(elsewhere.path());
    let cache = temp_dir();
    let hash = planted.file_name().unwrap();
    std::os::unix::fs::symlink(&planted, cache.path().join(hash)).unwrap();
    assert_runs_as_its_twin_with_cache(cache.path());
    assert!(
        !cache.path().join(hash).is_symlink(),
        "the link is still there"
    );
    assert!(
        planted.join("robot.toml").exists(),
        "the link's target was removed"
    );

    let link = elsewhere.path().join("cache-link");
    std::os::unix::fs::symlink(cache.path(), &link).unwrap();
    let mut worker = Command::new(crate::support::trot_binary());
    worker.args(["worker", "--coordinator", "http://127.0.0.1:9", "--cache"]);
    worker.arg(&link);
    let output = crate::support::output_within(&mut worker, "a worker on a linked cache", PATIENCE);
    crate::support::assert_refused(&output, &["symbolic link", link.to_str().unwrap()]);
}

/// A child process killed when dropped, so that a failing test leaves none behind.
struct KillOnDrop(Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        self.0.kill().ok();
        self.0.wait().ok();
    }
}

#[test]
fn the_default_worker_cache_is_in_the_users_cache_folder_and_private() {
    use std::os::unix::fs::PermissionsExt;
    let home = temp_dir();
    let cluster = Cluster::start(0);
    let worker = Command::new(crate::support::trot_binary())
        .args(["worker", "--coordinator", &cluster.url, "--slots", "1"])
        .env("XDG_CACHE_HOME", home.path())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("a worker");
    let _worker = KillOnDrop(worker);
    let cache = home.path().join("trot-worker");
    wait_until("the worker's cache folder", Duration::from_secs(30), || {
        cache.is_dir()
    });
    let mode = std::fs::metadata(&cache).unwrap().permissions().mode();
    assert_eq!(mode & 0o777, 0o700, "mode {mode:o}");
    let id = cluster.create_run(TINY_RUN);
    assert_eq!(cluster.wait_for_end(&id, PATIENCE)["state"], "succeeded");
    let hash = cluster.run_status(&id)["bundle_hash"]
        .as_str()
        .unwrap()
        .to_string();
    assert!(cache.join(hash).join("robot.toml").exists());
}
