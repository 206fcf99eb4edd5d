//! The safety envelope of a robot on the bench (`[safety]` in robot.toml): what a gait may ask
//! of its joints, and how it starts and stops.
//!
//! A simulated robot that flails comes to no harm; a real one strips its gears, so a run on a
//! robot that declares `[safety]` never sends a gait outside the envelope: the coordinator
//! clamps every candidate into it ([`Envelope::clamp`]) before the candidate is stored, sent
//! or selected, and `trot export` clamps the gait it writes. The envelope is, per driven
//! joint, its angle limits (the `[safety]` ones, else the URDF's; a continuous joint has none)
//! and, for every joint, a cap on the peak speed of its sine, `|a| * omega` (rad/s), and on
//! its peak acceleration, `|a| * omega^2` (rad/s^2).
//!
//! The clamp is deterministic, pure f64 arithmetic on each joint alone, and leaves omega and
//! the phases as they are:
//! 1. a gait already inside is returned unchanged, bit for bit;
//! 2. the swing `|a|` is capped at `max_speed / omega` and `max_acceleration / omega^2`;
//! 3. if the joint has limits `[lo, hi]`, the swing `[c - |a|, c + |a|]` is put inside them:
//!    the offset `c` moves to the nearest value that fits (`[lo + |a|, hi - |a|]`) or, if the
//!    range is narrower than the swing, the swing shrinks to half the range and the offset
//!    goes to its centre; the offset then stays within its gait bounds (which overlap the
//!    limits: checked when the bundle loads) and the swing shrinks to fit around it;
//! 4. rounding can leave the result an ulp outside a cap or limit as the same arithmetic
//!    checks it, so the swing then steps down one ulp at a time until it is inside.
//!
//! So the clamped gait is inside the envelope in the f64 arithmetic that plays it
//! ([`Gait::angle`]: every angle `c + a sin(..)` lies within the limits), clamping again
//! changes nothing, and amplitudes only shrink (a robot with `[safety]` has amplitude bounds
//! from 0, so the clamped gait stays within the gait bounds).
//!
//! The ramps ([`Ramp`]): the pose at rest is each joint's zero angle clamped into its limits;
//! over `ramp_in` seconds the commanded angle goes from it to the gait with the smoothstep
//! weight `w = 3u^2 - 2u^3` of `u = t / ramp_in` (`rest + w * (gait(t) - rest)`, starting at
//! rest with zero speed), and over an episode's last `ramp_out` seconds back to rest the same
//! way. The ramps' own speed is not capped beyond this: a longer ramp is a gentler one.

use crate::gait::{Gait, GaitError};
use crate::manifest::{JointInfo, Manifest, ManifestError, Range};
use serde::Serialize;

/// A robot's safety envelope, joint by joint in gait order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Envelope {
    /// Cap of every joint's peak speed `|a| * omega` (rad/s); `None`: none.
    pub max_speed: Option<f64>,
    /// Cap of every joint's peak acceleration `|a| * omega^2` (rad/s^2); `None`: none.
    pub max_acceleration: Option<f64>,
    pub ramp: Ramp,
    pub joints: Vec<JointEnvelope>,
}

/// One driven joint of the envelope.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointEnvelope {
    pub name: String,
    /// Its angle limits (rad): the `[safety]` ones, else the URDF's; `None` for a continuous
    /// joint without `[safety]` limits.
    pub limits: Option<Range>,
    /// The gait's bounds of its offset (rad), which the clamp keeps the offset in.
    pub offset: Range,
    /// The pose at rest the ramps start from and end at (rad): 0 clamped into the limits.
    pub rest: f64,
}

/// The ramp-in and ramp-out times (s); 0: none.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Ramp {
    pub ramp_in: f64,
    pub ramp_out: f64,
}

/// A gait clamped into an envelope.
#[derive(Debug, Clone, PartialEq)]
pub struct Clamped {
    pub gait: Gait,
    /// How many of its parameters (amplitudes and offsets) the clamp changed; 0: the gait was
    /// inside.
    pub parameters: usize,
}

/// The steps of one ulp the swing may take down after rounding (step 4 of the clamp); far
/// more than rounding ever needs, and past them the swing is 0, which always fits.
const ULP_STEPS: usize = 64;

