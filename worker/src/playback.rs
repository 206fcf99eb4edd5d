//! A gait as a servo plays it: each driven joint's target angle per tick of a fixed rate, a
//! ramp-in from the pose at rest and then one period to loop, clamped to the robot's joint
//! limits. What `trot export` writes for a microcontroller, so that a robot on the bench gets
//! the very angles the simulator drove ([`Gait::angle`] is the one formula), never an angle
//! its URDF forbids.
//!
//! A robot with a safety envelope (`[safety]`, [`crate::envelope`]) has the gait clamped into
//! it first, by the same clamp the coordinator applies before dispatch, and the parameters
//! that changed counted ([`Playback::envelope`]); its limits are the envelope's, and its
//! ramp-in is at least the envelope's `ramp_in` (the default, when it sets one).
//!
//! The pose at rest is each joint's zero angle (clamped into its limits, as
//! [`crate::manifest::Manifest::infer`] takes it). Over the ramp-in, of `ramp_in` seconds
//! (whole ticks), the angle goes from rest to the gait with a smoothstep weight
//! `w = 3u^2 - 2u^3` of `u = t / ramp_in`: `rest + w * (gait(t) - rest)`, so it starts at rest
//! with zero speed. The loop follows at the next tick, the gait's own time running on: one
//! period `2 pi / omega` rounded to whole ticks, to be repeated for as long as the robot walks.
//! A joint's limits (revolute joints; continuous ones have none) bound every angle: an angle
//! past one is clamped to it and counted.

use crate::bundle::RobotBundle;
use crate::envelope::smoothstep;
use crate::gait::{Gait, GaitError};
use crate::urdf::movable_joints;
use std::f64::consts::TAU;

/// The longest table: a period of ten minutes at 1 kHz is far more than a servo loop needs.
pub const MAX_TICKS: usize = 1_000_000;

/// The ramp-in of a robot whose envelope sets none (s).
pub const DEFAULT_RAMP_IN: f64 = 1.0;

/// One driven joint of the table, in gait order.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PlaybackJoint {
    pub name: String,
    /// Its limits (rad): the safety envelope's if the robot has one, else the URDF's; `None`
    /// for a continuous joint.
    pub limits: Option<[f64; 2]>,
    /// The pose at rest the ramp starts from (rad).
    pub rest: f64,
    /// Ticks at which the angle was clamped to a limit.
    pub clamped_ticks: usize,
}

/// Every joint's angle per tick: `ramp_ticks` rows of ramp-in, then `loop_ticks` of the loop.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Playback {
    pub hz: f64,
    pub ramp_ticks: usize,
    pub loop_ticks: usize,
    /// The gait's period (s), before rounding to whole ticks.
    pub period_s: f64,
    pub joints: Vec<PlaybackJoint>,
    /// Per tick, per joint: the angle (rad).
    pub angles: Vec<Vec<f64>>,
    /// The safety envelope applied; `None` for a robot without `[safety]`.
    pub envelope: Option<EnvelopeApplied>,
}

/// How the safety envelope changed the gait before it was played.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EnvelopeApplied {
    /// Parameters (amplitudes and offsets) the clamp changed; 0: the gait was inside.
    pub parameters_clamped: usize,
    /// The gait as played: the given one clamped into the envelope.
    pub gait: Gait,
}

/// Why a table cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlaybackError {
    #[error(transparent)]
    Gait(#[from] GaitError),
    #[error("hz = {0}: must be a number in (0, 100000]")]
    Rate(f64),
    #[error("ramp-in = {0} s: must be a number in [0, 600]")]
    RampIn(f64),
    #[error(
        "ramp-in = {given} s is shorter than the {required} s the robot's [safety] ramp_in \
         requires"
    )]
    RampShorterThanSafety { given: f64, required: f64 },
    #[error("omega = {0}: a gait of zero (or no finite) frequency has no period to loop")]
    NoPeriod(f64),
    #[error("the table would have {0} ticks; at most {MAX_TICKS} (lower --hz or --ramp-in)")]
    TooLong(usize),
}

