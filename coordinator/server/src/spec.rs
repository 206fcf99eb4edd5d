//! Run specifications: every field checked before a run is created.
//!
//! A refused spec gets INVALID_ARGUMENT with a message naming the field and its allowed range,
//! and nothing is created. The budget rule: `evaluations` counts the candidates after the
//! initial gait, so a run has `evaluations / candidates` rounds of `candidates` each, and
//! `evaluations` must be a multiple of `candidates` (no silent rounding).

use crate::climb::Mutation;
use tonic::Status;
use trot_proto::{MutationRule, RunSpec};
use trot_worker::episode::{DURATION_RANGE, SETTLE_RANGE, STEP_HZ_RANGE};

pub const MAX_CANDIDATES: u32 = 1024;
pub const MAX_EVALUATIONS: u64 = 1_000_000;
pub const MAX_MUTATION_SCALE: f64 = 10.0;

/// Checks `spec` and returns the mutation it asks for.
pub fn check(spec: &RunSpec) -> Result<Mutation, Status> {
    let invalid = |message: String| Err(Status::invalid_argument(message));
    if !(1..=MAX_CANDIDATES).contains(&spec.candidates) {
        return invalid(format!(
            "candidates = {}: must be in 1..={MAX_CANDIDATES}",
            spec.candidates
        ));
    }
    let m = u64::from(spec.candidates);
    if !(m..=MAX_EVALUATIONS).contains(&spec.evaluations) {
        return invalid(format!(
            "evaluations = {}: must be in {m}..={MAX_EVALUATIONS} (at least one round of {m} candidates)",
            spec.evaluations
        ));
    }
    if !spec.evaluations.is_multiple_of(m) {
        return invalid(format!(
            "evaluations = {} is not a multiple of candidates = {m}: a run has evaluations / \
             candidates whole rounds (try {} or {})",
            spec.evaluations,
            spec.evaluations / m * m,
            (spec.evaluations / m + 1) * m
        ));
    }
    let scale = spec.mutation_scale;
    if !(scale.is_finite() && scale > 0.0 && scale <= MAX_MUTATION_SCALE) {
        return invalid(format!(
            "mutation_scale = {scale}: must be a number in (0, {MAX_MUTATION_SCALE}]"
        ));
    }
    let mutation = match spec.mutation_rule() {
        MutationRule::Unspecified | MutationRule::Paper => Mutation::Paper,
        MutationRule::SeedCode => {
            let rate = spec.mutation_rate;
            if !(rate.is_finite() && rate > 0.0 && rate <= 1.0) {
                return invalid(format!(
                    "mutation_rate = {rate}: the seed code's rule needs a probability in (0, 1]"
                ));
            }
            Mutation::SeedCode { rate }
        }
    };
    let Some(settings) = spec.settings else {
        return invalid("settings: missing (duration, settle, step_hz)".into());
    };
    for (field, value, [min, max]) in [
        ("settings.duration", settings.duration, DURATION_RANGE),
        ("settings.settle", settings.settle, SETTLE_RANGE),
        ("settings.step_hz", settings.step_hz, STEP_HZ_RANGE),
    ] {
        if !(value.is_finite() && (min..=max).contains(&value)) {
            return invalid(format!("{field} = {value}: must be in [{min}, {max}]"));
        }
    }
    Ok(mutation)
}

/// Rounds after the initial gait.
pub fn rounds(spec: &RunSpec) -> u32 {
    (spec.evaluations / u64::from(spec.candidates.max(1))) as u32
}

#[cfg(test)]
mod tests {
    use super::*;
    use trot_proto::EpisodeSettings;

    fn good() -> RunSpec {
        RunSpec {
            robot: "trotbot".into(),
            evaluations: 100,
            candidates: 4,
            seed: 1,
            mutation_scale: 0.1,
            mutation_rule: MutationRule::Paper as i32,
            mutation_rate: 0.0,
            settings: Some(EpisodeSettings {
                duration: 10.0,
                settle: 0.5,
                step_hz: 240.0,
            }),
        }
    }

    fn refused(spec: RunSpec) -> String {
        let status = check(&spec).unwrap_err();
        assert_eq!(status.code(), tonic::Code::InvalidArgument);
        status.message().to_string()
    }

    #[test]
    fn a_good_spec_passes_and_counts_its_rounds() {
        assert_eq!(check(&good()).unwrap(), Mutation::Paper);
        assert_eq!(rounds(&good()), 25);
    }

    #[test]
    fn every_bad_field_is_named_with_its_range() {
        let m = refused(RunSpec {
            candidates: 0,
            ..good()
        });
        assert!(
            m.contains("candidates = 0") && m.contains("1..=1024"),
            "{m}"
        );
        let m = refused(RunSpec {
            evaluations: 2,
            ..good()
        });
        assert!(m.contains("evaluations = 2") && m.contains("4..="), "{m}");
        let m = refused(RunSpec {
            evaluations: 10,
            ..good()
        });
        assert!(
            m.contains("not a multiple") && m.contains("try 8 or 12"),
            "{m}"
        );
        for scale in [-0.1, f64::NAN, 0.0] {
            let m = refused(RunSpec {
                mutation_scale: scale,
                ..good()
            });
            assert!(m.contains("mutation_scale"), "{m}");
        }
        let m = refused(RunSpec {
            mutation_rule: MutationRule::SeedCode as i32,
            ..good()
        });
        assert!(m.contains("mutation_rate"), "{m}");
        for duration in [0.0, 1e6] {
            let mut spec = good();
            spec.settings.as_mut().unwrap().duration = duration;
            let m = refused(spec);
            assert!(
                m.contains("settings.duration") && m.contains("[0.01, 600]"),
                "{m}"
            );
        }
    }
}
