//! Every joint's commanded and measured angle against time over one episode, a panel per
//! joint: how closely the motors follow the gait.

use super::chart::{self, Area, Backend, Draw, Figure, Grid};
use plotters::prelude::*;
use trot_worker::trace::Trace;

const COLUMNS: usize = 2;
const PANEL: (u32, u32) = (700, 260);

pub struct Joints<'a>(pub &'a Trace);

impl Joints<'_> {
    /// A panel per joint, `COLUMNS` to a row.
    fn grid(&self) -> Grid {
        Grid {
            panels: self.0.joints.len(),
            columns: COLUMNS,
        }
    }
}

impl Figure for Joints<'_> {
    const NAME: &'static str = "joints";
    const TITLE: &'static str = "Joint angles";

    fn size(&self) -> (u32, u32) {
        self.grid().size(PANEL)
    }

    fn draw<DB: Backend>(&self, root: &Area<DB>) -> Draw {
        let trace = self.0;
        let title = format!("{}: {}, commanded and measured", Self::TITLE, trace.robot);
        let panels = self.grid().split(root, &title)?;
        let time = chart::range_of(trace.times.iter().copied());
        for (j, (name, panel)) in trace.joints.iter().zip(&panels).enumerate() {
            let series = [
                ("commanded", trace.target_deg.get(j), chart::colour(0)),
                ("measured", trace.actual_deg.get(j), chart::colour(1)),
            ];
            let angles = series
                .iter()
                .flat_map(|(_, s, _)| s.iter().flat_map(|v| v.iter().copied()));
            let mut chart = ChartBuilder::on(panel)
                .caption(name, ("sans-serif", chart::AXIS))
                .margin(10)
                .x_label_area_size(44)
                .y_label_area_size(64)
                .build_cartesian_2d(time.clone(), chart::headroom(chart::range_of(angles)))?;
            chart::axes(&mut chart, "time (s)", "angle (deg)")
                .y_labels(5)
                .draw()?;
            for (label, samples, colour) in series {
                let points = trace
                    .times
                    .iter()
                    .copied()
                    .zip(samples.into_iter().flatten().copied());
                let style = colour.stroke_width(2);
                chart
                    .draw_series(LineSeries::new(points, style))?
                    .label(label)
                    .legend(chart::line_key(style));
            }
            chart::legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
        Ok(())
    }
}
