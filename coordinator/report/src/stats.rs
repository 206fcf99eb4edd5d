//! Descriptive statistics of one configuration's seeds: mean, sample standard deviation,
//! extremes and the Student t 95% confidence interval of the mean (the few seeds a study
//! affords make the normal approximation too narrow).

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Spread {
    pub n: usize,
    pub mean: f64,
    /// Sample standard deviation (n - 1); none for a single value.
    pub std_dev: Option<f64>,
    /// Half-width of the 95% confidence interval of the mean; none for a single value.
    pub ci95_half: Option<f64>,
    pub min: f64,
    pub max: f64,
}

impl Spread {
    /// The spread of `values`, none when there are none.
    pub fn of(values: &[f64]) -> Option<Spread> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let std_dev = (n > 1).then(|| {
            let squares: f64 = values.iter().map(|v| (v - mean).powi(2)).sum();
            (squares / (n - 1) as f64).sqrt()
        });
        let ci95_half = std_dev.map(|s| t_quantile_975(n - 1) * s / (n as f64).sqrt());
        Some(Spread {
            n,
            mean,
            std_dev,
            ci95_half,
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        })
    }

    /// The 95% interval (mean itself at both ends for a single value).
    pub fn ci95(&self) -> (f64, f64) {
        let half = self.ci95_half.unwrap_or(0.0);
        (self.mean - half, self.mean + half)
    }
}

/// The 97.5% quantile of Student's t with `df` degrees of freedom (`df` at least 1).
pub fn t_quantile_975(df: usize) -> f64 {
    StudentsT::new(0.0, 1.0, df as f64)
        .expect("a positive number of degrees of freedom")
        .inverse_cdf(0.975)
}

/// The mean of `values`, none when there are none.
pub fn mean(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values
        .into_iter()
        .fold((0.0, 0usize), |(sum, n), v| (sum + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tolerance: f64) -> bool {
        (a - b).abs() < tolerance
    }

    #[test]
    fn t_quantiles_match_the_tables() {
        // Two-sided 95% critical values from the standard t table.
        for (df, expected) in [
            (1, 12.7062),
            (2, 4.3027),
            (4, 2.7764),
            (9, 2.2622),
            (29, 2.0452),
        ] {
            let t = t_quantile_975(df);
            assert!(close(t, expected, 1e-4), "df {df}: {t}");
        }
    }

    #[test]
    fn spread_of_one_to_five() {
        let s = Spread::of(&[3.0, 1.0, 5.0, 2.0, 4.0]).unwrap();
        assert_eq!(s.n, 5);
        assert_eq!(s.mean, 3.0);
        assert!(close(s.std_dev.unwrap(), 2.5f64.sqrt(), 1e-12));
        // 2.7764 * sqrt(2.5) / sqrt(5) = 2.7764 / sqrt(2)
        assert!(close(s.ci95_half.unwrap(), 1.96320, 1e-4));
        assert_eq!((s.min, s.max), (1.0, 5.0));
        let (low, high) = s.ci95();
        assert!(close(low + high, 6.0, 1e-12));
    }

    #[test]
    fn two_values_use_twelve_point_seven() {
        let s = Spread::of(&[1.0, 2.0]).unwrap();
        assert!(close(s.std_dev.unwrap(), 0.5f64.sqrt(), 1e-12));
        assert!(close(s.ci95_half.unwrap(), 12.7062 * 0.5, 1e-3));
    }

    #[test]
    fn one_value_has_no_spread_and_none_has_no_statistics() {
        let s = Spread::of(&[2.5]).unwrap();
        assert_eq!((s.mean, s.std_dev, s.ci95_half), (2.5, None, None));
        assert_eq!(s.ci95(), (2.5, 2.5));
        assert_eq!(Spread::of(&[]), None);
        assert_eq!(mean([]), None);
        assert_eq!(mean([1.0, 2.0, 6.0]), Some(3.0));
    }
}