/// The smoothstep `3u^2 - 2u^3` of `u` in `[0, 1]`: 0 at 0, 1 at 1, zero slope at both.
pub fn smoothstep(u: f64) -> f64 {
    u * u * (3.0 - 2.0 * u)
}

/// The slope of [`smoothstep`] at `u`.
fn smoothstep_slope(u: f64) -> f64 {
    6.0 * u * (1.0 - u)
}

impl Ramp {
    /// Whether there is neither a ramp-in nor a ramp-out.
    pub fn is_none(&self) -> bool {
        self.ramp_in == 0.0 && self.ramp_out == 0.0
    }

    /// The ramps' weight on the gait at time `t` of a window of `duration` seconds, and its
    /// time derivative: `smoothstep(t / ramp_in) * smoothstep((duration - t) / ramp_out)`,
    /// each factor 1 past its ramp (or without it).
    pub fn weight(&self, t: f64, duration: f64) -> (f64, f64) {
        let factor = |elapsed: f64, ramp: f64| {
            if ramp > 0.0 && elapsed < ramp {
                let u = (elapsed / ramp).max(0.0);
                (smoothstep(u), smoothstep_slope(u) / ramp)
            } else {
                (1.0, 0.0)
            }
        };
        let (w_in, dw_in) = factor(t, self.ramp_in);
        let (w_out, dw_out) = factor(duration - t, self.ramp_out);
        (w_in * w_out, dw_in * w_out - w_in * dw_out)
    }
}

