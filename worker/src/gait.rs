//! The gait: one sine wave per driven joint, and the bounds it must stay in.
//!
//! Joint j follows `theta_j(t) = c_j + a_j * sin(omega * t + b_j)` (a amplitude, b phase,
//! c offset, all radians; omega in rad/s). The flat vector the hill-climber mutates is
//! `P = [omega, a_1..a_J, b_1..b_J, c_1..c_J]`, the paper's order. In JSON a gait is written
//! with named fields (`omega`, `amplitude`, `phase`, `offset`), the form `trot eval --gait`
//! reads and runs write out.

use crate::manifest::{Manifest, Range};
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gait {
    pub omega: f64,
    pub amplitude: Vec<f64>,
    pub phase: Vec<f64>,
    pub offset: Vec<f64>,
}

/// Bounds of every gait parameter, in gait order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GaitBounds {
    pub omega: Range,
    pub joints: Vec<JointBounds>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointBounds {
    pub name: String,
    pub amplitude: Range,
    pub phase: Range,
    pub offset: Range,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GaitError {
    #[error("gait field '{field}' has {found} values; the robot has {expected} driven joints")]
    WrongLength {
        field: &'static str,
        expected: usize,
        found: usize,
    },
    #[error("gait vector has {found} values; the robot needs {expected} (1 + 3 x joints)")]
    WrongVectorLength { expected: usize, found: usize },
    #[error("gait {field} = {value} is not a finite number")]
    NotFinite { field: String, value: f64 },
    #[error("gait {field} = {value} is outside its bounds [{min}, {max}]")]
    OutOfBounds {
        field: String,
        value: f64,
        min: f64,
        max: f64,
    },
}

impl Gait {
    /// Refuses a gait whose amplitudes, phases or offsets are not one per driven joint
    /// (`joints` of them), naming the field.
    pub fn check_joint_count(&self, joints: usize) -> Result<(), GaitError> {
        for (field, values) in [
            ("amplitude", &self.amplitude),
            ("phase", &self.phase),
            ("offset", &self.offset),
        ] {
            if values.len() != joints {
                return Err(GaitError::WrongLength {
                    field,
                    expected: joints,
                    found: values.len(),
                });
            }
        }
        Ok(())
    }

    /// Target angle of joint `j` at time `t` (s) of the measured window.
    pub fn angle(&self, j: usize, t: f64) -> f64 {
        self.offset[j] + self.amplitude[j] * (self.omega * t + self.phase[j]).sin()
    }

    /// Target angular velocity of joint `j` at time `t`: the motors' velocity feed-forward.
    pub fn angular_velocity(&self, j: usize, t: f64) -> f64 {
        self.amplitude[j] * self.omega * (self.omega * t + self.phase[j]).cos()
    }

    pub fn joints(&self) -> usize {
        self.amplitude.len()
    }

    /// `[omega, a_1..a_J, b_1..b_J, c_1..c_J]`.
    pub fn to_vector(&self) -> Vec<f64> {
        let mut v = Vec::with_capacity(1 + 3 * self.joints());
        v.push(self.omega);
        v.extend(&self.amplitude);
        v.extend(&self.phase);
        v.extend(&self.offset);
        v
    }

    /// The inverse of [`Gait::to_vector`] for a robot of `joints` driven joints.
    pub fn from_vector(v: &[f64], joints: usize) -> Result<Gait, GaitError> {
        if v.len() != 1 + 3 * joints {
            return Err(GaitError::WrongVectorLength {
                expected: 1 + 3 * joints,
                found: v.len(),
            });
        }
        let part = |k: usize| v[1 + k * joints..1 + (k + 1) * joints].to_vec();
        Ok(Gait {
            omega: v[0],
            amplitude: part(0),
            phase: part(1),
            offset: part(2),
        })
    }
}

impl GaitBounds {
    pub fn from_manifest(manifest: &Manifest) -> GaitBounds {
        GaitBounds {
            omega: manifest.omega,
            joints: manifest
                .joints
                .iter()
                .map(|j| JointBounds {
                    name: j.name.clone(),
                    amplitude: j.amplitude,
                    phase: j.phase,
                    offset: j.offset,
                })
                .collect(),
        }
    }

    /// A gait drawn uniformly from the bounds, one parameter after another in vector order.
    pub fn sample(&self, rng: &mut impl Rng) -> Gait {
        let mut draw = |[min, max]: Range| {
            if min == max {
                min
            } else {
                rng.random_range(min..=max)
            }
        };
        let omega = draw(self.omega);
        let amplitude = self.joints.iter().map(|j| draw(j.amplitude)).collect();
        let phase = self.joints.iter().map(|j| draw(j.phase)).collect();
        let offset = self.joints.iter().map(|j| draw(j.offset)).collect();
        Gait {
            omega,
            amplitude,
            phase,
            offset,
        }
    }

    /// Refuses a gait of the wrong shape, with a non-finite value, or out of bounds; the error
    /// names the field and the joint.
    pub fn check(&self, gait: &Gait) -> Result<(), GaitError> {
        gait.check_joint_count(self.joints.len())?;
        check_value("omega".into(), gait.omega, self.omega)?;
        for (j, bounds) in self.joints.iter().enumerate() {
            let name = |field: &str| format!("{field}[{j}] (joint '{}')", bounds.name);
            check_value(name("amplitude"), gait.amplitude[j], bounds.amplitude)?;
            check_value(name("phase"), gait.phase[j], bounds.phase)?;
            check_value(name("offset"), gait.offset[j], bounds.offset)?;
        }
        Ok(())
    }
}

fn check_value(field: String, value: f64, [min, max]: Range) -> Result<(), GaitError> {
    if !value.is_finite() {
        return Err(GaitError::NotFinite { field, value });
    }
    if !(min..=max).contains(&value) {
        return Err(GaitError::OutOfBounds {
            field,
            value,
            min,
            max,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn bounds() -> GaitBounds {
        let joint = |name: &str| JointBounds {
            name: name.into(),
            amplitude: [0.0, 0.5],
            phase: [0.0, std::f64::consts::TAU],
            offset: [-0.2, 0.2],
        };
        GaitBounds {
            omega: [0.5, 10.0],
            joints: vec![joint("hip"), joint("knee")],
        }
    }

    #[test]
    fn vector_round_trips_in_paper_order() {
        let gait = Gait {
            omega: 2.0,
            amplitude: vec![0.1, 0.2],
            phase: vec![0.3, 0.4],
            offset: vec![0.05, -0.05],
        };
        let v = gait.to_vector();
        assert_eq!(v, [2.0, 0.1, 0.2, 0.3, 0.4, 0.05, -0.05]);
        assert_eq!(Gait::from_vector(&v, 2).unwrap(), gait);
        assert!(matches!(
            Gait::from_vector(&v[1..], 2),
            Err(GaitError::WrongVectorLength { .. })
        ));
    }

    #[test]
    fn samples_are_in_bounds_and_seeded() {
        let b = bounds();
        let draw = |seed| b.sample(&mut ChaCha8Rng::seed_from_u64(seed));
        for seed in 0..50 {
            b.check(&draw(seed)).unwrap();
        }
        assert_eq!(draw(7), draw(7));
        assert_ne!(draw(7), draw(8));
    }

    #[test]
    fn bad_gaits_name_the_field_and_joint() {
        let b = bounds();
        let mut gait = b.sample(&mut ChaCha8Rng::seed_from_u64(1));
        gait.offset[1] = 0.9;
        let err = b.check(&gait).unwrap_err().to_string();
        assert!(err.contains("offset[1] (joint 'knee')"), "{err}");
        gait.offset[1] = f64::NAN;
        assert!(matches!(b.check(&gait), Err(GaitError::NotFinite { .. })));
        gait.offset[1] = 0.0;
        gait.omega = f64::INFINITY;
        assert!(matches!(b.check(&gait), Err(GaitError::NotFinite { .. })));
        gait.omega = 1.0;
        gait.phase.pop();
        let err = b.check(&gait).unwrap_err();
        assert!(matches!(err, GaitError::WrongLength { field: "phase", .. }));
    }
}
