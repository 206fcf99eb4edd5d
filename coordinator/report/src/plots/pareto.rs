//! For duration studies with an assessment: each configuration's long-window speed against
//! its training CPU seconds (means with 95% intervals over the seeds, each seed faint behind),
//! the Pareto front joined and its durations named ([`crate::pareto`]).

use crate::chart::{self, Area, Backend, Draw, Figure};
use crate::data::StudyData;
use crate::pareto::{self, Pareto};
use plotters::prelude::*;

pub struct Front<'a> {
    pub study: &'a StudyData,
    pub pareto: &'a Pareto,
}

impl Figure for Front<'_> {
    const NAME: &'static str = "pareto";
    const TITLE: &'static str = "Long-window speed against training compute: the Pareto front";

    fn draw<DB: Backend>(&self, root: &Area<DB>) -> Draw {
        let window = self.pareto.assessment_s;
        let seeds: Vec<(f64, f64)> = self
            .study
            .configs
            .iter()
            .flat_map(|c| &c.runs)
            .filter_map(|r| Some((r.episode_s, pareto::speed(r, window)?)))
            .collect();
        let points = &self.pareto.points;
        let intervals = points.iter().flat_map(|p| {
            let (lo, hi) = p.speed_m_per_s.ci95();
            [lo, hi]
        });
        let x = chart::from_zero(seeds.iter().map(|s| s.0));
        let y = chart::headroom(chart::range_of(seeds.iter().map(|s| s.1).chain(intervals)));
        let mut chart = chart::titled(root, Self::TITLE).build_cartesian_2d(x, y)?;
        chart::axes(
            &mut chart,
            "training compute per run (CPU s, summed episode times)",
            &format!("speed on a {window} s window (m/s)"),
        )
        .draw()?;
        let seed_style = chart::colour(0).mix(0.4).filled();
        chart
            .draw_series(seeds.iter().map(|&p| Circle::new(p, 3, seed_style)))?
            .label("one seed")
            .legend(chart::point_key(seed_style));
        let bar = BLACK.stroke_width(1);
        chart.draw_series(points.iter().map(|p| {
            let (lo, hi) = p.speed_m_per_s.ci95();
            PathElement::new(vec![(p.cpu_s.mean, lo), (p.cpu_s.mean, hi)], bar)
        }))?;
        let front_style = chart::colour(1).stroke_width(3);
        let front: Vec<(f64, f64)> = self
            .pareto
            .front()
            .iter()
            .map(|p| (p.cpu_s.mean, p.speed_m_per_s.mean))
            .collect();
        chart
            .draw_series(LineSeries::new(front, front_style))?
            .label("Pareto front (efficient durations)")
            .legend(chart::line_key(front_style));
        let mean_style = BLACK.filled();
        chart
            .draw_series(points.iter().map(|p| {
                let at = (p.cpu_s.mean, p.speed_m_per_s.mean);
                EmptyElement::at(at)
                    + Circle::new((0, 0), 5, mean_style)
                    + Text::new(
                        p.label.clone(),
                        (8, -18),
                        ("sans-serif", chart::LABEL).into_font(),
                    )
            }))?
            .label("configuration mean, 95% interval")
            .legend(chart::point_key(mean_style));
        chart::legend(&mut chart, SeriesLabelPosition::LowerRight)
    }
}
