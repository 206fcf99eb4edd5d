//! CMA-ES: the covariance matrix adaptation evolution strategy, lambda = the run's candidates
//! per round, searching the gait's parameters in normalised space.
//!
//! The algorithm is the one of Nikolaus Hansen, "The CMA Evolution Strategy: A Tutorial"
//! (arXiv:1604.00772, 2016), with positive weights only (its "original" recombination, no
//! active update): mu = floor(lambda / 2) parents, the log weights
//! `w_i ∝ ln((lambda + 1) / 2) - ln i` normalised to sum 1, and the tutorial's default
//! learning rates (its Table 1): `c_sigma`, `d_sigma`, `c_c`, `c_1`, `c_mu` with
//! `alpha_cov = 2` and `c_m = 1` ([`Parameters`]). Each round is one generation: sample
//! `x_k = m + sigma * B D z_k`, rank by fitness (higher is better: the distance walked; a
//! failed or NaN candidate ranks last), move the mean to the weighted mean of the best mu,
//! update both evolution paths (with the `h_sigma` stall of the tutorial's eq. 45), the
//! covariance (rank-one and rank-mu, eq. 47) and the step size (cumulative step-size
//! adaptation, eq. 44). A round in which every candidate failed teaches it nothing.
//!
//! The search space: each of the gait's `n` parameters (omega, then each joint's amplitudes,
//! phases and offsets, as [`Gait::to_vector`] orders them) mapped from its bounds `[lo, hi]`
//! to `[0, 1]`, so that the covariance starts isotropic in units of each parameter's range. It
//! starts at the run's initial gait (the mean) with `sigma = mutation_scale` and `C = I`. The
//! distribution lives in unbounded space; a sample outside `[0, 1]` is clamped into it before
//! it becomes a candidate (a phase wraps round its range instead), and the distribution learns
//! from the sample as drawn: CMA-ES optimises `f(clamp(x))`, a function on all of R^n, so its
//! update rules hold unchanged. The step size is kept within [[`MIN_SIGMA`], [`MAX_SIGMA`]].
//!
//! Determinism: candidate `k` of round `r` draws its `N(0, I)` vector (Box-Muller, pairs of
//! uniform draws) only from its own stream `(r << 32) | k` of the run's seed
//! ([`crate::search::climb`]), so a candidate depends on the seed, the round, its index and the state
//! alone, never on how many candidates the round has. The eigendecomposition `C = B D^2 B^T`
//! (nalgebra's `SymmetricEigen`) is recomputed every round from the stored matrix (n is about
//! 25, a few microseconds), so the state ([`CmaState`]: mean, sigma, C row-major, both paths,
//! the generation) is all there is, and a resumed run goes on bit for bit. Should `C` lose its
//! positive definiteness to rounding, or its condition number pass [`MAX_CONDITION`], it starts
//! again at the identity with both paths at zero (as reference implementations do).
//!
//! Why not the `cmaes` crate (0.2): it drives the evaluations itself (its objective is a
//! closure it calls), draws its own random numbers from its own generator, and keeps its state
//! private, so it fits neither the ask-by-round shape, nor the run's streams, nor a state
//! stored per round.

use super::{Parent, StateError, Strategy};
use crate::search::climb::{self, Climber};
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand::RngExt;
use std::f64::consts::PI;
use trot_proto::strategy_state::State;
use trot_proto::{CmaState, StrategyState};
use trot_worker::Gait;

/// The smallest step size: below it a sample no longer differs measurably from the mean.
pub const MIN_SIGMA: f64 = 1e-12;
/// The largest step size, in units of the parameters' ranges (the spec's largest scale).
pub const MAX_SIGMA: f64 = crate::spec::limits::MAX_MUTATION_SCALE;
/// The covariance's largest condition number before it starts again at the identity.
pub const MAX_CONDITION: f64 = 1e14;

