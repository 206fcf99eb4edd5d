//! What every plot shares: drawing one figure onto both backends (SVG, and PNG through the
//! bitmap backend with the embedded font, so no system fonts are needed), the text sizes, the
//! colours, category axes and value ranges.

use super::error::ReportError;
use plotters::chart::MeshStyle;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::ops::Range;
use std::path::Path;
use std::sync::OnceLock;

pub type Draw = Result<(), Box<dyn std::error::Error>>;

pub const CAPTION: u32 = 26;
pub const LABEL: u32 = 15;
pub const AXIS: u32 = 17;
pub const SIZE: (u32, u32) = (1000, 600);

/// A plotters backend whose errors can be boxed into a [`Draw`]: SVG, PNG, any figure's.
pub trait Backend: DrawingBackend<ErrorType: 'static> {}

impl<DB: DrawingBackend<ErrorType: 'static>> Backend for DB {}

/// The whole area a figure is drawn on.
pub type Area<DB> = DrawingArea<DB, Shift>;

/// A figure that can draw itself on any backend.
pub trait Figure {
    /// The file name, without extension.
    const NAME: &'static str;
    /// What it shows (its caption starts with this).
    const TITLE: &'static str;
    fn size(&self) -> (u32, u32) {
        SIZE
    }
    fn draw<DB: Backend>(&self, root: &Area<DB>) -> Draw;
}

/// A figure that was drawn: its file name (without extension) and what it shows.
#[derive(Debug, Clone)]
pub struct Plot {
    pub name: String,
    pub title: String,
}

/// Draws `figure` as `NAME.svg` and `NAME.png` in `dir`.
pub fn save<F: Figure>(figure: &F, dir: &Path) -> Result<Plot, ReportError> {
    let name = F::NAME;
    let failed = |e: Box<dyn std::error::Error>| ReportError::Plot {
        name: name.to_string(),
        message: e.to_string(),
    };
    register_fonts().map_err(failed)?;
    let svg = dir.join(format!("{name}.svg"));
    present(figure, SVGBackend::new(&svg, figure.size())).map_err(failed)?;
    let png = dir.join(format!("{name}.png"));
    present(figure, BitMapBackend::new(&png, figure.size())).map_err(failed)?;
    Ok(Plot {
        name: name.to_string(),
        title: F::TITLE.to_string(),
    })
}

fn present<DB: Backend>(figure: &impl Figure, backend: DB) -> Draw {
    let root = backend.into_drawing_area();
    root.fill(&WHITE)?;
    figure.draw(&root)?;
    root.present()?;
    Ok(())
}

/// Registers the embedded font as plotters' "sans-serif", once per process.
fn register_fonts() -> Result<(), Box<dyn std::error::Error>> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        )
        .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err("the embedded font did not load".into())
    }
}

/// The colour of series `i`.
pub fn colour(i: usize) -> RGBAColor {
    Palette99::pick(i).to_rgba()
}

/// An x axis of `n` categories with one tick each, at 0, 1, .., n - 1; continuous, so that
/// bars and points can stand beside a tick.
pub struct Categories(pub usize);

impl Categories {
    fn linear(&self) -> RangedCoordf64 {
        self.range().into()
    }
}

impl Ranged for Categories {
    type ValueType = f64;
    type FormatOption = DefaultFormatting;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.linear().map(value, limit)
    }

    fn key_points<H: KeyPointHint>(&self, _hint: H) -> Vec<f64> {
        (0..self.0).map(|i| i as f64).collect()
    }

    fn range(&self) -> Range<f64> {
        -0.5..self.0 as f64 - 0.5
    }
}

/// The label of the category at tick `x`.
fn category_label(labels: &[String], x: f64) -> String {
    labels
        .get(x.round().max(0.0) as usize)
        .cloned()
        .unwrap_or_default()
}

/// A range holding every finite value, padded by 8%; (0, 1) when there is none.
pub fn range_of(values: impl IntoIterator<Item = f64>) -> Range<f64> {
    let (lo, hi) = values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo > hi {
        return 0.0..1.0;
    }
    let pad = if hi > lo {
        (hi - lo) * 0.08
    } else {
        lo.abs().max(1.0) * 0.1
    };
    lo - pad..hi + pad
}

/// A step curve (a best-so-far, constant between improvements) drawn exactly with few points:
/// the first and last points and, at each change, the corner before it and the new value; a
/// run of 10,000 rounds with a hundred improvements is drawn with some two hundred points.
pub fn steps(points: impl IntoIterator<Item = (f64, f64)>) -> Vec<(f64, f64)> {
    let mut kept: Vec<(f64, f64)> = Vec::new();
    let mut last = None;
    for (x, y) in points {
        match kept.last() {
            Some(&(_, previous)) if previous == y => {}
            Some(&(_, previous)) => kept.extend([(x, previous), (x, y)]),
            None => kept.push((x, y)),
        }
        last = Some((x, y));
    }
    if let Some(end) = last
        && kept.last() != Some(&end)
    {
        kept.push(end);
    }
    kept
}

