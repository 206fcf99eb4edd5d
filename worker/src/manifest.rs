//! `robot.toml`: what a robot bundle states beyond its URDF.
//!
//! A URDF describes links, joints and shapes; it does not say which joints a gait drives, in
//! what order, within which bounds, how strong the motors are, how to place the robot on the
//! ground or which way is forward. The manifest says that. Every angle is in radians, every
//! length in metres. A bare URDF gets [`Manifest::infer`]: every revolute or continuous joint
//! driven, bounds from the joint limits, the robot dropped onto the ground.

use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;
use std::path::PathBuf;

/// A closed interval `[min, max]`, written as a two-element array in TOML and JSON.
pub type Range = [f64; 2];

/// Default omega bounds (rad/s), the paper's.
pub const DEFAULT_OMEGA: Range = [0.5, 10.0];
/// Largest amplitude inferred for a joint without a manifest (rad, about 29 degrees).
const INFERRED_MAX_AMPLITUDE: f64 = 0.5;
/// Half-width of the offset range inferred around a joint's rest angle (rad).
const INFERRED_OFFSET_HALF_WIDTH: f64 = 0.5;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Display name; defaults to the URDF's robot name.
    #[serde(default)]
    pub name: Option<String>,
    /// The URDF, relative to the manifest's folder.
    pub urdf: PathBuf,
    #[serde(default)]
    pub spawn: Spawn,
    /// Motor gains of every driven joint unless the joint overrides them.
    #[serde(default)]
    pub motor: MotorGains,
    #[serde(default)]
    pub contact: Contact,
    /// Bounds of the gait frequency omega (rad/s).
    #[serde(default = "default_omega")]
    pub omega: Range,
    /// The driven joints, in gait order.
    #[serde(rename = "joint", default)]
    pub joints: Vec<DrivenJoint>,
    /// The safety envelope for a robot on the bench ([`crate::envelope`]); `None`: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub safety: Option<Safety>,
}

/// `[safety]`: what a physical robot may be asked to do. The coordinator clamps every
/// candidate of a run on this robot into it before dispatch, episodes and `trot export` ramp
/// the gait in (and episodes out) over the times given; [`crate::envelope`] says how.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Safety {
    /// Largest peak joint speed `|a| * omega` (rad/s); `None`: no cap.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_speed: Option<f64>,
    /// Largest peak joint acceleration `|a| * omega^2` (rad/s^2); `None`: no cap.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_acceleration: Option<f64>,
    /// Seconds over which a gait starts from the pose at rest (0: none).
    #[serde(default)]
    pub ramp_in: f64,
    /// Seconds at the end of an episode over which the gait returns to the pose at rest (0:
    /// none).
    #[serde(default)]
    pub ramp_out: f64,
    /// Joint angle limits (rad) by driven joint name, narrower than the URDF's; a joint not
    /// named keeps its URDF limits (a continuous joint: none).
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub limits: std::collections::BTreeMap<String, Range>,
}

/// The longest ramp-in or ramp-out (s).
pub const MAX_RAMP: f64 = 600.0;

/// How the robot is placed in the world before the episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spawn {
    /// Height of the root link's frame above the ground (m). `None`: dropped so that its lowest
    /// collision shape starts 2 cm above the ground.
    #[serde(default)]
    pub height: Option<f64>,
    /// Orientation as fixed-axis roll, pitch, yaw (rad), applied to the whole model; a Y-up
    /// model such as the paper's robot uses `[1.5708, 0, 0]`.
    #[serde(default)]
    pub rpy: [f64; 3],
    /// The world direction (horizontal) along which distance counts as forward.
    #[serde(default = "default_forward")]
    pub forward: [f64; 3],
}

/// A position motor: a spring of `stiffness` (N m/rad) and `damping` (N m s/rad) towards the
/// target angle, its torque capped at `max_force` (N m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorGains {
    pub stiffness: f64,
    pub damping: f64,
    pub max_force: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Contact {
    /// Coulomb friction coefficient of the robot's shapes and of the ground.
    pub friction: f64,
}

