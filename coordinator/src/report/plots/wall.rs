//! Plot 3: each configuration's mean wall time on the cluster beside its sequential
//! equivalent (the summed episode times: one worker doing everything), with the speed-up the
//! paper could only assume written above.

use crate::report::chart::{self, Draw, Figure};
use crate::report::summary::StudySummary;
use plotters::coord::Shift;
use plotters::prelude::*;

pub struct Wall<'a>(pub &'a StudySummary);

impl Figure for Wall<'_> {
    const NAME: &'static str = "wall-time";
    const TITLE: &'static str = "Wall time against the sequential equivalent";

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Draw
    where
        DB::ErrorType: 'static,
    {
        let configs = &self.0.configs;
        let labels = self.0.labels();
        let y = chart::from_zero(
            configs
                .iter()
                .flat_map(|c| c.times())
                .flatten()
                // Headroom for the speed-ups and the legend above the bars.
                .map(|v| v * 1.35),
        );
        let title = format!("{} ({} worker slots)", Self::TITLE, self.0.worker_slots);
        let mut chart = chart::by_category(root, &title, &labels, y, "time per run (s)")?;
        let bars = [
            ("cluster wall time", -0.36, chart::colour(0)),
            (
                "sequential equivalent (sum of episode times)",
                0.02,
                chart::colour(1),
            ),
        ];
        for (series, (label, offset, colour)) in bars.into_iter().enumerate() {
            let style = colour.filled();
            let rects = configs.iter().enumerate().filter_map(|(i, c)| {
                let value = c.times()[series]?;
                let left = i as f64 + offset;
                Some(Rectangle::new([(left, 0.0), (left + 0.34, value)], style))
            });
            chart
                .draw_series(rects)?
                .label(label)
                .legend(chart::box_key(style));
        }
        let speedups = configs.iter().enumerate().filter_map(|(i, c)| {
            let top = c.mean_wall_s?.max(c.mean_sequential_s?);
            Some(Text::new(
                format!("{:.2}x", c.speedup?),
                (i as f64 - 0.1, top * 1.06),
                ("sans-serif", chart::AXIS),
            ))
        });
        chart.draw_series(speedups)?;
        chart::legend(&mut chart, SeriesLabelPosition::UpperLeft)
    }
}
