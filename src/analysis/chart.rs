//! The drawing kit of the report's figures: axes whose ticks we choose (linear, log10 and
//! categorical, all drawn on linear plotters coordinates so every figure has one chart type),
//! legends drawn in their own panel (they never cover data), box glyphs, markers, and an SVG
//! writer that goes through [`crate::io::write_text`] (nothing half-written is left) and puts a
//! PNG beside every SVG, rendered from the SVG by resvg with an embedded font (DejaVu Sans,
//! `assets/fonts/`), so no system font is needed.
//!
//! Every figure is [`WIDTH`] pixels wide and laid out to be printed one journal column wide
//! (3.5 in = 252 pt): font sizes are given in points at that width ([`pt`]). Font sizes are
//! plotters sizes; the SVG backend writes `font-size = size / 1.24` pixels.

use std::error::Error;
use std::path::Path;
use std::sync::{Arc, OnceLock};

use plotters::coord::Shift;
use plotters::coord::cartesian::Cartesian2d;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::error::OutputError;

pub(crate) type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
pub(crate) type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<Ticked, Ticked>>;
pub(crate) type DrawResult = Result<(), Box<dyn Error>>;

pub(crate) const FONT: &str = "sans-serif";
/// Width of every figure in SVG pixels.
pub const WIDTH: u32 = 700;
/// The print width the font sizes are chosen for: one journal column, 3.5 in, in points.
pub const PRINT_WIDTH_PT: f64 = 252.0;
/// PNG pixels per SVG pixel: 1050 pixels across 3.5 in, 300 dpi.
pub const PNG_SCALE: f32 = 1.5;

/// The plotters font size of text `points` high when the figure is printed
/// [`PRINT_WIDTH_PT`] wide.
pub const fn pt(points: f64) -> u32 {
    (points * WIDTH as f64 / PRINT_WIDTH_PT * 1.24 + 0.5) as u32
}

pub(crate) const TITLE: u32 = pt(9.5);
pub(crate) const DESC: u32 = pt(8.5);
pub(crate) const LABEL: u32 = pt(8.0);
pub(crate) const LEGEND: u32 = pt(8.0);
pub(crate) const NOTE: u32 = pt(8.0);
/// The font every text of the PNG figures is drawn with (Bitstream Vera licence,
/// `assets/fonts/LICENSE-DejaVu.txt`).
pub(crate) const FONT_TTF: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
pub(crate) const GRID: RGBColor = RGBColor(215, 215, 215);
pub(crate) const GRID_LIGHT: RGBColor = RGBColor(238, 238, 238);
pub(crate) const INK: RGBColor = RGBColor(40, 40, 40);
pub(crate) const ALERT: RGBColor = RGBColor(200, 30, 30);

/// The Okabe–Ito palette (Okabe & Ito, "Color Universal Design", 2008), told apart with
/// every common colour-vision deficiency: blue, orange, bluish green, vermillion, reddish
/// purple, sky blue, black and, last for it is faint on white, yellow. Series `i` of a figure takes colour `i % 8`; from the
/// ninth series on the marker and the line pattern change too ([`style`]), so no two series
/// of a figure share both a colour and a marker.
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
    RGBColor(213, 94, 0),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];

/// The `i`-th colour of [`PALETTE`].
pub fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// How series `i` of a figure is drawn: its colour, marker and line pattern. Colours are
/// unique up to eight series; series `i` and `i + 8` share a colour but never a marker
/// (the marker shifts by one per eight series, and five markers cycle), so no colour and
/// marker pair repeats in a figure of fewer than forty series.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Style {
    pub color: RGBColor,
    pub shape: Shape,
    pub dash: Dash,
}

/// The style of series `i` ([`Style`]).
pub fn style(i: usize) -> Style {
    Style {
        color: color(i),
        shape: Shape::nth(i),
        dash: Dash::nth(i),
    }
}

/// Approximate rendered width in pixels of `s` at plotters font size `size` (sans-serif,
/// about 0.6 em per character: DejaVu Sans, the font of the PNGs and one of the widest,
/// averages 0.55 to 0.6 em over identifiers with underscores and brackets).
pub(crate) fn text_width(s: &str, size: u32) -> i32 {
    (s.chars().count() as f64 * size as f64 / 1.24 * 0.6).ceil() as i32
}

/// `s` cut to at most `max` characters, with an ellipsis when cut.
pub(crate) fn shorten(s: &str, max: usize) -> String {
    if s.chars().count() <= max {
        s.to_string()
    } else {
        let mut t: String = s.chars().take(max.saturating_sub(1)).collect();
        t.push('…');
        t
    }
}