/// The weights and learning rates for `n` dimensions and `lambda` samples (Hansen 2016,
/// Table 1, positive weights).
#[derive(Debug, Clone, PartialEq)]
pub struct Parameters {
    /// The recombination weights of the best mu samples, summing to 1.
    pub weights: Vec<f64>,
    pub mu_eff: f64,
    pub c_sigma: f64,
    pub d_sigma: f64,
    pub c_c: f64,
    pub c_1: f64,
    pub c_mu: f64,
    /// `E ||N(0, I)||`.
    pub chi_n: f64,
}

impl Parameters {
    /// mu = floor(lambda / 2), at least 1 (lambda = 1 is computed, though it selects nothing:
    /// [`crate::spec::check`] refuses it for a run).
    pub fn new(n: usize, lambda: usize) -> Parameters {
        let mu = (lambda / 2).max(1);
        let raw: Vec<f64> = (1..=mu)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln())
            .collect();
        let sum: f64 = raw.iter().sum();
        // lambda = 1: the one log weight is ln 1 - ln 1 = 0; its parent weighs 1.
        let weights: Vec<f64> = if sum > 0.0 {
            raw.iter().map(|w| w / sum).collect()
        } else {
            vec![1.0 / mu as f64; mu]
        };
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let n = n as f64;
        let c_sigma = (mu_eff + 2.0) / (n + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (n + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / n) / (n + 4.0 + 2.0 * mu_eff / n);
        let alpha_cov = 2.0;
        let c_1 = alpha_cov / ((n + 1.3).powi(2) + mu_eff);
        let c_mu = (1.0 - c_1).min(
            alpha_cov * (mu_eff - 2.0 + 1.0 / mu_eff)
                / ((n + 2.0).powi(2) + alpha_cov * mu_eff / 2.0),
        );
        let chi_n = n.sqrt() * (1.0 - 1.0 / (4.0 * n) + 1.0 / (21.0 * n * n));
        Parameters {
            weights,
            mu_eff,
            c_sigma,
            d_sigma,
            c_c,
            c_1,
            c_mu,
            chi_n,
        }
    }
}

/// The search distribution, what [`CmaState`] stores.
#[derive(Debug, Clone, PartialEq)]
pub struct Distribution {
    pub mean: DVector<f64>,
    pub sigma: f64,
    pub covariance: DMatrix<f64>,
    pub path_sigma: DVector<f64>,
    pub path_c: DVector<f64>,
    pub generation: u32,
}

impl Distribution {
    /// A new search at `mean` with step size `sigma` and `C = I`.
    pub fn start(mean: DVector<f64>, sigma: f64) -> Distribution {
        let n = mean.len();
        Distribution {
            mean,
            sigma: sigma.clamp(MIN_SIGMA, MAX_SIGMA),
            covariance: DMatrix::identity(n, n),
            path_sigma: DVector::zeros(n),
            path_c: DVector::zeros(n),
            generation: 0,
        }
    }

    pub fn to_proto(&self) -> CmaState {
        let n = self.mean.len();
        CmaState {
            mean: self.mean.iter().copied().collect(),
            sigma: self.sigma,
            // nalgebra is column-major; C is symmetric, but the wire says row-major.
            covariance: (0..n)
                .flat_map(|i| (0..n).map(move |j| (i, j)))
                .map(|(i, j)| self.covariance[(i, j)])
                .collect(),
            path_sigma: self.path_sigma.iter().copied().collect(),
            path_c: self.path_c.iter().copied().collect(),
            generation: self.generation,
        }
    }

