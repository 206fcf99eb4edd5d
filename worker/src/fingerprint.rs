//! The determinism fingerprint of a build: 16 hex digits that say which bits its episodes
//! give, so that workers of different builds are told apart instead of trusted alike.
//!
//! An episode is deterministic within one build, but a build for another platform, with
//! another rapier or another libm (the gait's sine is the platform's), may round differently,
//! and then whichever worker answered a task first would choose a run's bits. So every worker
//! sends its fingerprint in its Hello, the coordinator computes its own at start-up, and a
//! run's tasks go only to workers whose fingerprint is the run's: the coordinator's own, or the
//! one the run is pinned to (docs/reliability.md, docs/cluster.md).
//!
//! A fingerprint is the SHA-256 digest, cut to 64 bits, of the build's [`identity`] (package
//! version, target triple, rapier version) and of every deterministic bit of the reference
//! episodes: the built-in trotbot walking [`reference_gait`] for [`REFERENCE_SETTINGS`] on the
//! flat plane, then for [`GROUND_SETTINGS`] on each of [`REFERENCE_GROUNDS`] (a slope, whose
//! placement and plane take the platform's f64 `tan` and `sin_cos`, and a rough heightfield),
//! each from a turned and moved start. All are computed, not declared, so a build that rounds
//! one step of them differently gets another fingerprint whatever it calls itself. Equal
//! fingerprints cannot prove equal bits for every gait and ground; they rule out the
//! differences the reference episodes meet and any difference of version, platform or physics
//! engine. (A platform function that differs only in the last bit of an f64 changes the
//! episodes only where that difference survives the rounding to rapier's f32: docs/physics.md,
//! "Determinism".)
//!
//! For tests only, [`Fingerprint::perturbed`] (which `trot worker` applies when
//! [`PERTURB_ENV`] is set) gives a worker a fingerprint of its own, so that the refusal of a
//! foreign build can be tested with one build on one machine.

use crate::bundle::RobotBundle;
use crate::bundle_error::BundleError;
use crate::episode::{EpisodeError, EpisodeOutcome, EpisodeSettings, run_episode, run_episode_in};
use crate::gait::{Gait, GaitBounds};
use crate::model::RobotModel;
use crate::terrain::{Condition, Scene, Terrain};
use sha2::{Digest, Sha256};

/// Hexadecimal digits in a fingerprint.
pub const DIGITS: usize = 16;

/// Test-only: when this environment variable is set and not empty, `trot worker` announces
/// its fingerprint perturbed by the variable's value ([`Fingerprint::perturbed`]). Its episodes
/// are unchanged; only the coordinator's matching sees a foreign build.
pub const PERTURB_ENV: &str = "TROT_TEST_PERTURB_FINGERPRINT";

/// The flat reference episode: short, so that start-up stays fast, yet long enough for the robot
/// to land, touch the ground with every foot and walk a few strides of its gait.
pub const REFERENCE_SETTINGS: EpisodeSettings = EpisodeSettings {
    duration: 1.0,
    settle: 0.25,
    step_hz: 240.0,
};

/// The episodes on other ground that follow the flat one: shorter, as they only need the
/// robot to land there (it falls its 2 cm clearance in about 0.06 s) and push off it.
pub const GROUND_SETTINGS: EpisodeSettings = EpisodeSettings {
    duration: 0.15,
    settle: 0.1,
    step_hz: 240.0,
};

/// The other ground the reference walks, each from a start turned about the vertical and moved
/// (so that the start's rotation is met too): a slope (the terrain's `tan` places the robot,
/// its `sin_cos` tilts the plane) and a seeded rough heightfield (its generation and contacts).
pub const REFERENCE_GROUNDS: [Scene; 2] = [
    Scene {
        terrain: Terrain::Slope { degrees: 7.0 },
        condition: Condition {
            terrain_seed: 0,
            yaw_deg: 17.0,
            offset: [0.1, -0.05],
        },
    },
    Scene {
        terrain: Terrain::Rough {
            roughness: 0.03,
            cell: 0.1,
        },
        condition: Condition {
            terrain_seed: 24,
            yaw_deg: -11.0,
            offset: [-0.05, 0.1],
        },
    },
];

/// A build's fingerprint: [`DIGITS`] lowercase hexadecimal digits.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Fingerprint(String);