/// The table of `gait` on `robot` at `hz` ticks per second, after `ramp_in` seconds of
/// ramp-in (`None`: the envelope's `ramp_in` if it sets one, else [`DEFAULT_RAMP_IN`]; never
/// less than the envelope's). The gait is checked against the robot's joint count and, if
/// the robot has a safety envelope, clamped into it.
pub fn playback(
    robot: &RobotBundle,
    gait: &Gait,
    hz: f64,
    ramp_in: Option<f64>,
) -> Result<Playback, PlaybackError> {
    let driven = &robot.manifest.joints;
    gait.check_joint_count(driven.len())?;
    if !(hz.is_finite() && hz > 0.0 && hz <= 100_000.0) {
        return Err(PlaybackError::Rate(hz));
    }
    let required = robot.envelope.as_ref().map_or(0.0, |e| e.ramp.ramp_in);
    let ramp_in = match ramp_in {
        Some(given) if given < required => {
            return Err(PlaybackError::RampShorterThanSafety { given, required });
        }
        Some(given) => given,
        None if required > 0.0 => required,
        None => DEFAULT_RAMP_IN,
    };
    if !(ramp_in.is_finite() && (0.0..=600.0).contains(&ramp_in)) {
        return Err(PlaybackError::RampIn(ramp_in));
    }
    let envelope = robot
        .envelope
        .as_ref()
        .map(|envelope| {
            envelope.clamp(gait).map(|clamped| EnvelopeApplied {
                parameters_clamped: clamped.parameters,
                gait: clamped.gait,
            })
        })
        .transpose()?;
    let gait = envelope.as_ref().map_or(gait, |applied| &applied.gait);
    let omega = gait.omega.abs();
    if !(omega.is_finite() && omega > 0.0) {
        return Err(PlaybackError::NoPeriod(gait.omega));
    }
    let period_s = TAU / omega;
    let ramp_ticks = (ramp_in * hz).round() as usize;
    let loop_ticks = ((period_s * hz).round() as usize).max(1);
    let total = ramp_ticks.saturating_add(loop_ticks);
    if total > MAX_TICKS {
        return Err(PlaybackError::TooLong(total));
    }
    let urdf_joints = movable_joints(&robot.urdf.robot);
    let mut joints: Vec<PlaybackJoint> = driven
        .iter()
        .enumerate()
        .map(|(j, joint)| {
            let limits = match &robot.envelope {
                Some(envelope) => envelope.joints[j].limits,
                None => urdf_joints
                    .iter()
                    .find(|u| u.name == joint.name)
                    .and_then(|u| u.limits)
                    .filter(|(lower, upper)| lower <= upper)
                    .map(|(lower, upper)| [lower, upper]),
            };
            let rest = limits.map_or(0.0, |[lower, upper]| 0.0f64.clamp(lower, upper));
            PlaybackJoint {
                name: joint.name.clone(),
                limits,
                rest,
                clamped_ticks: 0,
            }
        })
        .collect();
    let angles = (0..total)
        .map(|tick| {
            let t = tick as f64 / hz;
            let weight = if tick < ramp_ticks {
                smoothstep(t / (ramp_ticks as f64 / hz))
            } else {
                1.0
            };
            joints
                .iter_mut()
                .enumerate()
                .map(|(j, joint)| {
                    let angle = joint.rest + weight * (gait.angle(j, t) - joint.rest);
                    match joint.limits {
                        Some([lower, upper]) if !(lower..=upper).contains(&angle) => {
                            joint.clamped_ticks += 1;
                            angle.clamp(lower, upper)
                        }
                        _ => angle,
                    }
                })
                .collect()
        })
        .collect();
    Ok(Playback {
        hz,
        ramp_ticks,
        loop_ticks,
        period_s,
        joints,
        angles,
        envelope,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trotbot() -> RobotBundle {
        RobotBundle::builtin().unwrap()
    }

    fn gait(robot: &RobotBundle, omega: f64, amplitude: f64, offset: f64) -> Gait {
        let joints = robot.manifest.joints.len();
        Gait {
            omega,
            amplitude: vec![amplitude; joints],
            phase: (0..joints).map(|j| j as f64 * 0.7).collect(),
            offset: vec![offset; joints],
        }
    }

    #[test]
    fn the_ramp_starts_at_rest_and_the_loop_is_one_period_of_the_gait() {
        let robot = trotbot();
        let gait = gait(&robot, TAU, 0.2, 0.1);
        let table = playback(&robot, &gait, 50.0, Some(1.0)).unwrap();
        assert_eq!((table.ramp_ticks, table.loop_ticks), (50, 50));
        assert_eq!(table.angles.len(), 100);
        let rest: Vec<f64> = table.joints.iter().map(|j| j.rest).collect();
        assert_eq!(table.angles[0], rest);
        for (tick, row) in table.angles.iter().enumerate().skip(50) {
            for (j, angle) in row.iter().enumerate() {
                assert_eq!(*angle, gait.angle(j, tick as f64 / 50.0), "tick {tick}");
            }
        }
        assert!(table.joints.iter().all(|j| j.clamped_ticks == 0));
        assert_eq!(table.envelope, None);
        assert_eq!(playback(&robot, &gait, 50.0, None).unwrap(), table);
    }

    /// trotbot with a `[safety]` section: every speed capped at 1 rad/s, the first hip's
    /// limits narrowed to [-0.1, 0.2], a ramp-in of 2 s.
    fn trotbot_with_safety() -> RobotBundle {
        let mut robot = trotbot();
        let hip = robot.manifest.joints[0].name.clone();
        robot.manifest.safety = Some(crate::manifest::Safety {
            max_speed: Some(1.0),
            max_acceleration: None,
            ramp_in: 2.0,
            ramp_out: 0.0,
            limits: [(hip, [-0.1, 0.2])].into(),
        });
        robot.envelope =
            crate::envelope::Envelope::of(&robot.manifest, &movable_joints(&robot.urdf.robot))
                .unwrap();
        robot
    }

    #[test]
    fn a_robot_with_safety_plays_its_gait_clamped_into_the_envelope_after_its_ramp_in() {
        let robot = trotbot_with_safety();
        let gait = gait(&robot, 4.0, 0.3, 0.1);
        let table = playback(&robot, &gait, 50.0, None).unwrap();
        assert_eq!(table.ramp_ticks, 100, "the envelope's ramp-in of 2 s");
        let applied = table.envelope.as_ref().expect("the envelope applied");
        // Every amplitude capped at 1 / 4; the first hip's swing, wider than its range, halved
        // to it and centred (its offset moved).
        let joints = robot.manifest.joints.len();
        assert_eq!(applied.parameters_clamped, joints + 1);
        assert!(applied.gait.amplitude.iter().all(|a| *a * 4.0 <= 1.0));
        assert_eq!(table.joints[0].limits, Some([-0.1, 0.2]));
        for row in &table.angles {
            assert!((-0.1..=0.2).contains(&row[0]), "{}", row[0]);
        }
        for (tick, row) in table.angles.iter().enumerate().skip(100) {
            for (j, angle) in row.iter().enumerate() {
                assert_eq!(*angle, applied.gait.angle(j, tick as f64 / 50.0));
            }
        }
        assert!(table.joints.iter().all(|j| j.clamped_ticks == 0));
        let refused = playback(&robot, &gait, 50.0, Some(1.0)).unwrap_err();
        assert!(
            refused.to_string().contains("[safety] ramp_in"),
            "{refused}"
        );
        assert_eq!(
            playback(&robot, &gait, 50.0, Some(3.0)).unwrap().ramp_ticks,
            150
        );
    }

    #[test]
    fn angles_past_a_limit_are_clamped_to_it_and_counted() {
        let robot = trotbot();
        let limits = table_limits(&robot);
        let gait = gait(&robot, 2.0, 3.0, 0.0);
        let table = playback(&robot, &gait, 100.0, Some(0.0)).unwrap();
        assert_eq!(table.ramp_ticks, 0);
        for (j, joint) in table.joints.iter().enumerate() {
            let [lower, upper] = limits[j].expect("trotbot's joints are revolute");
            assert!(joint.clamped_ticks > 0, "{} never clamped", joint.name);
            assert!(
                table
                    .angles
                    .iter()
                    .all(|row| (lower..=upper).contains(&row[j]))
            );
        }
    }

    fn table_limits(robot: &RobotBundle) -> Vec<Option<[f64; 2]>> {
        playback(robot, &gait(robot, 1.0, 0.0, 0.0), 1.0, Some(0.0))
            .unwrap()
            .joints
            .into_iter()
            .map(|j| j.limits)
            .collect()
    }

    #[test]
    fn bad_arguments_are_refused_naming_them() {
        let robot = trotbot();
        let good = gait(&robot, 1.0, 0.1, 0.0);
        let refused =
            |g: &Gait, hz, ramp| playback(&robot, g, hz, Some(ramp)).unwrap_err().to_string();
        assert!(refused(&good, 0.0, 1.0).starts_with("hz = 0"));
        assert!(refused(&good, 50.0, -1.0).starts_with("ramp-in = -1"));
        assert!(refused(&gait(&robot, 0.0, 0.1, 0.0), 50.0, 1.0).contains("no period"));
        let mut short = good.clone();
        short.offset.pop();
        assert!(refused(&short, 50.0, 1.0).contains("'offset'"));
        assert!(refused(&gait(&robot, 1e-9, 0.1, 0.0), 50.0, 1.0).contains("ticks"));
    }
}