/// `s` cut to at most `max` characters by an ellipsis in the middle, so that both the start
/// and the end (where a variant's list value such as `[phi=0.001]` is) stay readable.
pub(crate) fn shorten_middle(s: &str, max: usize) -> String {
    let n = s.chars().count();
    if n <= max {
        return s.to_string();
    }
    let tail = (max.saturating_sub(1)) / 2;
    let head = max.saturating_sub(1) - tail;
    let mut t: String = s.chars().take(head).collect();
    t.push('…');
    t.extend(s.chars().skip(n - tail));
    t
}

/// A tick label without floating-point noise (9 significant digits, shortest form).
pub(crate) fn tick_label(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return "0".into();
    }
    let m = 10f64.powi(8 - v.abs().log10().floor() as i32);
    let r = (v * m).round() / m;
    if r == 0.0 {
        return "0".into();
    }
    if r.abs() >= 1e6 || r.abs() < 1e-4 {
        format!("{r:e}")
    } else {
        format!("{r}")
    }
}

/// `v` to `digits` significant digits, shortest form.
pub fn sig(v: f64, digits: i32) -> String {
    if v == 0.0 || !v.is_finite() {
        return tick_label(v);
    }
    let m = 10f64.powi(digits - 1 - v.abs().log10().floor() as i32);
    tick_label((v * m).round() / m)
}

/// One axis: its range in plot coordinates, its ticks, and how data map onto it.
#[derive(Debug, Clone)]
pub struct Axis {
    pub lo: f64,
    pub hi: f64,
    pub ticks: Vec<f64>,
    pub minor: Vec<f64>,
    kind: AxisKind,
}

#[derive(Debug, Clone)]
enum AxisKind {
    Linear,
    /// Plot coordinate = log10(value).
    Log,
    /// Symmetric log with linear core `[-c, c]`: plot coordinate = v inside it,
    /// sign(v) c (1 + log10(|v| / c)) outside (continuous at ±c, one decade per c).
    SymLog(f64),
    /// Plot coordinate = n - 1 - index, so the first category is at the top.
    Categories(Vec<String>),
}

fn symlog(v: f64, c: f64) -> f64 {
    if v.abs() <= c {
        v
    } else {
        v.signum() * c * (1.0 + (v.abs() / c).log10())
    }
}

fn symlog_inverse(p: f64, c: f64) -> f64 {
    if p.abs() <= c {
        p
    } else {
        p.signum() * c * 10f64.powf(p.abs() / c - 1.0)
    }
}

/// A tick step of 1, 2, 2.5 or 5 times a power of ten giving at most `max` intervals.
fn nice_step(span: f64, max: usize) -> f64 {
    let raw = span / max.max(1) as f64;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * p)
}

impl Axis {
    /// A linear axis over the finite values in `vals` (padded by 4 %), `fallback` if none.
    pub fn linear(vals: impl IntoIterator<Item = f64>, fallback: (f64, f64)) -> Axis {
        let (mut lo, mut hi) = finite_range(vals).unwrap_or(fallback);
        if hi - lo < 1e-12 * hi.abs().max(1.0) {
            let d = (hi.abs() * 0.1).max(0.5);
            lo -= d;
            hi += d;
        }
        let pad = 0.04 * (hi - lo);
        Axis::linear_exact(lo - pad, hi + pad)
    }

    /// A linear axis over exactly `[lo, hi]`.
    pub(crate) fn linear_exact(lo: f64, hi: f64) -> Axis {
        let step = nice_step(hi - lo, 7);
        let first = (lo / step).ceil() as i64;
        let last = (hi / step).floor() as i64;
        let ticks = (first..=last).map(|k| k as f64 * step).collect();
        let sub = step / 2.0;
        let minor = ((lo / sub).ceil() as i64..=(hi / sub).floor() as i64)
            .filter(|k| k % 2 != 0)
            .map(|k| k as f64 * sub)
            .collect();
        Axis {
            lo,
            hi,
            ticks,
            minor,
            kind: AxisKind::Linear,
        }
    }

