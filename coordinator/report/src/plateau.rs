//! The plateau (issue 15, the paper's figure 4: "more testing is required to observe" it):
//! where a run's improvement per 1,000 evaluations falls below a threshold.
//!
//! Each seed's best-so-far curve (every round of the run, so one long run already holds the
//! whole curve of every shorter budget of its seed: the candidates of round r depend only on the
//! seed, r and the strategy's state, so a 5,000-evaluation run is the first half of a
//! 10,000-evaluation one) is fitted by least squares with the saturating exponential
//! `f(n) = a - b exp(-n / tau)`: `a` the asymptote, `b` what is left to gain from n = 0, `tau`
//! the scale in evaluations. For a fixed `tau` the fit is linear in (a, b) and solved in closed
//! form; `tau` is searched on a log grid and refined by golden sections, so no optimiser crate
//! is needed. The fitted gain per 1,000 evaluations, `1000 b / tau exp(-n / tau)`, falls to the
//! threshold at `n* = tau ln(1000 b / (tau T))`: that is the seed's plateau. The threshold T is
//! a fraction (5% by default, `--plateau-threshold`) of the seed's final distance, so that it
//! scales with the robot. A seed whose n* lies beyond its budget has not plateaued within it;
//! the plateau is stated as the mean over the seeds that reached it with the 95% Student t
//! interval, beside how many did. The observed gain over the last 1,000 evaluations of each
//! run is given too, a check on the fit that assumes no model.

use super::data::{ConfigData, RunData};
use super::stats::Spread;
use serde::Serialize;

/// The default threshold: improvement per 1,000 evaluations below 5% of the final distance.
pub const DEFAULT_THRESHOLD: f64 = 0.05;

/// Improvement is measured per this many evaluations.
pub const PER: f64 = 1000.0;

/// A fitted saturating exponential `a - b exp(-n / tau)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Saturating {
    pub asymptote: f64,
    pub gain: f64,
    pub tau: f64,
    /// Share of the curve's variance the fit explains (1 for a flat curve fitted exactly).
    pub r2: f64,
}

impl Saturating {
    pub fn at(&self, n: f64) -> f64 {
        self.asymptote - self.gain * (-n / self.tau).exp()
    }

    /// The fitted improvement per [`PER`] evaluations at `n`.
    pub fn slope_per_thousand(&self, n: f64) -> f64 {
        PER * self.gain / self.tau * (-n / self.tau).exp()
    }

    /// Where the fitted improvement per [`PER`] evaluations falls to `threshold` (m), at the
    /// earliest `from`; none for a threshold that is not positive.
    pub fn falls_below(&self, threshold: f64, from: f64) -> Option<f64> {
        if threshold.is_nan() || threshold <= 0.0 {
            return None;
        }
        let start = PER * self.gain / self.tau;
        if start <= threshold {
            return Some(from);
        }
        Some((self.tau * (start / threshold).ln()).max(from))
    }
}

