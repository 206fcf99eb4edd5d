//! The hill-climber: the paper's Algorithm 1, made reproducible.
//!
//! The initial gait is drawn uniformly from the bounds; each round, `M` candidates are drawn
//! around the best gait and the best of them replaces it if it walks farther (greedy). Every
//! draw comes from its own ChaCha8 stream: candidate `k` of round `r` uses stream
//! `(r << 32) | k` of the run's seed (the initial gait is round 0, candidate 0), so the
//! candidates depend on nothing but the seed, the round, the index and the best gait, never
//! on which worker evaluates what or when.
//!
//! Stream spaces: the low 32 bits of a stream split in two. Below [`STRATEGY_STREAMS`] (2^31) they
//! are a candidate's index, which never reaches it (a round has at most
//! [`crate::spec::limits::MAX_CANDIDATES`]); from it up they are a strategy's own draws: a restart in round
//! `r` draws its fresh gait from stream `(r << 32) | 2^31` ([`Climber::fresh`]), and a robust run's
//! round `r` draws its conditions (terrain seeds, start yaws and offsets, [`crate::search::conditions`])
//! from stream `(r << 32) | (2^31 + 1)` ([`conditions_stream`]). So no strategy's draw can take a
//! candidate's numbers, nor another's. Strategies that move the scale draw their candidates through
//! [`Climber::candidate_at`], from the same candidate streams; CMA-ES draws candidate k's normal
//! vector from stream `(r << 32) | k` too ([`rng`]).
//!
//! Mutation rules (see the proto's `MutationRule`):
//! - paper (default): every parameter `x` moves by `U(-scale*|x|, +scale*|x|)`;
//! - seed code: each parameter moves with probability `rate`: amplitudes and offsets by
//!   `U(-scale*|x|, +scale*|x|)`, phases by `U(-scale*pi, +scale*pi)`, omega by
//!   `U(-scale*range, +scale*range)`.
//!
//! Either way the result is clamped to the bounds, except phases, which wrap around theirs.
//! Relative steps are the paper's as published, side effects included: a parameter at 0 never
//! moves, and with `scale < 1` none changes sign (docs/cluster.md, "The algorithm").

use crate::spec::Mutation;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use trot_worker::{Gait, GaitBounds};

#[derive(Debug, Clone)]
pub struct Climber {
    pub bounds: GaitBounds,
    pub mutation: Mutation,
    pub scale: f64,
    pub seed: u64,
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Omega,
    Amplitude,
    Phase,
    Offset,
}

/// The first of the low-32-bit stream numbers that belong to strategies, not candidates.
pub const STRATEGY_STREAMS: u32 = 1 << 31;

const _: () = assert!(
    crate::spec::limits::MAX_CANDIDATES <= STRATEGY_STREAMS,
    "candidate streams would reach the strategies' stream space"
);

/// The stream of candidate `candidate` of round `round`.
pub fn candidate_stream(round: u32, candidate: u32) -> u64 {
    (u64::from(round) << 32) | u64::from(candidate)
}

/// The stream a restart in round `round` draws its fresh gait from.
pub fn restart_stream(round: u32) -> u64 {
    (u64::from(round) << 32) | u64::from(STRATEGY_STREAMS)
}

/// The stream a robust run's round `round` draws its conditions from.
pub fn conditions_stream(round: u32) -> u64 {
    (u64::from(round) << 32) | u64::from(STRATEGY_STREAMS + 1)
}

/// Stream `stream` of the run seed `seed`.
pub fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

impl Climber {
    fn rng(&self, stream: u64) -> ChaCha8Rng {
        rng(self.seed, stream)
    }

    /// Each gait parameter's bounds, in [`Gait::to_vector`]'s order, and whether it wraps
    /// round them (a phase) rather than being clamped.
    pub fn ranges(&self) -> Vec<([f64; 2], bool)> {
        let joints = self.bounds.joints.len();
        (0..1 + 3 * joints)
            .map(|i| {
                let (kind, range) = self.parameter(i, joints);
                (range, kind == Kind::Phase)
            })
            .collect()
    }

    /// `P_best ~ U(P_min, P_max)`.
    pub fn initial(&self) -> Gait {
        self.bounds.sample(&mut self.rng(candidate_stream(0, 0)))
    }

    /// A fresh gait drawn uniformly from the bounds for a restart in round `round`, from the
    /// strategies' stream space.
    pub fn fresh(&self, round: u32) -> Gait {
        self.bounds.sample(&mut self.rng(restart_stream(round)))
    }

    /// Candidate `candidate` (from 0) of round `round` (from 1), around `best`, at the run's
    /// mutation scale.
    pub fn candidate(&self, best: &Gait, round: u32, candidate: u32) -> Gait {
        self.candidate_at(self.scale, best, round, candidate)
    }

