//! Plot 5, for duration studies: walking speed (final distance / duration) and compute time
//! against the simulated duration, side by side (the paper's figure 6).

use crate::chart::{self, Area, Backend, Draw, Figure};
use crate::summary::StudySummary;
use plotters::prelude::*;

pub struct Duration<'a>(pub &'a StudySummary);

impl Figure for Duration<'_> {
    const NAME: &'static str = "duration";
    const TITLE: &'static str = "Walking speed and compute time against episode duration";

    fn size(&self) -> (u32, u32) {
        (1400, 600)
    }

    fn draw<DB: Backend>(&self, root: &Area<DB>) -> Draw {
        let configs = &self.0.configs;
        let root = chart::headed(root, Self::TITLE)?;
        let (left, right) = root.split_horizontally(700);
        let x = chart::range_of(configs.iter().map(|c| c.duration_s));

        let speeds = || {
            configs.iter().flat_map(|c| {
                c.seeds
                    .iter()
                    .filter_map(move |s| Some((c.duration_s, s.final_fitness? / c.duration_s)))
            })
        };
        let y = chart::headroom(chart::range_of(speeds().map(|(_, v)| v)));
        let mut chart = chart::titled(&left, "Walking speed").build_cartesian_2d(x.clone(), y)?;
        chart::axes(&mut chart, "episode duration (s)", "walking speed (m/s)").draw()?;
        let seed_style = chart::colour(0).stroke_width(2);
        chart
            .draw_series(speeds().map(|p| Circle::new(p, 4, seed_style)))?
            .label("one seed")
            .legend(chart::point_key(seed_style));
        let mean_style = BLACK.stroke_width(2);
        let means = configs
            .iter()
            .filter_map(|c| Some((c.duration_s, c.speed_m_per_s.as_ref()?.mean)));
        chart
            .draw_series(LineSeries::new(means, mean_style))?
            .label("mean")
            .legend(chart::line_key(mean_style));
        chart::legend(&mut chart, SeriesLabelPosition::UpperRight)?;

        let times = [("cluster wall time", 0), ("sequential equivalent", 1)];
        let y = chart::headroom(chart::from_zero(
            configs.iter().flat_map(|c| c.times()).flatten(),
        ));
        let mut chart = chart::titled(&right, "Compute time").build_cartesian_2d(x, y)?;
        chart::axes(&mut chart, "episode duration (s)", "mean time per run (s)").draw()?;
        for (label, series) in times {
            let style = chart::colour(series + 1).stroke_width(2);
            let points = configs
                .iter()
                .filter_map(|c| Some((c.duration_s, c.times()[series]?)));
            chart
                .draw_series(LineSeries::new(points, style).point_size(4))?
                .label(label)
                .legend(chart::line_key(style));
        }
        chart::legend(&mut chart, SeriesLabelPosition::UpperLeft)
    }
}
