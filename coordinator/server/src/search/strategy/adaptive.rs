//! Adaptive mutation: a (1+lambda)-ES, lambda = the run's candidates per round, whose
//! mutation scale follows the one-fifth success rule generalised to lambda offspring.
//!
//! The parent is the best gait so far (elitist, selected as the hill-climber selects); each
//! round's candidates are the paper's (or the seed code's) mutations of it at the current
//! scale `sigma`, from the candidates' own streams. After the round, with `s` of its `lambda`
//! candidates beating the parent (a failed one does not), the success rate `p = s / lambda`
//! moves the scale:
//!
//! `sigma <- sigma * exp((p - 1/5) / (d * (1 - 1/5)))`, with damping `d = 1 + n / (2 lambda)`
//! for the gait's `n` parameters, then `sigma` kept in [[`MIN_SCALE`], [`MAX_SCALE`]].
//!
//! So the scale is multiplied up when more than a fifth of the candidates succeed and down
//! otherwise, and stays put at the target rate 1/5: Rechenberg's one-fifth rule (1973), in
//! the success-rule form of Kern, Müller, Hansen, Büche, Ocenasek and Koumoutsakos, "Learning
//! probability distributions in continuous evolutionary algorithms - a comparative review"
//! (Natural Computing 3, 2004), with the success rate taken over the lambda offspring and the
//! damping `1 + n / (2 lambda)` of Igel, Suttorp and Hansen's (1+lambda) success rule ("A
//! computational efficient covariance matrix update and a (1+1)-CMA for evolution
//! strategies", GECCO 2006), without its smoothing of `p` over rounds (one round's rate
//! alone, so that the state is the scale alone). With lambda = 1 a success multiplies the
//! scale by `exp(1/d)` and a failure by `exp(-1/(4d))`, the classic rule's equilibrium at one
//! success in five. The scale starts at the spec's `mutation_scale`; its value after each
//! round is the round's [`AdaptiveState`].

use super::{Parent, Strategy};
use crate::search::climb::Climber;
use crate::spec::limits::MAX_MUTATION_SCALE;
use trot_proto::strategy_state::State;
use trot_proto::{AdaptiveState, StrategyState};
use trot_worker::Gait;

/// The success rate at which the scale stays put.
pub const TARGET_SUCCESS: f64 = 0.2;
/// The smallest scale: below it a relative step no longer moves a gait measurably.
pub const MIN_SCALE: f64 = 1e-4;
/// The largest scale, the spec's largest `mutation_scale`.
pub const MAX_SCALE: f64 = MAX_MUTATION_SCALE;

pub struct Adaptive {
    climber: Climber,
    parent: Parent,
    scale: f64,
}

impl Adaptive {
    /// A new run's: the scale starts at the spec's mutation scale.
    pub fn new(climber: Climber, parent: Parent) -> Adaptive {
        let scale = climber.scale.clamp(MIN_SCALE, MAX_SCALE);
        Adaptive::resume(climber, parent, scale)
    }

    /// A resumed run's, at the scale its last committed round left.
    pub fn resume(climber: Climber, parent: Parent, scale: f64) -> Adaptive {
        Adaptive {
            climber,
            parent,
            scale,
        }
    }

    /// The gait's parameter count `n`: omega, then each joint's amplitude, phase and offset.
    fn dimensions(&self) -> usize {
        1 + 3 * self.climber.bounds.joints.len()
    }
}

/// The scale after a round in which `successes` of `lambda` candidates beat the parent, for
/// a gait of `dimensions` parameters.
pub fn next_scale(scale: f64, successes: usize, lambda: usize, dimensions: usize) -> f64 {
    let lambda = lambda.max(1) as f64;
    let rate = successes as f64 / lambda;
    let damping = 1.0 + dimensions as f64 / (2.0 * lambda);
    let factor = ((rate - TARGET_SUCCESS) / (damping * (1.0 - TARGET_SUCCESS))).exp();
    (scale * factor).clamp(MIN_SCALE, MAX_SCALE)
}

impl Strategy for Adaptive {
    fn ask(&mut self, round: u32, count: u32) -> Vec<Gait> {
        self.parent
            .around(&self.climber, self.scale, round, 0..count)
    }

