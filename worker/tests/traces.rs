//! Traces: one episode recorded for pictures, faithful to the episode it records.

mod common;

use common::{example_gait, trotbot, trotbot_dir};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use trot_worker::robust::run_conditions;
use trot_worker::terrain::{Condition, Scene, Terrain};
use trot_worker::trace::{Trace, record};
use trot_worker::{EpisodeError, EpisodeSettings, Gait, RobotModel, run_episode};

/// Short episodes keep the tests quick.
fn two_seconds() -> EpisodeSettings {
    EpisodeSettings {
        duration: 2.0,
        ..Default::default()
    }
}

fn walk(frames: usize, samples_per_second: f64) -> (RobotModel, Gait, Trace) {
    let model = trotbot();
    let gait = example_gait(&trotbot_dir());
    let trace = record(
        &model,
        &gait,
        &two_seconds(),
        &Scene::default(),
        frames,
        samples_per_second,
    )
    .unwrap();
    (model, gait, trace)
}

fn assert_near(value: f64, expected: f64, tolerance: f64) {
    assert!(
        (value - expected).abs() < tolerance,
        "{value} is not within {tolerance} of {expected}"
    );
}

#[test]
fn the_fitness_is_run_episodes_bit_for_bit() {
    let model = trotbot();
    let settings = two_seconds();
    let random = (0..2).map(|seed| model.bounds.sample(&mut ChaCha8Rng::seed_from_u64(seed)));
    for gait in random.chain([example_gait(&trotbot_dir())]) {
        let episode = run_episode(&model, &gait, &settings).unwrap();
        let trace = record(&model, &gait, &settings, &Scene::default(), 5, 60.0).unwrap();
        assert_eq!(trace.fitness.to_bits(), episode.fitness.to_bits());
    }
}

#[test]
fn on_rough_or_sloped_ground_from_a_turned_start_the_trace_walks_the_scored_distance() {
    let model = trotbot();
    let gait = example_gait(&trotbot_dir());
    let settings = two_seconds();
    let condition = Condition {
        terrain_seed: 5,
        yaw_deg: 12.0,
        offset: [0.2, -0.1],
    };
    let rough = Terrain::Rough {
        roughness: 0.03,
        cell: 0.1,
    };
    let flat = run_episode(&model, &gait, &settings).unwrap();
    for terrain in [rough, Terrain::Slope { degrees: 8.0 }] {
        // A task of one condition is scored exactly so (docs/physics.md, "Terrains and robust
        // fitness").
        let scored = run_conditions(&model, &gait, &settings, terrain, &[condition], None).unwrap();
        assert_ne!(
            scored.fitness, flat.fitness,
            "{terrain:?} made no difference"
        );
        let scene = Scene { terrain, condition };
        let trace = record(&model, &gait, &settings, &scene, 5, 60.0).unwrap();
        assert_eq!(
            trace.fitness.to_bits(),
            scored.fitness.to_bits(),
            "{terrain:?}: the trace walked {} m, the episode scored {} m",
            trace.fitness,
            scored.fitness
        );
        // The side views look along the turned heading, the fitness's axis.
        let walked = trace.frames[4].base[0] - trace.frames[0].base[0];
        assert_near(walked, trace.fitness, 1e-5);
    }
}

#[test]
fn samples_span_the_window_in_order_and_follow_the_gait() {
    let (model, gait, trace) = walk(3, 50.0);
    assert_eq!(trace.robot, "trotbot");
    let names: Vec<_> = model.bounds.joints.iter().map(|j| j.name.clone()).collect();
    assert_eq!(trace.joints, names);

    assert_eq!(trace.times.len(), 101, "50 a second over 2 s, both ends");
    assert_eq!(trace.times[0], 0.0);
    assert_near(*trace.times.last().unwrap(), 2.0, 1e-9);
    assert!(trace.times.windows(2).all(|w| w[0] < w[1]));
    for j in 0..trace.joints.len() {
        assert_eq!(trace.target_deg[j].len(), trace.times.len());
        assert_eq!(trace.actual_deg[j].len(), trace.times.len());
        for (k, &t) in trace.times.iter().enumerate() {
            assert_eq!(trace.target_deg[j][k], gait.angle(j, t).to_degrees());
        }
    }
}

#[test]
fn measured_angles_track_the_commanded_ones() {
    let (model, gait, trace) = walk(2, 240.0);
    assert_eq!(trace.times.len(), 481, "one sample a step");
    let mut squared_error_sum = 0.0;
    for (j, joint) in trace.joints.iter().enumerate() {
        // The episode's tracking error leaves out the window's start, which it does not step to.
        let errors: Vec<f64> = trace.target_deg[j][1..]
            .iter()
            .zip(&trace.actual_deg[j][1..])
            .map(|(target, actual)| target - actual)
            .collect();
        let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
        let worst = errors.iter().map(|e| e.abs()).fold(0.0, f64::max);
        // A brisk gait with foot impacts, as in the episode tests.
        assert!(
            rms < 2.5 && worst < 8.0,
            "{joint}: rms {rms}, worst {worst} degrees"
        );
        squared_error_sum += errors.iter().map(|e| e * e).sum::<f64>();
    }
    let rms = (squared_error_sum / (480 * trace.joints.len()) as f64).sqrt();
    let episode = run_episode(&model, &gait, &two_seconds()).unwrap();
    assert_near(rms, episode.tracking_rms_deg, 1e-9);
}

