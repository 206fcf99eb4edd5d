//! One episode recorded for pictures: side views of the robot at a few moments (a filmstrip,
//! the paper's figure 2) and every driven joint's commanded and measured angle against time.
//!
//! A fitness says how far a gait walked, not how; these pictures show how. [`record`] runs
//! the episode [`run_episode_in`](crate::episode::run_episode_in) runs in the same scene,
//! through the same loop, watching it without touching it, so its fitness is that episode's bit
//! for bit. Given a run's terrain and one of its conditions (its terrain seed, start yaw and
//! offset), it is the episode a worker scores for that condition: a task of that condition alone
//! scores exactly the trace's fitness, and a task of K conditions their mean.
//!
//! Side views lie in the plane of the robot's heading (its manifest's forward axis, turned by the
//! start's yaw: the axis its fitness is measured along) and world up.
//! A collider's outline is the 2-D convex hull of its shape projected onto that plane: the
//! projection of a convex hull's vertices, or, for the other (convex) shapes such as balls,
//! capsules and cylinders, of their support points in [`OUTLINE_DIRECTIONS`] directions of
//! the plane, which lie on the projection's boundary.

use crate::episode::{self, EpisodeError, EpisodeSettings, World};
use crate::gait::Gait;
use crate::model::RobotModel;
use crate::terrain::Scene;
use rapier3d::math::{Pose, Vector};
use rapier3d::prelude::Shape;
use serde::{Deserialize, Serialize};

/// Directions of the side-view plane in which round shapes are sampled: a ball's outline is a
/// polygon of this many sides, within 0.5% of its radius.
const OUTLINE_DIRECTIONS: usize = 32;

/// What happened during one episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trace {
    /// The robot's name (the manifest's, else the URDF's).
    pub robot: String,
    /// The driven joints, in gait order.
    pub joints: Vec<String>,
    /// Seconds since the measured window started (settling excluded), one per sample.
    pub times: Vec<f64>,
    /// `[joint][sample]`: the gait's commanded angle (degrees).
    pub target_deg: Vec<Vec<f64>>,
    /// `[joint][sample]`: the measured joint angle (degrees).
    pub actual_deg: Vec<Vec<f64>>,
    /// Side views at evenly spaced moments of the window.
    pub frames: Vec<Frame>,
    /// The fitness [`run_episode_in`](crate::episode::run_episode_in) returns for the same
    /// inputs.
    pub fitness: f64,
}

/// The robot seen from the side: points are (along the heading, up) in metres, world frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frame {
    /// Seconds since the window started.
    pub time: f64,
    /// One closed convex polygon per collider (the ground's left out), counter-clockwise.
    pub outlines: Vec<Vec<[f64; 2]>>,
    /// The base's centre of mass, the point whose forward displacement is the fitness.
    pub base: [f64; 2],
}

