//! Plot 1: the final distance of every configuration, each seed a point, the mean with its
//! 95% confidence interval beside them, failed runs marked on the axis.

use crate::chart::{self, Area, Backend, Draw, Figure};
use crate::summary::StudySummary;
use plotters::prelude::*;

pub struct Distance<'a>(pub &'a StudySummary);

impl Figure for Distance<'_> {
    const NAME: &'static str = "final-distance";
    const TITLE: &'static str = "Final distance per configuration";

    fn draw<DB: Backend>(&self, root: &Area<DB>) -> Draw {
        let configs = &self.0.configs;
        let labels = self.0.labels();
        let values = configs.iter().flat_map(|c| {
            let interval = c.final_fitness.as_ref().map(|s| s.ci95());
            let seeds = c.seeds.iter().filter_map(|s| s.final_fitness);
            seeds.chain(interval.into_iter().flat_map(|(lo, hi)| [lo, hi]))
        });
        let y = chart::headroom(chart::range_of(values));
        let bottom = y.start;
        let mut chart = chart::by_category(root, Self::TITLE, &labels, y, "final distance (m)")?;
        let seed_style = chart::colour(0).stroke_width(2);
        let seeds = configs.iter().enumerate().flat_map(|(i, c)| {
            c.seeds
                .iter()
                .filter_map(move |s| s.final_fitness.map(|f| (i as f64 - 0.12, f)))
        });
        chart
            .draw_series(seeds.map(|p| Circle::new(p, 4, seed_style)))?
            .label("one seed")
            .legend(chart::point_key(seed_style));

        let mean_style = BLACK.filled();
        let means = configs.iter().enumerate().filter_map(|(i, c)| {
            let s = c.final_fitness.as_ref()?;
            let (lo, hi) = s.ci95();
            Some(ErrorBar::new_vertical(
                i as f64 + 0.12,
                lo,
                s.mean,
                hi,
                mean_style,
                10,
            ))
        });
        chart
            .draw_series(means)?
            .label("mean, 95% interval")
            .legend(chart::point_key(mean_style));

        let failed_style = RED.stroke_width(2);
        let failed = configs.iter().enumerate().flat_map(|(i, c)| {
            c.failed
                .iter()
                .map(move |_| Cross::new((i as f64 - 0.12, bottom), 6, failed_style))
        });
        chart
            .draw_series(failed)?
            .label("failed run (no distance)")
            .legend(move |(x, y)| Cross::new((x + 10, y), 5, failed_style));
        chart::legend(&mut chart, SeriesLabelPosition::UpperRight)
    }
}