/// The least-squares saturating exponential through `points` (evaluations, distance); none
/// with fewer than three points or a non-finite value.
pub fn fit(points: &[(f64, f64)]) -> Option<Saturating> {
    if points.len() < 3 || points.iter().any(|(x, y)| !x.is_finite() || !y.is_finite()) {
        return None;
    }
    let first = points.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
    let last = points.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
    let span = (last - first).max(1.0);
    // tau from a 200th of the span to 20 spans, log-spaced; then golden sections around the
    // best grid point.
    const GRID: usize = 120;
    let (low, high) = ((span / 200.0).ln(), (span * 20.0).ln());
    let at = |k: usize| low + (high - low) * k as f64 / (GRID - 1) as f64;
    let error = |log_tau: f64| linear_for(points, log_tau.exp()).1;
    let best = (0..GRID)
        .min_by(|&i, &j| error(at(i)).total_cmp(&error(at(j))))
        .expect("a grid");
    let (mut lo, mut hi) = (at(best.saturating_sub(1)), at((best + 1).min(GRID - 1)));
    let golden = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..60 {
        let (m1, m2) = (hi - golden * (hi - lo), lo + golden * (hi - lo));
        if error(m1) <= error(m2) {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    let tau = ((lo + hi) / 2.0).exp();
    let ((asymptote, gain), sse) = linear_for(points, tau);
    let mean = points.iter().map(|p| p.1).sum::<f64>() / points.len() as f64;
    let total: f64 = points.iter().map(|p| (p.1 - mean).powi(2)).sum();
    Some(Saturating {
        asymptote,
        gain,
        tau,
        r2: if total > 0.0 { 1.0 - sse / total } else { 1.0 },
    })
}

/// For a fixed `tau`: the least-squares (a, b) of `y = a - b x`, `x = exp(-n / tau)`, with b
/// held at 0 or above (a curve that never falls), and the sum of squared errors.
fn linear_for(points: &[(f64, f64)], tau: f64) -> ((f64, f64), f64) {
    let n = points.len() as f64;
    let xs = || points.iter().map(|(e, _)| (-e / tau).exp());
    let mean_x = xs().sum::<f64>() / n;
    let mean_y = points.iter().map(|p| p.1).sum::<f64>() / n;
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for (x, (_, y)) in xs().zip(points) {
        sxx += (x - mean_x).powi(2);
        sxy += (x - mean_x) * (y - mean_y);
    }
    let gain = if sxx > 0.0 {
        (-sxy / sxx).max(0.0)
    } else {
        0.0
    };
    let asymptote = mean_y + gain * mean_x;
    let sse = xs()
        .zip(points)
        .map(|(x, (_, y))| (y - (asymptote - gain * x)).powi(2))
        .sum();
    ((asymptote, gain), sse)
}

/// One seed's plateau.
#[derive(Debug, Clone, Serialize)]
pub struct SeedPlateau {
    pub seed_index: u32,
    pub fit: Saturating,
    /// The threshold in metres per 1,000 evaluations.
    pub threshold_m: f64,
    /// Where the fitted gain falls below the threshold, if within the run's budget.
    pub plateau_evaluations: Option<f64>,
    /// Where the fit puts it beyond the budget (extrapolated), if it does.
    pub beyond_budget_evaluations: Option<f64>,
    /// The observed gain over the run's last 1,000 evaluations (m); none for a shorter run.
    pub last_thousand_gain_m: Option<f64>,
}

/// A configuration's plateau over its seeds.
#[derive(Debug, Clone, Serialize)]
pub struct Plateau {
    /// The threshold as a fraction of each seed's final distance, per 1,000 evaluations.
    pub threshold: f64,
    /// Evaluations of the configuration's budget (its initial gait's included).
    pub budget: u64,
    pub seeds: Vec<SeedPlateau>,
    /// The plateau over the seeds that reached it within the budget.
    pub evaluations: Option<Spread>,
    /// The fitted asymptote (m) over every fitted seed.
    pub asymptote_m: Option<Spread>,
    /// The observed gain over the last 1,000 evaluations (m), over the seeds long enough.
    pub last_thousand_gain_m: Option<Spread>,
}

impl Plateau {
    /// Seeds that plateaued within the budget, of those fitted.
    pub fn reached(&self) -> (usize, usize) {
        let reached = self
            .seeds
            .iter()
            .filter(|s| s.plateau_evaluations.is_some())
            .count();
        (reached, self.seeds.len())
    }
}

/// The run's best-so-far curve as (evaluations, distance), finite points only.
pub fn curve(run: &RunData) -> Vec<(f64, f64)> {
    run.rounds
        .iter()
        .map(|r| (r.evaluations as f64, r.best_so_far))
        .filter(|(_, y)| y.is_finite())
        .collect()
}

/// The plateau of `config`'s successful seeds at `threshold` (a fraction of each seed's final
/// distance); none when no seed could be fitted.
pub fn of(config: &ConfigData, threshold: f64) -> Option<Plateau> {
    let mut budget = 0;
    let seeds: Vec<SeedPlateau> = config
        .runs
        .iter()
        .filter(|r| r.succeeded())
        .filter_map(|run| {
            let points = curve(run);
            let fit = fit(&points)?;
            let (first, last) = (points.first()?.0, points.last()?.0);
            budget = budget.max(last as u64);
            let threshold_m = threshold * run.final_fitness.abs();
            let at = fit.falls_below(threshold_m, first);
            let last_thousand_gain_m = points
                .iter()
                .rev()
                .find(|(n, _)| *n <= last - PER)
                .map(|(_, y)| points.last().map_or(0.0, |p| p.1) - y);
            Some(SeedPlateau {
                seed_index: run.seed_index,
                fit,
                threshold_m,
                plateau_evaluations: at.filter(|n| *n <= last),
                beyond_budget_evaluations: at.filter(|n| *n > last),
                last_thousand_gain_m,
            })
        })
        .collect();
    if seeds.is_empty() {
        return None;
    }
    let values = |f: &dyn Fn(&SeedPlateau) -> Option<f64>| {
        Spread::of(&seeds.iter().filter_map(f).collect::<Vec<_>>())
    };
    Some(Plateau {
        threshold,
        budget,
        evaluations: values(&|s| s.plateau_evaluations),
        asymptote_m: values(&|s| Some(s.fit.asymptote)),
        last_thousand_gain_m: values(&|s| s.last_thousand_gain_m),
        seeds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn saturating(a: f64, b: f64, tau: f64, to: u64) -> Vec<(f64, f64)> {
        (1..=to)
            .map(|n| (n as f64, a - b * (-(n as f64) / tau).exp()))
            .collect()
    }

    #[test]
    fn a_saturating_curve_is_fitted_back_to_its_parameters() {
        let fit = fit(&saturating(2.0, 1.5, 800.0, 5000)).unwrap();
        assert!((fit.asymptote - 2.0).abs() < 1e-6, "{fit:?}");
        assert!((fit.gain - 1.5).abs() < 1e-6, "{fit:?}");
        assert!((fit.tau - 800.0).abs() < 1e-3, "{fit:?}");
        assert!(fit.r2 > 0.999_999);
    }

    #[test]
    fn the_plateau_is_where_the_gain_per_thousand_falls_to_the_threshold() {
        // f = 2 - 1.5 exp(-n / 800): the gain per 1,000 evaluations is
        // 1000 * 1.5 / 800 * exp(-n / 800) = 0.1 m (5% of 2 m) at n = 800 ln(18.75).
        let expected = 800.0 * (1000.0 * 1.5 / 800.0 / 0.1f64).ln();
        let fit = fit(&saturating(2.0, 1.5, 800.0, 10_000)).unwrap();
        let at = fit.falls_below(0.1, 1.0).unwrap();
        assert!((at - expected).abs() < 1.0, "{at} vs {expected}");
        assert!((fit.slope_per_thousand(at) - 0.1).abs() < 1e-9);
        // Already flat: below the threshold from the start.
        assert_eq!(fit.falls_below(10.0, 1.0), Some(1.0));
        assert_eq!(fit.falls_below(0.0, 1.0), None);
    }

    #[test]
    fn a_flat_or_short_curve_is_handled() {
        let flat: Vec<(f64, f64)> = (1..=50).map(|n| (n as f64, 1.25)).collect();
        let fit = fit(&flat).unwrap();
        assert_eq!((fit.asymptote, fit.gain, fit.r2), (1.25, 0.0, 1.0));
        assert_eq!(super::fit(&flat[..2]), None);
        assert_eq!(super::fit(&[(1.0, 1.0), (2.0, f64::NAN), (3.0, 2.0)]), None);
    }

    #[test]
    fn a_step_curve_like_a_climb_s_is_fitted_near_its_shape() {
        // A best-so-far that improves in steps along 2 - 1.5 exp(-n / 500), noise-free.
        let points: Vec<(f64, f64)> = (1..=5000)
            .map(|n| {
                let smooth = 2.0 - 1.5 * (-(n as f64) / 500.0).exp();
                (n as f64, (smooth * 50.0).floor() / 50.0)
            })
            .collect();
        let fit = fit(&points).unwrap();
        assert!((fit.asymptote - 2.0).abs() < 0.03, "{fit:?}");
        assert!((fit.tau - 500.0).abs() < 50.0, "{fit:?}");
    }
}