    /// The distribution `state` stores, for `n` parameters; refused if it is of another size
    /// or holds a value that is not finite (or a step size that is not positive).
    pub fn from_proto(state: &CmaState, n: usize) -> Result<Distribution, StateError> {
        let malformed = |why: String| Err(StateError::Malformed(why));
        for (field, len, want) in [
            ("mean", state.mean.len(), n),
            ("covariance", state.covariance.len(), n * n),
            ("path_sigma", state.path_sigma.len(), n),
            ("path_c", state.path_c.len(), n),
        ] {
            if len != want {
                return malformed(format!(
                    "{field} has {len} values; the robot's gait needs {want}"
                ));
            }
        }
        let bad = state
            .mean
            .iter()
            .chain(&state.covariance)
            .chain(&state.path_sigma)
            .chain(&state.path_c)
            .find(|v| !v.is_finite());
        if let Some(bad) = bad {
            return malformed(format!("it holds {bad}, not a finite number"));
        }
        if !(state.sigma.is_finite() && state.sigma > 0.0) {
            return malformed(format!("sigma = {}: not a positive number", state.sigma));
        }
        Ok(Distribution {
            mean: DVector::from_column_slice(&state.mean),
            sigma: state.sigma,
            covariance: DMatrix::from_row_slice(n, n, &state.covariance),
            path_sigma: DVector::from_column_slice(&state.path_sigma),
            path_c: DVector::from_column_slice(&state.path_c),
            generation: state.generation,
        })
    }
}

/// CMA-ES over R^n by rounds: asked for a round's sample vectors, told their fitness
/// (maximised).
#[derive(Debug, Clone)]
pub struct Cma {
    seed: u64,
    distribution: Distribution,
    /// The last round asked: `B` and `D` of its covariance and its steps `y_k = B D z_k`.
    asked: Option<Asked>,
}

#[derive(Debug, Clone)]
struct Asked {
    basis: DMatrix<f64>,
    scales: DVector<f64>,
    steps: Vec<DVector<f64>>,
}

impl Cma {
    pub fn new(seed: u64, distribution: Distribution) -> Cma {
        Cma {
            seed,
            distribution,
            asked: None,
        }
    }

    pub fn distribution(&self) -> &Distribution {
        &self.distribution
    }

    /// The `count` samples of round `round`: sample `k` from its own stream.
    pub fn ask(&mut self, round: u32, count: u32) -> Vec<DVector<f64>> {
        let (basis, scales) = self.decompose();
        let n = self.distribution.mean.len();
        let steps: Vec<DVector<f64>> = (0..count)
            .map(|k| {
                let z = normal(self.seed, climb::candidate_stream(round, k), n);
                &basis * z.component_mul(&scales)
            })
            .collect();
        let samples = steps
            .iter()
            .map(|y| &self.distribution.mean + self.distribution.sigma * y)
            .collect();
        self.asked = Some(Asked {
            basis,
            scales,
            steps,
        });
        samples
    }

