//! The paper's hill-climber (its Algorithm 1), the default strategy: each round, M
//! candidates around the best gait at the run's fixed mutation scale; the best of them
//! replaces it if it walks farther. Its only state is the best gait, which every round's
//! record holds already, so it stores no [`trot_proto::StrategyState`]: its runs are bit for
//! bit what they were before strategies existed.

use super::{Parent, Strategy};
use crate::search::climb::Climber;
use trot_proto::StrategyState;
use trot_worker::Gait;

pub struct HillClimber {
    climber: Climber,
    parent: Parent,
}

impl HillClimber {
    pub fn new(climber: Climber, parent: Parent) -> HillClimber {
        HillClimber { climber, parent }
    }
}

impl Strategy for HillClimber {
    fn ask(&mut self, round: u32, count: u32) -> Vec<Gait> {
        self.parent
            .around(&self.climber, self.climber.scale, round, 0..count)
    }

    fn champion_reevaluated(&mut self, champion: &Gait, mean: f64) {
        self.parent.reevaluated(champion, mean);
    }

    fn tell(&mut self, candidates: &[Gait], fitness: &[Option<f64>]) {
        self.parent.tell(candidates, fitness);
    }

    fn state(&self) -> Option<StrategyState> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;
    use super::*;

    #[test]
    fn candidates_are_the_climber_s_around_the_best_gait_so_far() {
        let c = climber();
        let mut strategy = HillClimber::new(c.clone(), start(&c, f64::NEG_INFINITY));
        let rounds = drive(&mut strategy, 1..=20, 3, |g| Some(fitness(g)));
        let mut best = (c.initial(), f64::NEG_INFINITY);
        for (round, (candidates, state)) in (1..).zip(&rounds) {
            let expected: Vec<Gait> = (0..3).map(|k| c.candidate(&best.0, round, k)).collect();
            assert_eq!(candidates, &expected, "round {round}");
            assert_eq!(*state, None);
            for gait in candidates {
                if fitness(gait) > best.1 {
                    best = (gait.clone(), fitness(gait));
                }
            }
        }
        // The same again: candidates depend on nothing but the seed, the round and the best.
        let mut twin = HillClimber::new(c.clone(), start(&c, f64::NEG_INFINITY));
        assert_eq!(drive(&mut twin, 1..=20, 3, |g| Some(fitness(g))), rounds);
    }
}
