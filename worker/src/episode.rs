//! One evaluation of a gait: the fitness the hill-climber maximises, and the metrics that say
//! whether to trust it.
//!
//! The robot first settles for `settle` seconds with its motors holding the gait's t = 0
//! pose, then the measured window of `duration` seconds runs the gait. The fitness is the
//! base's centre-of-mass displacement along the forward axis over the window. Motors are
//! commanded, at every step, the target angle for the end of that step, and the tracking error
//! compares that target with the angle reached. A non-finite or runaway state is an error,
//! never a fitness; so is, on a worker, an episode past its wall-clock cap
//! ([`run_episode_in`]'s limit), which the worker reports as its own fault.
//!
//! A robot whose `[safety]` sets a ramp-in or ramp-out ([`crate::envelope::Ramp`]) starts
//! from its pose at rest instead: it is posed and settles there, and the window's targets are
//! the gait ramped in from rest over its first `ramp_in` seconds and out to rest over its last
//! `ramp_out` seconds (the distance is still measured over the whole window). Any other robot's
//! episode is the gait alone, exactly as without the envelope.
//!
//! An episode plays on a [`Scene`] ([`crate::terrain`]): its ground and where the robot starts
//! on it. [`run_episode`] plays the plain one (the flat plane, the usual start); a robust
//! evaluation ([`crate::robust`]) plays one per condition, on its terrain. The fitness and the
//! sideways drift are measured along the scene's heading (the forward axis turned by the
//! start's yaw).

use crate::envelope::Ramp;
use crate::gait::{Gait, GaitError};
use crate::model::RobotModel;
use crate::terrain::Scene;
use rapier3d::math::{Real, Vector};
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Standard gravity (m/s^2), along -Z: trot's world is Z-up.
const GRAVITY: Real = 9.81;
/// Solver substeps per step and Gauss-Seidel iterations per substep. The extra stabilisation
/// pass rapier runs by default is off: with it, robots standing still creep by centimetres per
/// second. docs/physics.md gives the measurements behind these choices.
const SOLVER_SUBSTEPS: usize = 2;
const PGS_ITERATIONS: usize = 2;
/// The top speed of an episode (m/s): a base faster than this means the simulation blew up.
/// The coordinator refuses any outcome that moved farther than this over its window.
pub const TOP_SPEED: Real = 50.0;
/// The torso counts as fallen once its up axis tilts more than 60 degrees from vertical.
const FALLEN_UP_Z: Real = 0.5;

/// Per-episode settings; the defaults are the paper's protocol.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeSettings {
    /// Length of the measured window (s).
    pub duration: f64,
    /// Settling time before the window (s).
    pub settle: f64,
    /// Physics steps per simulated second (Hz).
    pub step_hz: f64,
}

/// The paper's protocol: the default measured window (s), settling time (s) and physics rate
/// (Hz), which the command line's flags and the API's unset fields take.
pub const DEFAULT_DURATION: f64 = 10.0;
pub const DEFAULT_SETTLE: f64 = 0.5;
pub const DEFAULT_STEP_HZ: f64 = 240.0;

impl Default for EpisodeSettings {
    fn default() -> Self {
        EpisodeSettings {
            duration: DEFAULT_DURATION,
            settle: DEFAULT_SETTLE,
            step_hz: DEFAULT_STEP_HZ,
        }
    }
}

/// Allowed ranges of the settings, inclusive.
pub const DURATION_RANGE: [f64; 2] = [0.01, 600.0];
pub const SETTLE_RANGE: [f64; 2] = [0.0, 60.0];
pub const STEP_HZ_RANGE: [f64; 2] = [30.0, 2000.0];

