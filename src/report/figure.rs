//! Figures: a small description of line/point plots in panels, drawn as SVG with
//! plotters, and rendered to PNG from that SVG with resvg (system fonts via fontdb,
//! DejaVu Sans as the sans-serif family).

use super::files::write_file;
use crate::error::{Error, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor;
use resvg::usvg;
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// Solid line.
    Line,
    /// Dashed line.
    Dashed,
    /// Markers only.
    Points,
    /// Solid line with markers.
    LinePoints,
}

/// One series of a panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend entry (empty = not in the legend).
    pub name: String,
    /// RGB colour.
    pub color: (u8, u8, u8),
    /// Line or markers.
    pub style: Style,
    /// Line width, px.
    pub width: u32,
    /// The points (x, y); non-finite points are skipped (and break the line).
    pub points: Vec<(f64, f64)>,
    /// An optional shaded band (x, low, high) drawn under the series.
    pub band: Option<Vec<(f64, f64, f64)>>,
}

impl Series {
    /// A solid line of width 2.
    pub fn line(name: &str, color: (u8, u8, u8), points: Vec<(f64, f64)>) -> Self {
        Self {
            name: name.to_string(),
            color,
            style: Style::Line,
            width: 2,
            points,
            band: None,
        }
    }

    /// The same series drawn with `style`.
    pub fn with_style(mut self, style: Style) -> Self {
        self.style = style;
        self
    }

    /// The same series with line width `w`.
    pub fn with_width(mut self, w: u32) -> Self {
        self.width = w;
        self
    }

    /// The same series with a shaded band.
    pub fn with_band(mut self, band: Vec<(f64, f64, f64)>) -> Self {
        self.band = Some(band);
        self
    }
}

/// Where a panel's legend goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LegendPos {
    /// Upper right (default).
    #[default]
    UpperRight,
    /// Upper left.
    UpperLeft,
    /// Lower right.
    LowerRight,
    /// Lower left.
    LowerLeft,
    /// No legend.
    None,
}

/// One panel: axes, labels and series.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Panel {
    /// Panel caption (drawn above the plot area; may be empty).
    pub title: String,
    /// X-axis label with unit.
    pub x_label: String,
    /// Y-axis label with unit.
    pub y_label: String,
    /// Logarithmic y axis (non-positive values are skipped).
    pub log_y: bool,
    /// Fixed x range (default: the data's).
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range (default: the data's, padded).
    pub y_range: Option<(f64, f64)>,
    /// Custom x tick labels at these positions (for categories).
    pub x_ticks: Option<Vec<(f64, String)>>,
    /// Vertical marker lines with labels (e.g. section boundaries).
    pub markers: Vec<(f64, String)>,
    /// Shaded vertical spans (x0, x1, label), e.g. the sections of a log.
    pub spans: Vec<(f64, f64, String)>,
    /// Where the legend goes.
    pub legend: LegendPos,
    /// The series, drawn in order.
    pub series: Vec<Series>,
}

/// A figure: a title and panels on a grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// Title on top of the figure.
    pub title: String,
    /// Panels, row by row.
    pub panels: Vec<Panel>,
    /// Number of panel columns.
    pub cols: usize,
    /// Width of the figure, px.
    pub width: u32,
    /// Height of each panel row, px.
    pub row_height: u32,
}

impl Figure {
    /// A figure of `panels` in one column, 1000 px wide, 380 px per row.
    pub fn new(title: &str, panels: Vec<Panel>) -> Self {
        Self {
            title: title.to_string(),
            panels,
            cols: 1,
            width: 1000,
            row_height: 380,
        }
    }

    /// Total height, px.
    pub fn height(&self) -> u32 {
        let rows = self.panels.len().div_ceil(self.cols.max(1)).max(1) as u32;
        rows * self.row_height + TITLE_H
    }
}

const TITLE_H: u32 = 48;
const FONT: &str = "sans-serif";

