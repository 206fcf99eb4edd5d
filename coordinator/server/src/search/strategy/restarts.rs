//! Restarts against local optima: the hill-climber, restarted from a fresh random gait after
//! `restart_after` (R) rounds in a row in which its current climb did not improve.
//!
//! The climb's current gait is the parent its candidates are drawn around (at the run's fixed
//! scale, as the hill-climber draws them). After R flat rounds, the next round restarts: its
//! candidate 0 is a fresh gait drawn uniformly from the bounds, as the initial gait was, and
//! its other candidates are mutations of that gait; the fresh gait starts at fitness
//! -infinity, so the round's best valid candidate becomes the new climb's current gait. The
//! fresh gait of a restart in round `r` comes from stream `(r << 32) | 2^31` of the run's seed,
//! a stream no candidate uses ([`crate::search::climb`], "Stream spaces").
//!
//! The run's result is its best gait ever, which the runner keeps whatever the climb does: a
//! restart never loses it. The state after each round ([`RestartsState`]) is the current gait
//! and its fitness, the flat rounds so far and the number of restarts.

use super::{Parent, StateError, Strategy};
use crate::search::climb::Climber;
use trot_proto::strategy_state::State;
use trot_proto::{RestartsState, StrategyState};
use trot_worker::Gait;

pub struct Restarts {
    climber: Climber,
    /// Flat rounds before a restart (R).
    after: u32,
    current: Parent,
    /// Rounds in a row the current climb has not improved.
    flat: u32,
    restarts: u32,
}

impl Restarts {
    /// A new run's: the climb starts at the initial gait.
    pub fn new(climber: Climber, start: Parent, after: u32) -> Restarts {
        Restarts {
            climber,
            after,
            current: start,
            flat: 0,
            restarts: 0,
        }
    }

    /// A resumed run's, from its last committed round's state; refused if the stored current
    /// gait does not fit the robot.
    pub fn resume(
        climber: Climber,
        state: &RestartsState,
        after: u32,
    ) -> Result<Restarts, StateError> {
        let gait: Gait = state.current.clone().ok_or(StateError::NoGait)?.into();
        climber.bounds.check(&gait).map_err(StateError::Gait)?;
        Ok(Restarts {
            climber,
            after,
            current: Parent {
                gait,
                fitness: state.current_fitness,
            },
            flat: state.flat_rounds,
            restarts: state.restarts,
        })
    }
}

impl Strategy for Restarts {
    fn ask(&mut self, round: u32, count: u32) -> Vec<Gait> {
        let scale = self.climber.scale;
        if self.flat < self.after {
            return self.current.around(&self.climber, scale, round, 0..count);
        }
        self.current = Parent {
            gait: self.climber.fresh(round),
            fitness: f64::NEG_INFINITY,
        };
        self.flat = 0;
        self.restarts += 1;
        let mutations = self.current.around(&self.climber, scale, round, 1..count);
        std::iter::once(self.current.gait.clone())
            .chain(mutations)
            .collect()
    }

    fn champion_reevaluated(&mut self, champion: &Gait, mean: f64) {
        self.current.reevaluated(champion, mean);
    }

    fn tell(&mut self, candidates: &[Gait], fitness: &[Option<f64>]) {
        if self.current.tell(candidates, fitness) {
            self.flat = 0;
        } else {
            self.flat += 1;
        }
    }