/// Why this build could not compute its fingerprint: the built-in robot or its reference
/// episode failed, which only a broken build does.
#[derive(Debug, thiserror::Error)]
pub enum FingerprintError {
    #[error("the reference robot (the built-in trotbot) does not load: {0}")]
    Robot(#[from] BundleError),
    #[error("a reference episode failed: {0}")]
    Episode(#[from] EpisodeError),
}

/// Text that is not a fingerprint.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{0:?} is not a fingerprint: one is {DIGITS} lowercase hexadecimal digits, as `trot workers` \
     shows them"
)]
pub struct MalformedFingerprint(pub String);

impl Fingerprint {
    /// This build's fingerprint: its identity and the bits of the reference episodes, which it
    /// simulates (a few tens of milliseconds: `trot bench fingerprint`).
    pub fn of_this_build() -> Result<Fingerprint, FingerprintError> {
        let model = RobotModel::build(&RobotBundle::builtin()?)?;
        Ok(Fingerprint::of(&identity(), &reference_outcomes(&model)?))
    }

    /// The fingerprint of a build called `identity` whose reference episodes gave `outcomes`,
    /// in order (their wall times, the one field that varies, left out).
    fn of(identity: &str, outcomes: &[EpisodeOutcome]) -> Fingerprint {
        let mut digest = Sha256::new();
        digest.update(b"trot determinism fingerprint 2\n");
        digest.update(identity.as_bytes());
        for outcome in outcomes {
            for value in [
                outcome.fitness,
                outcome.lateral_drift,
                outcome.final_height,
                outcome.tracking_rms_deg,
                outcome.tracking_max_deg,
            ] {
                digest.update(value.to_bits().to_le_bytes());
            }
            digest.update([u8::from(outcome.fell)]);
            digest.update(outcome.steps.to_le_bytes());
        }
        Fingerprint::from_digest(digest)
    }

    fn from_digest(digest: Sha256) -> Fingerprint {
        Fingerprint(hex::encode(&digest.finalize()[..DIGITS / 2]))
    }