    /// Candidate `candidate` of round `round` around `best`, at mutation scale `scale`.
    pub fn candidate_at(&self, scale: f64, best: &Gait, round: u32, candidate: u32) -> Gait {
        let mut rng = self.rng(candidate_stream(round, candidate));
        let joints = self.bounds.joints.len();
        let mut vector = best.to_vector();
        for (i, x) in vector.iter_mut().enumerate() {
            let (kind, [lo, hi]) = self.parameter(i, joints);
            // Draw the same numbers whatever the rule decides, so that streams stay aligned.
            let unit: f64 = rng.random_range(-1.0..=1.0);
            let chance: f64 = rng.random();
            let step = match self.mutation {
                Mutation::Paper => scale * x.abs() * unit,
                Mutation::SeedCode { rate } if chance < rate => match kind {
                    Kind::Phase => scale * PI * unit,
                    Kind::Omega => scale * (hi - lo) * unit,
                    Kind::Amplitude | Kind::Offset => scale * x.abs() * unit,
                },
                Mutation::SeedCode { .. } => 0.0,
            };
            *x = if kind == Kind::Phase && hi > lo {
                lo + (*x + step - lo).rem_euclid(hi - lo)
            } else {
                (*x + step).clamp(lo, hi)
            };
        }
        Gait::from_vector(&vector, joints).expect("a vector of the bounds' shape")
    }

    fn parameter(&self, i: usize, joints: usize) -> (Kind, [f64; 2]) {
        if i == 0 {
            return (Kind::Omega, self.bounds.omega);
        }
        let joint = &self.bounds.joints[(i - 1) % joints];
        match (i - 1) / joints {
            0 => (Kind::Amplitude, joint.amplitude),
            1 => (Kind::Phase, joint.phase),
            _ => (Kind::Offset, joint.offset),
        }
    }
}

