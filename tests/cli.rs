//! The `trot` command line, run as real processes: evaluation reproducible across processes,
//! robots shown, gaits rendered to pictures, bad input refused with exit code 3 and a message
//! naming what is wrong, `trot run watch` following a run through a restart of its
//! coordinator, `trot bench coordinator` loading a real coordinator with simulated sessions,
//! and `trot bench worker` measuring real worker processes of several slot counts.

use crate::support::{
    Cluster, assert_refused, bless, json_of, paper_robot, repo_root, stdout_of, trot,
};
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The outcome of `trot eval ... --json`, without the wall time (the one field that varies).
fn outcome_of(args: &[&str]) -> Value {
    let mut report = json_of(&trot(args));
    let outcome = report["outcome"].as_object_mut().expect("an outcome");
    outcome.remove("wall_time_s").expect("a wall time");
    report["outcome"].take()
}

fn assert_same_in_two_processes(robot: &str) {
    let args = [
        "eval",
        "--robot",
        robot,
        "--random-gait",
        "--seed",
        "11",
        "--json",
    ];
    let first = outcome_of(&args);
    let second = outcome_of(&args);
    // serde_json prints f64 exactly (shortest round-trip form): equal text is equal bits.
    assert_eq!(first, second);
    assert!(first["fitness"].as_f64().unwrap().is_finite());
}

#[test]
fn an_evaluation_is_bit_identical_across_processes() {
    assert_same_in_two_processes("builtin:trotbot");
    assert_same_in_two_processes("robots/trotbot");
}

#[test]
fn the_paper_robot_evaluates_identically_across_processes() {
    let Some(robot) = paper_robot() else { return };
    assert_same_in_two_processes(robot);
}

#[test]
fn a_gait_file_round_trips_through_eval() {
    let report = json_of(&trot(&[
        "eval",
        "--gait",
        "robots/trotbot/example-gait.json",
        "--duration",
        "2",
        "--json",
    ]));
    let file: Value = serde_json::from_str(
        &std::fs::read_to_string(
            crate::support::repo_root().join("robots/trotbot/example-gait.json"),
        )
        .unwrap(),
    )
    .unwrap();
    assert_eq!(report["gait"], file);
    assert_eq!(report["settings"]["duration"], 2.0);
    assert_eq!(report["outcome"]["steps"], 600);
}

#[test]
fn text_output_names_the_fitness_and_metrics() {
    let text = stdout_of(&trot(&[
        "eval",
        "--random-gait",
        "--seed",
        "3",
        "--duration",
        "1",
    ]));
    for field in [
        "fitness",
        "lateral drift",
        "final height",
        "fell",
        "tracking",
        "steps",
    ] {
        assert!(text.contains(field), "no {field} in:\n{text}");
    }
}

#[test]
fn robot_show_lists_links_joints_and_bounds() {
    let report = json_of(&trot(&["robot", "show", "robots/trotbot", "--json"]));
    assert_eq!(report["name"], "trotbot");
    assert_eq!(report["links"].as_array().unwrap().len(), 9);
    assert_eq!(report["driven_joints"].as_array().unwrap().len(), 8);
    assert_eq!(report["driven_joints"][0]["name"], "fl_hip");
    let text = String::from_utf8(trot(&["robot", "show"]).stdout).unwrap();
    assert!(
        text.contains("fl_knee") && text.contains("built into trot"),
        "{text}"
    );
}

#[test]
fn the_paper_robot_shows_its_meshes() {
    let Some(robot) = paper_robot() else { return };
    let report = json_of(&trot(&["robot", "show", robot, "--json"]));
    assert_eq!(report["meshes"].as_array().unwrap().len(), 9);
    assert!(report["mass_kg"].as_f64().unwrap() > 7.0);
}