/// The result of one episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeOutcome {
    /// Forward displacement of the base over the measured window (m).
    pub fitness: f64,
    /// Sideways displacement over the window, positive to the left of forward (m).
    pub lateral_drift: f64,
    /// Height of the base's centre of mass at the end (m).
    pub final_height: f64,
    /// Whether the torso tilted past 60 degrees at any moment of the window.
    pub fell: bool,
    /// RMS over joints and steps of target minus reached angle (degrees).
    pub tracking_rms_deg: f64,
    /// Largest such error (degrees).
    pub tracking_max_deg: f64,
    /// Physics steps simulated, settling included.
    pub steps: u64,
    /// Wall time of the simulation (s); the only field that varies from run to run.
    pub wall_time_s: f64,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EpisodeError {
    #[error(transparent)]
    Gait(#[from] GaitError),
    #[error("setting {field} = {value} is outside [{min}, {max}]")]
    Setting {
        field: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
    /// A [`crate::trace::record`] argument that cannot be honoured.
    #[error("trace {field} = {value} is refused: {problem}")]
    TraceArgument {
        field: &'static str,
        value: f64,
        problem: String,
    },
    #[error("the simulation diverged at t = {time:.3} s: {what}")]
    Diverged { time: f64, what: String },
    /// The episode took longer than its wall-clock cap: a fact about the machine, not the
    /// gait, so never the candidate's fitness or failure.
    #[error(
        "the episode ran past its wall-clock cap of {limit_s} s (stopped at t = {time:.3} s of \
         simulated time)"
    )]
    WallClock { limit_s: f64, time: f64 },
}

/// A setting outside its allowed range (inclusive).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutOfRange {
    /// The setting's name: `duration`, `settle` or `step_hz`.
    pub field: &'static str,
    pub value: f64,
    pub min: f64,
    pub max: f64,
}

impl EpisodeSettings {
    /// The first setting outside its allowed range, if any: what both the simulator and the
    /// coordinator's spec check refuse.
    pub fn out_of_range(&self) -> Option<OutOfRange> {
        [
            ("duration", self.duration, DURATION_RANGE),
            ("settle", self.settle, SETTLE_RANGE),
            ("step_hz", self.step_hz, STEP_HZ_RANGE),
        ]
        .into_iter()
        .find(|&(_, value, [min, max])| !(value.is_finite() && (min..=max).contains(&value)))
        .map(|(field, value, [min, max])| OutOfRange {
            field,
            value,
            min,
            max,
        })
    }

    pub fn check(&self) -> Result<(), EpisodeError> {
        match self.out_of_range() {
            None => Ok(()),
            Some(OutOfRange {
                field,
                value,
                min,
                max,
            }) => Err(EpisodeError::Setting {
                field,
                value,
                min,
                max,
            }),
        }
    }

    fn steps(seconds: f64, hz: f64) -> u64 {
        (seconds * hz).round() as u64
    }

    /// Physics steps in the measured window.
    pub fn window_steps(&self) -> u64 {
        Self::steps(self.duration, self.step_hz)
    }

    /// Physics steps of a whole episode, settling included: its outcome's `steps`.
    pub fn total_steps(&self) -> u64 {
        Self::steps(self.settle, self.step_hz) + self.window_steps()
    }
}

/// Simulates `gait` on `model`.
pub fn run_episode(
    model: &RobotModel,
    gait: &Gait,
    settings: &EpisodeSettings,
) -> Result<EpisodeOutcome, EpisodeError> {
    simulate(model, gait, settings, &Scene::default(), None, |_, _, _| {})
}

/// Simulates `gait` on `model` in `scene`; with a `limit`, gives up with
/// [`EpisodeError::WallClock`] once the simulation has taken longer than that of wall time.
/// Within the limit, and in the plain scene, the outcome is [`run_episode`]'s, bit for bit.
pub fn run_episode_in(
    model: &RobotModel,
    gait: &Gait,
    settings: &EpisodeSettings,
    scene: &Scene,
    limit: Option<std::time::Duration>,
) -> Result<EpisodeOutcome, EpisodeError> {
    simulate(model, gait, settings, scene, limit, |_, _, _| {})
}

