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
//! version, target triple, rapier version) and of every deterministic bit of a reference
//! episode: the built-in trotbot walking [`reference_gait`] for [`REFERENCE_SETTINGS`]. Both
//! are computed, not declared, so a build that rounds one step of the reference differently
//! gets another fingerprint whatever it calls itself. Equal fingerprints cannot prove equal
//! bits for every gait; they rule out the differences the reference episode meets and any
//! difference of version, platform or physics engine.
//!
//! For tests only, [`Fingerprint::perturbed`] (which `trot worker` applies when
//! [`PERTURB_ENV`] is set) gives a worker a fingerprint of its own, so that the refusal of a
//! foreign build can be tested with one build on one machine.

use crate::bundle::RobotBundle;
use crate::bundle_error::BundleError;
use crate::episode::{EpisodeError, EpisodeOutcome, EpisodeSettings, run_episode};
use crate::gait::{Gait, GaitBounds};
use crate::model::RobotModel;
use sha2::{Digest, Sha256};

/// Hexadecimal digits in a fingerprint.
pub const DIGITS: usize = 16;

/// Test-only: when this environment variable is set and not empty, `trot worker` announces
/// its fingerprint perturbed by the variable's value ([`Fingerprint::perturbed`]). Its episodes
/// are unchanged; only the coordinator's matching sees a foreign build.
pub const PERTURB_ENV: &str = "TROT_TEST_PERTURB_FINGERPRINT";

/// The reference episode: short, so that start-up stays fast, yet long enough for the robot
/// to land, touch the ground with every foot and walk a few strides of its gait.
pub const REFERENCE_SETTINGS: EpisodeSettings = EpisodeSettings {
    duration: 1.0,
    settle: 0.25,
    step_hz: 240.0,
};

/// A build's fingerprint: [`DIGITS`] lowercase hexadecimal digits.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Fingerprint(String);

/// Why this build could not compute its fingerprint: the built-in robot or its reference
/// episode failed, which only a broken build does.
#[derive(Debug, thiserror::Error)]
pub enum FingerprintError {
    #[error("the reference robot (the built-in trotbot) does not load: {0}")]
    Robot(#[from] BundleError),
    #[error("the reference episode failed: {0}")]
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
    /// This build's fingerprint: its identity and the bits of the reference episode, which it
    /// simulates (a few milliseconds).
    pub fn of_this_build() -> Result<Fingerprint, FingerprintError> {
        let model = RobotModel::build(&RobotBundle::builtin()?)?;
        let outcome = run_episode(&model, &reference_gait(&model.bounds), &REFERENCE_SETTINGS)?;
        Ok(Fingerprint::of(&identity(), &outcome))
    }

    /// The fingerprint of a build called `identity` whose reference episode gave `outcome`
    /// (its wall time, the one field that varies, left out).
    fn of(identity: &str, outcome: &EpisodeOutcome) -> Fingerprint {
        let mut digest = Sha256::new();
        digest.update(b"trot determinism fingerprint 1\n");
        digest.update(identity.as_bytes());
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

/// The reference episode's gait: parameter k of the gait vector at the fraction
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

    #[test]
    fn one_bit_of_the_reference_episode_or_of_the_identity_changes_the_fingerprint() {
        let model = RobotModel::build(&RobotBundle::builtin().unwrap()).unwrap();
        let gait = reference_gait(&model.bounds);
        model.bounds.check(&gait).unwrap();
        let outcome = run_episode(&model, &gait, &REFERENCE_SETTINGS).unwrap();
        assert!(!outcome.fell && outcome.fitness.abs() > 1e-4, "{outcome:?}");
        let fingerprint = Fingerprint::of(&identity(), &outcome);
        let mut nudged = outcome.clone();
        nudged.fitness = f64::from_bits(outcome.fitness.to_bits() ^ 1);
        assert_ne!(Fingerprint::of(&identity(), &nudged), fingerprint);
        assert_ne!(Fingerprint::of("another build", &outcome), fingerprint);
        let mut slower = outcome.clone();
        slower.wall_time_s += 1.0;
        assert_eq!(Fingerprint::of(&identity(), &slower), fingerprint);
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