    /// The fitness of the last round's samples, in their order (None: failed).
    pub fn tell(&mut self, fitness: &[Option<f64>]) {
        let Some(Asked {
            basis,
            scales,
            steps,
        }) = self.asked.take()
        else {
            return;
        };
        let valid = |i: usize| fitness.get(i).copied().flatten().filter(|f| !f.is_nan());
        if (0..steps.len()).all(|i| valid(i).is_none()) {
            return;
        }
        let mut order: Vec<usize> = (0..steps.len()).collect();
        // Best first; failures last; ties in index order (the sort is stable).
        order.sort_by(|&a, &b| match (valid(a), valid(b)) {
            (Some(a), Some(b)) => b.total_cmp(&a),
            (Some(_), None) => std::cmp::Ordering::Less,
            (None, Some(_)) => std::cmp::Ordering::Greater,
            (None, None) => std::cmp::Ordering::Equal,
        });
        let d = &mut self.distribution;
        let n = d.mean.len();
        let p = Parameters::new(n, steps.len());
        let mut y_w = DVector::zeros(n);
        for (w, &i) in p.weights.iter().zip(&order) {
            y_w += *w * &steps[i];
        }
        // c_m = 1.
        d.mean += d.sigma * &y_w;
        let inverse_sqrt =
            &basis * DMatrix::from_diagonal(&scales.map(|s| 1.0 / s)) * basis.transpose();
        let c_s = p.c_sigma;
        d.path_sigma = (1.0 - c_s) * &d.path_sigma
            + (c_s * (2.0 - c_s) * p.mu_eff).sqrt() * (inverse_sqrt * &y_w);
        d.generation = d.generation.saturating_add(1);
        let norm = d.path_sigma.norm();
        let unbiased = (1.0 - (1.0 - c_s).powf(2.0 * f64::from(d.generation))).sqrt();
        let h_sigma = norm / unbiased < (1.4 + 2.0 / (n as f64 + 1.0)) * p.chi_n;
        let c_c = p.c_c;
        d.path_c *= 1.0 - c_c;
        if h_sigma {
            d.path_c += (c_c * (2.0 - c_c) * p.mu_eff).sqrt() * &y_w;
        }
        let delta = if h_sigma { 0.0 } else { c_c * (2.0 - c_c) };
        let mut rank_mu = DMatrix::zeros(n, n);
        for (w, &i) in p.weights.iter().zip(&order) {
            rank_mu += *w * &steps[i] * steps[i].transpose();
        }
        let keep = 1.0 + p.c_1 * delta - p.c_1 - p.c_mu;
        let c = keep * &d.covariance + p.c_1 * &d.path_c * d.path_c.transpose() + p.c_mu * rank_mu;
        // Exactly symmetric, whatever the rounding.
        d.covariance = (&c + c.transpose()) * 0.5;
        d.sigma = (d.sigma * ((c_s / p.d_sigma) * (norm / p.chi_n - 1.0)).exp())
            .clamp(MIN_SIGMA, MAX_SIGMA);
    }

    /// `B` and `D` of `C = B D^2 B^T`; a covariance that lost its positive definiteness or is
    /// too ill-conditioned starts again at the identity, both paths at zero.
    fn decompose(&mut self) -> (DMatrix<f64>, DVector<f64>) {
        let d = &mut self.distribution;
        let n = d.mean.len();
        let eigen = SymmetricEigen::try_new(d.covariance.clone(), f64::EPSILON, 100 * n.max(1));
        if let Some(eigen) = eigen {
            let (lo, hi) = eigen
                .eigenvalues
                .iter()
                .fold((f64::INFINITY, 0.0_f64), |(lo, hi), v| {
                    (lo.min(*v), hi.max(*v))
                });
            let finite = eigen.eigenvalues.iter().all(|v| v.is_finite());
            if finite && lo > 0.0 && hi / lo <= MAX_CONDITION {
                return (eigen.eigenvectors, eigen.eigenvalues.map(f64::sqrt));
            }
        }
        d.covariance = DMatrix::identity(n, n);
        d.path_sigma = DVector::zeros(n);
        d.path_c = DVector::zeros(n);
        (DMatrix::identity(n, n), DVector::from_element(n, 1.0))
    }
}

/// `n` standard normal numbers from stream `stream` of `seed`, by Box-Muller.
fn normal(seed: u64, stream: u64, n: usize) -> DVector<f64> {
    let mut rng = climb::rng(seed, stream);
    let mut values = Vec::with_capacity(n + 1);
    while values.len() < n {
        // u1 in (0, 1], so that its logarithm is finite.
        let u1: f64 = 1.0 - rng.random::<f64>();
        let u2: f64 = rng.random();
        let radius = (-2.0 * u1.ln()).sqrt();
        values.push(radius * (2.0 * PI * u2).cos());
        values.push(radius * (2.0 * PI * u2).sin());
    }
    values.truncate(n);
    DVector::from_vec(values)
}

/// One gait parameter's place in the normalised space.
#[derive(Debug, Clone, Copy)]
struct Axis {
    lo: f64,
    hi: f64,
    /// A phase: it wraps round its range instead of being clamped.
    periodic: bool,
}