/// The episode loop behind [`run_episode`] (in `scene`), which also shows `observe` the world
/// at every state of the measured window: `observe(step, time, world)` after `step` window steps
/// (0 to the window's step count), `time` seconds into the window. The observer only reads,
/// so it cannot change the outcome; [`crate::trace`] records pictures with it. With a
/// `limit`, the loop gives up once it has taken longer than that of wall time.
pub(crate) fn simulate(
    model: &RobotModel,
    gait: &Gait,
    settings: &EpisodeSettings,
    scene: &Scene,
    limit: Option<std::time::Duration>,
    mut observe: impl FnMut(u64, f64, &World),
) -> Result<EpisodeOutcome, EpisodeError> {
    settings.check()?;
    model.bounds.check(gait)?;
    let started = Instant::now();
    let within_limit = |time: f64| match limit {
        Some(limit) if started.elapsed() > limit => Err(EpisodeError::WallClock {
            limit_s: limit.as_secs_f64(),
            time,
        }),
        _ => Ok(()),
    };
    let targets = Targets::new(model, gait, settings.duration);
    let mut world = World::new(model, &targets, settings, scene);
    let dt = 1.0 / settings.step_hz;

    let settle_steps = EpisodeSettings::steps(settings.settle, settings.step_hz);
    world.hold(&targets);
    for step in 0..settle_steps {
        let time = step as f64 * dt;
        world.step(time)?;
        within_limit(time)?;
    }

    let start = world.base_position();
    let window_steps = settings.window_steps();
    observe(0, 0.0, &world);
    let mut fell = false;
    let mut squared_error_sum = 0.0;
    let mut max_error: f64 = 0.0;
    for step in 0..window_steps {
        let t_end = (step + 1) as f64 * dt;
        world.drive(&targets, t_end);
        let time = settings.settle + step as f64 * dt;
        world.step(time)?;
        within_limit(time)?;
        for (motor, target) in model.motors.iter().zip(&world.targets) {
            let error = wrap_angle(target - world.joint_angle(motor)).abs();
            squared_error_sum += error * error;
            max_error = max_error.max(error);
        }
        fell |= world.base_up_z() < FALLEN_UP_Z;
        observe(step + 1, t_end, &world);
    }
    let end = world.base_position();
    world.check_all_finite(settings.settle + settings.duration)?;

    let displacement = end - start;
    let samples = (window_steps as usize * model.motors.len()).max(1) as f64;
    let (forward, lateral) = scene.heading(model);
    Ok(EpisodeOutcome {
        fitness: displacement.dot(forward) as f64,
        lateral_drift: displacement.dot(lateral) as f64,
        final_height: end.z as f64,
        fell,
        tracking_rms_deg: (squared_error_sum / samples).sqrt().to_degrees(),
        tracking_max_deg: max_error.to_degrees(),
        steps: settings.total_steps(),
        wall_time_s: started.elapsed().as_secs_f64(),
    })
}

/// What an episode commands the motors at each time of the window: the gait itself, or on a
/// robot with ramps, the gait ramped in from the pose at rest and out to it (module docs).
struct Targets<'g> {
    gait: &'g Gait,
    /// The ramps and the pose at rest, in gait order; `None`: the gait alone.
    ramp: Option<(Ramp, Vec<f64>)>,
    /// The window's length (s), where the ramp-out ends.
    duration: f64,
}

impl<'g> Targets<'g> {
    fn new(model: &RobotModel, gait: &'g Gait, duration: f64) -> Self {
        let ramp = model
            .envelope
            .as_ref()
            .filter(|envelope| !envelope.ramp.is_none())
            .map(|envelope| (envelope.ramp, envelope.rest()));
        Targets {
            gait,
            ramp,
            duration,
        }
    }

    fn joints(&self) -> usize {
        self.gait.joints()
    }

    /// Joint `j`'s target angle and angular velocity at time `t` of the window.
    fn at(&self, j: usize, t: f64) -> (f64, f64) {
        let (angle, velocity) = (self.gait.angle(j, t), self.gait.angular_velocity(j, t));
        match &self.ramp {
            None => (angle, velocity),
            Some((ramp, rest)) => {
                let (weight, slope) = ramp.weight(t, self.duration);
                let from_rest = angle - rest[j];
                (
                    rest[j] + weight * from_rest,
                    slope * from_rest + weight * velocity,
                )
            }
        }
    }
}

/// An episode's own copy of the model's physics.
pub(crate) struct World<'m> {
    model: &'m RobotModel,
    physics: PhysicsWorld,
    /// The angle each motor was last commanded, in gait order: what tracking compares with,
    /// kept so that the gait's `sin` is evaluated once per joint and step.
    targets: Vec<f64>,
}

