//! Noisy fitness: the champion re-evaluated (RunSpec.champion_reevaluations).
//!
//! On a physical robot or a noisy simulator one episode's distance is a sample, and greedy
//! selection keeps whichever gait was luckiest once. With `k` re-evaluations, each round
//! after round 0 evaluates the champion (the run's best gait) `k` more times beside its
//! candidates; its fitness for selection is the mean of all its evaluations since it became
//! champion, the one that made it champion included, and a challenger replaces it only if its
//! fitness beats that mean ([`crate::search::climb::select`] against [`Champion::mean`]). A failed or
//! NaN re-evaluation is no fitness and leaves the mean as it is.
//!
//! The mean is folded in from the stored `(mean, evaluations)` alone, in candidate order, so a
//! run resumed from its last committed round (which stores both) goes on bit for bit.

/// The champion's fitness for selection: its mean over its evaluations as champion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Champion {
    pub mean: f64,
    /// Its evaluations since it became champion, the first included.
    pub evaluations: u32,
}

impl Champion {
    /// A gait that has just become champion with `fitness`.
    pub fn new(fitness: f64) -> Champion {
        Champion {
            mean: fitness,
            evaluations: 1,
        }
    }

    /// Folds in a round's re-evaluations, in candidate order (None or NaN: failed, skipped).
    pub fn reevaluated(&mut self, fitness: &[Option<f64>]) {
        for value in fitness.iter().flatten().filter(|f| !f.is_nan()) {
            let evaluations = self.evaluations + 1;
            self.mean += (value - self.mean) / f64::from(evaluations);
            self.evaluations = evaluations;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::search::climb::select;

    #[test]
    fn the_mean_counts_every_valid_evaluation_since_it_became_champion() {
        let mut champion = Champion::new(1.0);
        champion.reevaluated(&[Some(2.0), None, Some(f64::NAN), Some(3.0)]);
        assert_eq!(
            champion,
            Champion {
                mean: 2.0,
                evaluations: 3
            }
        );
        champion.reevaluated(&[]);
        assert_eq!(champion.evaluations, 3);
    }

    #[test]
    fn a_lucky_challenger_that_beats_the_champion_s_single_value_but_not_its_mean_is_refused() {
        // Unlucky once (0.5), the champion walks about 0.87 m on average.
        let mut champion = Champion::new(0.5);
        champion.reevaluated(&[Some(1.0), Some(1.1)]);
        let challengers = [Some(0.7), Some(0.6)];
        assert_eq!(
            select(0.5, &challengers),
            Some(0),
            "its single value is beaten"
        );
        assert_eq!(
            select(champion.mean, &challengers),
            None,
            "but not its mean"
        );
        assert_eq!(select(champion.mean, &[Some(0.7), Some(0.9)]), Some(1));
    }
}
