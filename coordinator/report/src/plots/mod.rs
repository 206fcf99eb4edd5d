//! The study's plots, each drawn as SVG and PNG into `plots/`, and which of them a study of a
//! given kind calls for.

mod distance;
mod duration;
mod pareto;
mod phases;
mod plateau;
mod progress;
mod wall;

use super::chart::{Plot, save};
use super::data::{StudyData, StudyKind};
use super::error::ReportError;
use super::summary::StudySummary;
use std::path::Path;

/// Draws every plot `study`'s kind calls for into `dir`.
pub fn draw(
    study: &StudyData,
    summary: &StudySummary,
    dir: &Path,
) -> Result<Vec<Plot>, ReportError> {
    let mut plots = vec![
        save(&distance::Distance(summary), dir)?,
        save(&progress::Progress(study), dir)?,
        save(&wall::Wall(summary), dir)?,
        save(&phases::Phases(summary), dir)?,
    ];
    if study.kind == StudyKind::Duration {
        plots.push(save(&duration::Duration(summary), dir)?);
    }
    if let Some(pareto) = &summary.pareto {
        plots.push(save(&pareto::Front { study, pareto }, dir)?);
    }
    if let Some(plateau) = plateau::Plateau::of(study, summary) {
        plots.push(save(&plateau, dir)?);
    }
    Ok(plots)
}