/// Palette: grey for the raw gyro, black for the truth, then methods.
pub mod colors {
    /// The raw (uncompensated) gyro.
    pub const RAW: (u8, u8, u8) = (130, 130, 130);
    /// The truth.
    pub const TRUTH: (u8, u8, u8) = (0, 0, 0);
    /// PSO.
    pub const PSO: (u8, u8, u8) = (31, 119, 180);
    /// MOA.
    pub const MOA: (u8, u8, u8) = (255, 127, 14);
    /// IMOA.
    pub const IMOA: (u8, u8, u8) = (44, 160, 44);
    /// LM.
    pub const LM: (u8, u8, u8) = (214, 39, 40);
    /// IMOA+LM.
    pub const IMOA_LM: (u8, u8, u8) = (148, 103, 189);
    /// Extra colours for other series.
    pub const EXTRA: [(u8, u8, u8); 4] = [
        (140, 86, 75),
        (227, 119, 194),
        (23, 190, 207),
        (188, 189, 34),
    ];
}

fn data_range(p: &Panel) -> ((f64, f64), (f64, f64)) {
    let ok_y = |y: f64| y.is_finite() && (!p.log_y || y > 0.0);
    let mut xs = (f64::INFINITY, f64::NEG_INFINITY);
    let mut ys = (f64::INFINITY, f64::NEG_INFINITY);
    let mut see = |x: f64, y: f64| {
        if x.is_finite() && ok_y(y) {
            xs = (xs.0.min(x), xs.1.max(x));
            ys = (ys.0.min(y), ys.1.max(y));
        }
    };
    for s in &p.series {
        for &(x, y) in &s.points {
            see(x, y);
        }
        if let Some(b) = &s.band {
            for &(x, lo, hi) in b {
                see(x, lo);
                see(x, hi);
            }
        }
    }
    if !xs.0.is_finite() {
        xs = (0.0, 1.0);
    }
    if !ys.0.is_finite() {
        ys = if p.log_y { (0.1, 1.0) } else { (0.0, 1.0) };
    }
    let x = p.x_range.unwrap_or(if xs.1 > xs.0 {
        xs
    } else {
        (xs.0 - 0.5, xs.0 + 0.5)
    });
    let y = p.y_range.unwrap_or_else(|| {
        if p.log_y {
            let (lo, hi) = if ys.1 > ys.0 * 1.0001 {
                ys
            } else {
                (ys.0 / 2.0, ys.0 * 2.0)
            };
            let f = (hi / lo).powf(0.06);
            (lo / f, hi * f)
        } else {
            let (lo, hi) = ys;
            let span = if hi > lo { hi - lo } else { lo.abs().max(1e-9) };
            (lo - 0.07 * span, hi + 0.07 * span)
        }
    });
    (x, y)
}

fn rgb(c: (u8, u8, u8)) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// Segments of consecutive drawable points (non-finite points break the line).
fn segments(points: &[(f64, f64)], log_y: bool) -> Vec<Vec<(f64, f64)>> {
    let mut out = vec![Vec::new()];
    for &(x, y) in points {
        if x.is_finite() && y.is_finite() && (!log_y || y > 0.0) {
            out.last_mut().expect("non-empty").push((x, y));
        } else if !out.last().expect("non-empty").is_empty() {
            out.push(Vec::new());
        }
    }
    out.retain(|s| !s.is_empty());
    out
}

fn tick_fmt(v: f64, step: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.0e}");
    }
    let dec = if step > 0.0 {
        (-(step.log10().floor())).clamp(0.0, 6.0) as usize
    } else {
        2
    };
    format!("{v:.dec$}")
}