    /// A log10 axis covering the positive finite values in `vals`, widened to whole decades
    /// (so there is always a labelled decade at each end); `fallback` (positive) if none.
    pub fn log(vals: impl IntoIterator<Item = f64>, fallback: (f64, f64)) -> Axis {
        let (lo, hi) = finite_range(vals.into_iter().filter(|v| *v > 0.0)).unwrap_or(fallback);
        let mut a = lo.log10().floor();
        let mut b = hi.log10().ceil();
        if b - a < 1.0 {
            b = a + 1.0;
        }
        if !a.is_finite() || !b.is_finite() {
            (a, b) = (-1.0, 1.0);
        }
        let decades = (b - a).round() as i64;
        // At most five labelled decades (the labels are 8 pt on a 3.5 in figure); the others
        // keep a light grid line.
        let every = (decades as f64 / 4.0).ceil().max(1.0) as i64;
        let mut ticks: Vec<f64> = (0..=decades)
            .filter(|k| k % every == 0)
            .map(|k| a + k as f64)
            .collect();
        let mut minor: Vec<f64> = (0..=decades)
            .filter(|k| k % every != 0)
            .map(|k| a + k as f64)
            .collect();
        for d in 0..decades {
            for m in 2..=9 {
                let v = a + d as f64 + (m as f64).log10();
                if decades <= 2 && (m == 2 || m == 5) {
                    ticks.push(v);
                } else if decades <= 3 {
                    minor.push(v);
                }
            }
        }
        ticks.sort_by(f64::total_cmp);
        Axis {
            lo: a,
            hi: b,
            ticks,
            minor,
            kind: AxisKind::Log,
        }
    }