#[test]
fn frames_show_the_robot_on_the_ground_walking_the_fitness() {
    let (model, _, trace) = walk(5, 10.0);
    let times: Vec<f64> = trace.frames.iter().map(|f| f.time).collect();
    assert_eq!(times.len(), 5);
    for (k, &time) in times.iter().enumerate() {
        assert_near(time, 0.5 * k as f64, 1e-9);
    }
    // The torso, and an upper leg, a lower leg and a foot on each of the four legs.
    let colliders = model.colliders.len() - 1;
    assert_eq!(colliders, 13);
    for frame in &trace.frames {
        assert_eq!(frame.outlines.len(), colliders);
        for outline in &frame.outlines {
            assert!(outline.len() >= 3, "{outline:?}");
            assert!(outline.iter().flatten().all(|v| v.is_finite()));
        }
        assert!(frame.base.iter().all(|v| v.is_finite()));
        let lowest = frame
            .outlines
            .iter()
            .flatten()
            .map(|p| p[1])
            .fold(f64::MAX, f64::min);
        assert!(
            (-0.01..0.03).contains(&lowest),
            "lowest point at {lowest} m"
        );
    }
    let walked = trace.frames[4].base[0] - trace.frames[0].base[0];
    assert!(trace.fitness > 0.1, "walked only {} m", trace.fitness);
    assert_near(walked, trace.fitness, 1e-5);
}

#[test]
fn bad_arguments_are_refused() {
    let model = trotbot();
    let gait = example_gait(&trotbot_dir());
    let settings = two_seconds();
    let refused =
        |frames, rate| match record(&model, &gait, &settings, &Scene::default(), frames, rate) {
            Err(EpisodeError::TraceArgument { field, .. }) => field,
            other => panic!("{frames} frames at {rate} Hz gave {other:?}"),
        };
    assert_eq!(refused(0, 10.0), "frames");
    // 2 s at 240 Hz: 481 moments between steps.
    assert_eq!(refused(482, 10.0), "frames");
    for rate in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert_eq!(refused(2, rate), "samples_per_second");
    }
    let message = record(&model, &gait, &settings, &Scene::default(), 0, 1.0)
        .unwrap_err()
        .to_string();
    assert!(message.contains("frames = 0"), "{message}");

    let too_long = EpisodeSettings {
        duration: 1e9,
        ..settings
    };
    let error = record(&model, &gait, &too_long, &Scene::default(), 2, 10.0).unwrap_err();
    assert!(matches!(
        error,
        EpisodeError::Setting {
            field: "duration",
            ..
        }
    ));
    let mut short = gait.clone();
    short.offset.pop();
    let error = record(&model, &short, &settings, &Scene::default(), 2, 10.0).unwrap_err();
    assert!(matches!(error, EpisodeError::Gait(_)));
    assert!(record(&model, &gait, &settings, &Scene::default(), 481, 1e9).is_ok());
}

/// trotbot with a `[safety]` section of ramps only: 0.5 s in, 0.5 s out.
fn trotbot_with_ramps() -> RobotModel {
    let mut bundle = trot_worker::RobotBundle::builtin().unwrap();
    bundle.manifest.safety = Some(trot_worker::manifest::Safety {
        max_speed: None,
        max_acceleration: None,
        ramp_in: 0.5,
        ramp_out: 0.5,
        limits: Default::default(),
    });
    let joints = trot_worker::urdf::movable_joints(&bundle.urdf.robot);
    bundle.envelope = trot_worker::Envelope::of(&bundle.manifest, &joints).unwrap();
    RobotModel::build(&bundle).unwrap()
}

#[test]
fn a_robot_with_ramps_starts_and_ends_its_window_at_rest_and_walks_the_gait_between() {
    let model = trotbot_with_ramps();
    let gait = example_gait(&trotbot_dir());
    let settings = two_seconds();
    let trace = record(&model, &gait, &settings, &Scene::default(), 2, 60.0).unwrap();
    let rest = model.envelope.as_ref().unwrap().rest();
    for (j, targets) in trace.target_deg.iter().enumerate() {
        assert_eq!(
            targets[0],
            rest[j].to_degrees(),
            "joint {j} starts off rest"
        );
        assert_near(*targets.last().unwrap(), rest[j].to_degrees(), 1e-9);
        for (time, target) in trace.times.iter().zip(targets) {
            if (0.5..=1.5).contains(time) {
                assert_near(*target, gait.angle(j, *time).to_degrees(), 1e-9);
            }
        }
    }
    // The ramps change the episode; without them it is the gait's alone, as before.
    let ramped = run_episode(&model, &gait, &settings).unwrap();
    let plain = run_episode(&trotbot(), &gait, &settings).unwrap();
    assert_ne!(ramped.fitness, plain.fitness);
    assert_eq!(trace.fitness, ramped.fitness);
}