macro_rules! draw_chart {
    ($chart:ident, $p:ident, $xr:ident, $yr:ident) => {{
        let xstep = ($xr.1 - $xr.0) / 8.0;
        let ystep = ($yr.1 - $yr.0) / 6.0;
        let xfmt = |v: &f64| match &$p.x_ticks {
            Some(t) => t
                .iter()
                .find(|(x, _)| (x - v).abs() < 1e-6)
                .map(|(_, s)| s.clone())
                .unwrap_or_default(),
            None => tick_fmt(*v, xstep),
        };
        let log_y = $p.log_y;
        let yfmt = |v: &f64| {
            if log_y {
                let a = v.abs();
                if (1e-3..1e4).contains(&a) {
                    let s = format!("{v:.4}");
                    let s = s.trim_end_matches('0').trim_end_matches('.').to_string();
                    s
                } else {
                    format!("{v:.0e}")
                }
            } else {
                tick_fmt(*v, ystep)
            }
        };
        let mut mesh = $chart.configure_mesh();
        mesh.x_desc($p.x_label.as_str())
            .y_desc($p.y_label.as_str())
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(205, 205, 205))
            .x_label_formatter(&xfmt)
            .y_label_formatter(&yfmt);
        if let Some(t) = &$p.x_ticks {
            mesh.x_labels(4 * t.len().max(1) + 1);
        } else {
            mesh.x_labels(9);
        }
        mesh.y_labels(7);
        mesh.draw()
            .map_err(|e| Error::Internal(format!("drawing axes: {e:?}")))?;
        for (x0, x1, label) in &$p.spans {
            $chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(*x0, $yr.0), (*x1, $yr.1)],
                    RGBColor(120, 120, 200).mix(0.12).filled(),
                )))
                .map_err(|e| Error::Internal(format!("drawing spans: {e:?}")))?;
            if !label.is_empty() {
                $chart
                    .draw_series(std::iter::once(Text::new(
                        label.clone(),
                        (*x0, $yr.1),
                        (FONT, 13).into_font().color(&RGBColor(60, 60, 120)),
                    )))
                    .map_err(|e| Error::Internal(format!("drawing labels: {e:?}")))?;
            }
        }
        for (x, label) in &$p.markers {
            let st = ShapeStyle::from(&RGBColor(120, 120, 120)).stroke_width(1);
            $chart
                .draw_series(DashedLineSeries::new(
                    vec![(*x, $yr.0), (*x, $yr.1)],
                    4,
                    4,
                    st,
                ))
                .map_err(|e| Error::Internal(format!("drawing markers: {e:?}")))?;
            if !label.is_empty() {
                $chart
                    .draw_series(std::iter::once(Text::new(
                        label.clone(),
                        (*x, $yr.1),
                        (FONT, 13).into_font().color(&RGBColor(80, 80, 80)),
                    )))
                    .map_err(|e| Error::Internal(format!("drawing labels: {e:?}")))?;
            }
        }
        let mut any_label = false;
        for s in &$p.series {
            let c = rgb(s.color);
            if let Some(band) = &s.band {
                let mut poly: Vec<(f64, f64)> = band
                    .iter()
                    .filter(|b| b.0.is_finite() && b.1.is_finite() && (!log_y || b.1 > 0.0))
                    .map(|b| (b.0, b.1))
                    .collect();
                let upper: Vec<(f64, f64)> = band
                    .iter()
                    .rev()
                    .filter(|b| b.0.is_finite() && b.2.is_finite() && (!log_y || b.2 > 0.0))
                    .map(|b| (b.0, b.2))
                    .collect();
                poly.extend(upper);
                if poly.len() >= 3 {
                    $chart
                        .draw_series(std::iter::once(Polygon::new(poly, c.mix(0.18).filled())))
                        .map_err(|e| Error::Internal(format!("drawing band: {e:?}")))?;
                }
            }
            let style = ShapeStyle::from(&c).stroke_width(s.width);
            let segs = segments(&s.points, log_y);
            let mut labelled = false;
            for seg in segs {
                if s.style == Style::LinePoints {
                    $chart
                        .draw_series(seg.iter().map(|&p| Circle::new(p, 3, c.filled())))
                        .map_err(|e| Error::Internal(format!("drawing series: {e:?}")))?;
                }
                let ann = match s.style {
                    Style::Line | Style::LinePoints => $chart
                        .draw_series(LineSeries::new(seg.clone(), style))
                        .map_err(|e| Error::Internal(format!("drawing series: {e:?}")))?,
                    Style::Dashed => $chart
                        .draw_series(DashedLineSeries::new(seg.clone(), 8, 5, style))
                        .map_err(|e| Error::Internal(format!("drawing series: {e:?}")))?,
                    Style::Points => $chart
                        .draw_series(seg.iter().map(|&p| Circle::new(p, 4, c.filled())))
                        .map_err(|e| Error::Internal(format!("drawing series: {e:?}")))?,
                };
                if !labelled && !s.name.is_empty() {
                    labelled = true;
                    any_label = true;
                    let st = s.style;
                    let w = s.width;
                    ann.label(s.name.clone()).legend(move |(x, y)| {
                        let sty = ShapeStyle::from(&c).stroke_width(w);
                        let none = ShapeStyle::from(&TRANSPARENT);
                        let (s1, s2, dot) = match st {
                            Style::Points => (none, none, c.filled()),
                            Style::Dashed => (sty, sty, none),
                            Style::LinePoints => (sty, sty, c.filled()),
                            Style::Line => (sty, sty, none),
                        };
                        let gap = if st == Style::Dashed { 13 } else { 8 };
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(0, 0), (8, 0)], s1)
                            + PathElement::new(vec![(gap, 0), (20, 0)], s2)
                            + Circle::new((10, 0), 4, dot)
                    });
                }
            }
        }
        if any_label && $p.legend != LegendPos::None {
            let pos = match $p.legend {
                LegendPos::UpperLeft => SeriesLabelPosition::UpperLeft,
                LegendPos::LowerRight => SeriesLabelPosition::LowerRight,
                LegendPos::LowerLeft => SeriesLabelPosition::LowerLeft,
                _ => SeriesLabelPosition::UpperRight,
            };
            $chart
                .configure_series_labels()
                .position(pos)
                .label_font((FONT, 14))
                .background_style(WHITE.mix(0.88))
                .border_style(RGBColor(160, 160, 160))
                .draw()
                .map_err(|e| Error::Internal(format!("drawing legend: {e:?}")))?;
        }
    }};
}