/// One driven joint and the bounds of its gait parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrivenJoint {
    /// The URDF joint's name.
    pub name: String,
    /// Bounds of the amplitude a_j (rad).
    pub amplitude: Range,
    /// Bounds of the phase b_j (rad); the hill-climber wraps phases around this range.
    #[serde(default = "default_phase")]
    pub phase: Range,
    /// Bounds of the offset c_j (rad), relative to the URDF's zero angle.
    pub offset: Range,
    /// Gains for this joint only.
    #[serde(default)]
    pub motor: Option<MotorGains>,
}

/// Why a manifest was refused.
#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    /// Not TOML, or not a manifest's shape (an unknown or missing field): toml names it.
    #[error(transparent)]
    Syntax(#[from] toml::de::Error),
    /// A field whose value is out of bounds.
    #[error("{field} = {value}: must be {rule}")]
    Field {
        field: String,
        value: String,
        rule: String,
    },
}

impl ManifestError {
    fn field(field: &str, value: impl std::fmt::Display, rule: impl Into<String>) -> Self {
        ManifestError::Field {
            field: field.to_string(),
            value: value.to_string(),
            rule: rule.into(),
        }
    }
}

/// A revolute or continuous URDF joint, as [`Manifest::infer`] needs to see it.
pub struct JointInfo<'a> {
    pub name: &'a str,
    /// `None` for a continuous joint.
    pub limits: Option<(f64, f64)>,
}

fn default_omega() -> Range {
    DEFAULT_OMEGA
}
fn default_phase() -> Range {
    [0.0, TAU]
}
fn default_forward() -> [f64; 3] {
    [1.0, 0.0, 0.0]
}

impl Default for Spawn {
    fn default() -> Self {
        Spawn {
            height: None,
            rpy: [0.0; 3],
            forward: default_forward(),
        }
    }
}

impl Default for MotorGains {
    /// Gains that track within about 2 degrees on both of the project's robots (see
    /// docs/physics.md).
    fn default() -> Self {
        MotorGains {
            stiffness: 1000.0,
            damping: 2.0,
            max_force: 100.0,
        }
    }
}

impl Default for Contact {
    fn default() -> Self {
        Contact { friction: 0.8 }
    }
}

impl Manifest {
    /// Parses and checks a manifest; the error names the offending field.
    pub fn parse(text: &str) -> Result<Manifest, ManifestError> {
        let manifest: Manifest = toml::from_str(text)?;
        manifest.check()?;
        Ok(manifest)
    }

    /// The manifest of a bare URDF: every revolute or continuous joint driven, in URDF order.
    pub fn infer(urdf: PathBuf, joints: &[JointInfo]) -> Manifest {
        let joints = joints
            .iter()
            .map(|joint| {
                let (amplitude_max, offset) = match joint.limits {
                    Some((lower, upper)) if lower < upper => {
                        let rest = 0.0f64.clamp(lower, upper);
                        let amplitude_max = INFERRED_MAX_AMPLITUDE.min((upper - lower) / 2.0);
                        let offset = [
                            lower.max(rest - INFERRED_OFFSET_HALF_WIDTH),
                            upper.min(rest + INFERRED_OFFSET_HALF_WIDTH),
                        ];
                        (amplitude_max, offset)
                    }
                    _ => (
                        INFERRED_MAX_AMPLITUDE,
                        [-INFERRED_OFFSET_HALF_WIDTH, INFERRED_OFFSET_HALF_WIDTH],
                    ),
                };
                DrivenJoint {
                    name: joint.name.to_string(),
                    amplitude: [0.0, amplitude_max],
                    phase: default_phase(),
                    offset,
                    motor: None,
                }
            })
            .collect();
        Manifest {
            name: None,
            urdf,
            spawn: Spawn::default(),
            motor: MotorGains::default(),
            contact: Contact::default(),
            omega: DEFAULT_OMEGA,
            joints,
            safety: None,
        }
    }