#[test]
fn bad_input_is_refused_with_a_clear_message() {
    let dir = crate::support::temp_dir();
    let write = |name: &str, text: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path.to_string_lossy().into_owned()
    };
    assert_refused(
        &trot(&["eval", "--robot", "no/such/robot", "--random-gait"]),
        &["no/such/robot"],
    );
    let short = write(
        "short.json",
        r#"{"omega": 1, "amplitude": [0], "phase": [0], "offset": [0]}"#,
    );
    assert_refused(
        &trot(&["eval", "--gait", &short]),
        &["amplitude", "8 driven joints"],
    );
    let broken = write("broken.json", "{not json");
    assert_refused(&trot(&["eval", "--gait", &broken]), &["broken.json"]);
    let fast = write(
        "fast.json",
        &r#"{"omega": 50, "amplitude": [0,0,0,0,0,0,0,0], "phase": [0,0,0,0,0,0,0,0],
            "offset": [0,0,0,0,0,0,0,0]}"#
            .replace('\n', ""),
    );
    assert_refused(
        &trot(&["eval", "--gait", &fast]),
        &["omega = 50", "[0.5, 10]"],
    );
    assert_refused(
        &trot(&["eval", "--random-gait", "--duration", "0"]),
        &["duration = 0"],
    );
    let urdf = write(
        "bad.urdf",
        "<robot name='x'><link name='a'/><joint name='j' type='revolute'><parent link='a'/><child link='b'/><axis xyz='0 1 0'/><limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>",
    );
    assert_refused(&trot(&["robot", "show", &urdf]), &["bad.urdf", "'b'"]);
}

#[test]
fn eval_refuses_a_robot_fixed_to_the_world_naming_the_joint() {
    let dir = crate::support::temp_dir();
    let arm = dir.path().join("arm.urdf");
    let inertial = "<inertial><mass value='1'/><inertia ixx='0.01' iyy='0.01' izz='0.01' \
                    ixy='0' ixz='0' iyz='0'/></inertial>";
    let box_ = "<collision><geometry><box size='0.1 0.1 0.1'/></geometry></collision>";
    std::fs::write(
        &arm,
        format!(
            "<robot name='arm'><link name='world'/>\
             <joint name='world_to_base' type='fixed'><parent link='world'/>\
             <child link='base'/></joint>\
             <link name='base'>{inertial}{box_}</link>\
             <joint name='shoulder' type='revolute'><parent link='base'/><child link='upper'/>\
             <axis xyz='0 1 0'/><limit lower='-1' upper='1' effort='1' velocity='1'/></joint>\
             <link name='upper'>{inertial}{box_}</link></robot>"
        ),
    )
    .unwrap();
    let arm = arm.to_str().unwrap();
    assert_refused(
        &trot(&["eval", "--robot", arm, "--random-gait"]),
        &[
            "arm.urdf",
            "fixed to the world",
            "'world_to_base'",
            "cannot walk",
        ],
    );
}

#[test]
fn the_paper_robot_without_its_urdf_is_refused_saying_where_to_put_it() {
    // A copy of robots/urdf-assembly, as a fresh clone has it: the manifest and README only.
    // Its URDF path, relative to the copy, reaches no file.
    let dir = crate::support::temp_dir();
    let copy = dir.path().join("robots/urdf-assembly");
    std::fs::create_dir_all(&copy).unwrap();
    for file in ["robot.toml", "README.md"] {
        std::fs::copy(
            crate::support::repo_root()
                .join("robots/urdf-assembly")
                .join(file),
            copy.join(file),
        )
        .unwrap();
    }
    let robot = copy.to_str().unwrap();
    let needles = [
        "robot.toml: the URDF it names is missing",
        "shared/robots/urdf-assembly/urdf-assembly.urdf",
        "README.md says where to get them",
    ];
    assert_refused(
        &trot(&["eval", "--robot", robot, "--random-gait"]),
        &needles,
    );
    assert_refused(
        &trot(&["bench", "worker", "--robot", robot, "--slots", "1"]),
        &needles,
    );
}

