//! Figures: a small description of line/point plots in panels, drawn as SVG with
//! plotters, and rendered to PNG from that SVG with resvg (system fonts via fontdb,
//! DejaVu Sans as the sans-serif family).
//!
//! What every figure gets from here, so that no caller has to think about it:
//!
//! - legends outside the data: beside the plot or below it (whichever costs the plot
//!   less room), or one legend for the whole figure under its panels
//!   ([`Figure::shared_legend`]); never inside the plotting area, and no axis is
//!   stretched to make room for one;
//! - axis ranges from the data (a fixed range is the caller's, and [`problems`] flags
//!   one that leaves much of the axis empty);
//! - series told apart by colour *and* by marker shape, line style and width, so that
//!   series lying on top of each other stay visible (a wide translucent line under a
//!   thin one, a large open marker around a small filled one);
//! - text measured with the font it is rendered with, so legends and titles fit.

use super::files::write_file;
use gyrocomp::error::{Error, Result};
use plotters::coord::ranged1d::{
    AsRangedCoord, DefaultFormatting, KeyPointHint, Ranged, ValueFormatter,
};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use resvg::usvg;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// Solid line.
    Line,
    /// Dashed line.
    Dashed,
    /// Dotted line.
    Dotted,
    /// Long dashes (a fourth line style beside solid, dashed and dotted).
    LongDashed,
    /// Markers only.
    Points,
    /// Solid line with markers.
    LinePoints,
    /// Dashed line with markers.
    DashedPoints,
}

impl Style {
    /// The dash pattern (on, off) in px; `None` for a solid line.
    fn dashes(self) -> Option<(u32, u32)> {
        match self {
            Style::Dashed | Style::DashedPoints => Some((8, 5)),
            Style::Dotted => Some((2, 4)),
            Style::LongDashed => Some((18, 6)),
            Style::Line | Style::LinePoints | Style::Points => None,
        }
    }

    fn has_line(self) -> bool {
        !matches!(self, Style::Points)
    }

    fn has_markers(self) -> bool {
        matches!(
            self,
            Style::Points | Style::LinePoints | Style::DashedPoints
        )
    }
}

/// The shape of a series' markers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Marker {
    /// A circle.
    Circle,
    /// A square.
    Square,
    /// A triangle pointing up.
    Triangle,
    /// A diamond.
    Diamond,
    /// An x-shaped cross (never filled).
    Cross,
    /// A plus sign (never filled).
    Plus,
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
    /// Opacity of the line and the markers, 0..=1 (1: opaque).
    pub opacity: f64,
    /// Marker shape (for [`Style::Points`] and [`Style::LinePoints`]).
    pub marker: Marker,
    /// Marker radius, px.
    pub marker_size: u32,
    /// Open (outlined) markers instead of filled ones.
    pub hollow: bool,
    /// The points (x, y); non-finite points are skipped (and break the line).
    pub points: Vec<(f64, f64)>,
    /// An optional shaded band (x, low, high) drawn under the series.
    pub band: Option<Vec<(f64, f64, f64)>>,
}

impl Series {
    /// A solid line of width 2 (filled circles when markers are asked for).
    pub fn line(name: &str, color: (u8, u8, u8), points: Vec<(f64, f64)>) -> Self {
        Self {
            name: name.to_string(),
            color,
            style: Style::Line,
            width: 2,
            opacity: 1.0,
            marker: Marker::Circle,
            marker_size: 4,
            hollow: false,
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

    /// The same series with markers of `shape` and radius `size` px.
    pub fn with_marker(mut self, shape: Marker, size: u32) -> Self {
        self.marker = shape;
        self.marker_size = size;
        self
    }

    /// The same series with open (outlined) markers.
    pub fn hollow(mut self) -> Self {
        self.hollow = true;
        self
    }

    /// The same series with opacity `a` (0..=1).
    pub fn with_opacity(mut self, a: f64) -> Self {
        self.opacity = a.clamp(0.05, 1.0);
        self
    }

    /// The same series drawn to sit *under* a series that may cover it: a wide,
    /// translucent line, so that a thin line drawn later on top of it leaves it visible
    /// on both sides.
    pub fn underlay(self) -> Self {
        let w = self.width.max(1) * 2 + 2;
        self.with_width(w).with_opacity(0.45)
    }

    /// The same series with a shaded band.
    pub fn with_band(mut self, band: Vec<(f64, f64, f64)>) -> Self {
        self.band = Some(band);
        self
    }
}

/// Where a panel's legend goes: always outside the plotting area.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LegendPos {
    /// Beside or below the plot, whichever takes the plot less room (default).
    #[default]
    Auto,
    /// Right of the plot.
    Right,
    /// Below the plot (under the x-axis label).
    Below,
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
    /// Logarithmic x axis (non-positive values are skipped).
    pub log_x: bool,
    /// Logarithmic y axis (non-positive values are skipped).
    pub log_y: bool,
    /// Fixed x range (default: the data's).
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range (default: the data's, padded).
    pub y_range: Option<(f64, f64)>,
    /// Categories on the x axis: a label at each of these positions and nowhere else,
    /// with light separators half-way between neighbours.
    pub x_ticks: Option<Vec<(f64, String)>>,
    /// Vertical marker lines with labels (e.g. section boundaries).
    pub markers: Vec<(f64, String)>,
    /// Shaded vertical spans (x0, x1, label), e.g. the sections of a log.
    pub spans: Vec<(f64, f64, String)>,
    /// Where the legend goes (ignored when the figure has a shared legend).
    pub legend: LegendPos,
    /// The series, drawn in order (later ones on top).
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
    /// One legend for all panels, under them (entries with the same name and look are
    /// shown once); the panels then have none of their own.
    pub shared_legend: bool,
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
            shared_legend: false,
        }
    }

    /// The same figure with one legend under all its panels.
    pub fn with_shared_legend(mut self) -> Self {
        self.shared_legend = true;
        self
    }

    fn rows(&self) -> u32 {
        self.panels.len().div_ceil(self.cols.max(1)).max(1) as u32
    }

    /// Total height, px (the shared legend included).
    pub fn height(&self) -> u32 {
        self.rows() * self.row_height + TITLE_H + self.shared_legend_box().map_or(0, |b| b.h)
    }