impl Axis {
    fn normalise(&self, x: f64) -> f64 {
        if self.hi > self.lo {
            (x - self.lo) / (self.hi - self.lo)
        } else {
            0.0
        }
    }

    /// The parameter of normalised value `u`, clamped (or wrapped) into the bounds.
    fn parameter(&self, u: f64) -> f64 {
        let u = if self.periodic {
            u.rem_euclid(1.0)
        } else {
            u.clamp(0.0, 1.0)
        };
        (self.lo + u * (self.hi - self.lo)).clamp(self.lo, self.hi)
    }
}

/// The strategy: CMA-ES on the gait's normalised parameters.
pub struct CmaEs {
    axes: Vec<Axis>,
    joints: usize,
    cma: Cma,
}

impl CmaEs {
    /// A new run's: the mean at `start`'s gait, sigma the spec's mutation scale.
    pub fn new(climber: Climber, start: Parent) -> CmaEs {
        let axes = axes(&climber);
        let mean = start
            .gait
            .to_vector()
            .iter()
            .zip(&axes)
            .map(|(x, axis)| axis.normalise(*x))
            .collect::<Vec<_>>();
        let distribution = Distribution::start(DVector::from_vec(mean), climber.scale);
        CmaEs::with(climber, axes, distribution)
    }

    /// A resumed run's, from its last committed round's state; refused if it does not fit the
    /// robot's gait.
    pub fn resume(climber: Climber, state: &CmaState) -> Result<CmaEs, StateError> {
        let axes = axes(&climber);
        let distribution = Distribution::from_proto(state, axes.len())?;
        Ok(CmaEs::with(climber, axes, distribution))
    }

    fn with(climber: Climber, axes: Vec<Axis>, distribution: Distribution) -> CmaEs {
        CmaEs {
            axes,
            joints: climber.bounds.joints.len(),
            cma: Cma::new(climber.seed, distribution),
        }
    }

    fn gait(&self, sample: &DVector<f64>) -> Gait {
        let vector: Vec<f64> = sample
            .iter()
            .zip(&self.axes)
            .map(|(u, axis)| axis.parameter(*u))
            .collect();
        Gait::from_vector(&vector, self.joints).expect("a vector of the bounds' shape")
    }
}

/// The normalised axes of the climber's gait parameters, in [`Gait::to_vector`]'s order.
fn axes(climber: &Climber) -> Vec<Axis> {
    climber
        .ranges()
        .into_iter()
        .map(|([lo, hi], periodic)| Axis { lo, hi, periodic })
        .collect()
}

impl Strategy for CmaEs {
    fn ask(&mut self, round: u32, count: u32) -> Vec<Gait> {
        let samples = self.cma.ask(round, count);
        samples.iter().map(|s| self.gait(s)).collect()
    }

    fn tell(&mut self, _candidates: &[Gait], fitness: &[Option<f64>]) {
        self.cma.tell(fitness);
    }