#[test]
fn render_draws_a_gait_and_refuses_an_existing_folder() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("render");
    let out_arg = out.to_str().unwrap();
    let render = |extra: &[&str]| {
        let mut args = vec![
            "render",
            "--robot",
            "robots/trotbot",
            "--gait",
            "robots/trotbot/example-gait.json",
            "--out",
            out_arg,
            "--duration",
            "1",
        ];
        args.extend_from_slice(extra);
        trot(&args)
    };
    let text = stdout_of(&render(&[]));
    assert!(
        text.contains("trotbot walked") && text.contains("filmstrip.svg"),
        "{text}"
    );
    for name in ["filmstrip", "joints"] {
        let png = image::open(out.join(format!("{name}.png"))).unwrap();
        assert!(png.width() >= 800 && png.height() >= 300, "{name}.png");
        let svg = std::fs::read_to_string(out.join(format!("{name}.svg"))).unwrap();
        assert!(svg.contains("trotbot"), "{name}.svg");
    }
    let trace: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("trace.json")).unwrap()).unwrap();
    assert_eq!(trace["frames"].as_array().unwrap().len(), 8);
    assert_eq!(trace["joints"].as_array().unwrap().len(), 8);

    let before = std::fs::read(out.join("joints.png")).unwrap();
    assert_refused(&render(&[]), &["already exists", "--force"]);
    assert_eq!(std::fs::read(out.join("joints.png")).unwrap(), before);
    assert!(render(&["--force", "--frames", "3"]).status.success());
    let trace: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("trace.json")).unwrap()).unwrap();
    assert_eq!(trace["frames"].as_array().unwrap().len(), 3);
    assert_refused(&render(&["--force", "--frames", "0"]), &["frames"]);
    assert_eq!(
        std::fs::read_dir(root.path()).unwrap().count(),
        1,
        "a partial folder was left"
    );
}

#[test]
fn usage_errors_exit_with_code_2() {
    let output = trot(&["eval", "--gait", "x.json", "--random-gait"]);
    assert_eq!(output.status.code(), Some(2));
}

/// How long the restart test waits for each step.
const FOLLOW_DEADLINE: Duration = Duration::from_secs(300);

#[test]
fn run_watch_follows_a_run_through_a_coordinator_restart_to_its_end() {
    let mut cluster = Cluster::start(2);
    let id = cluster.create_run("--evaluations 60 --candidates 2 --duration 10");
    let mut watch = Command::new(crate::support::trot_binary())
        .args(["run", "watch", &id, "--coordinator", &cluster.url])
        .env("RUST_LOG", "trot::commands::follow=info")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let log = lines_of(watch.stderr.take().unwrap());
    let deadline = Instant::now() + FOLLOW_DEADLINE;
    let following = |log: &std::sync::mpsc::Receiver<String>| loop {
        let line = log
            .recv_timeout(deadline.saturating_duration_since(Instant::now()))
            .expect("the watch logs that it follows the run");
        if line.contains(&format!("following run {id}")) {
            break;
        }
    };
    following(&log);
    cluster.wait_for_round(&id, 2);
    assert_eq!(
        cluster.run_status(&id)["state"],
        "running",
        "killed too late"
    );
    assert!(watch.try_wait().unwrap().is_none(), "the watch ended early");
    cluster.restart_coordinator();
    following(&log);
    // The log closes when the watch exits.
    while log
        .recv_timeout(deadline.saturating_duration_since(Instant::now()))
        .is_ok()
    {}
    assert!(Instant::now() < deadline, "the watch did not end in time");
    let output = watch.wait_with_output().unwrap();
    assert_eq!(output.status.code(), Some(0));
    let shown = String::from_utf8(output.stdout).unwrap();
    assert!(shown.contains("state         succeeded"), "{shown}");
    let got = cluster.client(&["run", "get", &id]);
    assert_eq!(shown, String::from_utf8(got.stdout).unwrap());
}

/// The lines `pipe` carries, sent by a thread as they come; the channel closes at its end.
fn lines_of(pipe: impl std::io::Read + Send + 'static) -> std::sync::mpsc::Receiver<String> {
    let (send, receive) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(pipe).lines().map_while(Result::ok) {
            if send.send(line).is_err() {
                break;
            }
        }
    });
    receive
}