    /// The entries of the shared legend, in order of first appearance.
    fn shared_entries(&self) -> Vec<Entry> {
        let mut out: Vec<Entry> = Vec::new();
        for p in &self.panels {
            for e in entries(&p.series) {
                if !out.iter().any(|o| o.same(&e)) {
                    out.push(e);
                }
            }
        }
        out
    }

    fn shared_legend_box(&self) -> Option<LegendBox> {
        if !self.shared_legend {
            return None;
        }
        let e = self.shared_entries();
        (!e.is_empty()).then(|| legend_below(&e, self.width as f64 - 40.0))
    }
}

const TITLE_H: u32 = 48;
const FONT: &str = "sans-serif";
const TITLE_SIZE: f64 = 22.0;
const CAPTION_SIZE: f64 = 18.0;
const LEGEND_SIZE: f64 = 14.0;
const LEGEND_PAD: u32 = 8;
const LEGEND_LINE_H: u32 = 22;
const LEGEND_SAMPLE_W: u32 = 34;
const LEGEND_GAP: u32 = 8;
const LEGEND_COL_GAP: u32 = 20;
/// Room between the plot and a legend beside it, px.
const LEGEND_MARGIN: u32 = 14;

/// Palettes: grey for the raw gyro, black for the truth, then the methods (Tableau 10),
/// and a qualitative palette for other series.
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
    /// Okabe-Ito: eight colours told apart also with the common colour-vision
    /// deficiencies (black, orange, sky blue, bluish green, yellow, blue, vermillion,
    /// reddish purple); the yellow is weak on white, so it comes last in [`QUALITATIVE`].
    pub const OKABE_ITO: [(u8, u8, u8); 8] = [
        (0, 0, 0),
        (230, 159, 0),
        (86, 180, 233),
        (0, 158, 115),
        (240, 228, 66),
        (0, 114, 178),
        (213, 94, 0),
        (204, 121, 167),
    ];
    /// Okabe-Ito without black, strongest on white first: for up to seven series that
    /// are told apart by colour (beyond that, combine with markers or split panels).
    pub const QUALITATIVE: [(u8, u8, u8); 7] = [
        (0, 114, 178),
        (213, 94, 0),
        (0, 158, 115),
        (204, 121, 167),
        (230, 159, 0),
        (86, 180, 233),
        (240, 228, 66),
    ];
    /// The three axes x, y, z (Okabe-Ito vermillion, bluish green, blue: the usual red,
    /// green, blue, told apart also with a colour-vision deficiency).
    pub const AXES: [(u8, u8, u8); 3] = [(213, 94, 0), (0, 158, 115), (0, 114, 178)];
}

// ---------------------------------------------------------------------------------
// Text measurement

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Width in px of `text` at font size `size` in the sans-serif font the PNG is rendered
/// with (the ink extent, measured by laying the text out with resvg's text engine; a
/// generous estimate when no font is found).
pub fn text_width(text: &str, size: f64) -> f64 {
    static CACHE: OnceLock<Mutex<HashMap<(String, u64), f64>>> = OnceLock::new();
    let key = (text.to_string(), size.to_bits());
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(w) = cache.lock().ok().and_then(|c| c.get(&key).copied()) {
        return w;
    }
    let estimate = 0.62 * size * text.chars().count() as f64;
    let svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"8000\" height=\"200\">\
         <text x=\"10\" y=\"100\" font-family=\"{FONT}\" font-size=\"{size}\">{}</text></svg>",
        xml_escape(text)
    );
    let measured = usvg::Tree::from_str(&svg, &options())
        .ok()
        .map(|t| t.root().abs_bounding_box().width() as f64)
        .filter(|w| *w > 0.0);
    // the ink extent is a little narrower than the advance; keep a small margin
    let w = measured.map(|w| w + 0.15 * size).unwrap_or(estimate);
    if let Ok(mut c) = cache.lock() {
        c.insert(key, w);
    }
    w
}

// ---------------------------------------------------------------------------------
// Layout: where the plots and legends are, in figure pixels

/// A rectangle in figure pixels: `[x0, x1) × [y0, y1)`, y downwards.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    /// Left.
    pub x0: i32,
    /// Top.
    pub y0: i32,
    /// Right.
    pub x1: i32,
    /// Bottom.
    pub y1: i32,
}

impl Rect {
    /// True when the two rectangles share some area.
    pub fn overlaps(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    /// True when `o` lies inside this rectangle (up to `tol` px).
    pub fn contains(&self, o: &Rect, tol: i32) -> bool {
        o.x0 >= self.x0 - tol
            && o.x1 <= self.x1 + tol
            && o.y0 >= self.y0 - tol
            && o.y1 <= self.y1 + tol
    }
}

/// Where one panel's plotting area and legend were drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct PanelLayout {
    /// The plotting area (inside the axes).
    pub plot: Rect,
    /// The panel's legend, if it has one.
    pub legend: Option<Rect>,
}

/// A drawn figure: the SVG and where its parts are.
#[derive(Clone, Debug)]
pub struct Rendered {
    /// The SVG document.
    pub svg: String,
    /// Figure size, px.
    pub size: (u32, u32),
    /// Each panel's layout, in the order of [`Figure::panels`].
    pub panels: Vec<PanelLayout>,
    /// The shared legend, if the figure has one.
    pub legend: Option<Rect>,
}

// ---------------------------------------------------------------------------------
// Legends

/// One legend entry: how a series looks.
#[derive(Clone, Debug, PartialEq)]
struct Entry {
    name: String,
    color: (u8, u8, u8),
    style: Style,
    width: u32,
    opacity: f64,
    marker: Marker,
    marker_size: u32,
    hollow: bool,
    band: bool,
}

impl Entry {
    fn of(s: &Series) -> Self {
        Self {
            name: s.name.clone(),
            color: s.color,
            style: s.style,
            width: s.width,
            opacity: s.opacity,
            marker: s.marker,
            marker_size: s.marker_size,
            hollow: s.hollow,
            band: s.band.is_some(),
        }
    }

    /// Same name and the same look.
    fn same(&self, o: &Entry) -> bool {
        self.name == o.name && self.looks_like(o) && self.color == o.color
    }

    /// The same line style and markers (colour aside).
    fn looks_like(&self, o: &Entry) -> bool {
        self.style == o.style
            && (!self.style.has_markers() || (self.marker == o.marker && self.hollow == o.hollow))
    }

    fn width_px(&self) -> u32 {
        LEGEND_SAMPLE_W + LEGEND_GAP + text_width(&self.name, LEGEND_SIZE).ceil() as u32
    }
}

