//! Search strategies: how a run turns one round's fitness into the next round's candidates.
//!
//! Every strategy has one shape ([`Strategy`]): each round it is asked for the round's M
//! candidates, drawn from the run's RNG streams ([`crate::search::climb`]: candidate `k` of round `r`
//! from stream `(r << 32) | k`, a strategy's own draws from the streams at and above 2^31 of
//! the low half), then told their fitness. Whatever it carries from one round to the next is a
//! small value, [`StrategyState`], stored with the round ([`Strategy::state`]), so that a run
//! resumed from its last committed round rebuilds the strategy ([`build`]) exactly as it was
//! and goes on bit for bit. Its candidates depend on nothing else: the seed, the round, the
//! index and that state. The run's best gait ever is the runner's, not the strategy's: a
//! strategy may climb from another gait (a restart) without losing it.
//!
//! The strategies, one file each: [`hill_climber`] (the paper's, the default), [`adaptive`]
//! (a (1+lambda)-ES with the one-fifth success rule), [`restarts`] (the hill-climber
//! restarted from a fresh random gait after R rounds without improvement), [`cma_es`]
//! (CMA-ES, lambda = M, on the gait's normalised parameters). docs/cluster.md, "Strategies".

pub mod adaptive;
pub mod cma_es;
pub mod hill_climber;
pub mod restarts;

use crate::search::climb::{self, Climber};
use crate::spec::StrategyChoice;
use trot_proto::StrategyState;
use trot_proto::strategy_state::State;
use trot_worker::{Gait, GaitError};

/// A run's search strategy, asked for every round's candidates and told their fitness.
pub trait Strategy: Send {
    /// The `count` candidates of round `round` (from 1).
    fn ask(&mut self, round: u32, count: u32) -> Vec<Gait>;
    /// The fitness of the candidates it gave for the round, in their order (None: the
    /// evaluation failed; a NaN is no fitness either).
    fn tell(&mut self, candidates: &[Gait], fitness: &[Option<f64>]);
    /// Its state after the last round it was told of (None: nothing beyond the best gait).
    fn state(&self) -> Option<StrategyState>;
    /// Told, before a round's [`Strategy::tell`], that the champion `champion` (the run's
    /// best gait) was evaluated again and its fitness for selection is now `mean` (the run's
    /// `champion_reevaluations`): a climb from that gait compares its candidates with the mean.
    /// Only the strategies the spec lets re-evaluate ([`crate::spec::check`]) are told.
    fn champion_reevaluated(&mut self, champion: &Gait, mean: f64) {
        let _ = (champion, mean);
    }
}

/// Why a stored strategy state cannot be resumed from.
#[derive(Debug, thiserror::Error)]
pub enum StateError {
    #[error("the stored strategy state is not of the {expected} strategy the run names")]
    WrongKind { expected: &'static str },
    #[error("the stored strategy state has no current gait")]
    NoGait,
    #[error("the stored current gait does not fit the robot: {0}")]
    Gait(GaitError),
    #[error("the stored CMA-ES state is malformed: {0}")]
    Malformed(String),
}

/// The strategy `choice` with its climb at `parent`: for a new run, the initial gait
/// (`state` None); for a resumed one, its best gait and its last committed round's state.
pub fn build(
    choice: StrategyChoice,
    climber: Climber,
    parent: Parent,
    state: Option<&StrategyState>,
) -> Result<Box<dyn Strategy>, StateError> {
    let state = state.and_then(|s| s.state.as_ref());
    Ok(match choice {
        StrategyChoice::HillClimber => {
            if state.is_some() {
                return Err(StateError::WrongKind {
                    expected: "hill-climber",
                });
            }
            Box::new(hill_climber::HillClimber::new(climber, parent))
        }
        StrategyChoice::Adaptive => match state {
            None => Box::new(adaptive::Adaptive::new(climber, parent)),
            Some(State::Adaptive(s)) => {
                Box::new(adaptive::Adaptive::resume(climber, parent, s.scale))
            }
            Some(_) => {
                return Err(StateError::WrongKind {
                    expected: "adaptive",
                });
            }
        },
        StrategyChoice::Restarts { after } => match state {
            None => Box::new(restarts::Restarts::new(climber, parent, after)),
            Some(State::Restarts(s)) => Box::new(restarts::Restarts::resume(climber, s, after)?),
            Some(_) => {
                return Err(StateError::WrongKind {
                    expected: "restarts",
                });
            }
        },
        StrategyChoice::CmaEs => match state {
            None => Box::new(cma_es::CmaEs::new(climber, parent)),
            Some(State::Cma(s)) => Box::new(cma_es::CmaEs::resume(climber, s)?),
            Some(_) => return Err(StateError::WrongKind { expected: "cma-es" }),
        },
    })
}

/// A climb's parent: the gait its candidates are drawn around, replaced by a round's best
/// candidate when that walks farther (greedy, elitist: the paper's selection).
#[derive(Debug, Clone, PartialEq)]
pub struct Parent {
    pub gait: Gait,
    /// Its fitness; -infinity for a gait not evaluated yet, which any valid fitness beats.
    pub fitness: f64,
}

impl Parent {
    /// Takes the round's winner ([`climb::select`]) if it walks farther; says whether one did.
    fn tell(&mut self, candidates: &[Gait], fitness: &[Option<f64>]) -> bool {
        let winner = climb::select(self.fitness, fitness)
            .and_then(|k| Some((candidates.get(k)?, fitness[k]?)));
        match winner {
            Some((gait, fitness)) => {
                self.gait = gait.clone();
                self.fitness = fitness;
                true
            }
            None => false,
        }
    }

