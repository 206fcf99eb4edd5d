//! Plot 4: the mean time of a round split into its phases (mutation, evaluation, selection,
//! waiting), stacked, one bar per configuration: the paper's figure 3.

use crate::chart::{self, Area, Backend, Draw, Figure};
use crate::data::PHASES;
use crate::summary::StudySummary;
use plotters::prelude::*;

pub struct Phases<'a>(pub &'a StudySummary);

impl Figure for Phases<'_> {
    const NAME: &'static str = "phases";
    const TITLE: &'static str = "Time per round by phase";

    fn draw<DB: Backend>(&self, root: &Area<DB>) -> Draw {
        let configs = &self.0.configs;
        let labels = self.0.labels();
        let phases: Vec<[f64; 4]> = configs
            .iter()
            .map(|c| c.mean_phase_s.map_or([0.0; 4], |p| p.as_array()))
            .collect();
        let y = chart::from_zero(phases.iter().map(|p| p.iter().sum::<f64>() * 1.15));
        let mut chart =
            chart::by_category(root, Self::TITLE, &labels, y, "mean time per round (s)")?;
        for (k, phase) in PHASES.iter().enumerate() {
            let style = chart::colour(k + 2).filled();
            let rects = phases.iter().enumerate().map(|(i, p)| {
                let below: f64 = p[..k].iter().sum();
                let x = i as f64;
                Rectangle::new([(x - 0.3, below), (x + 0.3, below + p[k])], style)
            });
            chart
                .draw_series(rects)?
                .label(*phase)
                .legend(chart::box_key(style));
        }
        chart::legend(&mut chart, SeriesLabelPosition::UpperLeft)
    }
}