/// The named series of a panel, one entry per name and look.
fn entries(series: &[Series]) -> Vec<Entry> {
    let mut out: Vec<Entry> = Vec::new();
    for s in series.iter().filter(|s| !s.name.is_empty()) {
        let e = Entry::of(s);
        if !out.iter().any(|o| o.same(&e)) {
            out.push(e);
        }
    }
    out
}

/// A legend's grid: `cols` × `rows` cells of `col_w` px, `w` × `h` px in all;
/// `row_major`: entries fill rows first.
#[derive(Clone, Copy, Debug, PartialEq)]
struct LegendBox {
    cols: u32,
    rows: u32,
    col_w: u32,
    w: u32,
    h: u32,
    row_major: bool,
}

impl LegendBox {
    fn new(n: usize, col_w: u32, cols: u32, row_major: bool) -> Self {
        let n = n.max(1) as u32;
        let cols = cols.clamp(1, n);
        let rows = n.div_ceil(cols);
        let cols = n.div_ceil(rows);
        Self {
            cols,
            rows,
            col_w,
            w: cols * col_w - LEGEND_COL_GAP + 2 * LEGEND_PAD,
            h: rows * LEGEND_LINE_H + 2 * LEGEND_PAD,
            row_major,
        }
    }

    /// The top-left corner of entry `i`'s cell, relative to the box.
    fn cell(&self, i: usize) -> (i32, i32) {
        let i = i as u32;
        let (c, r) = if self.row_major {
            (i % self.cols, i / self.cols)
        } else {
            (i / self.rows, i % self.rows)
        };
        (
            (LEGEND_PAD + c * self.col_w) as i32,
            (LEGEND_PAD + r * LEGEND_LINE_H) as i32,
        )
    }
}

fn col_width(e: &[Entry]) -> u32 {
    e.iter().map(Entry::width_px).max().unwrap_or(0) + LEGEND_COL_GAP
}

/// A legend in one column beside the plot (more columns when it is taller than
/// `avail_h`).
fn legend_right(e: &[Entry], avail_h: f64) -> LegendBox {
    let fit = ((avail_h - 2.0 * LEGEND_PAD as f64) / LEGEND_LINE_H as f64).floor() as u32;
    let cols = (e.len() as u32).div_ceil(fit.max(1));
    LegendBox::new(e.len(), col_width(e), cols, false)
}

/// A legend in rows under the plot, as many columns as fit in `avail_w`.
fn legend_below(e: &[Entry], avail_w: f64) -> LegendBox {
    let cw = col_width(e);
    let cols = ((avail_w - 2.0 * LEGEND_PAD as f64 + LEGEND_COL_GAP as f64) / cw as f64).floor();
    LegendBox::new(e.len(), cw, cols.max(1.0) as u32, true)
}

/// Where a panel of `w` × `h` px puts its legend: `None` without one.
fn place_legend(p: &Panel, w: u32, h: u32) -> Option<(LegendPos, LegendBox)> {
    let e = entries(&p.series);
    if e.is_empty() || p.legend == LegendPos::None {
        return None;
    }
    let right = legend_right(&e, h as f64 - 90.0);
    let below = legend_below(&e, w as f64 - 100.0);
    let pos = match p.legend {
        LegendPos::Auto => {
            let loss_right = (right.w + LEGEND_MARGIN) as f64 / w as f64;
            let loss_below = below.h as f64 / h as f64;
            if loss_right <= loss_below && loss_right <= 0.4 {
                LegendPos::Right
            } else {
                LegendPos::Below
            }
        }
        other => other,
    };
    Some(match pos {
        LegendPos::Right => (pos, right),
        _ => (LegendPos::Below, below),
    })
}

fn draw_err<E: std::fmt::Debug>(what: &str) -> impl Fn(E) -> Error + '_ {
    move |e| Error::Internal(format!("drawing {what}: {e:?}"))
}

fn rgba(c: (u8, u8, u8), a: f64) -> RGBAColor {
    RGBColor(c.0, c.1, c.2).mix(a)
}

/// A marker's outline: a circle's radius, or a polygon's vertices, or strokes.
enum Shape {
    Circle(i32),
    Polygon(Vec<(i32, i32)>),
    Strokes(Vec<Vec<(i32, i32)>>),
}

fn shape(m: Marker, r: u32) -> Shape {
    let r = r.max(1) as i32;
    match m {
        Marker::Circle => Shape::Circle(r),
        Marker::Square => Shape::Polygon(vec![(-r, -r), (r, -r), (r, r), (-r, r)]),
        Marker::Triangle => {
            let h = (r as f64 * 1.25).round() as i32;
            Shape::Polygon(vec![(0, -h), (h, h * 3 / 4), (-h, h * 3 / 4)])
        }
        Marker::Diamond => {
            let d = (r as f64 * 1.35).round() as i32;
            Shape::Polygon(vec![(0, -d), (d, 0), (0, d), (-d, 0)])
        }
        Marker::Cross => Shape::Strokes(vec![vec![(-r, -r), (r, r)], vec![(-r, r), (r, -r)]]),
        Marker::Plus => {
            let r = r + 1;
            Shape::Strokes(vec![vec![(-r, 0), (r, 0)], vec![(0, -r), (0, r)]])
        }
    }
}

/// Draw one marker at `at` (in `area`'s coordinates).
fn draw_marker<DB, CT>(
    area: &DrawingArea<DB, CT>,
    at: CT::From,
    m: Marker,
    size: u32,
    hollow: bool,
    color: RGBAColor,
) -> Result<()>
where
    DB: DrawingBackend,
    CT: plotters::coord::CoordTranslate,
    CT::From: Clone + 'static,
{
    let line = ShapeStyle::from(&color).stroke_width(2);
    let fill = if hollow { line } else { color.filled() };
    let err = draw_err("markers");
    match shape(m, size) {
        Shape::Circle(r) => area
            .draw(&(EmptyElement::at(at) + Circle::new((0, 0), r, fill)))
            .map_err(err),
        Shape::Polygon(v) if hollow => {
            let mut closed = v.clone();
            closed.push(v[0]);
            area.draw(&(EmptyElement::at(at) + PathElement::new(closed, line)))
                .map_err(err)
        }
        Shape::Polygon(v) => area
            .draw(&(EmptyElement::at(at) + Polygon::new(v, fill)))
            .map_err(err),
        Shape::Strokes(s) => {
            let mut it = s.into_iter();
            let a = it.next().unwrap_or_default();
            let b = it.next().unwrap_or_default();
            area.draw(
                &(EmptyElement::at(at) + PathElement::new(a, line) + PathElement::new(b, line)),
            )
            .map_err(err)
        }
    }
}

