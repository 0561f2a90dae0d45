//! SVG plots for the examples' figures (`plotters`, SVG backend, no system fonts needed).

use plotters::element::ErrorBar;
use plotters::prelude::*;

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mark {
    /// Filled circles with vertical error bars (the third value of each point).
    Points,
    /// A solid line through the points.
    Line,
    /// A dashed line through the points.
    Dashed,
}

/// One labelled series of `(x, y, y_err)` points, its colour an index into the palette.
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64, f64)>,
    pub mark: Mark,
    pub color: usize,
}

impl Series {
    /// A series without points yet.
    pub fn new(label: impl Into<String>, mark: Mark, color: usize) -> Self {
        let (label, points) = (label.into(), Vec::new());
        Self {
            label,
            points,
            mark,
            color,
        }
    }

    /// A curve `y = f(x)` sampled at 101 points over `[x0, x1]` (where it is finite).
    pub fn curve(
        label: impl Into<String>,
        mark: Mark,
        color: usize,
        (x0, x1): (f64, f64),
        f: impl Fn(f64) -> f64,
    ) -> Self {
        let mut s = Self::new(label, mark, color);
        s.points = (0..=100)
            .map(|k| x0 + (x1 - x0) * k as f64 / 100.0)
            .map(|x| (x, f(x), 0.0))
            .filter(|p| p.1.is_finite())
            .collect();
        s
    }
}

/// One panel: axes, labels and series; a fixed y range, or by default the data's range with
/// a margin.
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub y_range: Option<(f64, f64)>,
}

impl Panel {
    pub fn new(title: impl Into<String>, x_label: &str, y_label: &str) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            y_range: None,
        }
    }

    /// A series of points per distinct `key` of `rows` (coloured in order of first appearance),
    /// labelled by `label`, a point per row where `point` gives one.
    pub fn groups<R, K: PartialEq>(
        &mut self,
        rows: &[R],
        key: impl Fn(&R) -> K,
        label: impl Fn(&K) -> String,
        point: impl Fn(&R) -> Option<(f64, f64, f64)>,
    ) {
        let mut keys = Vec::new();
        for k in rows.iter().map(&key) {
            if !keys.contains(&k) {
                keys.push(k);
            }
        }
        for (c, k) in keys.iter().enumerate() {
            let mut s = Series::new(label(k), Mark::Points, c);
            s.points = (rows.iter().filter(|r| key(r) == *k))
                .filter_map(&point)
                .collect();
            self.series.push(s);
        }
    }

    /// The x and y ranges: a point without a finite position is not drawn and sets none.
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        let points = self.series.iter().flat_map(|s| &s.points);
        for &(x, y, e) in points.filter(|p| p.0.is_finite() && p.1.is_finite()) {
            let e = if e.is_finite() { e } else { 0.0 };
            (x0, x1) = (x0.min(x), x1.max(x));
            (y0, y1) = (y0.min(y - e), y1.max(y + e));
        }
        if x0 > x1 {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        let pad = |a: f64, b: f64| {
            let d = if b > a { 0.05 * (b - a) } else { 0.5 };
            (a - d, b + d)
        };
        (pad(x0, x1), self.y_range.unwrap_or_else(|| pad(y0, y1)))
    }
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(23, 190, 207),
    RGBColor(127, 127, 127),
];

/// Write `panels` as one SVG (rank 0), `columns` panels per row, each `w x h` pixels.
pub fn write_svg(
    path: &str,
    panels: &[Panel],
    columns: usize,
    (w, h): (u32, u32),
) -> Result<(), String> {
    if !super::is_root() {
        return Ok(());
    }
    let columns = columns.max(1);
    let rows = panels.len().div_ceil(columns).max(1);
    let root = SVGBackend::new(path, (w * columns as u32, h * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    for (area, panel) in root.split_evenly((rows, columns)).iter().zip(panels) {
        draw_panel(area, panel).map_err(|e| format!("{path}: {e}"))?;
    }
    root.present().map_err(|e| format!("{path}: {e}"))
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    p: &Panel,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let ((x0, x1), (y0, y1)) = p.ranges();
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    // tiny ranges (a sum of forces that cancel to round-off) in scientific notation
    let sci = |y: &f64| format!("{y:.1e}");
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .light_line_style(WHITE.mix(0.0));
    if (y1 - y0).abs() < 1e-3 {
        mesh.y_label_formatter(&sci);
    }
    mesh.draw()?;
    for s in &p.series {
        let c = PALETTE[s.color % PALETTE.len()];
        // keep inside the axes: curves are cut at the y range, error bars clamped to it
        let inside = |y: f64| (y0..=y1).contains(&y);
        let xy = (s.points.iter())
            .filter(|p| p.0.is_finite() && inside(p.1))
            .map(|&(x, y, _)| (x, y));
        let anno = match s.mark {
            Mark::Points => {
                let drawn = s
                    .points
                    .iter()
                    .filter(|p| [p.0, p.1, p.2].iter().all(|v| v.is_finite()));
                chart.draw_series(drawn.map(|&(x, y, e)| {
                    let (lo, hi) = ((y - e).max(y0), (y + e).min(y1));
                    ErrorBar::new_vertical(x, lo, y.clamp(y0, y1), hi, c.stroke_width(1), 6)
                }))?;
                chart.draw_series(xy.map(|(x, y)| Circle::new((x, y), 3, c.filled())))?
            }
            Mark::Line => chart.draw_series(LineSeries::new(xy, c.stroke_width(2)))?,
            Mark::Dashed => {
                chart.draw_series(DashedLineSeries::new(xy, 6, 4, c.stroke_width(2)))?
            }
        };
        // an unlabelled series (marks over a labelled line) stays out of the legend
        if !s.label.is_empty() {
            anno.label(s.label.as_str()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
            });
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()?;
    Ok(())
}
