//! `trot export`: a gait as servo angles per tick, checked without golden files. For the
//! built-in robot and a gait of period 1 s at 50 Hz with 1 s of ramp-in: 50 ramp ticks then
//! 50 loop ticks, the first at the pose at rest, the loop's ticks the gait's own angles (the
//! simulator's formula), one column per joint in degrees and radians; a gait past the joint
//! limits is clamped to them, and said to be; the CSV, the JSON and the C array (compiled by
//! the system's C compiler when there is one) parse and agree.

use crate::support::{assert_refused, stdout_of, temp_dir, trot};
use std::f64::consts::TAU;
use std::path::Path;
use std::process::Output;
use trot_worker::{Gait, RobotBundle};

/// The built-in robot's driven joints and their URDF limits (rad).
const JOINTS: usize = 8;
const HIP_LIMITS: [f64; 2] = [-1.2, 1.2];

fn gait(amplitude: f64) -> Gait {
    Gait {
        omega: TAU,
        amplitude: vec![amplitude; JOINTS],
        phase: (0..JOINTS).map(|j| 0.4 * j as f64).collect(),
        offset: vec![0.1; JOINTS],
    }
}

/// `trot export` of `gait` (written into `folder`) on the built-in robot (the default), with
/// `extra` flags; at 50 Hz unless they say otherwise.
fn export(folder: &Path, gait: &Gait, extra: &[&str]) -> Output {
    let path = folder.join("gait.json");
    std::fs::write(&path, serde_json::to_string(gait).unwrap()).unwrap();
    let mut args = vec!["export", "--gait", path.to_str().unwrap()];
    if !extra.contains(&"--hz") {
        args.extend(["--hz", "50"]);
    }
    args.extend(extra);
    trot(&args)
}

#[test]
fn the_csv_ramps_from_rest_then_loops_one_period_of_the_gait() {
    let folder = temp_dir();
    let gait = gait(0.3);
    let text = stdout_of(&export(folder.path(), &gait, &["--format", "csv"]));
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(header.len(), 3 + 2 * JOINTS, "{header:?}");
    assert_eq!(&header[..4], ["tick", "time_s", "section", "fl_hip_deg"]);
    assert_eq!(header[3 + JOINTS], "fl_hip_rad");
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 100, "50 ticks of ramp and 50 of one period");
    let cell = |row: &csv::StringRecord, i: usize| row[i].parse::<f64>().unwrap();
    let names = RobotBundle::builtin().unwrap().manifest.joints;
    assert_eq!(names.len(), JOINTS);
    for (tick, row) in rows.iter().enumerate() {
        assert_eq!(row[0].parse::<usize>().unwrap(), tick);
        assert_eq!(&row[2], if tick < 50 { "ramp" } else { "loop" });
        for j in 0..JOINTS {
            let (deg, rad) = (cell(row, 3 + j), cell(row, 3 + JOINTS + j));
            assert!((deg - rad.to_degrees()).abs() < 1e-9, "tick {tick}");
        }
    }
    // The first tick is the pose at rest (every zero angle is within trotbot's limits).
    assert!(
        (0..JOINTS).all(|j| cell(&rows[0], 3 + JOINTS + j) == 0.0),
        "{:?}",
        rows[0]
    );
    // Every loop tick is the gait itself, at its own time, and the last closes the period.
    for row in &rows[50..] {
        let t = cell(row, 1);
        for j in 0..JOINTS {
            assert!((cell(row, 3 + JOINTS + j) - gait.angle(j, t)).abs() < 1e-12);
        }
    }
    let last = cell(&rows[99], 1);
    assert!(
        (last + 1.0 / 50.0 - 2.0).abs() < 1e-12,
        "the loop is not one period: {last}"
    );
}

#[test]
fn a_gait_past_the_joint_limits_is_clamped_and_said_to_be() {
    let folder = temp_dir();
    let output = export(
        folder.path(),
        &gait(2.0),
        &["--format", "json", "--ramp-in", "0"],
    );
    let text = stdout_of(&output);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("clamped: fl_hip"), "{stderr}");
    let table: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        (table["ramp_ticks"].as_u64(), table["loop_ticks"].as_u64()),
        (Some(0), Some(50))
    );
    let joints = table["joints"].as_array().unwrap();
    assert_eq!(joints.len(), JOINTS);
    assert_eq!(joints[0]["name"], "fl_hip");
    assert_eq!(joints[0]["limits"], serde_json::json!(HIP_LIMITS));
    assert!(joints[0]["clamped_ticks"].as_u64().unwrap() > 0);
    let rad = table["angles_rad"].as_array().unwrap();
    let deg = table["angles_deg"].as_array().unwrap();
    assert_eq!((rad.len(), deg.len()), (50, 50));
    for (r, d) in rad.iter().zip(deg) {
        let hip = r[0].as_f64().unwrap();
        assert!((HIP_LIMITS[0]..=HIP_LIMITS[1]).contains(&hip), "{hip}");
        assert!((d[0].as_f64().unwrap() - hip.to_degrees()).abs() < 1e-9);
    }
    assert!(
        rad.iter().any(|r| r[0].as_f64() == Some(HIP_LIMITS[1])),
        "never at the limit"
    );
}

#[test]
fn the_c_array_compiles_and_holds_every_tick() {
    let folder = temp_dir();
    let header = folder.path().join("gait.h");
    let output = export(
        folder.path(),
        &gait(0.3),
        &["--format", "c-array", "--out", header.to_str().unwrap()],
    );
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let text = std::fs::read_to_string(&header).unwrap();
    assert!(text.contains("#define TROT_JOINTS 8\n"), "{text}");
    assert!(text.contains("#define TROT_RAMP_TICKS 50\n"));
    assert!(text.contains("#define TROT_LOOP_TICKS 50\n"));
    let rows = text.lines().filter(|l| l.starts_with("  {")).count();
    assert_eq!(rows, 2 * 100, "degrees and radians, 100 ticks each");
    // With a C compiler, the header compiles and its sizes and names are what they say.
    let program = folder.path().join("check.c");
    std::fs::write(
        &program,
        "#include <stdio.h>\n#include \"gait.h\"\nint main(void) {\n  printf(\"%d %d %s %.3f\\n\", \
         (int)(sizeof trot_angles_deg / sizeof trot_angles_deg[0]), \
         (int)(sizeof trot_angles_rad[0] / sizeof(float)), trot_joint_names[0], \
         trot_angles_deg[0][0]);\n  return 0;\n}\n",
    )
    .unwrap();
    let binary = folder.path().join("check");
    let compiled = std::process::Command::new("cc")
        .args(["-std=c99", "-Wall", "-Werror", "-o"])
        .arg(&binary)
        .arg(&program)
        .output();
    match compiled {
        Err(e) => eprintln!("not compiled: no C compiler ({e})"),
        Ok(compiled) => {
            assert!(
                compiled.status.success(),
                "{}",
                String::from_utf8_lossy(&compiled.stderr)
            );
            let ran = std::process::Command::new(&binary).output().unwrap();
            assert_eq!(String::from_utf8_lossy(&ran.stdout), "100 8 fl_hip 0.000\n");
        }
    }
}

#[test]
fn bad_rates_and_gaits_of_the_wrong_shape_are_refused() {
    let folder = temp_dir();
    assert_refused(
        &export(folder.path(), &gait(0.1), &["--hz", "0"]),
        &["hz = 0"],
    );
    let mut short = gait(0.1);
    short.phase.pop();
    assert_refused(
        &export(folder.path(), &short, &[]),
        &["'phase'", "8 driven joints"],
    );
}