    /// A log10 axis fitted to the positive finite values in `vals` (padded by 4 % of the span
    /// in decades, not widened to whole decades), ticks at 1, 2 and 5 times powers of ten
    /// (every mantissa when that gives fewer than three), no minor grid; `fallback` if none.
    pub fn log_fit(vals: impl IntoIterator<Item = f64>, fallback: (f64, f64)) -> Axis {
        let (lo, hi) = finite_range(vals.into_iter().filter(|v| *v > 0.0)).unwrap_or(fallback);
        let (mut a, mut b) = (lo.log10(), hi.log10());
        if !(a.is_finite() && b.is_finite()) {
            (a, b) = (-1.0, 1.0);
        }
        if b - a < 0.1 {
            (a, b) = ((a + b) / 2.0 - 0.05, (a + b) / 2.0 + 0.05);
        }
        let pad = 0.04 * (b - a);
        let (a, b) = (a - pad, b + pad);
        let ticks_with = |mantissas: &[f64]| -> Vec<f64> {
            let mut t: Vec<f64> = (a.floor() as i64..=b.ceil() as i64)
                .flat_map(|d| mantissas.iter().map(move |m| d as f64 + m.log10()))
                .filter(|p| *p >= a && *p <= b)
                .collect();
            t.sort_by(f64::total_cmp);
            t
        };
        let mut ticks = ticks_with(&[1.0, 2.0, 5.0]);
        if ticks.len() < 3 {
            ticks = ticks_with(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
        }
        if (b - a) > 2.5 {
            ticks = ticks_with(&[1.0]);
        }
        Axis {
            lo: a,
            hi: b,
            ticks,
            minor: vec![],
            kind: AxisKind::Log,
        }
    }

    /// A symmetric-log axis (linear on `[-c, c]`, logarithmic beyond, see `SymLog`) over the
    /// finite values in `vals`, padded by 4 % of its span in plot coordinates; `fallback`
    /// if none. Ticks inside the core at a nice step (halves of `c` when the data stay in
    /// it, 1 and 0 otherwise), and beyond it at 2, 5 and 10 times powers of ten (1 and 2
    /// past most of a decade, powers of ten alone past two), so the labels never crowd.
    pub fn symlog(vals: impl IntoIterator<Item = f64>, fallback: (f64, f64), c: f64) -> Axis {
        let (lo, hi) = finite_range(vals).unwrap_or(fallback);
        let (a, b) = (symlog(lo.min(-c), c), symlog(hi.max(c), c));
        let pad = 0.04 * (b - a);
        let (a, b) = (a - pad, b + pad);
        let far = symlog_inverse(a.abs().max(b.abs()), c);
        let beyond = far >= 1.5 * c;
        let step = if beyond {
            nice_step(2.0 * c, 3)
        } else {
            nice_step(2.0 * c, 5)
        };
        let mut ticks: Vec<f64> = ((-c / step).ceil() as i64..=(c / step).floor() as i64)
            .map(|k| k as f64 * step)
            .collect();
        let decades = (far / c).log10();
        let mantissas: &[f64] = if decades > 2.0 {
            &[1.0]
        } else if decades > 1.0 {
            &[1.0, 2.0]
        } else {
            &[1.0, 2.0, 5.0]
        };
        // The first log tick at least 1.5 c out, so it does not crowd the core's last one.
        for d in (1.5 * c).log10().floor() as i64..=far.log10().ceil() as i64 {
            for m in mantissas {
                let v = m * 10f64.powi(d as i32);
                if v >= 1.5 * c && v <= far {
                    ticks.extend([symlog(v, c), -symlog(v, c)]);
                }
            }
        }
        ticks.retain(|p| *p >= a && *p <= b);
        ticks.sort_by(f64::total_cmp);
        Axis {
            lo: a,
            hi: b,
            ticks,
            minor: vec![],
            kind: AxisKind::SymLog(c),
        }
    }

    /// Whether the axis is a symmetric log one.
    pub fn is_symlog(&self) -> bool {
        matches!(self.kind, AxisKind::SymLog(_))
    }

    /// This axis without its minor grid.
    pub(crate) fn without_minor(mut self) -> Axis {
        self.minor.clear();
        self
    }

    /// One slot per name, the first at the top.
    pub fn categories(names: &[String]) -> Axis {
        let n = names.len().max(1);
        Axis {
            lo: -0.5,
            hi: n as f64 - 0.5,
            ticks: (0..n).map(|i| i as f64).collect(),
            minor: vec![],
            kind: AxisKind::Categories(names.to_vec()),
        }
    }

    /// The plot coordinate of a data value (`None` for non-finite values and, on a log axis,
    /// non-positive ones).
    pub fn to(&self, v: f64) -> Option<f64> {
        match self.kind {
            AxisKind::Log => (v > 0.0 && v.is_finite()).then(|| v.log10()),
            AxisKind::SymLog(c) => v.is_finite().then(|| symlog(v, c)),
            _ => v.is_finite().then_some(v),
        }
    }

    /// The plot coordinate of category `i`.
    pub fn slot(&self, i: usize) -> f64 {
        match &self.kind {
            AxisKind::Categories(names) => (names.len().max(1) - 1 - i) as f64,
            _ => i as f64,
        }
    }

    /// A plot coordinate clamped into the axis (for glyphs that would leave the panel).
    pub fn clamp(&self, p: f64) -> f64 {
        p.clamp(self.lo, self.hi)
    }

    /// Tick label at plot coordinate `p`.
    pub fn label(&self, p: f64) -> String {
        match &self.kind {
            AxisKind::Linear => tick_label(p),
            AxisKind::Log => tick_label(10f64.powf(p)),
            AxisKind::SymLog(c) => sig(symlog_inverse(p, *c), 6),
            AxisKind::Categories(names) => {
                let n = names.len();
                let k = p.round();
                if (p - k).abs() > 1e-6 || k < 0.0 || k as usize >= n {
                    return String::new();
                }
                shorten_middle(&names[n - 1 - k as usize], 26)
            }
        }
    }

    /// Pixel width of the longest tick label at size `size`.
    pub(crate) fn label_width(&self, size: u32) -> i32 {
        self.ticks
            .iter()
            .map(|&p| text_width(&self.label(p), size))
            .max()
            .unwrap_or(0)
    }

    fn coord(&self) -> Ticked {
        Ticked {
            lo: self.lo,
            hi: self.hi,
            ticks: self.ticks.clone(),
            minor: self.minor.clone(),
        }
    }
}

/// A linear plotters coordinate with the axis's own ticks (bold) and minor grid (light).
/// (plotters' key-point combinators drop the value formatter that the mesh needs.)
#[derive(Debug, Clone)]
pub struct Ticked {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
    minor: Vec<f64>,
}

impl Ranged for Ticked {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let f = (v - self.lo) / (self.hi - self.lo);
        let f = if f.is_finite() {
            f.clamp(-1.0, 2.0)
        } else {
            0.5
        };
        limit.0 + (f * (limit.1 - limit.0) as f64).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.minor.clone()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// `(min, max)` of the finite values, `None` if there are none.
pub fn finite_range(vals: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = vals
        .into_iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    (lo <= hi).then_some((lo, hi))
}

/// Renders one figure into an SVG string and writes it atomically to `path`, and beside it
/// the same figure as a PNG ([`png_path`], rendered from the SVG text by [`svg_to_png`]).
pub fn write_svg(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Area) -> DrawResult,
) -> Result<(), OutputError> {
    let err = |e: Box<dyn Error>| OutputError::Plot {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.into()))?;
        draw(&root).map_err(err)?;
        root.present().map_err(|e| err(e.into()))?;
    }
    let png = svg_to_png(&svg).map_err(|message| OutputError::Plot {
        path: png_path(path),
        message,
    })?;
    crate::io::write_text(path, &svg)?;
    let png_file = png_path(path);
    crate::io::write_atomically(&png_file, |w| {
        use std::io::Write;
        w.write_all(&png).map_err(|source| OutputError::Io {
            path: png_file.clone(),
            source,
        })
    })
}

