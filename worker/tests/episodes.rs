//! Episodes: refused gaits and settings, reproducible results, and physics that can be
//! trusted on the project's robot and the paper's.

mod common;

use common::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Duration;
use trot_worker::terrain::Scene;
use trot_worker::{
    EpisodeError, EpisodeOutcome, EpisodeSettings, Gait, GaitError, RobotBundle, RobotModel,
    run_episode, run_episode_in,
};

fn random_gait(model: &RobotModel, seed: u64) -> Gait {
    model.bounds.sample(&mut ChaCha8Rng::seed_from_u64(seed))
}

/// Every field but the wall time, which is the only one allowed to vary.
fn physics_of(outcome: &EpisodeOutcome) -> EpisodeOutcome {
    EpisodeOutcome {
        wall_time_s: 0.0,
        ..outcome.clone()
    }
}

fn stance(model: &RobotModel) -> Gait {
    let joints = &model.bounds.joints;
    Gait {
        omega: model.bounds.omega[0],
        amplitude: vec![0.0; joints.len()],
        phase: joints.iter().map(|j| j.phase[0]).collect(),
        offset: joints
            .iter()
            .map(|j| (j.offset[0] + j.offset[1]) / 2.0)
            .collect(),
    }
}

/// Asserts that the robot did not fall, walked more than `metres` forward and tracked its
/// gait within `degrees` (RMS).
fn assert_walked(outcome: &EpisodeOutcome, metres: f64, degrees: f64) {
    assert!(!outcome.fell, "{outcome:?}");
    assert!(
        outcome.fitness > metres,
        "walked only {} m",
        outcome.fitness
    );
    assert!(
        outcome.tracking_rms_deg <= degrees,
        "{} deg",
        outcome.tracking_rms_deg
    );
}

#[test]
fn gaits_of_the_wrong_shape_or_out_of_bounds_are_refused() {
    let model = trotbot();
    let settings = EpisodeSettings::default();
    let good = random_gait(&model, 1);

    let mut short = good.clone();
    short.amplitude.pop();
    let error = run_episode(&model, &short, &settings).unwrap_err();
    assert!(matches!(
        error,
        EpisodeError::Gait(GaitError::WrongLength {
            field: "amplitude",
            ..
        })
    ));

    for bad in [f64::NAN, f64::INFINITY, 99.0] {
        let mut gait = good.clone();
        gait.phase[3] = bad;
        let message = run_episode(&model, &gait, &settings)
            .unwrap_err()
            .to_string();
        assert!(message.contains("phase[3] (joint 'br_hip')"), "{message}");
    }
    let mut gait = good.clone();
    gait.omega = -1.0;
    let message = run_episode(&model, &gait, &settings)
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("omega = -1") && message.contains("[0.5, 10]"),
        "{message}"
    );
}

#[test]
fn settings_out_of_range_are_refused() {
    let model = trotbot();
    let gait = random_gait(&model, 1);
    for (settings, field) in [
        (
            EpisodeSettings {
                duration: 0.0,
                ..Default::default()
            },
            "duration",
        ),
        (
            EpisodeSettings {
                duration: 1e9,
                ..Default::default()
            },
            "duration",
        ),
        (
            EpisodeSettings {
                settle: -1.0,
                ..Default::default()
            },
            "settle",
        ),
        (
            EpisodeSettings {
                step_hz: f64::NAN,
                ..Default::default()
            },
            "step_hz",
        ),
    ] {
        let error = run_episode(&model, &gait, &settings).unwrap_err();
        assert!(
            matches!(error, EpisodeError::Setting { field: f, .. } if f == field),
            "{error}"
        );
    }
}

#[test]
fn the_same_gait_gives_the_same_outcome_bit_for_bit() {
    let model = trotbot();
    let settings = EpisodeSettings {
        duration: 2.0,
        ..Default::default()
    };
    for seed in 0..3 {
        let gait = random_gait(&model, seed);
        let first = run_episode(&model, &gait, &settings).unwrap();
        let again = run_episode(&model, &gait, &settings).unwrap();
        assert_eq!(physics_of(&first), physics_of(&again));
        assert_eq!(first.fitness.to_bits(), again.fitness.to_bits());
    }
}

#[test]
fn an_episode_past_its_wall_clock_limit_is_an_error_and_one_within_it_has_the_same_bits() {
    let model = trotbot();
    let settings = EpisodeSettings {
        duration: 1.0,
        ..Default::default()
    };
    let gait = random_gait(&model, 0);
    let plain = Scene::default();
    let past = run_episode_in(&model, &gait, &settings, &plain, Some(Duration::ZERO));
    assert!(
        matches!(past, Err(EpisodeError::WallClock { .. })),
        "{past:?}"
    );
    let within = run_episode_in(
        &model,
        &gait,
        &settings,
        &plain,
        Some(Duration::from_secs(3600)),
    );
    let unlimited = run_episode(&model, &gait, &settings).unwrap();
    assert_eq!(physics_of(&within.unwrap()), physics_of(&unlimited));
}

#[test]
fn settings_change_the_number_of_steps() {
    let model = trotbot();
    let gait = random_gait(&model, 2);
    let settings = EpisodeSettings {
        duration: 1.0,
        settle: 0.25,
        step_hz: 120.0,
    };
    let outcome = run_episode(&model, &gait, &settings).unwrap();
    assert_eq!(outcome.steps, 150);
}

#[test]
fn the_project_robot_holds_its_stance_for_ten_seconds() {
    let model = trotbot();
    let outcome = run_episode(&model, &stance(&model), &EpisodeSettings::default()).unwrap();
    assert!(!outcome.fell);
    assert!(
        outcome.final_height > 0.2,
        "height {}",
        outcome.final_height
    );
    assert!(
        outcome.fitness.abs() < 0.01,
        "drifted {} m",
        outcome.fitness
    );
    assert!(
        outcome.lateral_drift.abs() < 0.01,
        "drifted {} m",
        outcome.lateral_drift
    );
    assert!(
        outcome.tracking_rms_deg < 1.0,
        "{} deg",
        outcome.tracking_rms_deg
    );
}

#[test]
fn the_project_robot_walks_its_example_gait_and_tracks_it() {
    let model = trotbot();
    let gait = example_gait(&trotbot_dir());
    let outcome = run_episode(&model, &gait, &EpisodeSettings::default()).unwrap();
    // A brisk gait with foot impacts: looser than the 2 degree target on random gaits.
    assert_walked(&outcome, 1.0, 2.5);
}

#[test]
fn the_paper_robot_stands_and_walks() {
    let Some(dir) = paper_robot() else { return };
    let model = RobotModel::build(&RobotBundle::load(&dir).unwrap()).unwrap();
    let settings = EpisodeSettings::default();
    // Dropped from 0.5 m as in the paper, it is still rocking after the paper's 0.5 s settle;
    // given 3 s to land, it then stands still.
    let landed = EpisodeSettings {
        settle: 3.0,
        ..settings
    };
    let standing = run_episode(&model, &stance(&model), &landed).unwrap();
    assert!(!standing.fell, "{standing:?}");
    assert!(
        standing.fitness.abs() < 0.01,
        "drifted {} m",
        standing.fitness
    );
    let walking = run_episode(&model, &example_gait(&dir), &settings).unwrap();
    assert_walked(&walking, 0.3, 2.0);
}