/// Draw the legend sample of `e` with its left end at (x, y), centred vertically on y.
fn draw_sample<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    e: &Entry,
    x: i32,
    y: i32,
) -> Result<()> {
    let c = rgba(e.color, e.opacity);
    let w = LEGEND_SAMPLE_W as i32;
    if e.band {
        area.draw(&Rectangle::new(
            [(x, y - 6), (x + w, y + 6)],
            rgba(e.color, 0.2).filled(),
        ))
        .map_err(draw_err("legend"))?;
    }
    if e.style.has_line() {
        let st = ShapeStyle::from(&c).stroke_width(e.width.clamp(2, 8));
        let (on, off) = e
            .style
            .dashes()
            .map_or((w, 0), |(on, off)| (on as i32, off as i32));
        let mut x0 = x;
        while x0 < x + w {
            let x1 = (x0 + on).min(x + w);
            area.draw(&PathElement::new(vec![(x0, y), (x1, y)], st))
                .map_err(draw_err("legend"))?;
            x0 = x1 + off.max(1);
            if off == 0 {
                break;
            }
        }
    }
    if e.style.has_markers() {
        let m = e.marker_size.min(8);
        draw_marker(
            area,
            (x + w / 2, y),
            e.marker,
            m,
            e.hollow,
            rgba(e.color, 1.0),
        )?;
    }
    Ok(())
}

/// Draw a legend box at `origin` (top-left, in `area`'s pixels); returns its rectangle in
/// figure pixels.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    e: &[Entry],
    b: &LegendBox,
    origin: (i32, i32),
) -> Result<Rect> {
    let (ox, oy) = origin;
    area.draw(&Rectangle::new(
        [(ox, oy), (ox + b.w as i32, oy + b.h as i32)],
        ShapeStyle::from(&RGBColor(200, 200, 200)).stroke_width(1),
    ))
    .map_err(draw_err("legend"))?;
    let text = TextStyle::from((FONT, LEGEND_SIZE).into_font())
        .color(&RGBColor(20, 20, 20))
        .pos(Pos::new(HPos::Left, VPos::Center));
    for (i, en) in e.iter().enumerate() {
        let (cx, cy) = b.cell(i);
        let (x, y) = (ox + cx, oy + cy + LEGEND_LINE_H as i32 / 2);
        draw_sample(area, en, x, y)?;
        area.draw_text(
            &en.name,
            &text,
            (x + (LEGEND_SAMPLE_W + LEGEND_GAP) as i32, y),
        )
        .map_err(draw_err("legend"))?;
    }
    let (bx, by) = area.get_base_pixel();
    Ok(Rect {
        x0: bx + ox,
        y0: by + oy,
        x1: bx + ox + b.w as i32,
        y1: by + oy + b.h as i32,
    })
}

// ---------------------------------------------------------------------------------
// Ranges and ticks

/// An axis interval (low, high).
type Span = (f64, f64);

/// The extent of the drawable data of a panel: (x, y), `None` on an axis without data.
fn data_extent(p: &Panel) -> (Option<Span>, Option<Span>) {
    let ok = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
    let mut xs = (f64::INFINITY, f64::NEG_INFINITY);
    let mut ys = (f64::INFINITY, f64::NEG_INFINITY);
    let mut see = |x: f64, y: f64| {
        if ok(x, p.log_x) && ok(y, p.log_y) {
            xs = (xs.0.min(x), xs.1.max(x));
            ys = (ys.0.min(y), ys.1.max(y));
        }
    };
    for s in &p.series {
        for &(x, y) in &s.points {
            see(x, y);
        }
        for &(x, lo, hi) in s.band.iter().flatten() {
            see(x, lo);
            see(x, hi);
        }
    }
    let f = |r: (f64, f64)| r.0.is_finite().then_some(r);
    (f(xs), f(ys))
}

/// Pad `(lo, hi)` by `frac` of its span on each side (in log space on a log axis);
/// a single value becomes a small range around it.
fn pad(r: (f64, f64), frac: f64, log: bool) -> (f64, f64) {
    if log {
        let (lo, hi) = if r.1 > r.0 * 1.0001 {
            r
        } else {
            (r.0 / 2.0, r.0 * 2.0)
        };
        let f = (hi / lo).powf(frac);
        (lo / f, hi * f)
    } else {
        let (lo, hi) = r;
        let span = if hi > lo { hi - lo } else { lo.abs().max(1e-9) };
        (lo - frac * span, hi + frac * span)
    }
}

fn data_range(p: &Panel) -> ((f64, f64), (f64, f64)) {
    let (xs, ys) = data_extent(p);
    let default = |log: bool| if log { (0.1, 1.0) } else { (0.0, 1.0) };
    let x = p.x_range.unwrap_or_else(|| match xs {
        Some(r) if r.1 > r.0 => {
            if p.log_x {
                pad(r, 0.02, true)
            } else if r.0 > 0.0 && r.0 < 0.02 * (r.1 - r.0) {
                // data starting just after 0 (a time axis): start the axis at 0
                (0.0, r.1)
            } else {
                r
            }
        }
        Some(r) => pad(r, 0.5, p.log_x),
        None => default(p.log_x),
    });
    let y = p.y_range.unwrap_or_else(|| match ys {
        Some(r) => pad(r, if p.log_y { 0.06 } else { 0.07 }, p.log_y),
        None => default(p.log_y),
    });
    (x, y)
}

fn rgb(c: (u8, u8, u8)) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// Segments of consecutive drawable points (non-finite points break the line).
fn segments(points: &[(f64, f64)], log_x: bool, log_y: bool) -> Vec<Vec<(f64, f64)>> {
    let mut out = vec![Vec::new()];
    for &(x, y) in points {
        if x.is_finite() && y.is_finite() && (!log_x || x > 0.0) && (!log_y || y > 0.0) {
            out.last_mut().expect("non-empty").push((x, y));
        } else if !out.last().expect("non-empty").is_empty() {
            out.push(Vec::new());
        }
    }
    out.retain(|s| !s.is_empty());
    out
}

