//! Plot 3: each configuration's mean wall time on the cluster beside its sequential
//! equivalent (the summed episode times: one worker doing everything), with the study's
//! speed-up, which the paper could only assume, in the title and as a last pair of bars: the
//! whole study's wall time beside every episode's time summed.

use crate::chart::{self, Area, Backend, Draw, Figure};
use crate::summary::StudySummary;
use crate::text::times;
use plotters::prelude::*;

pub struct Wall<'a>(pub &'a StudySummary);

impl Figure for Wall<'_> {
    const NAME: &'static str = "wall-time";
    const TITLE: &'static str = "Wall time against the sequential equivalent";

    fn draw<DB: Backend>(&self, root: &Area<DB>) -> Draw {
        // One pair of bars per configuration (a mean run), then one for the whole study.
        let cluster = &self.0.cluster;
        let pairs: Vec<[Option<f64>; 2]> = self
            .0
            .configs
            .iter()
            .map(|c| c.times())
            .chain([[Some(cluster.wall_s), Some(cluster.sequential_s)]])
            .collect();
        let mut labels = self.0.labels();
        labels.push("whole study".into());
        let y = chart::from_zero(
            pairs
                .iter()
                .flatten()
                .flatten()
                // Headroom for the legend above the bars.
                .map(|v| v * 1.35),
        );
        let title = format!(
            "{}: study speed-up {}",
            Self::TITLE,
            times(self.0.cluster.speedup)
        );
        let mut chart =
            chart::by_category(root, &title, &labels, y, "time (s): a run, or the study")?;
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
            let rects = pairs.iter().enumerate().filter_map(|(i, pair)| {
                let value = pair[series]?;
                let left = i as f64 + offset;
                Some(Rectangle::new([(left, 0.0), (left + 0.34, value)], style))
            });
            chart
                .draw_series(rects)?
                .label(label)
                .legend(chart::box_key(style));
        }
        chart::legend(&mut chart, SeriesLabelPosition::UpperLeft)
    }
}
