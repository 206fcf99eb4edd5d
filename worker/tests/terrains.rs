//! Terrains and robust fitness on the project's robot: heightfield episodes as reproducible
//! as flat ones, the plain scene exactly the flat episode, the robot standing on every
//! terrain, a turned start measured along its own heading, and K conditions reported as their
//! mean.

mod common;

use common::*;
use trot_worker::episode::run_episode_in;
use trot_worker::robust::run_conditions;
use trot_worker::terrain::{Condition, Scene, Terrain};
use trot_worker::{EpisodeOutcome, EpisodeSettings, Gait, RobotModel, run_episode};

const ROUGH: Terrain = Terrain::Rough {
    roughness: 0.03,
    cell: 0.1,
};

fn two_seconds() -> EpisodeSettings {
    EpisodeSettings {
        duration: 2.0,
        ..EpisodeSettings::default()
    }
}

/// Every field but the wall time, which is the only one allowed to vary.
fn physics_of(outcome: &EpisodeOutcome) -> EpisodeOutcome {
    EpisodeOutcome {
        wall_time_s: 0.0,
        ..outcome.clone()
    }
}

fn walk(model: &RobotModel, gait: &Gait, terrain: Terrain, condition: Condition) -> EpisodeOutcome {
    let scene = Scene { terrain, condition };
    run_episode_in(model, gait, &two_seconds(), &scene, None).unwrap()
}

fn seed(terrain_seed: u64) -> Condition {
    Condition {
        terrain_seed,
        ..Condition::default()
    }
}

#[test]
fn a_heightfield_episode_is_bit_identical_twice_and_another_seed_walks_otherwise() {
    let model = trotbot();
    let gait = example_gait(&trotbot_dir());
    let once = walk(&model, &gait, ROUGH, seed(3));
    assert_eq!(
        physics_of(&once),
        physics_of(&walk(&model, &gait, ROUGH, seed(3)))
    );
    let other = walk(&model, &gait, ROUGH, seed(4));
    assert_ne!(
        once.fitness, other.fitness,
        "the heightfield made no difference"
    );
    let flat = walk(&model, &gait, Terrain::Flat, seed(3));
    assert_ne!(once.fitness, flat.fitness);
}

#[test]
fn the_plain_scene_is_the_flat_episode_bit_for_bit() {
    let model = trotbot();
    let gait = example_gait(&trotbot_dir());
    let settings = two_seconds();
    let flat = physics_of(&run_episode(&model, &gait, &settings).unwrap());
    let plain = run_episode_in(&model, &gait, &settings, &Scene::default(), None).unwrap();
    assert_eq!(physics_of(&plain), flat);
    let task = run_conditions(&model, &gait, &settings, Terrain::Flat, &[], None).unwrap();
    assert_eq!(physics_of(&task), flat);
}

#[test]
fn the_robot_walks_without_falling_on_a_slope_and_on_rough_ground() {
    let model = trotbot();
    let gait = example_gait(&trotbot_dir());
    let flat = walk(&model, &gait, Terrain::Flat, Condition::default());
    let uphill = walk(
        &model,
        &gait,
        Terrain::Slope { degrees: 5.0 },
        Condition::default(),
    );
    let rough = walk(&model, &gait, ROUGH, seed(1));
    for outcome in [&uphill, &rough] {
        assert!(!outcome.fell, "{outcome:?}");
        assert!(outcome.fitness > 0.0, "{outcome:?}");
    }
    assert!(
        uphill.fitness < flat.fitness,
        "uphill {} m, flat {} m",
        uphill.fitness,
        flat.fitness
    );
    let rise = 5f64.to_radians().tan() * uphill.fitness;
    assert!(
        uphill.final_height > flat.final_height + 0.5 * rise,
        "the base did not climb: {} against {} on the flat",
        uphill.final_height,
        flat.final_height
    );
}

#[test]
fn a_turned_start_is_measured_along_its_own_heading() {
    let model = trotbot();
    let gait = example_gait(&trotbot_dir());
    let straight = walk(&model, &gait, Terrain::Flat, Condition::default());
    let turned = walk(
        &model,
        &gait,
        Terrain::Flat,
        Condition {
            yaw_deg: 90.0,
            offset: [0.5, -0.3],
            ..Condition::default()
        },
    );
    // The flat plane looks the same every way: only rounding differs.
    let gap = (turned.fitness - straight.fitness).abs();
    assert!(
        gap < 0.1 * straight.fitness.abs().max(0.05),
        "turned {} m, straight {} m",
        turned.fitness,
        straight.fitness
    );
}

#[test]
fn k_conditions_are_one_outcome_their_mean_fitness_and_summed_steps() {
    let model = trotbot();
    let gait = example_gait(&trotbot_dir());
    let settings = two_seconds();
    let conditions = [
        seed(1),
        Condition {
            terrain_seed: 2,
            yaw_deg: -8.0,
            offset: [0.1, 0.1],
        },
    ];
    let each: Vec<_> = conditions
        .iter()
        .map(|&c| walk(&model, &gait, ROUGH, c))
        .collect();
    let task = run_conditions(&model, &gait, &settings, ROUGH, &conditions, None).unwrap();
    assert_eq!(task.fitness, (each[0].fitness + each[1].fitness) / 2.0);
    assert_eq!(task.steps, 2 * settings.total_steps());
    assert_eq!(task.fell, each[0].fell || each[1].fell);
    assert_eq!(
        task.tracking_max_deg,
        each[0].tracking_max_deg.max(each[1].tracking_max_deg)
    );
}