    /// Takes `mean` as its fitness if it is the gait `champion` (re-evaluated).
    fn reevaluated(&mut self, champion: &Gait, mean: f64) {
        if self.gait == *champion {
            self.fitness = mean;
        }
    }

    /// Candidates `indices` of round `round` around this gait, at mutation scale `scale`.
    fn around(
        &self,
        climber: &Climber,
        scale: f64,
        round: u32,
        indices: std::ops::Range<u32>,
    ) -> Vec<Gait> {
        indices
            .map(|k| climber.candidate_at(scale, &self.gait, round, k))
            .collect()
    }
}

#[cfg(test)]
pub(crate) mod testing {
    //! What the strategies' tests share: the built-in robot's climber and a fitness that
    //! depends only on the gait.

    use super::*;
    use crate::spec::Mutation;
    use trot_worker::{RobotBundle, RobotModel};

    pub fn climber() -> Climber {
        let model = RobotModel::build(&RobotBundle::builtin().unwrap()).unwrap();
        Climber {
            bounds: model.bounds,
            mutation: Mutation::Paper,
            scale: 0.1,
            seed: 42,
        }
    }

    /// The start of a new run: the initial gait at `fitness`.
    pub fn start(climber: &Climber, fitness: f64) -> Parent {
        Parent {
            gait: climber.initial(),
            fitness,
        }
    }

    /// A made-up fitness: higher for a faster, wider gait; the same for the same gait.
    pub fn fitness(gait: &Gait) -> f64 {
        gait.omega + gait.amplitude.iter().sum::<f64>()
    }

    /// Runs `rounds` rounds of `count` candidates, each told `fitness` of its gaits; answers
    /// every round's candidates and the state after it.
    pub fn drive(
        strategy: &mut dyn Strategy,
        rounds: std::ops::RangeInclusive<u32>,
        count: u32,
        fitness: impl Fn(&Gait) -> Option<f64>,
    ) -> Vec<(Vec<Gait>, Option<StrategyState>)> {
        rounds
            .map(|round| {
                let candidates = strategy.ask(round, count);
                let told: Vec<Option<f64>> = candidates.iter().map(&fitness).collect();
                strategy.tell(&candidates, &told);
                (candidates, strategy.state())
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::testing::*;
    use super::*;

    #[test]
    fn a_state_of_another_strategy_is_refused_naming_the_run_s() {
        let c = climber();
        let adaptive = StrategyState {
            state: Some(State::Adaptive(trot_proto::AdaptiveState { scale: 0.2 })),
        };
        for (choice, expected) in [
            (StrategyChoice::HillClimber, "hill-climber"),
            (StrategyChoice::Restarts { after: 3 }, "restarts"),
            (StrategyChoice::CmaEs, "cma-es"),
        ] {
            let error = build(choice, c.clone(), start(&c, 0.0), Some(&adaptive))
                .err()
                .expect("refused")
                .to_string();
            assert!(error.contains(expected), "{error}");
        }
    }

    #[test]
    fn the_parent_takes_only_a_candidate_that_walks_farther() {
        let c = climber();
        let mut parent = start(&c, 1.0);
        let candidates = parent.around(&c, 0.1, 1, 0..3);
        assert!(!parent.tell(&candidates, &[Some(0.5), None, Some(f64::NAN)]));
        assert_eq!(parent.gait, c.initial());
        assert!(parent.tell(&candidates, &[Some(0.5), Some(2.0), Some(1.5)]));
        assert_eq!(
            (parent.gait.clone(), parent.fitness),
            (candidates[1].clone(), 2.0)
        );
    }
}
