//! The seed paper's published figures (PyBullet, the urdf-assembly robot), as data for the
//! comparison in report.md. Source: the paper's public code and results, summarised in the
//! project's shared reference (seed-paper-results.md). One run per configuration unless a row
//! lists several.

/// Iterations x candidates splitting 1000 evaluations (figure 5).
pub struct SplitRow {
    pub iterations: u32,
    pub candidates: u32,
    pub best_m: f64,
    /// Mean time per iteration (s); candidates were evaluated one after another.
    pub s_per_iteration: f64,
}

pub const SPLIT: [SplitRow; 4] = [
    SplitRow {
        iterations: 1000,
        candidates: 1,
        best_m: 2.065,
        s_per_iteration: 0.223,
    },
    SplitRow {
        iterations: 500,
        candidates: 2,
        best_m: 1.664,
        s_per_iteration: 0.419,
    },
    SplitRow {
        iterations: 250,
        candidates: 4,
        best_m: 1.760,
        s_per_iteration: 0.871,
    },
    SplitRow {
        iterations: 125,
        candidates: 8,
        best_m: 1.965,
        s_per_iteration: 1.868,
    },
];

/// Per-iteration phase times of the paper's runs (s): evaluation was over 99.9% of the time.
pub const MUTATION_S: f64 = 2e-5;
pub const SELECTION_S: f64 = 3e-6;
pub const EVALUATION_S_PER_CANDIDATE: f64 = 0.22;

/// Number of iterations, one candidate each (figure 4).
pub struct IterationsRow {
    pub iterations: u64,
    pub best_m: &'static [f64],
    /// Wall time per run (s), where published.
    pub wall_s: &'static [f64],
}

pub const ITERATIONS: [IterationsRow; 5] = [
    IterationsRow {
        iterations: 250,
        best_m: &[2.061, 1.298, 0.692],
        wall_s: &[],
    },
    IterationsRow {
        iterations: 500,
        best_m: &[1.312, 1.297, 1.528],
        wall_s: &[],
    },
    IterationsRow {
        iterations: 1000,
        best_m: &[1.845, 1.684, 1.599],
        wall_s: &[],
    },
    IterationsRow {
        iterations: 2000,
        best_m: &[2.340, 1.695, 1.091],
        wall_s: &[471.0, 461.0, 446.0],
    },
    IterationsRow {
        iterations: 4000,
        best_m: &[2.281],
        wall_s: &[886.0],
    },
];

/// Simulated duration of an episode (figure 6).
pub struct DurationRow {
    pub duration_s: f64,
    pub speed_m_per_s: f64,
    pub wall_s: f64,
}

pub const DURATION: [DurationRow; 5] = [
    DurationRow {
        duration_s: 1.25,
        speed_m_per_s: 0.274,
        wall_s: 37.2,
    },
    DurationRow {
        duration_s: 2.5,
        speed_m_per_s: 0.106,
        wall_s: 42.3,
    },
    DurationRow {
        duration_s: 5.0,
        speed_m_per_s: 0.208,
        wall_s: 59.9,
    },
    DurationRow {
        duration_s: 10.0,
        speed_m_per_s: 0.108,
        wall_s: 104.9,
    },
    DurationRow {
        duration_s: 20.0,
        speed_m_per_s: 0.205,
        wall_s: 181.4,
    },
];
