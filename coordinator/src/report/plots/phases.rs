//! Plot 4: the mean time of a round split into its phases (mutation, evaluation, selection,
//! waiting), stacked, one bar per configuration: the paper's figure 3.

use crate::report::chart::{self, Draw, Figure};
use crate::report::data::PHASES;
use crate::report::summary::StudySummary;
use plotters::coord::Shift;
use plotters::prelude::*;

pub const TITLE: &str = "Time per round by phase";

pub struct Phases<'a>(pub &'a StudySummary);

impl Figure for Phases<'_> {
    fn name(&self) -> String {
        "phases".into()
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Draw
    where
        DB::ErrorType: 'static,
    {
        let configs = &self.0.configs;
        let labels: Vec<String> = configs.iter().map(|c| c.label.clone()).collect();
        let phases: Vec<[f64; 4]> = configs
            .iter()
            .map(|c| c.mean_phase_s.map_or([0.0; 4], |p| p.as_array()))
            .collect();
        let y = chart::from_zero(phases.iter().map(|p| p.iter().sum::<f64>() * 1.15));
        let mut chart =
            chart::titled(root, TITLE).build_cartesian_2d(chart::Categories(configs.len()), y)?;
        chart::axes(&mut chart, "configuration", "mean time per round (s)")
            .disable_x_mesh()
            .x_label_formatter(&|x| chart::category_label(&labels, *x))
            .draw()?;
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
