//! `trot bench sim`: seconds per evaluation and joint tracking, printed beside the targets.
//!
//! Each robot runs `--evaluations` seeded random gaits with the paper's protocol (10 s window,
//! 0.5 s settle, 240 Hz by default) on one thread; the figure is the median. It also runs the
//! stance gait (every joint holding the middle of its offset range, no swing) to check that
//! the robot stays standing. `--terrain` runs them all on that ground instead of the flat plane
//! (a rough one from seed 0), to measure what a terrain costs.

use crate::cli::BenchArgs;
use crate::views::bench::{RobotBench, table};
use crate::views::{KeyOrder, to_json};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;
use trot_worker::bundle::BUILTIN_NAME;
use trot_worker::robust::run_conditions;
use trot_worker::{EpisodeOutcome, Gait, RobotModel};

/// The paper's robot, read in place from the shared folder.
const PAPER_ROBOT: &str = "robots/urdf-assembly";
/// Seconds per evaluation targeted per robot name: MuJoCo's speed on the paper's robot
/// (issue 2), and trotbot's of issue 13 (0.025 s of issue 2 was missed; see docs/physics.md).
const TIME_TARGETS: [(&str, f64); 2] = [("urdf-assembly", 0.046), ("trotbot", 0.030)];
/// Largest RMS tracking error (degrees) for physics that can be trusted.
const TRACKING_TARGET_DEG: f64 = 2.0;

pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    let robots = if args.robot.is_empty() {
        vec![PathBuf::from(BUILTIN_NAME), PathBuf::from(PAPER_ROBOT)]
    } else {
        args.robot.clone()
    };
    let settings = args.episode.settings();
    let terrain = args.terrain.terrain;
    let run_episode = |model: &RobotModel, gait: &Gait| {
        run_conditions(model, gait, &settings, terrain, &[], None)
    };
    let mut results = Vec::new();
    for path in &robots {
        let model = match crate::commands::load_model(path) {
            Ok((_, model)) => model,
            Err(error) if args.robot.is_empty() && path == &PathBuf::from(PAPER_ROBOT) => {
                eprintln!("skipping the paper's robot: {error:#}");
                continue;
            }
            Err(error) => return Err(error),
        };
        let outcomes = (0..args.evaluations.max(1))
            .map(|i| {
                let mut rng = ChaCha8Rng::seed_from_u64(args.seed + i as u64);
                run_episode(&model, &model.bounds.sample(&mut rng))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let stance = run_episode(&model, &stance_gait(&model))?;
        results.push(summarise(&model, &outcomes, &stance));
    }
    if args.json {
        crate::commands::print(&to_json(&results, KeyOrder::Declared)?)?;
    } else {
        crate::commands::print(&table(&results, &settings)?)?;
    }
    Ok(())
}

/// Every joint holds the middle of its offset range; omega at its lower bound, no swing.
fn stance_gait(model: &RobotModel) -> Gait {
    let joints = &model.bounds.joints;
    Gait {
        omega: model.bounds.omega[0],
        amplitude: joints.iter().map(|j| j.amplitude[0]).collect(),
        phase: joints.iter().map(|j| j.phase[0]).collect(),
        offset: joints
            .iter()
            .map(|j| (j.offset[0] + j.offset[1]) / 2.0)
            .collect(),
    }
}

fn summarise(
    model: &RobotModel,
    outcomes: &[EpisodeOutcome],
    stance: &EpisodeOutcome,
) -> RobotBench {
    let times: Vec<f64> = outcomes.iter().map(|o| o.wall_time_s).collect();
    let tracking: Vec<f64> = outcomes.iter().map(|o| o.tracking_rms_deg).collect();
    let fitness: Vec<f64> = outcomes.iter().map(|o| o.fitness).collect();
    RobotBench {
        robot: model.name.clone(),
        evaluations: outcomes.len(),
        median_s: median(&times),
        min_s: times.iter().copied().fold(f64::INFINITY, f64::min),
        max_s: times.iter().copied().fold(0.0, f64::max),
        target_s: TIME_TARGETS
            .iter()
            .find(|(name, _)| *name == model.name)
            .map(|(_, target)| *target),
        tracking_rms_median_deg: median(&tracking),
        tracking_rms_max_deg: tracking.iter().copied().fold(0.0, f64::max),
        tracking_target_deg: TRACKING_TARGET_DEG,
        median_fitness_m: median(&fitness),
        stance_stays_standing: !stance.fell,
        stance_final_height_m: stance.final_height,
    }
}

pub(super) fn median(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
    }
}