    fn state(&self) -> Option<StrategyState> {
        Some(StrategyState {
            state: Some(State::Cma(self.cma.distribution().to_proto())),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::*;
    use super::*;
    use prost::Message;

    fn sphere(x: &DVector<f64>) -> f64 {
        x.norm_squared()
    }

    fn rosenbrock(x: &DVector<f64>) -> f64 {
        (0..x.len() - 1)
            .map(|i| 100.0 * (x[i + 1] - x[i] * x[i]).powi(2) + (1.0 - x[i]).powi(2))
            .sum()
    }

    /// Minimises `f` for `rounds` rounds of `lambda` samples from `start`; answers the best
    /// value seen and the search as it ended.
    fn minimise(
        f: fn(&DVector<f64>) -> f64,
        start: DVector<f64>,
        sigma: f64,
        lambda: u32,
        rounds: u32,
    ) -> (f64, Cma) {
        let mut cma = Cma::new(7, Distribution::start(start, sigma));
        let mut best = f64::INFINITY;
        for round in 1..=rounds {
            let samples = cma.ask(round, lambda);
            let values: Vec<f64> = samples.iter().map(f).collect();
            best = values.iter().copied().fold(best, f64::min);
            let fitness: Vec<Option<f64>> = values.iter().map(|v| Some(-v)).collect();
            cma.tell(&fitness);
        }
        (best, cma)
    }

    #[test]
    fn the_parameters_are_the_tutorial_s_defaults() {
        // n = 10, lambda = 10: mu = 5, mu_eff ~ 3.17 (Hansen 2016, Table 1).
        let p = Parameters::new(10, 10);
        assert_eq!(p.weights.len(), 5);
        assert!((p.weights.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!(p.weights.windows(2).all(|w| w[0] > w[1]));
        assert!((p.mu_eff - 3.1672).abs() < 1e-3, "{}", p.mu_eff);
        assert!((p.c_sigma - (p.mu_eff + 2.0) / (15.0 + p.mu_eff)).abs() < 1e-15);
        assert!((p.c_1 - 2.0 / (11.3_f64.powi(2) + p.mu_eff)).abs() < 1e-15);
        assert!((p.chi_n - 3.0843).abs() < 1e-3, "{}", p.chi_n);
        // lambda = 2 and 1: one parent of weight 1, no rank-mu update.
        for lambda in [1, 2] {
            let p = Parameters::new(10, lambda);
            assert_eq!(p.weights, [1.0]);
            assert_eq!((p.mu_eff, p.c_mu), (1.0, 0.0));
        }
    }

    #[test]
    fn it_minimises_the_sphere_and_its_step_size_shrinks() {
        let (best, cma) = minimise(sphere, DVector::from_element(10, 1.0), 0.5, 10, 300);
        assert!(best < 1e-10, "sphere: {best}");
        let sigma = cma.distribution().sigma;
        assert!(sigma < 0.5e-3, "sigma {sigma} did not shrink");
    }

    #[test]
    fn it_minimises_rosenbrock_in_ten_dimensions() {
        let (best, _) = minimise(rosenbrock, DVector::zeros(10), 0.5, 10, 1500);
        assert!(best < 1e-8, "rosenbrock: {best}");
    }

    #[test]
    fn two_candidates_a_round_still_converge_and_one_does_not_fail() {
        let (best, _) = minimise(sphere, DVector::from_element(10, 1.0), 0.5, 2, 2000);
        assert!(best < 1e-6, "sphere with lambda = 2: {best}");
        let (best, cma) = minimise(sphere, DVector::from_element(10, 1.0), 0.5, 1, 50);
        assert!(best.is_finite());
        assert!(cma.distribution().sigma.is_finite());
    }

    #[test]
    fn a_sample_depends_only_on_the_seed_the_round_its_index_and_the_state() {
        let start = Distribution::start(DVector::from_element(5, 0.5), 0.2);
        let mut a = Cma::new(3, start.clone());
        let mut b = Cma::new(3, start.clone());
        assert_eq!(a.ask(4, 6), b.ask(4, 6));
        // The same candidate whatever the round's size.
        assert_eq!(a.ask(4, 6)[..3], b.ask(4, 3)[..]);
        assert_ne!(a.ask(4, 2), a.ask(5, 2));
        assert_ne!(a.ask(4, 2), Cma::new(4, start).ask(4, 2));
        let samples = a.ask(4, 2);
        assert_ne!(samples[0], samples[1]);
    }

    #[test]
    fn failures_rank_last_and_a_round_of_failures_changes_nothing() {
        let start = Distribution::start(DVector::from_element(4, 0.5), 0.2);
        let mut cma = Cma::new(3, start.clone());
        cma.ask(1, 4);
        cma.tell(&[None, Some(f64::NAN), None, None]);
        assert_eq!(cma.distribution(), &start);
        // Failed samples weigh as the worst: the same update as ranking them below the rest.
        let mut failed = Cma::new(3, start.clone());
        let mut worst = Cma::new(3, start);
        failed.ask(1, 4);
        worst.ask(1, 4);
        failed.tell(&[Some(1.0), None, Some(2.0), Some(f64::NAN)]);
        worst.tell(&[Some(1.0), Some(-5.0), Some(2.0), Some(-6.0)]);
        assert_eq!(failed.distribution(), worst.distribution());
    }

    #[test]
    fn candidates_fit_the_robot_and_round_one_is_around_the_initial_gait() {
        let c = climber();
        let mut strategy = CmaEs::new(c.clone(), start(&c, f64::NEG_INFINITY));
        let rounds = drive(&mut strategy, 1..=40, 6, |g| Some(fitness(g)));
        for (candidates, _) in &rounds {
            for gait in candidates {
                c.bounds.check(gait).unwrap();
            }
        }
        let cma = match rounds[0].1.as_ref().and_then(|s| s.state.clone()) {
            Some(State::Cma(cma)) => cma,
            other => panic!("not a CMA-ES state: {other:?}"),
        };
        assert_eq!(cma.generation, 1);
        // The mean starts at the initial gait (to rounding: normalised and back).
        let fresh = CmaEs::new(c.clone(), start(&c, f64::NEG_INFINITY));
        let mean = fresh.gait(&fresh.cma.distribution().mean).to_vector();
        for (x, y) in mean.iter().zip(c.initial().to_vector()) {
            assert!((x - y).abs() <= 1e-12 * y.abs().max(1.0), "{x} vs {y}");
        }
        // It learns: the last round's best beats the first round's.
        let best = |candidates: &Vec<Gait>| candidates.iter().map(fitness).fold(f64::MIN, f64::max);
        assert!(best(&rounds[39].0) > best(&rounds[0].0));
    }

    #[test]
    fn the_state_round_trips_through_the_wire_and_a_resumed_run_goes_on_bit_for_bit() {
        let c = climber();
        let mut whole = CmaEs::new(c.clone(), start(&c, f64::NEG_INFINITY));
        let rounds = drive(&mut whole, 1..=30, 5, |g| Some(fitness(g)));
        let stored = rounds[11].1.clone().unwrap();
        let decoded = StrategyState::decode(stored.encode_to_vec().as_slice()).unwrap();
        assert_eq!(decoded, stored);
        let Some(State::Cma(cma)) = &decoded.state else {
            panic!("not a CMA-ES state");
        };
        let n = 1 + 3 * c.bounds.joints.len();
        assert_eq!(
            Distribution::from_proto(cma, n).unwrap().to_proto(),
            *cma,
            "not bit for bit"
        );
        let best = Parent {
            gait: c.initial(),
            fitness: 0.0,
        };
        let mut resumed =
            super::super::build(crate::spec::StrategyChoice::CmaEs, c, best, Some(&decoded))
                .unwrap();
        assert_eq!(
            drive(resumed.as_mut(), 13..=30, 5, |g| Some(fitness(g))),
            rounds[12..]
        );
    }

    #[test]
    fn a_stored_state_that_does_not_fit_is_refused_naming_what() {
        let c = climber();
        let n = 1 + 3 * c.bounds.joints.len();
        let good = Distribution::start(DVector::from_element(n, 0.5), 0.1).to_proto();
        let cases: [(CmaState, &str); 3] = [
            (
                CmaState {
                    mean: vec![0.5; 3],
                    ..good.clone()
                },
                "mean has 3 values",
            ),
            (
                CmaState {
                    sigma: 0.0,
                    ..good.clone()
                },
                "sigma = 0",
            ),
            (
                CmaState {
                    path_c: vec![f64::NAN; n],
                    ..good
                },
                "NaN",
            ),
        ];
        for (state, needle) in cases {
            let error = CmaEs::resume(c.clone(), &state)
                .err()
                .expect("refused")
                .to_string();
            assert!(error.contains(needle), "{error}");
        }
    }
}
