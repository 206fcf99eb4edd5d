//! The Pareto duration (issue 15, the paper's figure 6: "more testing is required to find the
//! Pareto efficient duration, but we estimate it will likely be around 20s or more").
//!
//! A duration study trains each configuration with its own episode window; the speed a gait
//! scored in a short window says little about how it walks for longer. So each run's best gait
//! is assessed on one long window (the study's assessment), and each configuration is judged by
//! two numbers over its seeds: the long-window speed of its best gaits (m/s, higher is better)
//! and the compute its training cost, in CPU seconds (the sum of its episodes' simulation times,
//! as the workers measured them; lower is better). A configuration is Pareto efficient when no
//! other has a mean speed at least as high for a mean cost at most as low, one of them strictly.

use super::data::{AssessmentStarts, ConfigData, RunData};
use super::stats::Spread;
use serde::Serialize;

/// One configuration's point: its long-window speed and training cost over its seeds.
#[derive(Debug, Clone, Serialize)]
pub struct ParetoPoint {
    pub label: String,
    pub duration_s: f64,
    /// Long-window speed of each assessed seed's best gait (m/s).
    pub speed_m_per_s: Spread,
    /// Training CPU seconds of the same seeds.
    pub cpu_s: Spread,
    pub efficient: bool,
}

/// The study's front: the assessment window and every configuration with an assessed seed.
#[derive(Debug, Clone, Serialize)]
pub struct Pareto {
    pub assessment_s: f64,
    /// The perturbed starts of the assessment; none: the usual start only.
    pub starts: Option<AssessmentStarts>,
    pub points: Vec<ParetoPoint>,
}

/// Which of `points` (cost, value) are efficient: none other costs no more and gives no less,
/// with one of the two strictly.
pub fn efficient(points: &[(f64, f64)]) -> Vec<bool> {
    points
        .iter()
        .map(|&(cost, value)| {
            !points
                .iter()
                .any(|&(c, v)| c <= cost && v >= value && (c < cost || v > value))
        })
        .collect()
}

/// A run's long-window speed, if it succeeded and was assessed.
pub fn speed(run: &RunData, assessment_s: f64) -> Option<f64> {
    run.assessed_fitness
        .filter(|f| f.is_finite() && run.succeeded())
        .map(|f| f / assessment_s)
}

/// The front of `configs` assessed on a window of `assessment_s`; none when no run was
/// assessed.
pub fn of(configs: &[ConfigData], assessment_s: f64) -> Option<Pareto> {
    let mut points: Vec<ParetoPoint> = configs
        .iter()
        .filter_map(|config| {
            let assessed: Vec<&RunData> = config
                .runs
                .iter()
                .filter(|r| speed(r, assessment_s).is_some())
                .collect();
            let speeds: Vec<f64> = assessed
                .iter()
                .filter_map(|r| speed(r, assessment_s))
                .collect();
            let costs: Vec<f64> = assessed.iter().map(|r| r.episode_s).collect();
            Some(ParetoPoint {
                label: config.label.clone(),
                duration_s: config.duration_s,
                speed_m_per_s: Spread::of(&speeds)?,
                cpu_s: Spread::of(&costs)?,
                efficient: false,
            })
        })
        .collect();
    if points.is_empty() {
        return None;
    }
    let means: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (p.cpu_s.mean, p.speed_m_per_s.mean))
        .collect();
    for (point, efficient) in points.iter_mut().zip(efficient(&means)) {
        point.efficient = efficient;
    }
    Some(Pareto {
        assessment_s,
        starts: None,
        points,
    })
}

impl Pareto {
    /// The efficient configurations, cheapest first.
    pub fn front(&self) -> Vec<&ParetoPoint> {
        let mut front: Vec<&ParetoPoint> = self.points.iter().filter(|p| p.efficient).collect();
        front.sort_by(|a, b| a.cpu_s.mean.total_cmp(&b.cpu_s.mean));
        front
    }

    /// The configuration whose gaits walk fastest on the long window, by mean.
    pub fn fastest(&self) -> Option<&ParetoPoint> {
        self.points
            .iter()
            .max_by(|a, b| a.speed_m_per_s.mean.total_cmp(&b.speed_m_per_s.mean))
    }

    /// The cheapest configuration whose mean speed lies within the fastest's 95% interval:
    /// the shortest training that cannot be told from the best at this many seeds.
    pub fn enough(&self) -> Option<&ParetoPoint> {
        let (low, _) = self.fastest()?.speed_m_per_s.ci95();
        self.points
            .iter()
            .filter(|p| p.speed_m_per_s.mean >= low)
            .min_by(|a, b| a.cpu_s.mean.total_cmp(&b.cpu_s.mean))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dominated_points_are_not_efficient() {
        // (cost, speed): the second dominates the third (cheaper and faster); the fourth is
        // the fastest; the first the cheapest; the fifth ties the fourth's speed at more cost.
        let points = [
            (10.0, 0.10),
            (20.0, 0.30),
            (30.0, 0.20),
            (40.0, 0.35),
            (50.0, 0.35),
        ];
        assert_eq!(efficient(&points), [true, true, false, true, false]);
        // Identical points dominate neither each other.
        assert_eq!(efficient(&[(1.0, 1.0), (1.0, 1.0)]), [true, true]);
        assert_eq!(efficient(&[]), Vec::<bool>::new());
    }
}
