//! Plot 2: best distance so far against evaluations done, one line per configuration (the
//! mean over its successful seeds), each seed's own line faint behind it. Curves are drawn as
//! steps through their changes only ([`chart::steps`]), so runs of 10,000 rounds stay light.

use crate::chart::{self, Area, Backend, Draw, Figure};
use crate::data::{ConfigData, RunData, StudyData};
use crate::stats::mean;
use plotters::prelude::*;

pub struct Progress<'a>(pub &'a StudyData);

/// The mean best-so-far over the successful seeds at each round that any of them reached,
/// placed at the evaluations of that round.
pub fn mean_curve(config: &ConfigData) -> Vec<(f64, f64)> {
    let ok: Vec<&RunData> = config.runs.iter().filter(|r| r.succeeded()).collect();
    let longest = ok.iter().map(|r| r.rounds.len()).max().unwrap_or(0);
    chart::steps((0..longest).filter_map(|k| {
        let reached = ok.iter().filter_map(|r| r.rounds.get(k));
        let x = reached.clone().next()?.evaluations as f64;
        Some((x, mean(reached.map(|r| r.best_so_far))?))
    }))
}

pub fn curve(run: &RunData) -> Vec<(f64, f64)> {
    chart::steps(crate::plateau::curve(run))
}

impl Figure for Progress<'_> {
    const NAME: &'static str = "best-so-far";
    const TITLE: &'static str = "Best distance so far against evaluations";

    fn draw<DB: Backend>(&self, root: &Area<DB>) -> Draw {
        let configs = &self.0.configs;
        let runs = || configs.iter().flat_map(|c| &c.runs);
        let curves: Vec<Vec<(f64, f64)>> = runs().map(curve).collect();
        let x = chart::from_zero(curves.iter().flatten().map(|(x, _)| *x));
        let y = chart::headroom(chart::range_of(curves.iter().flatten().map(|(_, y)| *y)));
        let mut chart = chart::titled(root, Self::TITLE).build_cartesian_2d(x, y)?;
        chart::axes(&mut chart, "evaluations", "best distance so far (m)").draw()?;
        for (i, config) in configs.iter().enumerate() {
            let colour = chart::colour(i);
            for run in &config.runs {
                chart.draw_series(LineSeries::new(curve(run), colour.mix(0.25)))?;
            }
            let style = colour.stroke_width(3);
            chart
                .draw_series(LineSeries::new(mean_curve(config), style))?
                .label(format!("{} (mean of seeds)", config.label))
                .legend(chart::line_key(style));
        }
        chart::legend(&mut chart, SeriesLabelPosition::LowerRight)
    }
}
