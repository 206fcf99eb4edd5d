//! For iterations studies: the plateau of the largest budget's runs. Each seed's best-so-far
//! (faint steps) with its fitted saturating exponential, and the plateau's mean as a vertical
//! line within its 95% interval over the seeds ([`crate::plateau`]).

use super::progress::curve;
use crate::chart::{self, Area, Backend, Draw, Figure};
use crate::data::{ConfigData, StudyData};
use crate::summary::{ConfigSummary, StudySummary};
use plotters::prelude::*;

pub struct Plateau<'a> {
    pub config: &'a ConfigData,
    pub summary: &'a ConfigSummary,
}

/// Points at which a fitted curve is drawn.
const SAMPLES: usize = 200;

impl<'a> Plateau<'a> {
    /// The largest budget's configuration, if its seeds were fitted.
    pub fn of(study: &'a StudyData, summary: &'a StudySummary) -> Option<Plateau<'a>> {
        let (config, summary) = study
            .configs
            .iter()
            .zip(&summary.configs)
            .filter(|(_, s)| s.plateau.is_some())
            .max_by_key(|(c, _)| c.evaluations)?;
        Some(Plateau { config, summary })
    }
}

impl Figure for Plateau<'_> {
    const NAME: &'static str = "plateau";
    const TITLE: &'static str =
        "The plateau: best-so-far, its fit, and where gains fall below the threshold";

    fn draw<DB: Backend>(&self, root: &Area<DB>) -> Draw {
        let Some(plateau) = &self.summary.plateau else {
            return Ok(());
        };
        let curves: Vec<Vec<(f64, f64)>> = self
            .config
            .runs
            .iter()
            .filter(|r| r.succeeded())
            .map(curve)
            .collect();
        let x = chart::from_zero(curves.iter().flatten().map(|(x, _)| *x));
        let y = chart::headroom(chart::range_of(curves.iter().flatten().map(|(_, y)| *y)));
        let (bottom, top) = (y.start, y.end);
        let end = x.end;
        let title = format!("{} ({})", Self::TITLE, self.config.label);
        let mut chart = chart::titled(root, &title).build_cartesian_2d(x, y)?;
        chart::axes(&mut chart, "evaluations", "best distance so far (m)").draw()?;
        if let Some(at) = &plateau.evaluations {
            let (lo, hi) = at.ci95();
            chart
                .draw_series([Rectangle::new(
                    [(lo.max(0.0), bottom), (hi.min(end), top)],
                    BLACK.mix(0.08).filled(),
                )])?
                .label("plateau, 95% interval over seeds")
                .legend(chart::box_key(BLACK.mix(0.2).into()));
            let style = BLACK.stroke_width(2);
            chart
                .draw_series(LineSeries::new([(at.mean, bottom), (at.mean, top)], style))?
                .label(format!("plateau, mean: {:.0} evaluations", at.mean))
                .legend(chart::line_key(style));
        }
        let seed_style = chart::colour(0).mix(0.35).stroke_width(1);
        for (i, points) in curves.iter().enumerate() {
            let series = chart.draw_series(LineSeries::new(points.clone(), seed_style))?;
            if i == 0 {
                series
                    .label("one seed's best so far")
                    .legend(chart::line_key(seed_style));
            }
        }
        let fit_style = chart::colour(1).stroke_width(2);
        for (i, seed) in plateau.seeds.iter().enumerate() {
            let fitted = (0..=SAMPLES).map(|k| {
                let n = end * k as f64 / SAMPLES as f64;
                (n, seed.fit.at(n))
            });
            let series = chart.draw_series(LineSeries::new(fitted, fit_style))?;
            if i == 0 {
                series
                    .label("its fit, a - b exp(-n / tau)")
                    .legend(chart::line_key(fit_style));
            }
        }
        chart::legend(&mut chart, SeriesLabelPosition::LowerRight)
    }
}
