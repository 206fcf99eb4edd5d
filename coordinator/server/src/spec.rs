//! Run specifications: every field checked before a run is created.
//!
//! A refused spec is a [`SpecError`] naming the field and its allowed range (the service
//! answers it with INVALID_ARGUMENT), and nothing is created. The budget rule: `evaluations`
//! counts the candidates after the initial gait, so a run has `evaluations / candidates`
//! rounds of `candidates` each, and `evaluations` must be a multiple of `candidates` (no
//! silent rounding).

use crate::climb::Mutation;
use trot_proto::{MutationRule, RunSpec};
use trot_worker::episode::{DURATION_RANGE, SETTLE_RANGE, STEP_HZ_RANGE};

pub const MAX_CANDIDATES: u32 = 1024;
pub const MAX_EVALUATIONS: u64 = 1_000_000;
pub const MAX_MUTATION_SCALE: f64 = 10.0;

/// A spec field outside its allowed range, named with the range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpecError {
    #[error("candidates = {0}: must be in 1..={MAX_CANDIDATES}")]
    Candidates(u32),
    #[error(
        "evaluations = {evaluations}: must be in {candidates}..={MAX_EVALUATIONS} (at least one \
         round of {candidates} candidates)"
    )]
    Evaluations { evaluations: u64, candidates: u64 },
    #[error(
        "evaluations = {evaluations} is not a multiple of candidates = {candidates}: a run has \
         evaluations / candidates whole rounds (try {below} or {above})"
    )]
    NotWholeRounds {
        evaluations: u64,
        candidates: u64,
        /// The nearest budgets that are whole rounds.
        below: u64,
        above: u64,
    },
    #[error("mutation_scale = {0}: must be a number in (0, {MAX_MUTATION_SCALE}]")]
    MutationScale(f64),
    #[error("mutation_rate = {0}: the seed code's rule needs a probability in (0, 1]")]
    MutationRate(f64),
    #[error("settings: missing (duration, settle, step_hz)")]
    MissingSettings,
    #[error("{field} = {value}: must be in [{min}, {max}]")]
    Setting {
        field: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
}

/// Checks `spec` and returns the mutation it asks for.
pub fn check(spec: &RunSpec) -> Result<Mutation, SpecError> {
    if !(1..=MAX_CANDIDATES).contains(&spec.candidates) {
        return Err(SpecError::Candidates(spec.candidates));
    }
    let candidates = u64::from(spec.candidates);
    let evaluations = spec.evaluations;
    if !(candidates..=MAX_EVALUATIONS).contains(&evaluations) {
        return Err(SpecError::Evaluations {
            evaluations,
            candidates,
        });
    }
    if !evaluations.is_multiple_of(candidates) {
        let below = evaluations / candidates * candidates;
        return Err(SpecError::NotWholeRounds {
            evaluations,
            candidates,
            below,
            above: below + candidates,
        });
    }
    let scale = spec.mutation_scale;
    if !(scale.is_finite() && scale > 0.0 && scale <= MAX_MUTATION_SCALE) {
        return Err(SpecError::MutationScale(scale));
    }
    let mutation = match spec.mutation_rule() {
        MutationRule::Unspecified | MutationRule::Paper => Mutation::Paper,
        MutationRule::SeedCode => {
            let rate = spec.mutation_rate;
            if !(rate.is_finite() && rate > 0.0 && rate <= 1.0) {
                return Err(SpecError::MutationRate(rate));
            }
            Mutation::SeedCode { rate }
        }
    };
    let settings = spec.settings.ok_or(SpecError::MissingSettings)?;
    for (field, value, [min, max]) in [
        ("settings.duration", settings.duration, DURATION_RANGE),
        ("settings.settle", settings.settle, SETTLE_RANGE),
        ("settings.step_hz", settings.step_hz, STEP_HZ_RANGE),
    ] {
        if !(value.is_finite() && (min..=max).contains(&value)) {
            return Err(SpecError::Setting {
                field,
                value,
                min,
                max,
            });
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
        check(&spec).unwrap_err().to_string()
    }

    #[test]
    fn a_good_spec_passes_and_counts_its_rounds() {
        assert_eq!(check(&good()).unwrap(), Mutation::Paper);
        assert_eq!(rounds(&good()), 25);
    }

    #[test]
    fn refusals_read_word_for_word_as_clients_see_them() {
        let cases = [
            (
                RunSpec {
                    evaluations: 2,
                    ..good()
                },
                "evaluations = 2: must be in 4..=1000000 (at least one round of 4 candidates)",
            ),
            (
                RunSpec {
                    evaluations: 10,
                    ..good()
                },
                "evaluations = 10 is not a multiple of candidates = 4: a run has evaluations / \
                 candidates whole rounds (try 8 or 12)",
            ),
            (
                RunSpec {
                    mutation_scale: 11.0,
                    ..good()
                },
                "mutation_scale = 11: must be a number in (0, 10]",
            ),
            (
                RunSpec {
                    mutation_rule: MutationRule::SeedCode as i32,
                    mutation_rate: 1.5,
                    ..good()
                },
                "mutation_rate = 1.5: the seed code's rule needs a probability in (0, 1]",
            ),
            (
                RunSpec {
                    settings: None,
                    ..good()
                },
                "settings: missing (duration, settle, step_hz)",
            ),
        ];
        for (spec, message) in cases {
            assert_eq!(refused(spec), message);
        }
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