/// Tick values of a log axis over `[lo, hi]`: labelled ticks at 1, 2, 5 x 10^k (all of
/// 1..9 x 10^k when the range is under a decade and a half), grid lines at 1..9 x 10^k.
fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    let mut bold = Vec::new();
    let mut light = Vec::new();
    if !(lo > 0.0 && hi > lo) {
        return (bold, light);
    }
    let dense = hi / lo < 30.0;
    let sparse = hi / lo > 2000.0;
    let k0 = lo.log10().floor() as i32 - 1;
    let k1 = hi.log10().ceil() as i32 + 1;
    for k in k0..=k1 {
        let p = 10f64.powi(k);
        for m in 1..=9 {
            let v = m as f64 * p;
            if v < lo || v > hi {
                continue;
            }
            if dense || m == 1 || (!sparse && (m == 2 || m == 5)) {
                bold.push(v);
            } else {
                light.push(v);
            }
        }
    }
    if bold.len() < 2 {
        bold.append(&mut light);
        bold.sort_by(f64::total_cmp);
    }
    (bold, light)
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<()> {
    let (xr, yr) = data_range(p);
    let mut b = ChartBuilder::on(area);
    b.margin_left(12)
        .margin_right(22)
        .margin_top(8)
        .margin_bottom(8)
        .x_label_area_size(48)
        .y_label_area_size(78);
    if !p.title.is_empty() {
        b.caption(p.title.as_str(), (FONT, 18));
    }
    if p.log_y {
        let (bold, light) = log_ticks(yr.0, yr.1);
        let mut chart = b
            .build_cartesian_2d(
                xr.0..xr.1,
                (yr.0..yr.1)
                    .log_scale()
                    .with_key_points(bold)
                    .with_light_points(light),
            )
            .map_err(|e| Error::Internal(format!("building chart: {e:?}")))?;
        draw_chart!(chart, p, xr, yr);
    } else {
        let mut chart = b
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(|e| Error::Internal(format!("building chart: {e:?}")))?;
        draw_chart!(chart, p, xr, yr);
    }
    Ok(())
}

/// Draw a figure as an SVG document.
pub fn render_svg(fig: &Figure) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (fig.width, fig.height())).into_drawing_area();
        root.fill(&WHITE)
            .map_err(|e| Error::Internal(format!("{e:?}")))?;
        let (top, body) = root.split_vertically(TITLE_H);
        top.draw_text(
            &fig.title,
            &TextStyle::from((FONT, 22).into_font().style(FontStyle::Bold)).pos(
                text_anchor::Pos::new(text_anchor::HPos::Center, text_anchor::VPos::Center),
            ),
            (fig.width as i32 / 2, TITLE_H as i32 / 2),
        )
        .map_err(|e| Error::Internal(format!("{e:?}")))?;
        let cols = fig.cols.max(1);
        let rows = fig.panels.len().div_ceil(cols).max(1);
        let areas = body.split_evenly((rows, cols));
        for (p, a) in fig.panels.iter().zip(areas.iter()) {
            draw_panel(a, p)?;
        }
        root.present()
            .map_err(|e| Error::Internal(format!("{e:?}")))?;
    }
    Ok(svg)
}