    fn state(&self) -> Option<StrategyState> {
        Some(StrategyState {
            state: Some(State::Restarts(RestartsState {
                current: Some(self.current.gait.clone().into()),
                current_fitness: self.current.fitness,
                flat_rounds: self.flat,
                restarts: self.restarts,
            })),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;
    use super::*;

    fn restarts_of(state: &Option<StrategyState>) -> RestartsState {
        match state.as_ref().and_then(|s| s.state.clone()) {
            Some(State::Restarts(r)) => r,
            other => panic!("not a restarts state: {other:?}"),
        }
    }

    #[test]
    fn a_climb_restarts_after_r_flat_rounds_from_a_fresh_gait() {
        let c = climber();
        let mut strategy = Restarts::new(c.clone(), start(&c, 0.0), 3);
        // Nothing ever beats the initial gait's 0: flat rounds 1, 2, 3, then a restart.
        let rounds = drive(&mut strategy, 1..=4, 2, |_| Some(-1.0));
        let flat: Vec<u32> = rounds
            .iter()
            .map(|(_, s)| restarts_of(s).flat_rounds)
            .collect();
        assert_eq!(flat, [1, 2, 3, 0], "a restart round improves on -infinity");
        let count: Vec<u32> = rounds
            .iter()
            .map(|(_, s)| restarts_of(s).restarts)
            .collect();
        assert_eq!(count, [0, 0, 0, 1]);
        for (round, (candidates, _)) in (1..=3).zip(&rounds) {
            let around: Vec<Gait> = (0..2)
                .map(|k| c.candidate(&c.initial(), round, k))
                .collect();
            assert_eq!(
                candidates, &around,
                "round {round} climbs from the initial gait"
            );
        }
        let (restart, state) = &rounds[3];
        assert_eq!(
            restart[0],
            c.fresh(4),
            "candidate 0 of the restart is the fresh gait"
        );
        assert_eq!(restart[1], c.candidate(&c.fresh(4), 4, 1));
        let state = restarts_of(state);
        assert_eq!(state.current, Some(restart[0].clone().into()));
        assert_eq!(state.current_fitness, -1.0);
    }

    /// A made-up fitness in steps, so that climbs stall now and then.
    fn stepped(gait: &Gait) -> Option<f64> {
        Some((fitness(gait) * 2.0).floor())
    }

    #[test]
    fn a_climb_never_goes_more_than_r_rounds_flat() {
        let c = climber();
        let mut strategy = Restarts::new(c.clone(), start(&c, f64::NEG_INFINITY), 2);
        let rounds = drive(&mut strategy, 1..=40, 4, stepped);
        for (round, (_, state)) in (1..).zip(&rounds) {
            let state = restarts_of(state);
            assert!(state.flat_rounds <= 2, "round {round}: {state:?}");
        }
    }

    /// The runner's part: the best ever is the best of every round told, whatever the climb.
    #[test]
    fn restarts_never_lose_the_best_ever_and_resume_bit_for_bit() {
        let c = climber();
        let mut whole = Restarts::new(c.clone(), start(&c, f64::NEG_INFINITY), 2);
        let rounds = drive(&mut whole, 1..=60, 3, stepped);
        let states: Vec<RestartsState> = rounds.iter().map(|(_, s)| restarts_of(s)).collect();
        assert!(states.last().unwrap().restarts >= 2, "{:?}", states.last());
        let mut best_ever = f64::NEG_INFINITY;
        for ((candidates, _), state) in rounds.iter().zip(&states) {
            best_ever = candidates
                .iter()
                .flat_map(stepped)
                .fold(best_ever, f64::max);
            assert!(state.current_fitness <= best_ever);
        }
        let best_of_all = rounds
            .iter()
            .flat_map(|(candidates, _)| candidates.iter().flat_map(stepped))
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(best_ever, best_of_all);
        assert!(
            states.iter().any(|s| s.current_fitness < best_ever),
            "no restart ever climbed below the best ever"
        );
        // Resumed after round 25 from its stored state alone: rounds 26..=60 as before.
        let stored = rounds[24].1.clone().unwrap();
        let best = Parent {
            gait: c.initial(),
            fitness: best_ever,
        };
        let mut resumed = super::super::build(
            crate::spec::StrategyChoice::Restarts { after: 2 },
            c,
            best,
            Some(&stored),
        )
        .unwrap();
        assert_eq!(drive(resumed.as_mut(), 26..=60, 3, stepped), rounds[25..]);
    }

    #[test]
    fn a_stored_current_gait_of_another_robot_is_refused() {
        let c = climber();
        let state = RestartsState {
            current: Some(
                Gait {
                    omega: 1.0,
                    amplitude: vec![0.1],
                    phase: vec![0.0],
                    offset: vec![0.0],
                }
                .into(),
            ),
            ..Default::default()
        };
        let error = Restarts::resume(c, &state, 2)
            .err()
            .expect("refused")
            .to_string();
        assert!(error.contains("does not fit the robot"), "{error}");
    }
}