    /// Checks every number; the error names the field and what is allowed.
    fn check(&self) -> Result<(), ManifestError> {
        check_range("omega", self.omega, 0.0)?;
        if let Some(height) = self.spawn.height {
            check_finite("spawn.height", height)?;
        }
        for (i, v) in self.spawn.rpy.iter().enumerate() {
            check_finite(&format!("spawn.rpy[{i}]"), *v)?;
        }
        let [fx, fy, fz] = self.spawn.forward;
        for (i, v) in [fx, fy, fz].iter().enumerate() {
            check_finite(&format!("spawn.forward[{i}]"), *v)?;
        }
        if fz != 0.0 || (fx == 0.0 && fy == 0.0) {
            return Err(ManifestError::field(
                "spawn.forward",
                format!("{:?}", self.spawn.forward),
                "a horizontal, non-zero direction (z = 0)",
            ));
        }
        self.motor.check("motor")?;
        if !(self.contact.friction.is_finite() && self.contact.friction >= 0.0) {
            return Err(ManifestError::field(
                "contact.friction",
                self.contact.friction,
                "a finite number >= 0",
            ));
        }
        for joint in &self.joints {
            let at = |field: &str| format!("joint '{}' {field}", joint.name);
            check_range(&at("amplitude"), joint.amplitude, 0.0)?;
            check_range(&at("phase"), joint.phase, f64::NEG_INFINITY)?;
            check_range(&at("offset"), joint.offset, f64::NEG_INFINITY)?;
            if let Some(motor) = &joint.motor {
                motor.check(&at("motor"))?;
            }
        }
        if let Some(safety) = &self.safety {
            self.check_safety(safety)?;
        }
        Ok(())
    }

    /// Checks `[safety]`: positive finite caps, ramps in `[0, MAX_RAMP]`, limits of driven
    /// joints only, and, since the envelope may shrink any swing to nothing, amplitude bounds
    /// that start at 0.
    fn check_safety(&self, safety: &Safety) -> Result<(), ManifestError> {
        for (field, cap) in [
            ("safety.max_speed", safety.max_speed),
            ("safety.max_acceleration", safety.max_acceleration),
        ] {
            if let Some(cap) = cap
                && !(cap.is_finite() && cap > 0.0)
            {
                return Err(ManifestError::field(field, cap, "a finite number > 0"));
            }
        }
        for (field, ramp) in [
            ("safety.ramp_in", safety.ramp_in),
            ("safety.ramp_out", safety.ramp_out),
        ] {
            if !(ramp.is_finite() && (0.0..=MAX_RAMP).contains(&ramp)) {
                return Err(ManifestError::field(
                    field,
                    ramp,
                    format!("a number of seconds in [0, {MAX_RAMP}]"),
                ));
            }
        }
        for (name, limits) in &safety.limits {
            let field = format!("safety.limits.{name}");
            if !self.joints.iter().any(|j| &j.name == name) {
                let driven: Vec<&str> = self.joints.iter().map(|j| j.name.as_str()).collect();
                return Err(ManifestError::field(
                    &field,
                    format!("{limits:?}"),
                    format!("limits of a driven joint (they are: {})", driven.join(", ")),
                ));
            }
            check_range(&field, *limits, f64::NEG_INFINITY)?;
        }
        for joint in &self.joints {
            if joint.amplitude[0] != 0.0 {
                return Err(ManifestError::field(
                    &format!("joint '{}' amplitude", joint.name),
                    format!("{:?}", joint.amplitude),
                    "[0, max] on a robot with [safety], whose envelope may shrink any swing to 0",
                ));
            }
        }
        Ok(())
    }

    /// The gains of driven joint `index`.
    pub fn gains(&self, index: usize) -> MotorGains {
        self.joints[index].motor.unwrap_or(self.motor)
    }
}

impl MotorGains {
    fn check(&self, at: &str) -> Result<(), ManifestError> {
        for (field, value) in [
            ("stiffness", self.stiffness),
            ("damping", self.damping),
            ("max_force", self.max_force),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ManifestError::field(
                    &format!("{at}.{field}"),
                    value,
                    "a finite number >= 0",
                ));
            }
        }
        Ok(())
    }
}

fn check_finite(field: &str, value: f64) -> Result<(), ManifestError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ManifestError::field(field, value, "a finite number"))
    }
}