fn tick_fmt(v: f64, step: f64) -> String {
    if v == 0.0 || v.abs() < step * 1e-6 {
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

fn log_fmt(v: f64) -> String {
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.0e}")
    }
}

/// Round ticks of a linear axis over `[lo, hi]`, about `n` of them at 1, 2 or 5 × 10^k,
/// and grid lines between them: (ticks, light lines, step).
fn linear_ticks(lo: f64, hi: f64, n: f64) -> (Vec<f64>, Vec<f64>, f64) {
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return (vec![lo], Vec::new(), 1.0);
    }
    let raw = (hi - lo) / n;
    let p = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p);
    let sub = if (step / p - 2.0).abs() < 1e-9 {
        step / 4.0
    } else {
        step / 5.0
    };
    let ticks = |s: f64| -> Vec<f64> {
        let k0 = (lo / s).ceil() as i64;
        let k1 = (hi / s).floor() as i64;
        (k0..=k1).map(|k| k as f64 * s).collect()
    };
    let bold = ticks(step);
    let light = ticks(sub)
        .into_iter()
        .filter(|v| bold.iter().all(|b| (b - v).abs() > sub * 1e-6))
        .collect();
    (bold, light, step)
}

/// Tick values of a log axis over `[lo, hi]`: labelled ticks at 1, 2, 5 x 10^k (all of
/// 1..9 x 10^k when the range is under a decade and a half, only 10^k over more than
/// three decades), grid lines at the others.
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

/// A linear axis with the ticks and grid lines given (plotters' own linear axis picks
/// its ticks itself).
#[derive(Clone, Debug)]
struct LinearAxis {
    lo: f64,
    hi: f64,
    bold: Vec<f64>,
    light: Vec<f64>,
}

impl Ranged for LinearAxis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let span = self.hi - self.lo;
        if span == 0.0 {
            return limit.1;
        }
        let f = (*v - self.lo) / span;
        limit.0 + ((limit.1 - limit.0) as f64 * f + 1e-3).floor() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.light.clone()
        } else {
            self.bold.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// The x axis' ticks: categories, log or linear; (ticks, light lines, linear step).
fn x_ticks(p: &Panel, xr: (f64, f64)) -> (Vec<f64>, Vec<f64>, f64) {
    if let Some(t) = &p.x_ticks {
        return (t.iter().map(|(x, _)| *x).collect(), Vec::new(), 1.0);
    }
    if p.log_x {
        let (b, l) = log_ticks(xr.0, xr.1);
        return (b, l, 0.0);
    }
    linear_ticks(xr.0, xr.1, 8.0)
}

// ---------------------------------------------------------------------------------
// Drawing a panel

/// Everything but the axes: spans, markers, category separators, bands, series;
/// returns the plotting area in figure pixels.
fn draw_body<DB, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    p: &Panel,
    yr: (f64, f64),
) -> Result<Rect>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    for (x0, x1, label) in &p.spans {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(*x0, yr.0), (*x1, yr.1)],
                RGBColor(120, 120, 200).mix(0.12).filled(),
            )))
            .map_err(draw_err("spans"))?;
        if !label.is_empty() {
            chart
                .draw_series(std::iter::once(Text::new(
                    label.clone(),
                    (*x0, yr.1),
                    (FONT, 13).into_font().color(&RGBColor(60, 60, 120)),
                )))
                .map_err(draw_err("labels"))?;
        }
    }
    let mut vlines: Vec<(f64, &str, RGBColor, u32, u32)> = p
        .markers
        .iter()
        .map(|(x, l)| (*x, l.as_str(), RGBColor(120, 120, 120), 4, 4))
        .collect();
    if let Some(t) = &p.x_ticks {
        for w in t.windows(2) {
            vlines.push((
                0.5 * (w[0].0 + w[1].0),
                "",
                RGBColor(215, 215, 215),
                1000,
                1,
            ));
        }
    }
    for (x, label, c, on, off) in vlines {
        let st = ShapeStyle::from(&c).stroke_width(1);
        chart
            .draw_series(DashedLineSeries::new(
                vec![(x, yr.0), (x, yr.1)],
                on,
                off,
                st,
            ))
            .map_err(draw_err("markers"))?;
        if !label.is_empty() {
            chart
                .draw_series(std::iter::once(Text::new(
                    label.to_string(),
                    (x, yr.1),
                    (FONT, 13).into_font().color(&RGBColor(80, 80, 80)),
                )))
                .map_err(draw_err("labels"))?;
        }
    }
    for s in &p.series {
        draw_series(chart, p, s)?;
    }
    let (xs, ys) = chart.plotting_area().get_pixel_range();
    Ok(Rect {
        x0: xs.start,
        y0: ys.start,
        x1: xs.end,
        y1: ys.end,
    })
}

fn draw_series<DB, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    p: &Panel,
    s: &Series,
) -> Result<()>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let (lx, ly) = (p.log_x, p.log_y);
    let ok = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
    if let Some(band) = &s.band {
        let mut poly: Vec<(f64, f64)> = band
            .iter()
            .filter(|b| ok(b.0, lx) && ok(b.1, ly))
            .map(|b| (b.0, b.1))
            .collect();
        poly.extend(
            band.iter()
                .rev()
                .filter(|b| ok(b.0, lx) && ok(b.2, ly))
                .map(|b| (b.0, b.2)),
        );
        if poly.len() >= 3 {
            chart
                .draw_series(std::iter::once(Polygon::new(
                    poly,
                    rgb(s.color).mix(0.18).filled(),
                )))
                .map_err(draw_err("band"))?;
        }
    }
    let c = rgba(s.color, s.opacity);
    let style = ShapeStyle::from(&c).stroke_width(s.width);
    // markers stay opaque (the opacity is for lines lying under others)
    let mc = rgba(s.color, 1.0);
    for seg in segments(&s.points, lx, ly) {
        match (s.style.has_line(), s.style.dashes()) {
            (false, _) => Ok(()),
            (true, None) => chart
                .draw_series(LineSeries::new(seg.clone(), style))
                .map(|_| ()),
            (true, Some((on, off))) => chart
                .draw_series(DashedLineSeries::new(seg.clone(), on, off, style))
                .map(|_| ()),
        }
        .map_err(draw_err("series"))?;
        if s.style.has_markers() {
            for &pt in &seg {
                draw_marker(
                    chart.plotting_area(),
                    pt,
                    s.marker,
                    s.marker_size,
                    s.hollow,
                    mc,
                )?;
            }
        }
    }
    Ok(())
}