impl Envelope {
    /// The envelope a manifest's `[safety]` section sets (`None` without one), given the URDF's
    /// revolute and continuous joints. Refuses `[safety]` limits outside the URDF's and offset
    /// bounds that miss a joint's limits, naming the field.
    pub fn of(manifest: &Manifest, urdf: &[JointInfo]) -> Result<Option<Envelope>, ManifestError> {
        let Some(safety) = &manifest.safety else {
            return Ok(None);
        };
        let joints = manifest
            .joints
            .iter()
            .map(|joint| {
                let urdf_limits = urdf
                    .iter()
                    .find(|j| j.name == joint.name)
                    .and_then(|j| j.limits)
                    .filter(|(lower, upper)| lower <= upper)
                    .map(|(lower, upper)| [lower, upper]);
                let limits = match (safety.limits.get(&joint.name), urdf_limits) {
                    (Some(&[lo, hi]), Some([lower, upper])) if lo < lower || hi > upper => {
                        return Err(ManifestError::Field {
                            field: format!("safety.limits.{}", joint.name),
                            value: format!("[{lo}, {hi}]"),
                            rule: format!("within the URDF's limits [{lower}, {upper}]"),
                        });
                    }
                    (Some(&limits), _) => Some(limits),
                    (None, urdf_limits) => urdf_limits,
                };
                if let Some([lo, hi]) = limits
                    && (joint.offset[1] < lo || joint.offset[0] > hi)
                {
                    return Err(ManifestError::Field {
                        field: format!("joint '{}' offset", joint.name),
                        value: format!("{:?}", joint.offset),
                        rule: format!("bounds that overlap the joint's limits [{lo}, {hi}]"),
                    });
                }
                let rest = limits.map_or(0.0, |[lo, hi]| 0.0f64.clamp(lo, hi));
                Ok(JointEnvelope {
                    name: joint.name.clone(),
                    limits,
                    offset: joint.offset,
                    rest,
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Some(Envelope {
            max_speed: safety.max_speed,
            max_acceleration: safety.max_acceleration,
            ramp: Ramp {
                ramp_in: safety.ramp_in,
                ramp_out: safety.ramp_out,
            },
            joints,
        }))
    }

    /// The pose at rest, in gait order.
    pub fn rest(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.rest).collect()
    }

    /// `gait` clamped into the envelope (the module docs give the rule). Refuses a gait of
    /// another joint count or with a value that is not finite.
    pub fn clamp(&self, gait: &Gait) -> Result<Clamped, GaitError> {
        self.check_shape(gait)?;
        let omega = gait.omega.abs();
        let mut clamped = gait.clone();
        let mut parameters = 0;
        for (j, joint) in self.joints.iter().enumerate() {
            let (a, c) = (gait.amplitude[j], gait.offset[j]);
            let (amplitude, offset) = self.clamp_joint(omega, a, c, joint);
            parameters += usize::from(amplitude.to_bits() != a.to_bits());
            parameters += usize::from(offset.to_bits() != c.to_bits());
            clamped.amplitude[j] = amplitude;
            clamped.offset[j] = offset;
        }
        Ok(Clamped {
            gait: clamped,
            parameters,
        })
    }

    /// Whether `gait` (of the envelope's joint count) is inside the envelope: the test the
    /// clamp starts with and ends on.
    pub fn contains(&self, gait: &Gait) -> bool {
        let omega = gait.omega.abs();
        self.joints
            .iter()
            .enumerate()
            .all(|(j, joint)| self.fits(omega, gait.amplitude[j].abs(), gait.offset[j], joint))
    }

    fn check_shape(&self, gait: &Gait) -> Result<(), GaitError> {
        gait.check_joint_count(self.joints.len())?;
        let values = std::iter::once(("omega".to_string(), gait.omega)).chain(
            ["amplitude", "phase", "offset"]
                .into_iter()
                .zip([&gait.amplitude, &gait.phase, &gait.offset])
                .flat_map(|(field, values)| {
                    values
                        .iter()
                        .enumerate()
                        .map(move |(j, v)| (format!("{field}[{j}]"), *v))
                }),
        );
        for (field, value) in values {
            if !value.is_finite() {
                return Err(GaitError::NotFinite { field, value });
            }
        }
        Ok(())
    }

    /// The largest swing the caps allow at `omega` (infinite without caps or at omega 0).
    fn swing_cap(&self, omega: f64) -> f64 {
        let by_speed = self.max_speed.map_or(f64::INFINITY, |cap| cap / omega);
        let by_acceleration = self
            .max_acceleration
            .map_or(f64::INFINITY, |cap| cap / (omega * omega));
        by_speed.min(by_acceleration)
    }

    /// Whether a swing of `swing` (>= 0) around `offset` at `omega` is inside the envelope,
    /// computed as the gait is played: peak speed `swing * omega`, peak acceleration
    /// `swing * omega * omega`, extreme angles `offset - swing` and `offset + swing`.
    fn fits(&self, omega: f64, swing: f64, offset: f64, joint: &JointEnvelope) -> bool {
        let speed = swing * omega;
        self.max_speed.is_none_or(|cap| speed <= cap)
            && self.max_acceleration.is_none_or(|cap| speed * omega <= cap)
            && joint
                .limits
                .is_none_or(|[lo, hi]| offset - swing >= lo && offset + swing <= hi)
    }

    /// One joint's `(amplitude, offset)` clamped (steps 1 to 4 of the module docs).
    fn clamp_joint(&self, omega: f64, a: f64, c: f64, joint: &JointEnvelope) -> (f64, f64) {
        if self.fits(omega, a.abs(), c, joint) {
            return (a, c);
        }
        let mut swing = a.abs().min(self.swing_cap(omega));
        let mut offset = c;
        if let Some([lo, hi]) = joint.limits {
            let (low, high) = (lo + swing, hi - swing);
            offset = if low <= high {
                c.max(low).min(high)
            } else {
                lo + (hi - lo) / 2.0
            };
            let [offset_min, offset_max] = joint.offset;
            offset = offset.max(offset_min.max(lo)).min(offset_max.min(hi));
            swing = swing.min(offset - lo).min(hi - offset).max(0.0);
        }
        for _ in 0..ULP_STEPS {
            if self.fits(omega, swing, offset, joint) {
                return (swing.copysign(a), offset);
            }
            swing = swing.next_down().max(0.0);
        }
        (0.0f64.copysign(a), offset)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn joint(name: &str, limits: Option<Range>) -> JointEnvelope {
        JointEnvelope {
            name: name.into(),
            limits,
            offset: [-1.0, 1.0],
            rest: limits.map_or(0.0, |[lo, hi]| 0.0f64.clamp(lo, hi)),
        }
    }

    fn envelope() -> Envelope {
        Envelope {
            max_speed: Some(2.0),
            max_acceleration: Some(6.0),
            ramp: Ramp::default(),
            joints: vec![
                joint("hip", Some([-0.5, 0.5])),
                joint("knee", Some([0.1, 0.3])),
                joint("wheel", None),
            ],
        }
    }

    fn gait(omega: f64, amplitude: [f64; 3], offset: [f64; 3]) -> Gait {
        Gait {
            omega,
            amplitude: amplitude.to_vec(),
            phase: vec![0.1, 0.2, 0.3],
            offset: offset.to_vec(),
        }
    }

    #[test]
    fn a_gait_inside_is_unchanged_bit_for_bit() {
        let inside = gait(1.0, [0.3, 0.05, 1.5], [0.1, 0.2, -0.7]);
        let clamped = envelope().clamp(&inside).unwrap();
        assert_eq!(clamped.parameters, 0);
        assert_eq!(clamped.gait, inside);
        assert!(envelope().contains(&inside));
    }

    #[test]
    fn the_caps_shrink_the_swing_onto_the_boundary() {
        let e = envelope();
        // At omega 4 the speed cap allows 0.5, the acceleration cap 6/16 = 0.375.
        let clamped = e
            .clamp(&gait(4.0, [0.45, 0.0, 3.0], [0.0, 0.2, 0.0]))
            .unwrap();
        assert_eq!(clamped.gait.amplitude[0], 0.375);
        assert_eq!(clamped.gait.amplitude[2], 0.375);
        assert_eq!(clamped.gait.offset, [0.0, 0.2, 0.0]);
        assert_eq!(clamped.parameters, 2);
        // At omega 1.5 the speed cap binds: 2 / 1.5.
        let clamped = e.clamp(&gait(1.5, [0.0, 0.0, 3.0], [0.0; 3])).unwrap();
        assert!(clamped.gait.amplitude[2] <= 2.0 / 1.5);
        assert!(clamped.gait.amplitude[2] >= (2.0f64 / 1.5).next_down().next_down());
    }

    #[test]
    fn a_swing_past_a_limit_moves_the_offset_or_centres_a_half_range_swing() {
        let e = envelope();
        // The hip's swing of 0.2 around 0.45 passes 0.5: the offset moves to 0.3.
        let clamped = e
            .clamp(&gait(1.0, [0.2, 0.05, 0.0], [0.45, 0.2, 0.0]))
            .unwrap();
        assert_eq!(clamped.gait.amplitude[0], 0.2);
        assert!((clamped.gait.offset[0] - 0.3).abs() < 1e-15);
        assert!(clamped.gait.offset[0] + 0.2 <= 0.5);
        // The knee's range [0.1, 0.3] is narrower than a swing of 0.15: half the range, centred.
        let clamped = e
            .clamp(&gait(1.0, [0.0, 0.15, 0.0], [0.0, 0.25, 0.0]))
            .unwrap();
        assert!((clamped.gait.amplitude[1] - 0.1).abs() < 1e-15);
        assert!((clamped.gait.offset[1] - 0.2).abs() < 1e-15);
        assert!(e.contains(&clamped.gait));
    }

    #[test]
    fn the_offset_stays_within_its_gait_bounds() {
        let mut e = envelope();
        e.joints[0].offset = [0.4, 0.45];
        let clamped = e
            .clamp(&gait(1.0, [0.3, 0.0, 0.0], [0.45, 0.2, 0.0]))
            .unwrap();
        let (a, c) = (clamped.gait.amplitude[0], clamped.gait.offset[0]);
        assert_eq!(c, 0.4, "the offset went past its bounds");
        assert!(c + a <= 0.5 && a > 0.0, "{a} around {c}");
    }

    #[test]
    fn bad_shapes_and_values_are_refused() {
        let e = envelope();
        let mut g = gait(1.0, [0.1; 3], [0.0; 3]);
        g.phase.pop();
        assert!(matches!(e.clamp(&g), Err(GaitError::WrongLength { .. })));
        let mut g = gait(1.0, [0.1; 3], [0.0; 3]);
        g.offset[1] = f64::NAN;
        let err = e.clamp(&g).unwrap_err().to_string();
        assert!(err.contains("offset[1]"), "{err}");
    }

    /// Random gaits, many far outside: every clamped one is inside the envelope (peak speed,
    /// acceleration, every angle played over a period), clamping it again changes nothing,
    /// and amplitudes never grow.
    #[test]
    fn random_gaits_clamp_into_the_envelope_and_stay_there() {
        let e = envelope();
        let mut rng = ChaCha8Rng::seed_from_u64(14);
        for _ in 0..2000 {
            let omega = rng.random_range(0.0..12.0);
            let amplitude: [f64; 3] = std::array::from_fn(|_| rng.random_range(-2.0..2.0));
            let offset: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.5..1.5));
            let mut g = gait(omega, amplitude, offset);
            g.phase = (0..3).map(|_| rng.random_range(0.0..6.3)).collect();
            let clamped = e.clamp(&g).unwrap();
            let c = &clamped.gait;
            assert!(e.contains(c), "{g:?} clamped to {c:?} is outside");
            assert_eq!(e.clamp(c).unwrap().gait, *c, "not idempotent");
            assert_eq!(e.clamp(c).unwrap().parameters, 0);
            assert_eq!((c.omega, &c.phase), (g.omega, &g.phase));
            for j in 0..3 {
                let a = c.amplitude[j].abs();
                assert!(a <= g.amplitude[j].abs());
                assert!(
                    a * omega <= 2.0 && a * omega * omega <= 6.0,
                    "{a} at {omega}"
                );
                if let Some([lo, hi]) = e.joints[j].limits {
                    for tick in 0..200 {
                        let angle = c.angle(j, tick as f64 * 0.05);
                        assert!((lo..=hi).contains(&angle), "joint {j}: {angle}");
                    }
                }
            }
        }
    }

    #[test]
    fn a_bundle_s_envelope_takes_the_urdf_limits_unless_narrowed_and_refuses_wider_ones() {
        let urdf = [
            JointInfo {
                name: "hip",
                limits: Some((-1.0, 1.0)),
            },
            JointInfo {
                name: "wheel",
                limits: None,
            },
        ];
        let manifest = |safety: &str| {
            Manifest::parse(&format!(
                "urdf = 'r.urdf'\n\
                 [[joint]]\nname = 'hip'\namplitude = [0, 0.5]\noffset = [-0.5, 0.5]\n\
                 [[joint]]\nname = 'wheel'\namplitude = [0, 0.5]\noffset = [-0.5, 0.5]\n\
                 {safety}"
            ))
            .unwrap()
        };
        assert_eq!(Envelope::of(&manifest(""), &urdf).unwrap(), None);
        let e = Envelope::of(&manifest("[safety]\nramp_in = 1\n"), &urdf)
            .unwrap()
            .unwrap();
        assert_eq!(e.joints[0].limits, Some([-1.0, 1.0]));
        assert_eq!(e.joints[1].limits, None);
        assert_eq!(e.ramp.ramp_in, 1.0);
        let narrowed = "[safety]\n[safety.limits]\nhip = [0.2, 0.6]\n";
        let e = Envelope::of(&manifest(narrowed), &urdf).unwrap().unwrap();
        assert_eq!(e.joints[0].limits, Some([0.2, 0.6]));
        assert_eq!(e.rest(), [0.2, 0.0], "rest: 0 clamped into the limits");
        let wider = "[safety]\n[safety.limits]\nhip = [-2, 0.5]\n";
        let err = Envelope::of(&manifest(wider), &urdf)
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("safety.limits.hip") && err.contains("URDF"),
            "{err}"
        );
        let apart = "[safety]\n[safety.limits]\nhip = [0.7, 0.9]\n";
        let err = Envelope::of(&manifest(apart), &urdf)
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("joint 'hip' offset"), "{err}");
    }

    #[test]
    fn the_ramp_weight_rises_and_falls_smoothly() {
        let ramp = Ramp {
            ramp_in: 1.0,
            ramp_out: 2.0,
        };
        assert_eq!(ramp.weight(0.0, 10.0), (0.0, 0.0));
        assert_eq!(ramp.weight(0.5, 10.0), (0.5, 1.5));
        assert_eq!(ramp.weight(5.0, 10.0), (1.0, 0.0));
        assert_eq!(ramp.weight(9.0, 10.0), (0.5, -0.75));
        assert_eq!(ramp.weight(10.0, 10.0).0, 0.0);
        assert!(Ramp::default().is_none());
        assert_eq!(Ramp::default().weight(0.0, 10.0), (1.0, 0.0));
    }
}
