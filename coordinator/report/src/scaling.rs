//! The coordinator's scaling figures (`trot bench coordinator`): one CSV row per load of N
//! worker sessions, and a figure of the coordinator's CPU per evaluation and its memory
//! against N (log scale), for docs/performance.md.

use crate::chart::{self, Area, Backend, Draw, Figure, Grid};
use crate::error::{ReportError, io};
use plotters::prelude::*;
use std::path::Path;

/// What one load measured: a row of the bench's CSV.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Row {
    pub sessions: u32,
    pub slots: u32,
    pub candidates: u32,
    pub runs: u32,
    /// Seconds until every session was welcomed, and until every one had a task.
    pub connect_s: f64,
    pub working_s: f64,
    /// Evaluations stored (committed with their rounds) per second, and answered per second.
    pub stored_per_s: f64,
    pub answered_per_s: f64,
    /// Coordinator CPU (user + system) per stored evaluation, in microseconds.
    pub cpu_us_per_evaluation: f64,
    /// Cores the coordinator kept busy over the window, and the load generator.
    pub coordinator_cores: f64,
    pub generator_cores: f64,
    pub resident_mib: f64,
    pub peak_mib: f64,
}

/// Writes `rows` as CSV to `path`.
pub fn write_csv(path: &Path, rows: &[Row]) -> Result<(), ReportError> {
    let failed = |source| ReportError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let mut writer = csv::Writer::from_path(path).map_err(failed)?;
    for row in rows {
        writer.serialize(row).map_err(failed)?;
    }
    writer.flush().map_err(io(path))
}

/// Reads the rows of the CSV at `path`.
pub fn read_csv(path: &Path) -> Result<Vec<Row>, ReportError> {
    let failed = |source| ReportError::Csv {
        path: path.to_path_buf(),
        source,
    };
    csv::Reader::from_path(path)
        .map_err(failed)?
        .deserialize()
        .collect::<Result<Vec<Row>, _>>()
        .map_err(failed)
}

/// Draws the rows of the CSV at `csv` as `performance-scaling.svg` and `.png` in `dir`.
pub fn plot(csv: &Path, dir: &Path) -> Result<chart::Plot, ReportError> {
    let rows = read_csv(csv)?;
    chart::save(&Scaling(rows), dir)
}

/// A panel of the figure: its title, its y axis and the value it plots of each row.
type Panel = (&'static str, &'static str, fn(&Row) -> f64);

/// CPU per evaluation and memory against sessions, side by side.
pub struct Scaling(pub Vec<Row>);

const GRID: Grid = Grid {
    panels: 2,
    columns: 2,
};

impl Figure for Scaling {
    const NAME: &'static str = "performance-scaling";
    const TITLE: &'static str = "The coordinator against the worker sessions connected";

    fn size(&self) -> (u32, u32) {
        GRID.size((600, 450))
    }

    fn draw<DB: Backend>(&self, root: &Area<DB>) -> Draw {
        let panels = GRID.split(root, Self::TITLE)?;
        let series: [Panel; 2] = [
            (
                "CPU per evaluation",
                "coordinator CPU (us per evaluation)",
                |r| r.cpu_us_per_evaluation,
            ),
            ("Memory", "coordinator resident memory (MiB)", |r| {
                r.resident_mib
            }),
        ];
        for (i, (panel, (title, y_desc, value))) in panels.iter().zip(series).enumerate() {
            let points: Vec<(f64, f64)> = self
                .0
                .iter()
                .map(|r| (f64::from(r.sessions), value(r)))
                .collect();
            let (lo, hi) = points
                .iter()
                .fold((f64::INFINITY, 0.0_f64), |(lo, hi), (x, _)| {
                    (lo.min(*x), hi.max(*x))
                });
            let x = if lo.is_finite() {
                lo / 2.0..hi * 2.0
            } else {
                1.0..10.0
            };
            let y = chart::from_zero(points.iter().map(|(_, y)| y * 1.15));
            let mut chart = chart::titled(panel, title).build_cartesian_2d(x.log_scale(), y)?;
            chart::axes(&mut chart, "worker sessions (log scale)", y_desc).draw()?;
            let colour = chart::colour(i);
            chart.draw_series(LineSeries::new(
                points.iter().copied(),
                colour.stroke_width(2),
            ))?;
            chart.draw_series(points.iter().map(|p| Circle::new(*p, 4, colour.filled())))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(sessions: u32, cpu: f64) -> Row {
        Row {
            sessions,
            slots: 1,
            candidates: 1000,
            runs: sessions.div_ceil(1000) + 1,
            connect_s: 0.1,
            working_s: 0.2,
            stored_per_s: 1000.0,
            answered_per_s: 1000.0,
            cpu_us_per_evaluation: cpu,
            coordinator_cores: 0.5,
            generator_cores: 0.6,
            resident_mib: 20.0,
            peak_mib: 21.0,
        }
    }

    #[test]
    fn rows_written_as_csv_read_back_the_same_and_plot_as_svg_and_png() {
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("scaling.csv");
        let rows = vec![row(10, 30.0), row(100, 25.0), row(1000, 24.0)];
        write_csv(&csv, &rows).unwrap();
        assert_eq!(read_csv(&csv).unwrap(), rows);
        let plot = plot(&csv, dir.path()).unwrap();
        let svg = std::fs::read_to_string(dir.path().join(format!("{}.svg", plot.name))).unwrap();
        assert!(svg.contains("CPU per evaluation") && svg.contains("Memory"));
        assert!(dir.path().join("performance-scaling.png").is_file());
    }
}
