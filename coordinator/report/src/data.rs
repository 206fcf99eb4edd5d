//! What a study report is made from: the study, its configurations, their runs (one per seed)
//! and each run's rounds, and the replay of its best gait ([`Film`]). The study commands fill
//! these from the coordinator; the report only reads them.

use serde::Serialize;
use trot_worker::trace::Trace;

/// Which of the paper's questions a study asks, and so which plots its report draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StudyKind {
    /// One evaluation budget split into iterations x candidates (the paper's figure 5).
    Split,
    /// The number of iterations (the paper's figure 4).
    Iterations,
    /// The simulated duration of an episode (the paper's figure 6).
    Duration,
    /// Search strategies at equal budgets, paired seed by seed against the first (issue 15).
    Strategies,
}

#[derive(Debug, Clone)]
pub struct StudyData {
    pub id: String,
    pub name: String,
    pub kind: StudyKind,
    pub robot: String,
    /// What its runs require of their workers (RunSpec.requires, e.g. `simulator=pybullet`).
    pub requires: Vec<String>,
    pub configs: Vec<ConfigData>,
    /// The long window each run's best gait was assessed on (s), for a duration study with an
    /// assessment (StudySpec.assessment); none otherwise.
    pub assessment_s: Option<f64>,
    /// The perturbed starts of that assessment (Assessment.starts); none: the usual start.
    pub assessment_starts: Option<AssessmentStarts>,
    /// The report's plateau threshold: improvement per 1,000 evaluations, as a fraction of a
    /// seed's final distance, below which an iterations study's runs count as plateaued
    /// ([`crate::plateau`]).
    pub plateau_threshold: f64,
}

#[derive(Debug, Clone)]
pub struct ConfigData {
    /// How the report names it: "250x4", "2000 evaluations", "10 s".
    pub label: String,
    pub evaluations: u64,
    pub candidates: u32,
    pub duration_s: f64,
    /// One per seed index.
    pub runs: Vec<RunData>,
}

#[derive(Debug, Clone)]
pub struct RunData {
    pub run_id: String,
    pub seed_index: u32,
    pub seed: u64,
    pub state: String,
    /// Forward distance of the best gait (m); NaN for a run that failed.
    pub final_fitness: f64,
    /// The run's wall time on the cluster (s).
    pub wall_s: f64,
    /// Sum of every episode's simulation time (s): what one worker would have taken.
    pub episode_s: f64,
    pub rounds: Vec<RoundData>,
    /// Forward distance of the best gait on the study's long window (m), once assessed.
    pub assessed_fitness: Option<f64>,
    /// The names of the workers that evaluated its candidates, as the store records them
    /// (Run.workers); their slots are not recorded.
    pub workers: Vec<String>,
}

#[derive(Debug, Clone)]
pub struct RoundData {
    pub round: u32,
    /// Evaluations done after this round.
    pub evaluations: u64,
    pub best_so_far: f64,
    pub mutation_s: f64,
    pub evaluation_s: f64,
    pub selection_s: f64,
    pub waiting_s: f64,
    pub wall_s: f64,
}

impl RunData {
    /// A run counts in the statistics only if it produced a distance.
    pub fn succeeded(&self) -> bool {
        self.final_fitness.is_finite()
    }
}

impl RoundData {
    /// The four phases in the order the plots stack them.
    pub fn phases(&self) -> [f64; 4] {
        [
            self.mutation_s,
            self.evaluation_s,
            self.selection_s,
            self.waiting_s,
        ]
    }
}

/// The names of [`RoundData::phases`], in the same order.
pub const PHASES: [&str; 4] = ["mutation", "evaluation", "selection", "waiting"];

/// The perturbed starts a duration study's best gaits were assessed from: `count` starts,
/// each turned by a yaw of at most `yaw_deg` and moved by at most `offset_m` along x and y.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct AssessmentStarts {
    pub count: u32,
    pub yaw_deg: f64,
    pub offset_m: f64,
}

/// The best run's gait replayed for the report's filmstrip and joint plots: a replay in rapier
/// on the machine writing the report, on the run's terrain from its first condition, which is
/// the walk that was scored only if rapier scored it.
#[derive(Debug, Clone)]
pub struct Film {
    /// The replay.
    pub trace: Trace,
    /// The run whose best gait it is.
    pub run_id: String,
    /// The distance the run scored for that gait (m).
    pub scored_fitness: f64,
    /// Whether the run was scored by trot's rapier worker, the simulator of the replay; if not,
    /// by what the study's runs require (another simulator, a physical robot).
    pub scored_in_rapier: bool,
}