impl<'m> World<'m> {
    /// A world with the robot posed in the targets' t = 0 pose (see
    /// [`RobotModel::posed_bodies`]), set in `scene` ([`Scene::set`]).
    fn new(
        model: &'m RobotModel,
        targets: &Targets,
        settings: &EpisodeSettings,
        scene: &Scene,
    ) -> Self {
        let step_hz = settings.step_hz;
        let start: Vec<f64> = (0..targets.joints())
            .map(|j| targets.at(j, 0.0).0)
            .collect();
        let mut physics = PhysicsWorld::new();
        physics.bodies = model.posed_bodies(&start);
        physics.colliders = model.colliders.clone();
        scene.set(
            model,
            settings.duration,
            &mut physics.bodies,
            &mut physics.colliders,
        );
        physics.impulse_joints = model.joints.clone();
        physics.gravity = Vector::new(0.0, 0.0, -GRAVITY);
        physics.integration_parameters.dt = (1.0 / step_hz) as Real;
        physics.integration_parameters.num_solver_iterations = SOLVER_SUBSTEPS;
        physics.integration_parameters.num_internal_pgs_iterations = PGS_ITERATIONS;
        physics
            .integration_parameters
            .num_internal_stabilization_iterations = 0;
        World {
            model,
            physics,
            targets: vec![0.0; model.motors.len()],
        }
    }

    /// Sets every motor to hold the targets' t = 0 angle, at rest.
    fn hold(&mut self, targets: &Targets) {
        self.command(|j| (targets.at(j, 0.0).0, 0.0));
    }

    /// Sets every motor's target to the targets' angle and angular velocity at time `t`.
    fn drive(&mut self, targets: &Targets, t: f64) {
        self.command(|j| targets.at(j, t));
    }

    /// The angle each motor was last commanded, in gait order.
    pub(crate) fn targets(&self) -> &[f64] {
        &self.targets
    }

    /// Sets motor `j` to the target `(angle, angular velocity)` given by `target(j)`, and
    /// records the angle in `targets`.
    fn command(&mut self, target: impl Fn(usize) -> (f64, f64)) {
        for (j, motor) in self.model.motors.iter().enumerate() {
            let (angle, velocity) = target(j);
            self.targets[j] = angle;
            if let Some(joint) = self.physics.impulse_joints.get_mut(motor.joint, false) {
                joint.data.set_motor(
                    JointAxis::AngX,
                    angle as Real,
                    velocity as Real,
                    motor.gains.stiffness as Real,
                    motor.gains.damping as Real,
                );
            }
        }
    }

    /// One physics step; `time` is only for the error message.
    fn step(&mut self, time: f64) -> Result<(), EpisodeError> {
        self.physics.step();
        let base = &self.physics.bodies[self.model.base];
        let position = base.center_of_mass();
        let speed = base.linvel().length();
        if !position.is_finite() || !speed.is_finite() || speed > TOP_SPEED {
            return Err(EpisodeError::Diverged {
                time,
                what: format!("base at {position:?} moving at {speed} m/s"),
            });
        }
        Ok(())
    }

    pub(crate) fn bodies(&self) -> &RigidBodySet {
        &self.physics.bodies
    }

    /// The base's centre of mass, the point whose displacement is the fitness.
    pub(crate) fn base_position(&self) -> Vector {
        self.physics.bodies[self.model.base].center_of_mass()
    }

    /// The vertical component of the base's up axis (1 upright, 0 on its side).
    fn base_up_z(&self) -> Real {
        (self.physics.bodies[self.model.base].rotation() * self.model.base_up).z
    }

    /// The angle of a driven joint: the rotation of body 2's joint frame relative to body 1's,
    /// about the joint axis (the frames' x axis), zero in the URDF's rest pose.
    pub(crate) fn joint_angle(&self, motor: &crate::model::Motor) -> f64 {
        let Some(joint) = self.physics.impulse_joints.get(motor.joint) else {
            return 0.0;
        };
        let frame1 =
            *self.physics.bodies[motor.body1].rotation() * joint.data.local_frame1.rotation;
        let frame2 =
            *self.physics.bodies[motor.body2].rotation() * joint.data.local_frame2.rotation;
        let relative = frame1.inverse() * frame2;
        wrap_angle(2.0 * (relative.x as f64).atan2(relative.w as f64))
    }

    fn check_all_finite(&self, time: f64) -> Result<(), EpisodeError> {
        for (_, body) in self.physics.bodies.iter() {
            if !body.position().is_finite() || !body.linvel().is_finite() {
                return Err(EpisodeError::Diverged {
                    time,
                    what: "a link's state is not finite".into(),
                });
            }
        }
        Ok(())
    }
}

/// The same angle in (-pi, pi].
fn wrap_angle(angle: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let wrapped = angle.rem_euclid(TAU);
    if wrapped > PI { wrapped - TAU } else { wrapped }
}