/// The index of the best valid fitness among `fitness` (ties go to the lowest index), if it
/// beats `best`. A NaN is no fitness: it neither wins nor blocks a later candidate.
pub fn select(best: f64, fitness: &[Option<f64>]) -> Option<usize> {
    let mut winner: Option<(usize, f64)> = None;
    for (i, f) in fitness.iter().enumerate() {
        if let Some(f) = *f
            && !f.is_nan()
            && winner.is_none_or(|(_, w)| f > w)
        {
            winner = Some((i, f));
        }
    }
    winner.filter(|(_, f)| *f > best).map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;
    use trot_worker::{RobotBundle, RobotModel};

    fn climber(mutation: Mutation) -> Climber {
        let model = RobotModel::build(&RobotBundle::builtin().unwrap()).unwrap();
        Climber {
            bounds: model.bounds,
            mutation,
            scale: 0.5,
            seed: 42,
        }
    }

    #[test]
    fn candidates_depend_only_on_seed_round_and_index() {
        let c = climber(Mutation::Paper);
        let best = c.initial();
        assert_eq!(c.candidate(&best, 3, 1), c.candidate(&best, 3, 1));
        assert_ne!(c.candidate(&best, 3, 1), c.candidate(&best, 3, 2));
        assert_ne!(c.candidate(&best, 3, 1), c.candidate(&best, 4, 1));
        assert_eq!(c.initial(), climber(Mutation::Paper).initial());
    }

    #[test]
    fn candidates_stay_in_bounds_and_phases_wrap() {
        for mutation in [Mutation::Paper, Mutation::SeedCode { rate: 0.9 }] {
            let c = climber(mutation);
            let mut best = c.initial();
            for round in 1..200 {
                best = c.candidate(&best, round, 0);
                c.bounds.check(&best).unwrap();
            }
        }
    }

    /// One parameter's move from a best gait to a candidate.
    struct Step {
        kind: Kind,
        /// The parameter in the best gait, and its bounds.
        from: f64,
        bounds: [f64; 2],
        /// How far it moved; a phase the short way round its range.
        by: f64,
    }

    fn steps(c: &Climber, best: &Gait, next: &Gait) -> Vec<Step> {
        let joints = c.bounds.joints.len();
        let next = next.to_vector();
        best.to_vector()
            .into_iter()
            .zip(next)
            .enumerate()
            .map(|(i, (from, to))| {
                let (kind, bounds) = c.parameter(i, joints);
                let period = bounds[1] - bounds[0];
                let mut by = to - from;
                if kind == Kind::Phase && by.abs() > period / 2.0 {
                    by -= period.copysign(by);
                }
                Step {
                    kind,
                    from,
                    bounds,
                    by,
                }
            })
            .collect()
    }

    /// Candidates of round 1 around one best gait, with a scale small enough that no phase
    /// step reaches half its range (so that its wrapped step is unambiguous).
    fn candidates(mutation: Mutation, count: u32) -> (Climber, Vec<Vec<Step>>) {
        let c = Climber {
            scale: 0.1,
            ..climber(mutation)
        };
        let best = c.initial();
        let moves = (0..count)
            .map(|k| steps(&c, &best, &c.candidate(&best, 1, k)))
            .collect();
        (c, moves)
    }

    /// Rounding in `from + step - from`.
    const ROUNDING: f64 = 1e-12;

    #[test]
    fn the_paper_rule_moves_every_parameter_relatively() {
        let (c, moves) = candidates(Mutation::Paper, 200);
        let mut widest = vec![0.0_f64; moves[0].len()];
        for candidate in &moves {
            for (i, step) in candidate.iter().enumerate() {
                let limit = c.scale * step.from.abs();
                assert_ne!(step.by, 0.0, "parameter {i} = {} did not move", step.from);
                assert!(
                    step.by.abs() <= limit + ROUNDING,
                    "parameter {i} = {} moved by {}, more than eps * |x| = {limit}",
                    step.from,
                    step.by
                );
                widest[i] = widest[i].max(step.by.abs() / limit);
            }
        }
        for (i, widest) in widest.iter().enumerate() {
            assert!(
                *widest > 0.9,
                "parameter {i} never moved by more than {widest} x eps * |x|: its steps do not \
                 span U(-eps * |x|, +eps * |x|)"
            );
        }
    }

    #[test]
    fn the_seed_code_rule_moves_a_parameter_at_its_rate_within_its_kind_s_range() {
        let rate = 0.25;
        let (c, moves) = candidates(Mutation::SeedCode { rate }, 400);
        let mut widest = vec![0.0_f64; moves[0].len()];
        let mut moved = 0;
        for candidate in &moves {
            for (i, step) in candidate.iter().enumerate() {
                if step.by == 0.0 {
                    continue;
                }
                moved += 1;
                let [lo, hi] = step.bounds;
                let limit = c.scale
                    * match step.kind {
                        Kind::Phase => PI,
                        Kind::Omega => hi - lo,
                        Kind::Amplitude | Kind::Offset => step.from.abs(),
                    };
                assert!(
                    step.by.abs() <= limit + ROUNDING,
                    "parameter {i} = {} moved by {}, more than its kind allows ({limit})",
                    step.from,
                    step.by
                );
                widest[i] = widest[i].max(step.by.abs() / limit);
            }
        }
        let share = f64::from(moved) / (moves.len() * moves[0].len()) as f64;
        assert!(
            (share - rate).abs() < 0.03,
            "{share} of the parameters moved, at a rate of {rate}"
        );
        for (i, widest) in widest.iter().enumerate() {
            assert!(
                *widest > 0.8,
                "parameter {i} never moved by more than {widest} of its kind's range"
            );
        }
    }

    /// The paper's rule as published (docs/cluster.md, "The algorithm"): with a scale below 1,
    /// however many candidates follow one another, a parameter at 0 stays there and every
    /// other one keeps its sign, so trotbot's hip offsets never cross 0.
    #[test]
    fn the_paper_rule_never_moves_a_zero_nor_flips_a_sign() {
        let c = Climber {
            scale: 0.9,
            ..climber(Mutation::Paper)
        };
        let mut start = c.initial();
        start.offset[0] = -0.1;
        start.offset[1] = 0.1;
        start.offset[2] = 0.0;
        start.amplitude[0] = 0.0;
        start.phase[0] = 0.0;
        let signs = |g: &Gait| g.to_vector().iter().map(|x| x.signum()).collect::<Vec<_>>();
        let mut best = start.clone();
        for round in 1..500 {
            best = c.candidate(&best, round, 0);
            assert_eq!(signs(&best), signs(&start), "round {round}: {best:?}");
            assert_eq!(
                (best.offset[2], best.amplitude[0], best.phase[0]),
                (0.0, 0.0, 0.0)
            );
        }
        assert_ne!(best.offset[0], start.offset[0], "the offsets did move");
    }

    #[test]
    fn restart_streams_never_collide_with_candidate_streams() {
        let rounds = [0, 1, 2, 1000, u32::MAX - 1, u32::MAX];
        let candidates = [
            0,
            1,
            crate::spec::limits::MAX_CANDIDATES - 1,
            STRATEGY_STREAMS - 1,
        ];
        for r in rounds {
            for k in candidates {
                for other in rounds {
                    assert_ne!(
                        candidate_stream(r, k),
                        restart_stream(other),
                        "{r} {k} {other}"
                    );
                }
            }
            assert_eq!(
                restart_stream(r) >> 32,
                u64::from(r),
                "one restart stream per round"
            );
        }
        let c = climber(Mutation::Paper);
        assert_ne!(c.fresh(1), c.candidate(&c.initial(), 1, 0));
        assert_ne!(c.fresh(1), c.fresh(2));
        c.bounds.check(&c.fresh(7)).unwrap();
    }

    #[test]
    fn selection_is_greedy_and_ignores_failures() {
        assert_eq!(select(1.0, &[Some(0.5), Some(2.0), Some(2.0)]), Some(1));
        assert_eq!(select(3.0, &[Some(0.5), Some(2.0)]), None);
        assert_eq!(select(0.0, &[None, Some(0.1)]), Some(1));
        assert_eq!(select(0.0, &[None]), None);
        assert_eq!(select(0.0, &[Some(f64::NAN), Some(0.1)]), Some(1));
        assert_eq!(select(0.0, &[Some(f64::NAN)]), None);
    }
}