/// Where the PNG of the figure `svg` goes: the same name with `.png`.
pub fn png_path(svg: &Path) -> std::path::PathBuf {
    svg.with_extension("png")
}

/// The fonts of the PNG renderer: only the embedded DejaVu Sans, which also stands for the
/// generic `sans-serif` the SVGs name.
fn font_db() -> Arc<resvg::usvg::fontdb::Database> {
    static DB: OnceLock<Arc<resvg::usvg::fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = resvg::usvg::fontdb::Database::new();
        db.load_font_data(FONT_TTF.to_vec());
        db.set_sans_serif_family("DejaVu Sans");
        Arc::new(db)
    })
    .clone()
}

/// An SVG rendered as PNG bytes at [`PNG_SCALE`] times its size, on white, with the embedded
/// font only (the same bytes on every machine).
pub fn svg_to_png(svg: &str) -> Result<Vec<u8>, String> {
    use resvg::tiny_skia::{Color, Pixmap, Transform};
    let opt = resvg::usvg::Options {
        font_family: "DejaVu Sans".into(),
        fontdb: font_db(),
        ..Default::default()
    };
    let tree = resvg::usvg::Tree::from_str(svg, &opt).map_err(|e| format!("SVG: {e}"))?;
    let size = tree.size();
    let (w, h) = (
        (size.width() * PNG_SCALE).round() as u32,
        (size.height() * PNG_SCALE).round() as u32,
    );
    let mut pixmap = Pixmap::new(w.max(1), h.max(1)).ok_or("empty or huge figure")?;
    pixmap.fill(Color::WHITE);
    resvg::render(
        &tree,
        Transform::from_scale(PNG_SCALE, PNG_SCALE),
        &mut pixmap.as_mut(),
    );
    pixmap.encode_png().map_err(|e| format!("PNG: {e}"))
}

/// The figure's title at the top; returns the area below it.
pub(crate) fn titled<'a>(area: &Area<'a>, title: &str) -> Result<Area<'a>, Box<dyn Error>> {
    Ok(area.titled(title, (FONT, TITLE).into_font().color(&INK))?)
}

/// Width of the area left of a chart for `y`'s tick labels and, unless they name
/// categories, its rotated description.
pub(crate) fn y_area_width(y: &Axis) -> i32 {
    y.label_width(LABEL)
        + if matches!(y.kind, AxisKind::Categories(_)) {
            24
        } else {
            62
        }
}

/// A chart with light grid lines, tick labels from the axes and axis descriptions (an empty
/// `x_desc` leaves less room below the axis).
pub fn chart<'a, 'b>(
    area: &'a Area<'b>,
    x: &Axis,
    y: &Axis,
    x_desc: &str,
    y_desc: &str,
) -> Result<Chart<'a, 'b>, Box<dyn Error>> {
    chart_aligned(area, x, y, x_desc, y_desc, y_area_width(y))
}

/// [`chart`] with a given width left of the plot (to align stacked panels).
pub(crate) fn chart_aligned<'a, 'b>(
    area: &'a Area<'b>,
    x: &Axis,
    y: &Axis,
    x_desc: &str,
    y_desc: &str,
    y_area: i32,
) -> Result<Chart<'a, 'b>, Box<dyn Error>> {
    let categorical_y = matches!(y.kind, AxisKind::Categories(_));
    let mut c = ChartBuilder::on(area)
        .margin_top(14)
        .margin_bottom(8)
        .margin_left(10)
        .margin_right(40)
        .x_label_area_size(if x_desc.is_empty() { 44 } else { 80 })
        .y_label_area_size(y_area.max(0) as u32)
        .build_cartesian_2d(x.coord(), y.coord())?;
    let xf = |v: &f64| x.label(*v);
    let yf = |v: &f64| y.label(*v);
    let mut mesh = c.configure_mesh();
    mesh.bold_line_style(GRID)
        .light_line_style(GRID_LIGHT)
        .axis_style(INK.stroke_width(1))
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .label_style((FONT, LABEL).into_font().color(&INK))
        .axis_desc_style((FONT, DESC).into_font().color(&INK));
    if !x_desc.is_empty() {
        mesh.x_desc(x_desc);
    }
    if categorical_y {
        mesh.disable_y_mesh();
    } else {
        mesh.y_desc(y_desc);
    }
    mesh.draw()?;
    Ok(c)
}

