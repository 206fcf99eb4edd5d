//! The safety envelope end to end, with real processes: a run on a robot whose robot.toml has a
//! `[safety]` section (trotbot's files copied, with tight caps on joint speed and acceleration,
//! a narrowed hip and ramps) has every candidate clamped into the envelope before dispatch:
//! every evaluation the store holds, the initial gait's included, is inside it (checked here
//! with the test's own arithmetic, not trot's clamp), the run counts the candidates it
//! clamped, and `trot export` of its best gait clamps nothing more and ramps in over the
//! robot's `ramp_in` (docs/robots.md, "[safety]").

use crate::support::{Cluster, PATIENCE, repo_root, temp_dir, trot};
use std::path::Path;

/// Peak joint speed (rad/s) and acceleration (rad/s^2) the test robot allows.
const MAX_SPEED: f64 = 0.6;
const MAX_ACCELERATION: f64 = 2.0;
/// The first hip's narrowed limits (rad); every other joint keeps its URDF limits.
const HIP_LIMITS: [f64; 2] = [-0.1, 0.12];
/// trotbot's URDF limits of its hips, then of its knees (rad).
const HIP_URDF: [f64; 2] = [-1.2, 1.2];
const KNEE_URDF: [f64; 2] = [-0.3, 1.8];
const JOINTS: usize = 8;

/// trotbot's bundle copied into `folder` with a `[safety]` section appended.
fn robot_with_safety(folder: &Path) {
    let trotbot = repo_root().join("robots/trotbot");
    for file in ["robot.toml", "trotbot.urdf"] {
        std::fs::copy(trotbot.join(file), folder.join(file)).unwrap();
    }
    let mut manifest = std::fs::read_to_string(folder.join("robot.toml")).unwrap();
    manifest.push_str(&format!(
        "\n[safety]\nmax_speed = {MAX_SPEED}\nmax_acceleration = {MAX_ACCELERATION}\n\
         ramp_in = 0.3\nramp_out = 0.2\n[safety.limits]\nfl_hip = [{}, {}]\n",
        HIP_LIMITS[0], HIP_LIMITS[1]
    ));
    std::fs::write(folder.join("robot.toml"), manifest).unwrap();
}

/// Every evaluation's gait vector `[omega, a_1..a_J, b_1..b_J, c_1..c_J]` stored for run `id`.
fn stored_gaits(data: &Path, id: &str) -> Vec<Vec<f64>> {
    let store = rusqlite::Connection::open(data.join("trot.sqlite")).expect("the store");
    let mut query = store
        .prepare("SELECT gait FROM evaluations WHERE run_id = ?1 ORDER BY round, candidate")
        .unwrap();
    query
        .query_map([id], |r| r.get::<_, Vec<u8>>(0))
        .unwrap()
        .map(|blob| {
            blob.unwrap()
                .chunks(8)
                .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
                .collect()
        })
        .collect()
}

#[test]
fn every_candidate_on_a_robot_with_safety_is_clamped_into_its_envelope_before_dispatch() {
    let folder = temp_dir();
    robot_with_safety(folder.path());
    let robot = folder.path().to_str().unwrap();
    let cluster = Cluster::start(2);
    let id = cluster.create_run(&format!(
        "--robot {robot} --evaluations 12 --candidates 4 --seed 5 --duration 1"
    ));
    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");

    let gaits = stored_gaits(cluster.data_folder(), &id);
    assert_eq!(gaits.len(), 13, "the initial gait and 12 candidates");
    for gait in &gaits {
        assert_eq!(gait.len(), 1 + 3 * JOINTS);
        let omega = gait[0];
        for j in 0..JOINTS {
            let (a, c) = (gait[1 + j].abs(), gait[1 + 2 * JOINTS + j]);
            assert!(
                a * omega <= MAX_SPEED,
                "joint {j} speed {} in {gait:?}",
                a * omega
            );
            assert!(
                a * omega * omega <= MAX_ACCELERATION,
                "joint {j} acceleration in {gait:?}"
            );
            let [lo, hi] = match j {
                0 => HIP_LIMITS,
                1..4 => HIP_URDF,
                _ => KNEE_URDF,
            };
            assert!(c - a >= lo && c + a <= hi, "joint {j} swing in {gait:?}");
        }
    }
    // trotbot's bounds draw faster gaits than these caps allow: most are clamped.
    let clamped = run["candidates_clamped"]
        .as_u64()
        .expect("candidates_clamped");
    assert!((1..=13).contains(&clamped), "{clamped} clamped: {run}");

    // The run's best gait is inside already: exporting it clamps nothing, after the robot's
    // ramp-in of 0.3 s (15 ticks at 50 Hz).
    let best = folder.path().join("best.json");
    std::fs::write(&best, run["best_gait"].to_string()).unwrap();
    let exported = trot(&[
        "export",
        "--robot",
        robot,
        "--gait",
        best.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert!(
        exported.status.success(),
        "{}",
        String::from_utf8_lossy(&exported.stderr)
    );
    let table: serde_json::Value = serde_json::from_slice(&exported.stdout).unwrap();
    assert_eq!(
        table["envelope"]["parameters_clamped"], 0,
        "{}",
        table["envelope"]
    );
    assert_eq!(table["ramp_ticks"], 15);
    let stderr = String::from_utf8_lossy(&exported.stderr);
    assert!(stderr.contains("safety envelope applied: 0"), "{stderr}");
}