    /// Reads a fingerprint as `trot workers` shows it.
    pub fn parse(text: &str) -> Result<Fingerprint, MalformedFingerprint> {
        let digits = text.len() == DIGITS
            && text
                .bytes()
                .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b));
        match digits {
            true => Ok(Fingerprint(text.to_string())),
            false => Err(MalformedFingerprint(text.to_string())),
        }
    }

    /// Test-only (see [`PERTURB_ENV`]): another fingerprint, made from this one and `salt`.
    pub fn perturbed(&self, salt: &str) -> Fingerprint {
        let mut digest = Sha256::new();
        digest.update(b"trot perturbed fingerprint\n");
        digest.update(self.0.as_bytes());
        digest.update(salt.as_bytes());
        Fingerprint::from_digest(digest)
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl std::fmt::Display for Fingerprint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// The build's name for itself: package version, target triple and rapier version (the last
/// two told by the build script).
pub fn identity() -> String {
    format!(
        "trot-worker {} {} rapier3d {}",
        env!("CARGO_PKG_VERSION"),
        env!("TROT_TARGET"),
        env!("TROT_RAPIER_VERSION")
    )
}

/// The reference episodes' outcomes on `model` (the built-in trotbot): the flat one, then one
/// on each of [`REFERENCE_GROUNDS`].
fn reference_outcomes(model: &RobotModel) -> Result<Vec<EpisodeOutcome>, EpisodeError> {
    let gait = reference_gait(&model.bounds);
    let on_ground = |scene| run_episode_in(model, &gait, &GROUND_SETTINGS, scene, None);
    std::iter::once(run_episode(model, &gait, &REFERENCE_SETTINGS))
        .chain(REFERENCE_GROUNDS.iter().map(on_ground))
        .collect()
}

/// The reference episodes' gait: parameter k of the gait vector at the fraction
/// `frac(0.5 + k * 0.618...)` of its range, so that every joint moves, each with its own
/// amplitude, phase and offset, all within the robot's bounds.
pub fn reference_gait(bounds: &GaitBounds) -> Gait {
    const GOLDEN_FRACTION: f64 = 0.618_033_988_749_894_9;
    let ranges = std::iter::once(bounds.omega)
        .chain(bounds.joints.iter().map(|j| j.amplitude))
        .chain(bounds.joints.iter().map(|j| j.phase))
        .chain(bounds.joints.iter().map(|j| j.offset));
    let vector: Vec<f64> = ranges
        .enumerate()
        .map(|(k, [min, max])| min + (max - min) * (0.5 + k as f64 * GOLDEN_FRACTION).fract())
        .collect();
    Gait::from_vector(&vector, bounds.joints.len()).expect("one value per gait parameter")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fingerprint_is_stable_and_well_formed() {
        let first = Fingerprint::of_this_build().unwrap();
        assert_eq!(Fingerprint::of_this_build().unwrap(), first);
        assert_eq!(Fingerprint::parse(first.as_str()).unwrap(), first);
    }

    fn trotbot() -> RobotModel {
        RobotModel::build(&RobotBundle::builtin().unwrap()).unwrap()
    }

    #[test]
    fn one_bit_of_any_reference_episode_or_of_the_identity_changes_the_fingerprint() {
        let model = trotbot();
        model.bounds.check(&reference_gait(&model.bounds)).unwrap();
        let outcomes = reference_outcomes(&model).unwrap();
        assert_eq!(outcomes.len(), 1 + REFERENCE_GROUNDS.len());
        let fingerprint = Fingerprint::of(&identity(), &outcomes);
        for k in 0..outcomes.len() {
            let mut nudged = outcomes.clone();
            nudged[k].fitness = f64::from_bits(outcomes[k].fitness.to_bits() ^ 1);
            assert_ne!(
                Fingerprint::of(&identity(), &nudged),
                fingerprint,
                "episode {k}"
            );
        }
        assert_ne!(Fingerprint::of("another build", &outcomes), fingerprint);
        let mut slower = outcomes.clone();
        slower.iter_mut().for_each(|o| o.wall_time_s += 1.0);
        assert_eq!(Fingerprint::of(&identity(), &slower), fingerprint);
    }

    #[test]
    fn the_reference_walks_a_slope_and_rough_ground_each_from_a_turned_start() {
        let model = trotbot();
        let outcomes = reference_outcomes(&model).unwrap();
        let gait = reference_gait(&model.bounds);
        let flat = &outcomes[0];
        assert!(!flat.fell && flat.fitness.abs() > 1e-4, "{flat:?}");
        assert!(matches!(
            REFERENCE_GROUNDS[0].terrain,
            Terrain::Slope { .. }
        ));
        assert!(matches!(
            REFERENCE_GROUNDS[1].terrain,
            Terrain::Rough { .. }
        ));
        for (scene, outcome) in REFERENCE_GROUNDS.iter().zip(&outcomes[1..]) {
            assert!(scene.condition.yaw_deg != 0.0 && scene.condition.offset != [0.0; 2]);
            assert!(!outcome.fell, "{scene:?}: {outcome:?}");
            assert_eq!(outcome.steps, GROUND_SETTINGS.total_steps());
            // The ground changed the walk from that start: it was played, not skipped.
            let on_the_plane = Scene {
                terrain: Terrain::Flat,
                ..*scene
            };
            let plane = run_episode_in(&model, &gait, &GROUND_SETTINGS, &on_the_plane, None);
            let plane = plane.unwrap();
            assert_ne!(outcome.final_height, plane.final_height, "{scene:?}");
            assert_ne!(outcome.fitness, plane.fitness, "{scene:?}");
        }
    }

    #[test]
    fn a_perturbed_fingerprint_is_another_well_formed_one() {
        let own = Fingerprint::of_this_build().unwrap();
        let perturbed = own.perturbed("1");
        assert_ne!(perturbed, own);
        assert_eq!(Fingerprint::parse(perturbed.as_str()).unwrap(), perturbed);
        assert_eq!(own.perturbed("1"), perturbed);
        assert_ne!(own.perturbed("2"), perturbed);
    }

    #[test]
    fn only_sixteen_lowercase_hex_digits_parse() {
        for bad in [
            "",
            "0123456789abcde",
            "0123456789abcdef0",
            "0123456789ABCDEF",
            "0123456789abcdeg",
        ] {
            assert_eq!(
                Fingerprint::parse(bad),
                Err(MalformedFingerprint(bad.into()))
            );
        }
        assert!(Fingerprint::parse("0123456789abcdef").is_ok());
    }
}