/// A message in the middle of a chart that has nothing to show.
pub(crate) fn empty_note(c: &mut Chart, x: &Axis, y: &Axis, text: &str) -> DrawResult {
    let pos = ((x.lo + x.hi) / 2.0, (y.lo + y.hi) / 2.0);
    c.draw_series(std::iter::once(Text::new(
        text.to_string(),
        pos,
        (FONT, DESC)
            .into_font()
            .color(&RGBColor(110, 110, 110))
            .pos(Pos::new(HPos::Center, VPos::Center)),
    )))?;
    Ok(())
}

/// Marker shapes, cycled per series so overlapping series stay apart in grey print too.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    Circle,
    Triangle,
    Square,
    Diamond,
    Cross,
    /// A short vertical tick (a censoring time on a survival curve); never a series' marker.
    Tick,
}

impl Shape {
    /// The `i`-th series' shape: shifted by one every eight series, so that series `i` and
    /// `i + 8`, which share a colour of the [`PALETTE`], never share a shape too.
    pub fn nth(i: usize) -> Shape {
        [
            Shape::Circle,
            Shape::Triangle,
            Shape::Square,
            Shape::Diamond,
            Shape::Cross,
        ][(i + i / PALETTE.len()) % 5]
    }
}

/// A marker centred on a backend pixel.
pub(crate) fn draw_marker(
    area: &Area,
    shape: Shape,
    at: (i32, i32),
    r: i32,
    style: ShapeStyle,
) -> DrawResult {
    let (x, y) = at;
    // A polygon, filled or (plotters fills every `Polygon`) as a closed outline.
    let poly = |pts: Vec<(i32, i32)>| -> DrawResult {
        if style.filled {
            area.draw(&Polygon::new(pts, style))?;
        } else {
            let mut closed = pts.clone();
            closed.push(pts[0]);
            area.draw(&PathElement::new(closed, style))?;
        }
        Ok(())
    };
    match shape {
        Shape::Circle => area.draw(&Circle::new(at, r, style))?,
        Shape::Triangle => poly(vec![(x, y - r - 1), (x - r - 1, y + r), (x + r + 1, y + r)])?,
        Shape::Square => area.draw(&Rectangle::new([(x - r, y - r), (x + r, y + r)], style))?,
        Shape::Diamond => poly(vec![
            (x, y - r - 2),
            (x + r + 1, y),
            (x, y + r + 2),
            (x - r - 1, y),
        ])?,
        Shape::Tick => {
            let s = ShapeStyle {
                filled: false,
                ..style
            };
            area.draw(&PathElement::new(vec![(x, y - r - 2), (x, y + r + 2)], s))?;
        }
        Shape::Cross => {
            let s = ShapeStyle {
                stroke_width: 2,
                filled: false,
                ..style
            };
            area.draw(&PathElement::new(vec![(x - r, y - r), (x + r, y + r)], s))?;
            area.draw(&PathElement::new(vec![(x - r, y + r), (x + r, y - r)], s))?;
        }
    }
    Ok(())
}

/// Markers at data points of a chart (points outside the axes are skipped).
pub(crate) fn draw_markers(
    c: &Chart,
    pts: &[(f64, f64)],
    shape: Shape,
    r: i32,
    style: ShapeStyle,
) -> DrawResult {
    let area = c.plotting_area();
    let (xr, yr) = (area.get_x_range(), area.get_y_range());
    // The plotting area is a child of the root: draw markers in the root's pixel frame.
    let root = area.strip_coord_spec();
    let (bx, by) = root.get_base_pixel();
    for &(x, y) in pts {
        if !(xr.contains(&x) || x == xr.end) || !(yr.contains(&y) || y == yr.end) {
            continue;
        }
        let (px, py) = c.backend_coord(&(x, y));
        draw_marker(&root, shape, (px - bx, py - by), r, style)?;
    }
    Ok(())
}

/// How a series' line is drawn; cycled with the colour so that series drawn over each other
/// stay apart (and apart in grey print).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dash {
    Solid,
    Long,
    Short,
    Dot,
}

impl Dash {
    pub fn nth(i: usize) -> Dash {
        [Dash::Solid, Dash::Long, Dash::Short, Dash::Dot][i % 4]
    }

    /// (dash, gap) in pixels; `None` for a solid line.
    fn pattern(self) -> Option<(u32, u32)> {
        match self {
            Dash::Solid => None,
            Dash::Long => Some((14, 6)),
            Dash::Short => Some((6, 5)),
            Dash::Dot => Some((2, 4)),
        }
    }
}