/// Runs `gait` on `model` in `scene` as [`run_episode_in`](crate::episode::run_episode_in)
/// does, recording `frames` side views evenly spaced over the measured window, its start and
/// end included (one frame: the start alone), and joint angles about `samples_per_second` times
/// a second, start and end included, at most once per physics step.
pub fn record(
    model: &RobotModel,
    gait: &Gait,
    settings: &EpisodeSettings,
    scene: &Scene,
    frames: usize,
    samples_per_second: f64,
) -> Result<Trace, EpisodeError> {
    let refuse = |field, value, problem: &str| EpisodeError::TraceArgument {
        field,
        value,
        problem: problem.into(),
    };
    if frames == 0 {
        return Err(refuse("frames", 0.0, "at least one frame is needed"));
    }
    if !(samples_per_second.is_finite() && samples_per_second > 0.0) {
        return Err(refuse(
            "samples_per_second",
            samples_per_second,
            "the sample rate must be a positive number",
        ));
    }
    settings.check()?;
    let window_steps = settings.window_steps();
    if frames as u64 > window_steps + 1 {
        return Err(refuse(
            "frames",
            frames as f64,
            &format!(
                "the window has only {} moments to show (its start and each step's end)",
                window_steps + 1
            ),
        ));
    }
    let intervals = (window_steps as f64 * samples_per_second / settings.step_hz)
        .round()
        .clamp(1.0, window_steps.max(1) as f64) as u64;
    let mut samples = evenly_spaced(window_steps, intervals + 1)
        .into_iter()
        .peekable();
    let mut shots = evenly_spaced(window_steps, frames as u64)
        .into_iter()
        .peekable();

    let (forward, _) = scene.heading(model);
    let directions = plane_directions(forward);
    let joints = model.motors.len();
    let mut trace = Trace {
        robot: model.name.clone(),
        joints: model.motors.iter().map(|m| m.name.clone()).collect(),
        times: Vec::new(),
        target_deg: vec![Vec::new(); joints],
        actual_deg: vec![Vec::new(); joints],
        frames: Vec::with_capacity(frames),
        fitness: 0.0,
    };
    let outcome = episode::simulate(model, gait, settings, scene, None, |step, time, world| {
        if samples.next_if_eq(&step).is_some() {
            trace.times.push(time);
            for (j, (motor, target)) in model.motors.iter().zip(world.targets()).enumerate() {
                trace.target_deg[j].push(target.to_degrees());
                trace.actual_deg[j].push(world.joint_angle(motor).to_degrees());
            }
        }
        if shots.next_if_eq(&step).is_some() {
            trace
                .frames
                .push(side_view(model, world, time, forward, &directions));
        }
    })?;
    trace.fitness = outcome.fitness;
    Ok(trace)
}

/// `count` step indices from 0 to `last`, evenly spaced and rounded, without repeats.
fn evenly_spaced(last: u64, count: u64) -> Vec<u64> {
    if count <= 1 {
        return vec![0];
    }
    let gaps = count - 1;
    let mut steps: Vec<u64> = (0..count)
        .map(|i| (2 * i * last + gaps) / (2 * gaps))
        .collect();
    steps.dedup();
    steps
}

/// The robot's colliders and base in `world` seen from the side: projected onto the plane of
/// `forward` and world up.
fn side_view(
    model: &RobotModel,
    world: &World,
    time: f64,
    forward: Vector,
    directions: &[Vector],
) -> Frame {
    let project = |p: Vector| [p.dot(forward) as f64, p.z as f64];
    let outlines = model
        .robot_colliders(world.bodies())
        .map(|(collider, pose)| {
            let points = shape_points(collider.shape(), &pose, directions);
            convex_hull(points.into_iter().map(project).collect())
        })
        .collect();
    Frame {
        time,
        outlines,
        base: project(world.base_position()),
    }
}

/// [`OUTLINE_DIRECTIONS`] unit vectors evenly spread around the plane of `forward` and up.
fn plane_directions(forward: Vector) -> Vec<Vector> {
    (0..OUTLINE_DIRECTIONS)
        .map(|k| {
            let angle = std::f32::consts::TAU * k as f32 / OUTLINE_DIRECTIONS as f32;
            forward * angle.cos() + Vector::Z * angle.sin()
        })
        .collect()
}

/// World points of `shape` at `pose` whose projection onto the side-view plane has the same
/// convex hull as the shape's (up to the sampling of round shapes in `directions`).
fn shape_points(shape: &dyn Shape, pose: &Pose, directions: &[Vector]) -> Vec<Vector> {
    if let Some(hull) = shape.as_convex_polyhedron() {
        hull.points()
            .iter()
            .map(|p| pose.transform_point(*p))
            .collect()
    } else if let Some(support) = shape.as_support_map() {
        directions
            .iter()
            .map(|d| support.support_point(pose, *d))
            .collect()
    } else {
        // Not convex (a triangle mesh, say): its bounding box stands in for it.
        shape.compute_aabb(pose).vertices().to_vec()
    }
}