#[test]
fn bench_coordinator_loads_a_real_coordinator_with_simulated_sessions_and_stores_their_answers() {
    let folder = tempfile::tempdir().unwrap();
    let csv = folder.path().join("scaling.csv");
    let output = trot(&[
        "bench",
        "coordinator",
        "--sessions",
        "3,6",
        "--slots",
        "2",
        "--candidates",
        "8",
        "--seconds",
        "1",
        "--skip-overhead",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        folder.path().to_str().unwrap(),
    ]);
    let stdout = stdout_of(&output);
    assert!(stdout.contains("6 sessions x 2 slot(s)"), "{stdout}");
    let rows: Vec<Vec<String>> = std::fs::read_to_string(&csv)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(rows.len(), 2);
    for (row, sessions) in rows.iter().zip(["3", "6"]) {
        assert_eq!(row[0], sessions);
        let stored: f64 = row[6].parse().unwrap();
        assert!(stored > 0.0, "no evaluation stored: {row:?}");
    }
    assert!(folder.path().join("performance-scaling.svg").is_file());
    // A load of no session is refused before anything starts.
    assert_refused(
        &trot(&["bench", "coordinator", "--sessions", "0"]),
        &["--sessions"],
    );
}

#[test]
fn bench_coordinator_measures_the_round_overhead_in_both_shapes_and_refuses_0_rounds() {
    let output = trot(&[
        "bench",
        "coordinator",
        "--sessions",
        "1",
        "--seconds",
        "1",
        "--overhead-rounds",
        "100",
    ]);
    let stdout = stdout_of(&output);
    for shape in ["on 4 sessions of 8 slot(s)", "on 32 sessions of 1 slot(s)"] {
        let at = stdout
            .find(&format!("round overhead: M = 32 {shape}, 100 rounds"))
            .unwrap_or_else(|| panic!("no overhead {shape}: {stdout}"));
        let lines: Vec<&str> = stdout[at..].lines().take(3).collect();
        assert!(lines[1].trim_start().starts_with("median "), "{lines:?}");
        assert!(
            lines[2].trim_start().starts_with("99th percentile "),
            "{lines:?}"
        );
    }
    // An overhead run beyond a run spec's bound is refused before anything starts.
    assert_refused(
        &trot(&["bench", "coordinator", "--overhead-rounds", "0"]),
        &["--overhead-rounds"],
    );
}

#[test]
fn bench_worker_measures_a_real_worker_for_each_slot_count() {
    let output = trot(&[
        "bench",
        "worker",
        "--slots",
        "1,2",
        "--evaluations",
        "8",
        "--duration",
        "0.05",
        "--settle",
        "0",
    ]);
    let stdout = stdout_of(&output);
    for slots in ["1 slot(s): 8 episodes", "2 slot(s): 8 episodes"] {
        let line = stdout
            .lines()
            .find(|l| l.starts_with(slots))
            .unwrap_or_else(|| panic!("no line for {slots}: {stdout}"));
        for figure in [
            "episodes/s per busy core",
            "worker resident",
            "target <= 50 MB",
        ] {
            assert!(line.contains(figure), "{line}");
        }
    }
    // A slot count out of range is refused before anything starts.
    assert_refused(&trot(&["bench", "worker", "--slots", "0"]), &["--slots"]);
}

/// The line of docs/cli.md below which the file is what `trot cli-reference` prints.
const GENERATED_BELOW: &str = "<!-- Generated from the command line's definitions below this line by `trot \
     cli-reference`: edit those (coordinator/cli/src/cli/), then TROT_BLESS=1 (docs/cli.md's \
     head says how). -->";

#[test]
fn docs_cli_md_is_what_the_command_line_definitions_generate() {
    let path = repo_root().join("docs/cli.md");
    let file = std::fs::read_to_string(&path).unwrap();
    let Some((head, written)) = file.split_once(&format!("{GENERATED_BELOW}\n\n")) else {
        panic!("docs/cli.md has no marker line: {GENERATED_BELOW}");
    };
    let generated = stdout_of(&trot(&["cli-reference"]));
    if bless() {
        std::fs::write(&path, format!("{head}{GENERATED_BELOW}\n\n{generated}")).unwrap();
        return;
    }
    let first_difference = written
        .lines()
        .zip(generated.lines())
        .enumerate()
        .find(|(_, (was, is))| was != is)
        .map(|(at, (was, is))| format!("line {} below the marker: {was:?}, now {is:?}", at + 1));
    assert!(
        written == generated,
        "docs/cli.md differs from what the command line's definitions generate ({}): \
         TROT_BLESS=1 cargo test --release -p trot --test e2e cli::docs_cli_md rewrites it",
        first_difference.unwrap_or_else(|| "one is longer".into())
    );
}
