//! A study's report: from the runs of a study ([`data`]) to a folder of CSV tables, a JSON
//! summary, plots (SVG and PNG) and a report.md that sets the results beside the paper's.
//!
//! Layout:
//! - [`data`]: what the study commands hand in.
//! - [`stats`]: mean, spread and the Student t interval.
//! - [`summary`]: the per-configuration numbers (summary.json), failed runs set apart.
//! - [`tables`]: runs.csv and rounds.csv.
//! - [`chart`], [`plots`]: drawing on SVG and PNG, and the study's plots.
//! - [`paper`], [`compare`]: the paper's figures and the computed comparison with them.
//! - [`plateau`], [`pareto`]: the paper's two open questions, where iterations stop paying
//!   and which episode durations are efficient against their compute.
//! - [`text`], [`headline`], [`markdown`], [`answers`]: tables of text and report.md.
//! - [`filmstrip`], [`joints`]: drawings of one episode's trace, for `trot render` and for
//!   a study's best gait.
//! - [`folder`]: writing the output folder whole or not at all.
//! - [`scaling`]: `trot bench coordinator`'s CSV rows and its plot of the coordinator's CPU
//!   per evaluation and memory against worker sessions.

pub mod answers;
pub mod chart;
pub mod compare;
pub mod data;
pub mod error;
pub mod filmstrip;
pub mod folder;
pub mod headline;
pub mod joints;
pub mod markdown;
pub mod paper;
pub mod pareto;
pub mod plateau;
pub mod plots;
pub mod scaling;
pub mod stats;
pub mod summary;
pub mod tables;
pub mod text;

pub use chart::Plot;
pub use data::{AssessmentStarts, ConfigData, Film, RoundData, RunData, StudyData, StudyKind};
pub use error::ReportError;
pub use trot_worker::trace::Trace;

use error::io;
use std::path::{Path, PathBuf};

/// What [`write`] made.
#[derive(Debug, Clone)]
pub struct Summary {
    /// The path of report.md.
    pub report: PathBuf,
    /// The headline table, aligned for the terminal, and the study's speed-up.
    pub table: String,
}

/// Writes `study`'s report into the folder `out` (refused if it exists, unless `force`).
/// Nothing is left half-written: the folder appears complete or not at all. With `film` (the
/// replay of the best run's gait), its filmstrip and joint angles are drawn and shown too,
/// saying what the replay is.
pub fn write(
    study: &StudyData,
    out: &Path,
    force: bool,
    film: Option<&Film>,
) -> Result<Summary, ReportError> {
    let summary = summary::summarise(study)?;
    let staging = folder::Staging::new(out, force)?;
    let dir = staging.path();
    tables::write(study, dir)?;
    let json = dir.join("summary.json");
    std::fs::write(&json, serde_json::to_string_pretty(&summary)? + "\n").map_err(io(&json))?;
    let plots_dir = dir.join("plots");
    std::fs::create_dir(&plots_dir).map_err(io(&plots_dir))?;
    let plots = plots::draw(study, &summary, &plots_dir)?;
    let film = match film {
        Some(film) => Some((film, draw_trace(&film.trace, &plots_dir)?)),
        None => None,
    };
    let report = dir.join("report.md");
    let text = markdown::report(&summary, &plots, film.as_ref().map(|(f, p)| (*f, &p[..])));
    std::fs::write(&report, text).map_err(io(&report))?;
    let out = staging.finish()?;
    Ok(Summary {
        report: out.join("report.md"),
        table: format!(
            "{}\n{}\n",
            headline::table(&summary).aligned().trim_end(),
            headline::cluster_line(&summary)
        ),
    })
}

/// Draws `trace`'s filmstrip (when it has frames) and joint angles, as SVG and PNG, into the
/// existing folder `dir`.
pub fn draw_trace(trace: &Trace, dir: &Path) -> Result<Vec<Plot>, ReportError> {
    let mut drawn = Vec::new();
    if !trace.frames.is_empty() {
        drawn.push(chart::save(&filmstrip::Filmstrip(trace), dir)?);
    }
    drawn.push(chart::save(&joints::Joints(trace), dir)?);
    Ok(drawn)
}

#[cfg(test)]
mod tests;