    fn tell(&mut self, candidates: &[Gait], fitness: &[Option<f64>]) {
        let successes = fitness
            .iter()
            .flatten()
            .filter(|f| **f > self.parent.fitness)
            .count();
        self.scale = next_scale(self.scale, successes, fitness.len(), self.dimensions());
        self.parent.tell(candidates, fitness);
    }

    fn state(&self) -> Option<StrategyState> {
        Some(StrategyState {
            state: Some(State::Adaptive(AdaptiveState { scale: self.scale })),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;
    use super::*;

    #[test]
    fn the_one_fifth_rule_holds_the_scale_at_a_fifth_and_moves_it_either_side() {
        // n = 25 (trotbot), lambda = 5: d = 1 + 25 / 10 = 3.5.
        let d: f64 = 3.5;
        assert_eq!(
            next_scale(0.1, 1, 5, 25),
            0.1,
            "one success in five keeps it"
        );
        let up = next_scale(0.1, 5, 5, 25);
        assert!((up - 0.1 * (1.0 / d).exp()).abs() < 1e-15, "{up}");
        let down = next_scale(0.1, 0, 5, 25);
        assert!((down - 0.1 * (-0.25 / d).exp()).abs() < 1e-15, "{down}");
        assert!(next_scale(0.1, 2, 5, 25) > 0.1 && next_scale(0.1, 0, 5, 25) < 0.1);
        // (1+1): up by exp(1/d), down by exp(-1/(4d)): four failures undo one success.
        let mut scale = 0.1;
        scale = next_scale(scale, 1, 1, 25);
        for _ in 0..4 {
            scale = next_scale(scale, 0, 1, 25);
        }
        assert!((scale - 0.1).abs() < 1e-15, "{scale}");
    }

    #[test]
    fn the_scale_stays_within_its_bounds() {
        let mut scale = 0.1;
        for _ in 0..10_000 {
            scale = next_scale(scale, 0, 4, 25);
        }
        assert_eq!(scale, MIN_SCALE);
        for _ in 0..10_000 {
            scale = next_scale(scale, 4, 4, 25);
        }
        assert_eq!(scale, MAX_SCALE);
    }

    #[test]
    fn candidates_are_drawn_at_the_stored_scale_and_a_resumed_run_goes_on_bit_for_bit() {
        let c = climber();
        let mut whole = Adaptive::new(c.clone(), start(&c, f64::NEG_INFINITY));
        let rounds = drive(&mut whole, 1..=30, 4, |g| Some(fitness(g)));
        let scale =
            |state: &Option<StrategyState>| match state.as_ref().and_then(|s| s.state.as_ref()) {
                Some(State::Adaptive(a)) => a.scale,
                other => panic!("not an adaptive state: {other:?}"),
            };
        let scales: Vec<f64> = rounds.iter().map(|(_, s)| scale(s)).collect();
        assert!(
            scales.windows(2).any(|w| w[0] != w[1]),
            "the scale never moved"
        );
        // Round 1 is drawn at the spec's scale, around the initial gait.
        let first: Vec<Gait> = (0..4).map(|k| c.candidate(&c.initial(), 1, k)).collect();
        assert_eq!(rounds[0].0, first);
        // Resumed after round 10 from its best gait and state: the same rounds 11..=30.
        let mut parent = start(&c, f64::NEG_INFINITY);
        for (candidates, _) in &rounds[..10] {
            let told: Vec<Option<f64>> = candidates.iter().map(|g| Some(fitness(g))).collect();
            parent.tell(candidates, &told);
        }
        let state = rounds[9].1.clone().unwrap();
        let mut resumed = super::super::build(
            crate::spec::StrategyChoice::Adaptive,
            c,
            parent,
            Some(&state),
        )
        .unwrap();
        assert_eq!(
            drive(resumed.as_mut(), 11..=30, 4, |g| Some(fitness(g))),
            rounds[10..]
        );
    }

    #[test]
    fn failed_candidates_count_as_failures() {
        let c = climber();
        let mut strategy = Adaptive::new(c.clone(), start(&c, 0.0));
        let candidates = strategy.ask(1, 4);
        strategy.tell(&candidates, &[None, Some(f64::NAN), None, None]);
        assert_eq!(strategy.scale, next_scale(0.1, 0, 4, 25));
        assert_eq!(strategy.parent.gait, c.initial());
    }
}