/// A line through data points in the dash pattern `dash`.
pub fn line(c: &mut Chart, pts: Vec<(f64, f64)>, style: ShapeStyle, dash: Dash) -> DrawResult {
    match dash.pattern() {
        None => c.plotting_area().draw(&PathElement::new(pts, style))?,
        Some((d, g)) => c
            .plotting_area()
            .draw(&DashedPathElement::new(pts, d, g, style))?,
    }
    Ok(())
}

/// A dashed line through data points.
pub fn dashed(c: &mut Chart, pts: Vec<(f64, f64)>, style: ShapeStyle, dash: u32) -> DrawResult {
    c.plotting_area()
        .draw(&DashedPathElement::new(pts, dash, dash * 2 / 3 + 2, style))?;
    Ok(())
}

/// A horizontal box glyph at plot height `y` (half-height `h`) from box statistics in plot
/// coordinates; the colour fills the box lightly, the median is a thick dark bar.
pub(crate) fn hbox(
    c: &mut Chart,
    b: &crate::stats::BoxStats,
    y: f64,
    h: f64,
    color: RGBColor,
) -> DrawResult {
    let area = c.plotting_area();
    let line = color.mix(1.0).stroke_width(2);
    area.draw(&Rectangle::new(
        [(b.q1, y - h), (b.q3, y + h)],
        color.mix(0.22).filled(),
    ))?;
    area.draw(&PathElement::new(vec![(b.lo, y), (b.q1, y)], line))?;
    area.draw(&PathElement::new(vec![(b.q3, y), (b.hi, y)], line))?;
    for w in [b.lo, b.hi] {
        area.draw(&PathElement::new(
            vec![(w, y - h * 0.5), (w, y + h * 0.5)],
            line,
        ))?;
    }
    area.draw(&Rectangle::new([(b.q1, y - h), (b.q3, y + h)], line))?;
    area.draw(&PathElement::new(
        vec![(b.median, y - h), (b.median, y + h)],
        INK.stroke_width(4),
    ))?;
    Ok(())
}

/// What a legend entry shows next to its label.
#[derive(Debug, Clone, Copy)]
pub enum Mark {
    Line(RGBColor),
    Dashed(RGBColor),
    /// A thick long-dashed line (a hard bound).
    Bound(RGBColor),
    Marker(Shape, RGBColor),
    /// A line with a marker on it (a series of connected points).
    LineMarker(Shape, RGBColor),
    /// A lightly filled marker with a full outline (scatter points).
    Open(Shape, RGBColor),
    /// A hollow marker (values drawn at an edge or a floor).
    Hollow(Shape, RGBColor),
    /// A light box with a dark median bar.
    Box(RGBColor),
    /// A white marker with a coloured outline on a vertical bar: an estimate and its interval.
    Point(Shape, RGBColor),
    /// A band of a light colour (a min–max envelope, a censored region).
    Band(RGBColor),
    /// A line in a dash pattern, with a marker on it or not.
    Series(Dash, Option<Shape>, RGBColor),
    /// No symbol: the label is a note (a definition, a count).
    Text,
}

const LEGEND_ROW: i32 = 28;
const LEGEND_SYMBOL: i32 = 40;
const LEGEND_PAD: i32 = 8;
const LEGEND_CHARS: usize = 50;

/// Column widths of a legend grid in an area `width` pixels wide: the most columns (entries
/// row by row, each column as wide as its widest entry) that fit.
fn legend_grid(entries: &[(Mark, String)], width: i32) -> Vec<i32> {
    let w: Vec<i32> = entries
        .iter()
        .map(|(_, l)| {
            // Legend text is mostly lowercase words: 0.56 em per character measures it
            // closely enough (the 0.6 of `text_width` is for the tightest places).
            let chars = shorten(l, LEGEND_CHARS).chars().count() as f64;
            LEGEND_SYMBOL + 8 + (chars * LEGEND as f64 / 1.24 * 0.56).ceil() as i32 + 16
        })
        .collect();
    for cols in (1..=w.len().max(1)).rev() {
        let widths: Vec<i32> = (0..cols)
            .map(|c| w.iter().skip(c).step_by(cols).copied().max().unwrap_or(0))
            .collect();
        if cols == 1 || widths.iter().sum::<i32>() <= width - 2 * LEGEND_PAD {
            return widths;
        }
    }
    vec![0]
}