fn fontdb() -> Arc<usvg::fontdb::Database> {
    static DB: OnceLock<Arc<usvg::fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = usvg::fontdb::Database::new();
        db.load_system_fonts();
        let dejavu = Path::new("/usr/share/fonts/truetype/dejavu");
        if dejavu.is_dir() {
            db.load_fonts_dir(dejavu);
        }
        db.set_sans_serif_family("DejaVu Sans");
        Arc::new(db)
    })
    .clone()
}

/// Render an SVG document to PNG bytes (resvg; system fonts, DejaVu Sans for sans-serif).
pub fn svg_to_png(svg: &str) -> Result<Vec<u8>> {
    let opt = usvg::Options {
        fontdb: fontdb(),
        font_family: "DejaVu Sans".into(),
        ..Default::default()
    };
    let tree = usvg::Tree::from_str(svg, &opt)
        .map_err(|e| Error::Internal(format!("parsing the SVG: {e}")))?;
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| Error::Internal("empty figure".into()))?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    pixmap
        .encode_png()
        .map_err(|e| Error::Internal(format!("encoding the PNG: {e}")))
}

/// Write `DIR/STEM.svg` and `DIR/STEM.png`; returns the two paths.
pub fn save(fig: &Figure, dir: &Path, stem: &str) -> Result<(PathBuf, PathBuf)> {
    let svg = render_svg(fig)?;
    let png = svg_to_png(&svg)?;
    let ps = dir.join(format!("{stem}.svg"));
    let pp = dir.join(format!("{stem}.png"));
    write_file(&ps, svg.as_bytes())?;
    write_file(&pp, &png)?;
    Ok((ps, pp))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig() -> Figure {
        let pts: Vec<(f64, f64)> = (0..50)
            .map(|i| (i as f64, 1.0 + (i as f64).sin()))
            .collect();
        let mut p1 = Panel {
            title: "panel".into(),
            x_label: "time (s)".into(),
            y_label: "rate (deg/s)".into(),
            markers: vec![(10.0, "x_rot".into())],
            ..Default::default()
        };
        p1.series.push(
            Series::line("a", colors::IMOA, pts.clone())
                .with_band(pts.iter().map(|&(x, y)| (x, y - 0.2, y + 0.2)).collect()),
        );
        p1.series
            .push(Series::line("b", colors::LM, pts.clone()).with_style(Style::Dashed));
        let mut p2 = p1.clone();
        p2.log_y = true;
        p2.series.push(
            Series::line(
                "c",
                colors::PSO,
                vec![(1.0, f64::NAN), (2.0, 0.5), (3.0, -1.0)],
            )
            .with_style(Style::Points),
        );
        p2.x_ticks = Some(vec![(0.0, "zero".into()), (25.0, "mid".into())]);
        Figure::new("A test figure", vec![p1, p2])
    }

    #[test]
    fn svg_and_png() {
        let f = fig();
        let svg = render_svg(&f).unwrap();
        assert!(svg.starts_with("<svg"));
        assert!(svg.contains("A test figure") && svg.contains("rate (deg/s)"));
        assert!(svg.contains(">a\n") || svg.contains(">a<") || svg.contains("a\n</text>"));
        let png = svg_to_png(&svg).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let dir = tempfile::tempdir().unwrap();
        let (s, p) = save(&f, dir.path(), "fig").unwrap();
        assert!(s.exists() && p.exists());
    }

    #[test]
    fn segments_break_at_gaps() {
        let s = segments(
            &[(0.0, 1.0), (1.0, f64::NAN), (2.0, 2.0), (3.0, 3.0)],
            false,
        );
        assert_eq!(s.len(), 2);
        let s = segments(&[(0.0, 1.0), (1.0, -1.0), (2.0, 2.0)], true);
        assert_eq!(s.len(), 2);
        assert_eq!(tick_fmt(0.25, 0.05), "0.25");
        assert_eq!(tick_fmt(120.0, 20.0), "120");
    }
}
