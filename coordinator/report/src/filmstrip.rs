//! The filmstrip of one episode (the paper's figure 2): the robot from the side at regular
//! moments, one panel each, side by side in reading order, all at one scale and each centred
//! on where the robot then stood, over the ground line, with the time above and the forward
//! position in metres below, so the progress reads from the axes.

use super::chart::{self, Area, Backend, Draw, Figure, Grid};
use plotters::prelude::*;
use trot_worker::trace::{Frame, Trace};

const PANEL: u32 = 300;
const COLUMNS: usize = 4;

pub struct Filmstrip<'a>(pub &'a Trace);

/// The window every panel shows: half its width, and its lowest and highest point (m).
struct Window {
    half_width: f64,
    bottom: f64,
    top: f64,
}

impl Window {
    fn of(frames: &[Frame]) -> Window {
        let points = || {
            frames
                .iter()
                .flat_map(|f| f.outlines.iter().flatten().map(move |p| (f.base, *p)))
        };
        let reach = points()
            .map(|(base, p)| (p[0] - base[0]).abs())
            .fold(0.0, f64::max);
        let top = points().map(|(_, p)| p[1]).fold(0.0, f64::max);
        let bottom = points().map(|(_, p)| p[1]).fold(0.0, f64::min);
        // Square panels at one scale, with a margin, and never degenerate.
        let span = (2.0 * reach).max(top - bottom).max(0.05) * 1.15;
        Window {
            half_width: span / 2.0,
            bottom: bottom - span * 0.05,
            top: bottom - span * 0.05 + span,
        }
    }
}

impl Filmstrip<'_> {
    /// A panel per frame, up to `COLUMNS` to a row.
    fn grid(&self) -> Grid {
        let frames = self.0.frames.len();
        Grid {
            panels: frames,
            columns: frames.clamp(1, COLUMNS),
        }
    }
}

impl Figure for Filmstrip<'_> {
    const NAME: &'static str = "filmstrip";
    const TITLE: &'static str = "Filmstrip";

    fn size(&self) -> (u32, u32) {
        self.grid().size((PANEL, PANEL))
    }

    fn draw<DB: Backend>(&self, root: &Area<DB>) -> Draw {
        let trace = self.0;
        let title = format!(
            "{}: {} walks {:.3} m in {:.2} s",
            Self::TITLE,
            trace.robot,
            trace.fitness,
            trace.times.last().copied().unwrap_or_default()
        );
        let grid = self.grid();
        let columns = grid.columns;
        let panels = grid.split(root, &title)?;
        let window = Window::of(&trace.frames);
        for (i, (frame, panel)) in trace.frames.iter().zip(&panels).enumerate() {
            let x = frame.base[0] - window.half_width..frame.base[0] + window.half_width;
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("t = {:.2} s", frame.time),
                    ("sans-serif", chart::AXIS),
                )
                .margin(8)
                .x_label_area_size(40)
                .y_label_area_size(if i % columns == 0 { 50 } else { 20 })
                .build_cartesian_2d(x.clone(), window.bottom..window.top)?;
            let mut axes = chart::axes(&mut chart, "forward (m)", "up (m)");
            axes.x_labels(4).y_labels(4).disable_mesh();
            if i % columns != 0 {
                axes.y_desc("").y_label_formatter(&|_| String::new());
            }
            axes.draw()?;
            let ground = RGBColor(120, 90, 60).stroke_width(2);
            chart.draw_series(LineSeries::new([(x.start, 0.0), (x.end, 0.0)], ground))?;
            let fill = chart::colour(i).mix(0.45).filled();
            for outline in &frame.outlines {
                let points: Vec<(f64, f64)> = outline.iter().map(|p| (p[0], p[1])).collect();
                chart.draw_series([Polygon::new(points.clone(), fill)])?;
                let closed = points.iter().chain(points.first()).copied();
                chart.draw_series(LineSeries::new(closed, BLACK))?;
            }
            let base = (frame.base[0], frame.base[1]);
            chart.draw_series([Circle::new(base, 3, BLACK.filled())])?;
        }
        Ok(())
    }
}