/// A legend as a framed grid of entries (row by row) in an area of its own.
pub fn legend(area: &Area, entries: &[(Mark, String)]) -> DrawResult {
    if entries.is_empty() {
        return Ok(());
    }
    let (w, _) = area.dim_in_pixel();
    let widths = legend_grid(entries, w as i32);
    let cols = widths.len();
    let rows = entries.len().div_ceil(cols) as i32;
    let (x_end, y_end) = (
        (LEGEND_PAD + widths.iter().sum::<i32>()).min(w as i32 - 2),
        LEGEND_PAD + rows * LEGEND_ROW + LEGEND_PAD / 2,
    );
    let frame = [(LEGEND_PAD / 2, LEGEND_PAD / 2), (x_end, y_end)];
    area.draw(&Rectangle::new(frame, WHITE.filled()))?;
    area.draw(&Rectangle::new(
        frame,
        RGBColor(160, 160, 160).stroke_width(1),
    ))?;
    for (k, (mark, label)) in entries.iter().enumerate() {
        let x = LEGEND_PAD + widths[..k % cols].iter().sum::<i32>();
        let cy = LEGEND_PAD + (k / cols) as i32 * LEGEND_ROW + LEGEND_ROW / 2;
        let (x0, x1) = (x + 4, x + LEGEND_SYMBOL);
        let cx = (x0 + x1) / 2;
        let text_x = if matches!(mark, Mark::Text) {
            x0
        } else {
            x1 + 8
        };
        match *mark {
            Mark::Text => {}
            Mark::Series(d, shape, c) => {
                let style = c.stroke_width(3);
                let pts = vec![(x0, cy), (x1, cy)];
                match d.pattern() {
                    None => area.draw(&PathElement::new(pts, style))?,
                    Some((a, b)) => area.draw(&DashedPathElement::new(pts, a, b, style))?,
                }
                if let Some(s) = shape {
                    draw_marker(area, s, (cx, cy), 5, WHITE.filled())?;
                    draw_marker(area, s, (cx, cy), 5, c.stroke_width(2))?;
                }
            }
            Mark::Line(c) => area.draw(&PathElement::new(
                vec![(x0, cy), (x1, cy)],
                c.stroke_width(3),
            ))?,
            Mark::Dashed(c) => area.draw(&DashedPathElement::new(
                vec![(x0, cy), (x1, cy)],
                7,
                4,
                c.stroke_width(2),
            ))?,
            Mark::Bound(c) => area.draw(&DashedPathElement::new(
                vec![(x0, cy), (x1, cy)],
                10,
                6,
                c.stroke_width(3),
            ))?,
            Mark::Marker(s, c) => draw_marker(area, s, (cx, cy), 5, c.mix(0.8).filled())?,
            Mark::LineMarker(s, c) => {
                area.draw(&PathElement::new(
                    vec![(x0, cy), (x1, cy)],
                    c.stroke_width(3),
                ))?;
                draw_marker(area, s, (cx, cy), 5, c.filled())?;
            }
            Mark::Hollow(s, c) => draw_marker(area, s, (cx, cy), 5, c.stroke_width(2))?,
            Mark::Open(s, c) => {
                draw_marker(area, s, (cx, cy), 5, c.mix(0.2).filled())?;
                draw_marker(area, s, (cx, cy), 5, c.stroke_width(2))?;
            }
            Mark::Point(s, c) => {
                area.draw(&PathElement::new(
                    vec![(cx, cy - 12), (cx, cy + 12)],
                    c.stroke_width(2),
                ))?;
                draw_marker(area, s, (cx, cy), 5, WHITE.filled())?;
                draw_marker(area, s, (cx, cy), 5, c.stroke_width(2))?;
            }
            Mark::Band(c) => {
                let b = [(x0, cy - 8), (x1, cy + 8)];
                area.draw(&Rectangle::new(b, c.filled()))?;
            }
            Mark::Box(c) => {
                let b = [(x0, cy - 8), (x1, cy + 8)];
                area.draw(&Rectangle::new(b, c.mix(0.22).filled()))?;
                area.draw(&Rectangle::new(b, c.stroke_width(2)))?;
                area.draw(&PathElement::new(
                    vec![(cx, cy - 8), (cx, cy + 8)],
                    INK.stroke_width(4),
                ))?;
            }
        }
        area.draw(&Text::new(
            shorten(label, LEGEND_CHARS),
            (text_x, cy),
            (FONT, LEGEND)
                .into_font()
                .color(&INK)
                .pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
    }
    Ok(())
}

/// Height the legend of `entries` needs in an area `width` pixels wide.
pub(crate) fn legend_height(entries: &[(Mark, String)], width: i32) -> i32 {
    if entries.is_empty() {
        return 0;
    }
    let cols = legend_grid(entries, width).len();
    entries.len().div_ceil(cols) as i32 * LEGEND_ROW + 2 * LEGEND_PAD + 6
}