fn check_range(field: &str, [min, max]: Range, floor: f64) -> Result<(), ManifestError> {
    if !(min.is_finite() && max.is_finite() && min <= max && min >= floor) {
        let floor = if floor.is_finite() {
            format!(" with min >= {floor}")
        } else {
            String::new()
        };
        return Err(ManifestError::field(
            field,
            format!("[{min}, {max}]"),
            format!("finite [min, max] with min <= max{floor}"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_fill_in_everything_but_the_urdf_and_joints() {
        let m = Manifest::parse(
            "urdf = 'r.urdf'\n[[joint]]\nname = 'hip'\namplitude = [0, 0.5]\noffset = [-0.1, 0.1]\n",
        )
        .unwrap();
        assert_eq!(m.omega, DEFAULT_OMEGA);
        assert_eq!(m.joints[0].phase, [0.0, TAU]);
        assert_eq!(m.spawn.forward, [1.0, 0.0, 0.0]);
        assert_eq!(m.gains(0), MotorGains::default());
    }

    #[test]
    fn bad_fields_are_named() {
        let refusal = |text: &str| Manifest::parse(text).unwrap_err().to_string();
        let err = Manifest::parse("urdf = 'r.urdf'\nomega = [3, 1]\n").unwrap_err();
        assert!(
            matches!(&err, ManifestError::Field { field, .. } if field == "omega"),
            "{err}"
        );
        let err = refusal("urdf = 'r.urdf'\nspeed = 3\n");
        assert!(err.contains("speed"), "{err}");
        let err = refusal(
            "urdf = 'r.urdf'\n[[joint]]\nname = 'knee'\namplitude = [-1, 0.5]\noffset = [0, 0]\n",
        );
        assert!(err.contains("joint 'knee' amplitude"), "{err}");
        let err = refusal("urdf = 'r.urdf'\n[spawn]\nforward = [0, 0, 1]\n");
        assert!(err.contains("spawn.forward"), "{err}");
    }

    const HIP: &str = "urdf = 'r.urdf'\n[[joint]]\nname = 'hip'\namplitude = [0, 0.5]\n\
                       offset = [-0.1, 0.1]\n";

    #[test]
    fn a_safety_section_is_optional_and_its_defaults_are_no_caps_and_no_ramps() {
        assert_eq!(Manifest::parse(HIP).unwrap().safety, None);
        let m = Manifest::parse(&format!("{HIP}[safety]\nmax_speed = 2\n")).unwrap();
        let safety = m.safety.unwrap();
        assert_eq!(safety.max_speed, Some(2.0));
        assert_eq!(safety.max_acceleration, None);
        assert_eq!((safety.ramp_in, safety.ramp_out), (0.0, 0.0));
        assert!(safety.limits.is_empty());
    }

    #[test]
    fn bad_safety_fields_are_named() {
        let refusal = |extra: &str| {
            Manifest::parse(&format!("{HIP}[safety]\n{extra}"))
                .unwrap_err()
                .to_string()
        };
        assert!(refusal("max_speed = 0\n").starts_with("safety.max_speed = 0"));
        assert!(refusal("max_acceleration = -1\n").starts_with("safety.max_acceleration"));
        assert!(refusal("ramp_in = 601\n").starts_with("safety.ramp_in = 601"));
        assert!(refusal("ramp_out = -1\n").starts_with("safety.ramp_out"));
        let err = refusal("[safety.limits]\nknee = [0, 1]\n");
        assert!(
            err.contains("safety.limits.knee") && err.contains("hip"),
            "{err}"
        );
        assert!(refusal("[safety.limits]\nhip = [1, 0]\n").starts_with("safety.limits.hip"));
        assert!(refusal("speed = 1\n").contains("speed"));
        let lifted = HIP.replace("[0, 0.5]", "[0.1, 0.5]");
        let err = Manifest::parse(&format!("{lifted}[safety]\n")).unwrap_err();
        assert!(err.to_string().contains("joint 'hip' amplitude"), "{err}");
    }

    #[test]
    fn inferred_bounds_stay_inside_joint_limits() {
        let joints = [
            JointInfo {
                name: "limited",
                limits: Some((0.25, 0.75)),
            },
            JointInfo {
                name: "free",
                limits: None,
            },
        ];
        let m = Manifest::infer("r.urdf".into(), &joints);
        assert_eq!(m.joints[0].amplitude, [0.0, 0.25]);
        assert_eq!(m.joints[0].offset, [0.25, 0.75]);
        assert_eq!(m.joints[1].offset, [-0.5, 0.5]);
        m.check().unwrap();
    }
}
