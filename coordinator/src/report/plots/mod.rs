//! The study's plots, each drawn as SVG and PNG into `plots/`, and which of them a study of a
//! given kind calls for.

mod distance;
mod duration;
mod phases;
mod progress;
mod wall;

use super::chart::save;
use super::data::{StudyData, StudyKind};
use super::error::ReportError;
use super::summary::StudySummary;
use std::path::Path;

/// A plot that was drawn: its file name (without extension) and what it shows.
#[derive(Debug, Clone)]
pub struct Plot {
    pub name: String,
    pub title: String,
}

/// Draws every plot `study`'s kind calls for into `dir`.
pub fn draw(
    study: &StudyData,
    summary: &StudySummary,
    dir: &Path,
) -> Result<Vec<Plot>, ReportError> {
    let mut plots = vec![
        plot(&distance::Distance(summary), dir, distance::TITLE)?,
        plot(&progress::Progress(study), dir, progress::TITLE)?,
        plot(&wall::Wall(summary), dir, wall::TITLE)?,
        plot(&phases::Phases(summary), dir, phases::TITLE)?,
    ];
    if study.kind == StudyKind::Duration {
        plots.push(plot(&duration::Duration(summary), dir, duration::TITLE)?);
    }
    Ok(plots)
}

/// Draws `figure` into `dir` and names it.
pub(super) fn plot(
    figure: &impl super::chart::Figure,
    dir: &Path,
    title: &str,
) -> Result<Plot, ReportError> {
    Ok(Plot {
        name: save(figure, dir)?,
        title: title.to_string(),
    })
}