/// The axes and grid (the mesh), with the panel's tick labels.
fn draw_mesh<DB, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    p: &Panel,
    xstep: f64,
    ystep: f64,
) -> Result<()>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let xfmt = |v: &f64| match &p.x_ticks {
        Some(t) => t
            .iter()
            .find(|(x, _)| (x - v).abs() < 1e-6)
            .map(|(_, s)| s.clone())
            .unwrap_or_default(),
        None if p.log_x => log_fmt(*v),
        None => tick_fmt(*v, xstep),
    };
    let yfmt = |v: &f64| {
        if p.log_y {
            log_fmt(*v)
        } else {
            tick_fmt(*v, ystep)
        }
    };
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .light_line_style(RGBColor(236, 236, 236))
        .bold_line_style(RGBColor(208, 208, 208))
        .x_label_formatter(&xfmt)
        .y_label_formatter(&yfmt)
        .x_labels(40)
        .y_labels(7);
    if p.x_ticks.is_some() {
        mesh.disable_x_mesh();
    }
    mesh.draw().map_err(draw_err("axes"))
}

fn build_err<E: std::fmt::Debug>(e: E) -> Error {
    Error::Internal(format!("building chart: {e:?}"))
}

/// Build the chart for `x` × `y` and draw the panel on it; returns the plotting area.
fn chart_on<DB, XS, YS>(
    b: &mut ChartBuilder<'_, '_, DB>,
    x: XS,
    y: YS,
    p: &Panel,
    steps: (f64, f64),
    yr: (f64, f64),
) -> Result<Rect>
where
    DB: DrawingBackend,
    XS: AsRangedCoord<Value = f64>,
    YS: AsRangedCoord<Value = f64>,
    XS::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
    YS::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let mut chart = b.build_cartesian_2d(x, y).map_err(build_err)?;
    draw_mesh(&mut chart, p, steps.0, steps.1)?;
    draw_body(&mut chart, p, yr)
}

/// The caption's font size: 18 px, smaller when it would not fit `w`.
fn fit_size(text: &str, size: f64, w: f64) -> f64 {
    let tw = text_width(text, size);
    if tw <= w || tw <= 0.0 {
        size
    } else {
        (size * w / tw).floor().max(9.0)
    }
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    legend: bool,
) -> Result<PanelLayout> {
    let (w, h) = area.dim_in_pixel();
    let placed = if legend { place_legend(p, w, h) } else { None };
    let (chart_area, legend_area) = match placed {
        Some((LegendPos::Right, b)) => {
            let (l, r) = area.split_horizontally(w as i32 - (b.w + LEGEND_MARGIN) as i32);
            (l, Some(r))
        }
        Some((_, b)) => {
            let (t, u) = area.split_vertically(h as i32 - b.h as i32 - 4);
            (t, Some(u))
        }
        None => (area.clone(), None),
    };
    let (xr, yr) = data_range(p);
    let mut b = ChartBuilder::on(&chart_area);
    b.margin_left(12)
        .margin_right(22)
        .margin_top(8)
        .margin_bottom(6)
        .x_label_area_size(48)
        .y_label_area_size(78);
    if !p.title.is_empty() {
        let size = fit_size(
            &p.title,
            CAPTION_SIZE,
            chart_area.dim_in_pixel().0 as f64 - 20.0,
        );
        b.caption(p.title.as_str(), (FONT, size));
    }
    let (xb, xl, xstep) = x_ticks(p, xr);
    let ystep = (yr.1 - yr.0) / 6.0;
    let xspec = |r: (f64, f64)| LinearAxis {
        lo: r.0,
        hi: r.1,
        bold: xb.clone(),
        light: xl.clone(),
    };
    let steps = (xstep, ystep);
    let plot = match (p.log_x, p.log_y) {
        (false, false) => chart_on(&mut b, xspec(xr), yr.0..yr.1, p, steps, yr)?,
        (true, false) => {
            let x = (xr.0..xr.1)
                .log_scale()
                .with_key_points(xb.clone())
                .with_light_points(xl.clone());
            chart_on(&mut b, x, yr.0..yr.1, p, steps, yr)?
        }
        (lx, true) => {
            let (yb, yl) = log_ticks(yr.0, yr.1);
            let y = (yr.0..yr.1)
                .log_scale()
                .with_key_points(yb)
                .with_light_points(yl);
            if lx {
                let x = (xr.0..xr.1)
                    .log_scale()
                    .with_key_points(xb.clone())
                    .with_light_points(xl.clone());
                chart_on(&mut b, x, y, p, steps, yr)?
            } else {
                chart_on(&mut b, xspec(xr), y, p, steps, yr)?
            }
        }
    };
    let legend = match (placed, legend_area) {
        (Some((pos, bx)), Some(la)) => {
            let (lx0, ly0) = la.get_base_pixel();
            let origin = if pos == LegendPos::Right {
                (LEGEND_MARGIN as i32 - 4, plot.y0 - ly0)
            } else {
                let cx = (plot.x0 + plot.x1) / 2 - lx0 - bx.w as i32 / 2;
                (cx.max(2), 0)
            };
            Some(draw_legend(&la, &entries(&p.series), &bx, origin)?)
        }
        _ => None,
    };
    Ok(PanelLayout { plot, legend })
}

/// Draw a figure: the SVG and where its plots and legends are.
pub fn render(fig: &Figure) -> Result<Rendered> {
    let mut svg = String::new();
    let size = (fig.width, fig.height());
    let (panels, legend) = {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err("background"))?;
        let (top, body) = root.split_vertically(TITLE_H);
        let tsize = fit_size(&fig.title, TITLE_SIZE, fig.width as f64 - 20.0);
        top.draw_text(
            &fig.title,
            &TextStyle::from((FONT, tsize).into_font().style(FontStyle::Bold))
                .pos(Pos::new(HPos::Center, VPos::Center)),
            (fig.width as i32 / 2, TITLE_H as i32 / 2),
        )
        .map_err(draw_err("title"))?;
        let shared = fig.shared_legend_box();
        let (grid, strip) = match shared {
            Some(b) => {
                let (g, s) = body.split_vertically((fig.rows() * fig.row_height) as i32);
                (g, Some((s, b)))
            }
            None => (body, None),
        };
        let cols = fig.cols.max(1);
        let areas = grid.split_evenly((fig.rows() as usize, cols));
        let mut panels = Vec::new();
        for (p, a) in fig.panels.iter().zip(areas.iter()) {
            panels.push(draw_panel(a, p, shared.is_none())?);
        }
        let legend = match strip {
            Some((s, b)) => {
                let x = (fig.width as i32 - b.w as i32) / 2;
                Some(draw_legend(&s, &fig.shared_entries(), &b, (x.max(2), 0))?)
            }
            None => None,
        };
        root.present().map_err(draw_err("figure"))?;
        (panels, legend)
    };
    Ok(Rendered {
        svg,
        size,
        panels,
        legend,
    })
}