/// `range` with room above its values for a legend in an upper corner.
pub fn headroom(range: Range<f64>) -> Range<f64> {
    range.start..range.end + (range.end - range.start) * 0.25
}

/// A range from zero to past the largest value, for bars.
pub fn from_zero(values: impl IntoIterator<Item = f64>) -> Range<f64> {
    let top = range_of(values.into_iter().chain([0.0])).end;
    0.0..top.max(1e-9)
}

/// A legend entry: a short line.
pub fn line_key<DB: DrawingBackend>(
    style: ShapeStyle,
) -> impl Fn((i32, i32)) -> DynElement<'static, DB, (i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style).into_dyn()
}

/// A legend entry: a filled square.
pub fn box_key<DB: DrawingBackend>(
    style: ShapeStyle,
) -> impl Fn((i32, i32)) -> DynElement<'static, DB, (i32, i32)> {
    move |(x, y)| Rectangle::new([(x, y - 6), (x + 12, y + 6)], style.filled()).into_dyn()
}

/// A legend entry: a marker.
pub fn point_key<DB: DrawingBackend>(
    style: ShapeStyle,
) -> impl Fn((i32, i32)) -> DynElement<'static, DB, (i32, i32)> {
    move |(x, y)| Circle::new((x + 10, y), 4, style).into_dyn()
}

/// Draws the chart's legend in the usual place and style.
pub fn legend<'a, DB: Backend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Draw {
    chart
        .configure_series_labels()
        .position(position)
        .label_font(("sans-serif", LABEL))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// The area under a figure's title, for figures made of several charts.
pub fn headed<DB: DrawingBackend>(
    root: &Area<DB>,
    title: &str,
) -> Result<Area<DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    root.margin(10, 0, 0, 0)
        .titled(title, ("sans-serif", CAPTION))
}

/// Panels in reading order, `columns` to a row, under a figure's title: the figures of one
/// episode, a panel per moment or per joint.
pub struct Grid {
    pub panels: usize,
    pub columns: usize,
}

impl Grid {
    /// The height kept above the panels for the title.
    const TITLE_HEIGHT: u32 = 50;

    /// At least one, so that a figure without panels still has its title.
    pub fn rows(&self) -> usize {
        self.panels.div_ceil(self.columns).max(1)
    }

    /// The figure's size with every panel `(width, height)` and the title above them.
    pub fn size(&self, (width, height): (u32, u32)) -> (u32, u32) {
        (
            self.columns as u32 * width,
            self.rows() as u32 * height + Self::TITLE_HEIGHT,
        )
    }

    /// Writes `title` on `root` and returns the panels below it, in reading order.
    pub fn split<DB: Backend>(
        &self,
        root: &Area<DB>,
        title: &str,
    ) -> Result<Vec<Area<DB>>, DrawingAreaErrorKind<DB::ErrorType>> {
        Ok(headed(root, title)?.split_evenly((self.rows(), self.columns)))
    }
}

/// A chart builder with the title and the room the axis labels need.
pub fn titled<'a, 'b, DB: DrawingBackend>(
    area: &'a Area<DB>,
    title: &str,
) -> ChartBuilder<'a, 'b, DB> {
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(title, ("sans-serif", CAPTION))
        .margin(16)
        .x_label_area_size(52)
        .y_label_area_size(76);
    builder
}

/// The axes of `chart`, described (with units) in the usual text sizes; the caller may set
/// more before drawing them.
pub fn axes<'a, 'b, DB, X, Y>(
    chart: &'b mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    x_desc: &str,
    y_desc: &str,
) -> MeshStyle<'a, 'b, X, Y, DB>
where
    DB: DrawingBackend,
    X: Ranged + ValueFormatter<X::ValueType>,
    Y: Ranged + ValueFormatter<Y::ValueType>,
{
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(("sans-serif", LABEL))
        .axis_desc_style(("sans-serif", AXIS));
    mesh
}

/// A chart of one category per configuration along x (named by `labels`) against `y`, its
/// axes drawn.
pub fn by_category<'a, DB: Backend>(
    root: &'a Area<DB>,
    title: &str,
    labels: &[String],
    y: Range<f64>,
    y_desc: &str,
) -> Result<ChartContext<'a, DB, Cartesian2d<Categories, RangedCoordf64>>, Box<dyn std::error::Error>>
{
    let mut chart = titled(root, title).build_cartesian_2d(Categories(labels.len()), y)?;
    axes(&mut chart, "configuration", y_desc)
        .disable_x_mesh()
        .x_label_formatter(&|x| category_label(labels, *x))
        .draw()?;
    Ok(chart)
}