/// The convex hull of `points`, counter-clockwise from the leftmost, without repeated or
/// collinear points (Andrew's monotone chain).
fn convex_hull(mut points: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    points.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let turn = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(points.len() + 1);
    // The lower chain left to right, then the upper chain back, which may not pop the lower.
    let mut floor = 1;
    for (i, &p) in points.iter().chain(points.iter().rev().skip(1)).enumerate() {
        if i == points.len() {
            floor = hull.len();
        }
        while hull.len() > floor && turn(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
            hull.pop();
        }
        hull.push(p);
    }
    hull.pop(); // the leftmost point, reached again
    hull
}

#[cfg(test)]
mod tests {
    use super::*;
    use rapier3d::prelude::SharedShape;

    #[test]
    fn the_hull_keeps_the_corners_counter_clockwise() {
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let mut points = square.to_vec();
        // Inside points, a repeated corner and a point on an edge are all dropped.
        points.extend([[0.5, 0.5], [0.2, 0.7], [1.0, 1.0], [0.5, 0.0]]);
        points.reverse();
        assert_eq!(convex_hull(points), square);
    }

    #[test]
    fn degenerate_hulls_are_their_distinct_points() {
        assert_eq!(convex_hull(vec![]), Vec::<[f64; 2]>::new());
        assert_eq!(convex_hull(vec![[1.0, 2.0], [1.0, 2.0]]), [[1.0, 2.0]]);
        let line = vec![[2.0, 2.0], [0.0, 0.0], [1.0, 1.0]];
        assert_eq!(convex_hull(line), [[0.0, 0.0], [2.0, 2.0]]);
    }

    /// Outlines in the x-z plane, as for a robot facing +x.
    fn outline(shape: SharedShape, pose: Pose) -> Vec<[f64; 2]> {
        let points = shape_points(shape.as_ref(), &pose, &plane_directions(Vector::X));
        convex_hull(points.iter().map(|p| [p.x as f64, p.z as f64]).collect())
    }

    #[test]
    fn outlines_are_the_shapes_silhouettes() {
        let lifted = Pose::from_translation(Vector::new(1.0, 5.0, 2.0));
        let corners = |[x, z]: [f64; 2]| [1.0 + x, 2.0 + z];
        let square = [[-0.1, -0.3], [0.1, -0.3], [0.1, 0.3], [-0.1, 0.3]].map(corners);
        let close = |a: &[[f64; 2]], b: &[[f64; 2]]| {
            a.len() == b.len()
                && a.iter()
                    .zip(b)
                    .all(|(p, q)| (p[0] - q[0]).abs() + (p[1] - q[1]).abs() < 1e-6)
        };
        let cuboid = outline(SharedShape::cuboid(0.1, 0.2, 0.3), lifted);
        assert!(close(&cuboid, &square), "{cuboid:?}");
        let box_hull = SharedShape::convex_hull(&[
            Vector::new(-0.1, -0.2, -0.3),
            Vector::new(0.1, 0.2, 0.3),
            Vector::new(-0.1, 0.2, 0.3),
            Vector::new(0.1, -0.2, -0.3),
            Vector::new(-0.1, -0.2, 0.3),
            Vector::new(0.1, 0.2, -0.3),
            Vector::new(-0.1, 0.2, -0.3),
            Vector::new(0.1, -0.2, 0.3),
        ])
        .unwrap();
        let hull = outline(box_hull, lifted);
        assert!(close(&hull, &square), "{hull:?}");

        let ball = outline(SharedShape::ball(0.5), lifted);
        assert_eq!(ball.len(), OUTLINE_DIRECTIONS);
        for [x, z] in ball {
            let radius = ((x - 1.0).powi(2) + (z - 2.0).powi(2)).sqrt();
            assert!((radius - 0.5).abs() < 1e-6, "{radius}");
        }
    }

    #[test]
    fn moments_are_evenly_spaced_with_both_ends() {
        assert_eq!(evenly_spaced(10, 3), [0, 5, 10]);
        assert_eq!(evenly_spaced(10, 4), [0, 3, 7, 10]);
        assert_eq!(evenly_spaced(10, 1), [0]);
        assert_eq!(evenly_spaced(0, 2), [0]);
    }
}