/// Draw a figure as an SVG document.
pub fn render_svg(fig: &Figure) -> Result<String> {
    Ok(render(fig)?.svg)
}

// ---------------------------------------------------------------------------------
// PNG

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

fn options() -> usvg::Options<'static> {
    usvg::Options {
        fontdb: fontdb(),
        font_family: "DejaVu Sans".into(),
        ..Default::default()
    }
}

/// Parse an SVG document as the PNG renderer sees it (text laid out with the fonts).
pub fn parse_svg(svg: &str) -> Result<usvg::Tree> {
    usvg::Tree::from_str(svg, &options())
        .map_err(|e| Error::Internal(format!("parsing the SVG: {e}")))
}

/// Render an SVG document to PNG bytes (resvg; system fonts, DejaVu Sans for sans-serif).
pub fn svg_to_png(svg: &str) -> Result<Vec<u8>> {
    let tree = parse_svg(svg)?;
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

// ---------------------------------------------------------------------------------
// What a reader would trip over

/// Every text of a rendered figure with its ink box in figure pixels.
pub fn texts(r: &Rendered) -> Result<Vec<(String, Rect)>> {
    fn walk(g: &usvg::Group, out: &mut Vec<(String, Rect)>) {
        for n in g.children() {
            match n {
                usvg::Node::Group(g) => walk(g, out),
                usvg::Node::Text(t) => {
                    let s: String = t.chunks().iter().map(|c| c.text()).collect();
                    let b = t.abs_bounding_box();
                    out.push((
                        s,
                        Rect {
                            x0: b.left().floor() as i32,
                            y0: b.top().floor() as i32,
                            x1: b.right().ceil() as i32,
                            y1: b.bottom().ceil() as i32,
                        },
                    ));
                }
                _ => {}
            }
        }
    }
    let tree = parse_svg(&r.svg)?;
    let mut out = Vec::new();
    walk(tree.root(), &mut out);
    Ok(out)
}

/// A colour distance that follows the eye better than plain RGB ("redmean").
fn color_distance(a: (u8, u8, u8), b: (u8, u8, u8)) -> f64 {
    let rm = (a.0 as f64 + b.0 as f64) / 2.0;
    let (dr, dg, db) = (
        a.0 as f64 - b.0 as f64,
        a.1 as f64 - b.1 as f64,
        a.2 as f64 - b.2 as f64,
    );
    ((2.0 + rm / 256.0) * dr * dr + 4.0 * dg * dg + (2.0 + (255.0 - rm) / 256.0) * db * db).sqrt()
}

/// Legend entries that a reader cannot tell apart: the same line style and markers and
/// colours closer than `min_dist`.
fn look_alikes(e: &[Entry], min_dist: f64) -> Vec<String> {
    let mut out = Vec::new();
    for (i, a) in e.iter().enumerate() {
        for b in &e[i + 1..] {
            if a.name != b.name && a.looks_like(b) && color_distance(a.color, b.color) < min_dist {
                out.push(format!("\"{}\" and \"{}\" look alike", a.name, b.name));
            }
        }
    }
    out
}

/// A fixed range that leaves more than 15 % of the axis empty on one side.
fn empty_range(
    fixed: Option<(f64, f64)>,
    data: Option<(f64, f64)>,
    log: bool,
    axis: &str,
) -> Option<String> {
    let ((lo, hi), (dlo, dhi)) = (fixed?, data?);
    let t = |v: f64| if log { v.max(1e-300).log10() } else { v };
    let span = t(hi) - t(lo);
    let (left, right) = ((t(dlo) - t(lo)) / span, (t(hi) - t(dhi)) / span);
    (left > 0.15 || right > 0.15).then(|| {
        format!(
            "the {axis} axis is {:.0} % empty ({:.0} % before the data, {:.0} % after)",
            100.0 * (left.max(0.0) + right.max(0.0)),
            100.0 * left.max(0.0),
            100.0 * right.max(0.0)
        )
    })
}

/// What a person reading the figure would trip over, in words (empty: nothing found):
/// a legend over a plot or beyond the figure, text cut off at the figure's edge or lying
/// on a plot (other than the panel's own span and marker labels), an axis mostly empty,
/// series in one legend that look alike, a panel without axis labels.
pub fn problems(fig: &Figure) -> Result<Vec<String>> {
    let r = render(fig)?;
    let mut out = Vec::new();
    let canvas = Rect {
        x0: 0,
        y0: 0,
        x1: r.size.0 as i32,
        y1: r.size.1 as i32,
    };
    let legends: Vec<Rect> = r
        .panels
        .iter()
        .filter_map(|l| l.legend)
        .chain(r.legend)
        .collect();
    for l in &legends {
        if !canvas.contains(l, 0) {
            out.push("a legend reaches beyond the figure".to_string());
        }
        if r.panels.iter().any(|p| p.plot.overlaps(l)) {
            out.push("a legend lies on a plot".to_string());
        }
    }
    let labels: Vec<&str> = fig
        .panels
        .iter()
        .flat_map(|p| {
            p.spans
                .iter()
                .map(|s| s.2.as_str())
                .chain(p.markers.iter().map(|m| m.1.as_str()))
        })
        .collect();
    for (s, b) in texts(&r)? {
        if !canvas.contains(&b, 1) {
            out.push(format!("text \"{s}\" is cut off at the figure's edge"));
        }
        let inner = r.panels.iter().any(|p| {
            let shrunk = Rect {
                x0: p.plot.x0 + 2,
                y0: p.plot.y0 + 2,
                x1: p.plot.x1 - 2,
                y1: p.plot.y1 - 2,
            };
            shrunk.overlaps(&b)
        });
        if inner && !labels.contains(&s.as_str()) {
            out.push(format!("text \"{s}\" lies on a plot"));
        }
    }
    for (k, p) in fig.panels.iter().enumerate() {
        let name = if p.title.is_empty() {
            format!("panel {}", k + 1)
        } else {
            format!("panel \"{}\"", p.title)
        };
        let (dx, dy) = data_extent(p);
        for m in [
            empty_range(p.x_range, dx, p.log_x, "x"),
            empty_range(p.y_range, dy, p.log_y, "y"),
        ]
        .into_iter()
        .flatten()
        {
            out.push(format!("{name}: {m}"));
        }
        if p.x_label.is_empty() || p.y_label.is_empty() {
            out.push(format!("{name}: an axis without a label"));
        }
        if !fig.shared_legend {
            out.extend(
                look_alikes(&entries(&p.series), 90.0)
                    .into_iter()
                    .map(|m| format!("{name}: {m}")),
            );
        }
    }
    if fig.shared_legend {
        out.extend(look_alikes(&fig.shared_entries(), 90.0));
    }
    Ok(out)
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
            .with_style(Style::Points)
            .with_marker(Marker::Triangle, 5)
            .hollow(),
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
        // the text boxes are where they are drawn: the marker's label on the plot, the
        // tick labels and the legend off it
        let r = render(&f).unwrap();
        let t = texts(&r).unwrap();
        let on_a_plot = |b: &Rect| r.panels.iter().any(|p| p.plot.overlaps(b));
        let on = |s: &str| t.iter().filter(|x| x.0 == s).all(|x| on_a_plot(&x.1));
        let off = |s: &str| t.iter().filter(|x| x.0 == s).all(|x| !on_a_plot(&x.1));
        let has = |s: &str| t.iter().any(|x| x.0 == s);
        assert!(has("x_rot") && on("x_rot"));
        assert!(has("a") && off("a"));
        assert!(has("time (s)") && off("time (s)"));
        let dir = tempfile::tempdir().unwrap();
        let (s, p) = save(&f, dir.path(), "fig").unwrap();
        assert!(s.exists() && p.exists());
    }

    #[test]
    fn segments_break_at_gaps() {
        let s = segments(
            &[(0.0, 1.0), (1.0, f64::NAN), (2.0, 2.0), (3.0, 3.0)],
            false,
            false,
        );
        assert_eq!(s.len(), 2);
        let s = segments(&[(0.0, 1.0), (1.0, -1.0), (2.0, 2.0)], false, true);
        assert_eq!(s.len(), 2);
        assert_eq!(tick_fmt(0.25, 0.05), "0.25");
        assert_eq!(tick_fmt(120.0, 20.0), "120");
    }

    /// A panel whose data fill the upper right corner (where a legend inside the plot
    /// used to go), with long legend names.
    fn crowded(n: usize) -> Panel {
        let mut p = Panel {
            title: "crowded".into(),
            x_label: "x (s)".into(),
            y_label: "y (deg)".into(),
            ..Default::default()
        };
        for k in 0..n {
            let pts = (0..40).map(|i| (i as f64, (i * (k + 1)) as f64)).collect();
            let c = colors::QUALITATIVE[k % colors::QUALITATIVE.len()];
            p.series.push(Series::line(
                &format!("a rather long legend entry number {k}"),
                c,
                pts,
            ));
        }
        p
    }

    /// The legend never lies on the plotting area, in any placement, and every text of
    /// the figure (legend entries included) lies inside the figure and off the plots.
    #[test]
    fn legends_lie_outside_the_plots() {
        for pos in [LegendPos::Auto, LegendPos::Right, LegendPos::Below] {
            for n in [1, 3, 7] {
                let mut p = crowded(n);
                p.legend = pos;
                let f = Figure::new("legend test", vec![p.clone(), p]);
                let r = render(&f).unwrap();
                for l in &r.panels {
                    let leg = l.legend.expect("a legend");
                    assert!(
                        !leg.overlaps(&l.plot),
                        "{pos:?} {n}: {leg:?} on {:?}",
                        l.plot
                    );
                }
                let names: Vec<String> = texts(&r).unwrap().into_iter().map(|t| t.0).collect();
                assert!(names.iter().any(|s| s.contains("legend entry number 0")));
                assert_eq!(problems(&f).unwrap(), Vec::<String>::new(), "{pos:?} {n}");
            }
        }
        let shared = Figure::new("shared", vec![crowded(4), crowded(4)]).with_shared_legend();
        let r = render(&shared).unwrap();
        let leg = r.legend.expect("a shared legend");
        assert!(r
            .panels
            .iter()
            .all(|p| p.legend.is_none() && !p.plot.overlaps(&leg)));
        assert!(leg.y0 >= r.panels.iter().map(|p| p.plot.y1).max().unwrap());
        assert_eq!(problems(&shared).unwrap(), Vec::<String>::new());
    }

    /// The checks find what a reader would: a stretched axis, look-alike colours, a title
    /// too long for the figure shrinks instead of being cut off.
    #[test]
    fn problems_are_found() {
        let mut p = crowded(2);
        p.x_range = Some((0.0, 80.0));
        p.series[1].color = (40, 120, 190);
        p.series[0].color = (31, 119, 180);
        let f = Figure::new(&"a very long title ".repeat(12), vec![p]);
        let found = problems(&f).unwrap();
        assert!(
            found.iter().any(|m| m.contains("x axis is 51 % empty")),
            "{found:?}"
        );
        assert!(found.iter().any(|m| m.contains("look alike")), "{found:?}");
        assert!(!found.iter().any(|m| m.contains("cut off")), "{found:?}");
        // the same colours with different markers are told apart
        let mut p = crowded(2);
        p.series[1].color = p.series[0].color;
        p.series[0].style = Style::LinePoints;
        assert!(problems(&Figure::new("t", vec![p])).unwrap().is_empty());
    }

    #[test]
    fn ticks() {
        let (b, l, s) = linear_ticks(0.0, 360.0, 8.0);
        assert_eq!(s, 50.0);
        assert_eq!(b.first(), Some(&0.0));
        assert_eq!(b.last(), Some(&350.0));
        assert!(l.contains(&10.0) && !l.contains(&50.0));
        let (b, _) = log_ticks(0.01, 1300.0);
        assert_eq!(b, vec![0.01, 0.1, 1.0, 10.0, 100.0, 1000.0]);
        assert!(text_width("abc", 14.0) > 10.0);
        assert!(text_width("a much longer text", 14.0) > 3.0 * text_width("abc", 14.0));
    }
}
