//! The report's figures, one function each (the Kaplan–Meier curves in `km.rs`, consensus
//! time against connectivity in `connectivity.rs`, the layer width in `layer.rs`, the
//! robustness curves in `robustness.rs`), and the statistics they draw (ECDF steps, box
//! statistics). The rules every figure keeps:
//! - each series has its own colour and marker ([`chart::style`], Okabe–Ito), the same in
//!   the plot and in the legend;
//! - more than [`MAX_PER_PANEL`] series are drawn as small multiples, one panel per law
//!   family (the paper's law, baselines; [`panels`]), never on one pair of axes;
//! - null, NaN and infinite values are skipped, censored times are drawn as censored, and a
//!   figure with no data to show is not drawn: the function returns [`NotDrawn`], the report
//!   says why in its text and writes no file;
//! - every axis names its unit (`(–)` for a dimensionless quantity), legends sit in a strip
//!   of their own below their panel so that no legend covers data.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::chart::{
    self, ALERT, Area, Axis, Chart, DrawResult, INK, Mark, Shape, draw_markers, empty_note, legend,
    legend_height, write_svg,
};
use super::error::ReportError;
pub use crate::stats::{BoxStats, ecdf};
use crate::store::table::Table;

mod connectivity;
mod km;
mod layer;
mod robustness;
pub mod trajectory;
pub use connectivity::consensus_vs_connectivity;
pub use km::{coinciding, consensus_time_km, km_distance};
pub use layer::boundary_layer;
pub(crate) use robustness::{Levels, RateCurve, robustness_curves};

/// Most series drawn on one pair of axes; more are drawn as small multiples ([`panels`]).
pub const MAX_PER_PANEL: usize = 6;

/// A figure the report did not draw, and why (said in the report's text instead).
#[derive(Debug, Clone, PartialEq)]
pub struct NotDrawn {
    /// The file it would have been (not written; an older one is removed).
    pub file: String,
    pub title: String,
    /// Why there is nothing to draw, as a sentence.
    pub reason: String,
}

/// A figure drawn, or the reason it was not.
pub(crate) type Drawing = Result<Figure, NotDrawn>;

/// Velocities further than this many half-ranges from the centre of the bounds are drawn at
/// the edge of the peak-velocity figure, so that one wild run does not squeeze the bounds.
pub(crate) const VELOCITY_AXIS_LIMIT: f64 = 3.0;
/// When the peak-velocity axis would reach beyond this many half-ranges, it turns
/// symmetric-log ([`Axis::symlog`]) with a linear core of ±[`VELOCITY_SYMLOG_CORE`].
pub(crate) const VELOCITY_SYMLOG_FROM: f64 = 2.5;
/// The linear core of the symmetric-log peak-velocity axis, in half-ranges of the bounds.
pub const VELOCITY_SYMLOG_CORE: f64 = 1.2;

use super::chart::WIDTH;
/// Most single-run dots drawn per variant in the box plots.
pub const MAX_DOTS: usize = 500;

/// A figure written into the report's folder.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File name inside the report folder.
    pub file: String,
    /// Short title (also drawn on the figure).
    pub title: String,
    /// One sentence saying what the figure shows.
    pub caption: String,
}

/// Rows per variant, variants in order of first appearance (the palette follows this order
/// in every figure).
#[derive(Debug, Clone, Default)]
pub struct Groups {
    pub names: Vec<String>,
    pub rows: Vec<Vec<usize>>,
    /// Each variant's law family: `paper law` (the `law` column is `paper`, or absent) or
    /// `baselines`.
    pub families: Vec<String>,
    /// Each variant's place in the order of [`panels`]: its style is [`chart::style`] of it,
    /// so the variants of one panel never share a colour and a variant is drawn alike in
    /// every figure of a report.
    pub slots: Vec<usize>,
}

impl Groups {
    pub(crate) fn by_variant(t: &Table) -> Result<Groups, ReportError> {
        let variant = t.str("variant")?;
        let law = t.str("law").ok();
        let mut g = Groups::default();
        for (i, v) in variant.iter().enumerate() {
            let name = v.clone().unwrap_or_else(|| "(no label)".into());
            match g.names.iter().position(|n| *n == name) {
                Some(k) => g.rows[k].push(i),
                None => {
                    let paper = law.is_none_or(|l| l[i].as_deref().is_none_or(|s| s == "paper"));
                    g.names.push(name);
                    g.rows.push(vec![i]);
                    g.families
                        .push(if paper { "paper law" } else { "baselines" }.into());
                }
            }
        }
        g.slots = vec![0; g.names.len()];
        for (slot, i) in panels(&g)
            .iter()
            .flat_map(|p| p.members.clone())
            .enumerate()
        {
            g.slots[i] = slot;
        }
        Ok(g)
    }

    /// How variant `i` is drawn.
    pub fn style(&self, i: usize) -> chart::Style {
        chart::style(self.slots.get(i).copied().unwrap_or(i))
    }
}

/// One panel of a small-multiple figure: its name and the variants (indices into
/// [`Groups`]) drawn in it.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    pub name: String,
    pub members: Vec<usize>,
}

/// The panels of a figure of `g`'s variants: one of them all when there are at most
/// [`MAX_PER_PANEL`], else one per law family in order of first appearance, a family of
/// more cut into panels of at most [`MAX_PER_PANEL`] (named `(a) family: n variants`,
/// `(b) family (1/2): n variants`, ...).
pub fn panels(g: &Groups) -> Vec<Panel> {
    let all: Vec<usize> = (0..g.names.len()).collect();
    if all.len() <= MAX_PER_PANEL {
        return vec![Panel {
            name: String::new(),
            members: all,
        }];
    }
    let mut families: Vec<&String> = Vec::new();
    for f in &g.families {
        if !families.contains(&f) {
            families.push(f);
        }
    }
    let mut out = Vec::new();
    for f in families {
        let members: Vec<usize> = all
            .iter()
            .copied()
            .filter(|&i| g.families[i] == *f)
            .collect();
        let parts = members.len().div_ceil(MAX_PER_PANEL);
        let per = members.len().div_ceil(parts);
        for (k, chunk) in members.chunks(per).enumerate() {
            out.push(Panel {
                name: if parts > 1 {
                    format!("{f} ({}/{parts})", k + 1)
                } else {
                    f.clone()
                },
                members: chunk.to_vec(),
            });
        }
    }
    for (k, p) in out.iter_mut().enumerate() {
        let letter = (b'a' + (k % 26) as u8) as char;
        p.name = format!("({letter}) {}: {} variants", p.name, p.members.len());
    }
    out
}

/// One panel of a figure stacked with others: its subtitle (none if empty), the height of
/// its chart and its legend.
pub(crate) struct Stacked<'e> {
    pub subtitle: String,
    pub chart_h: i32,
    pub entries: &'e [(Mark, String)],
}

const SUBTITLE_H: i32 = 34;

fn stacked_height(p: &Stacked) -> i32 {
    let sub = if p.subtitle.is_empty() { 0 } else { SUBTITLE_H };
    let lh = if p.entries.is_empty() {
        0
    } else {
        legend_height(p.entries, WIDTH as i32 - 20)
    };
    sub + p.chart_h + lh
}

/// Height of a figure of stacked panels.
pub(crate) fn stack_height(ps: &[Stacked]) -> u32 {
    (40 + ps.iter().map(stacked_height).sum::<i32>()) as u32
}

/// Title, then per panel its subtitle (left, as a panel label), chart area and legend area
/// (the legend drawn here); returns the chart areas.
pub(crate) fn stack<'a>(
    root: &Area<'a>,
    title: &str,
    ps: &[Stacked],
) -> Result<Vec<Area<'a>>, Box<dyn std::error::Error>> {
    let mut rest = chart::titled(root, title)?;
    let mut out = Vec::new();
    for p in ps {
        let (this, below) = rest.split_vertically(stacked_height(p));
        rest = below;
        let this = if p.subtitle.is_empty() {
            this
        } else {
            this.draw(&Text::new(
                p.subtitle.clone(),
                (14, 6),
                (chart::FONT, chart::DESC)
                    .into_font()
                    .color(&INK)
                    .pos(Pos::new(HPos::Left, VPos::Top)),
            ))?;
            this.split_vertically(SUBTITLE_H).1
        };
        let (c, l) = this.split_vertically(p.chart_h);
        legend(&l.margin(0, 6, 10, 10), p.entries)?;
        out.push(c);
    }
    Ok(out)
}

/// A column's finite values at `rows`.
fn finite(col: &[Option<f64>], rows: &[usize]) -> Vec<f64> {
    rows.iter()
        .filter_map(|&i| col[i])
        .filter(|x| x.is_finite())
        .collect()
}

/// A deterministic jitter in `[-1, 1]` for the `k`-th dot of a strip (golden-ratio sequence).
fn jitter(k: usize) -> f64 {
    2.0 * ((k as f64 * 0.618_033_988_75) % 1.0) - 1.0
}

/// Title, chart area and legend strip of a figure `WIDTH` wide whose chart is `chart_h` high.
fn layout<'a>(
    root: &Area<'a>,
    title: &str,
    entries: &[(Mark, String)],
) -> Result<(Area<'a>, Area<'a>), Box<dyn std::error::Error>> {
    let body = chart::titled(root, title)?;
    let (_, h) = body.dim_in_pixel();
    let lh = if entries.is_empty() {
        0
    } else {
        legend_height(entries, WIDTH as i32 - 20)
    };
    let (top, bottom) = body.split_vertically(h as i32 - lh);
    Ok((top, bottom.margin(0, 6, 10, 10)))
}

/// Figure height for a chart `chart_h` high plus its legend.
fn height(chart_h: i32, entries: &[(Mark, String)]) -> u32 {
    let lh = if entries.is_empty() {
        0
    } else {
        legend_height(entries, WIDTH as i32 - 20)
    };
    (chart_h + 40 + lh) as u32
}

/// Per variant, the lowest and highest sampled velocity of every run relative to the bounds:
/// `(v - v_r) / Delta` with `v_r = (v_max + v_min) / 2`, `Delta = (v_max - v_min) / 2`, so the
/// bounds are at -1 and +1.
pub fn peak_velocity(t: &Table, g: &Groups, dir: &Path) -> Result<Figure, ReportError> {
    let file = "peak_velocity.svg";
    let title = "Velocity excursions relative to the bounds";
    let (data, allow_rel) = normalised_velocities(t, g)?;
    let allow = BoxStats::of(&allow_rel).map(|b| b.median);
    let varies = BoxStats::of(&allow_rel).is_some_and(|b| b.hi - b.lo > 1e-9 * b.hi.abs());
    let edge = 1.0 + allow.unwrap_or(0.0);
    let (x, wide) = velocity_axis(&data, edge);
    let beyond = data
        .iter()
        .flat_map(|(l, h)| l.iter().chain(h))
        .filter_map(|&v| x.to(v))
        .any(|p| p < x.lo || p > x.hi);
    let y = Axis::categories(&g.names);
    let mut entries = vec![
        (
            Mark::Text,
            "v_r = (v_max + v_min)/2, Δ = (v_max − v_min)/2".to_string(),
        ),
        (
            Mark::Box(RGBColor(120, 120, 120)),
            "quartiles and median, whiskers 1.5 IQR".to_string(),
        ),
        (
            Mark::Marker(Shape::Circle, RGBColor(120, 120, 120)),
            "one run (lowest and highest v)".into(),
        ),
        (Mark::Bound(INK), "bounds v_min, v_max (at ±1)".into()),
    ];
    if let Some(a) = allow {
        entries.push((
            Mark::Dashed(ALERT),
            format!(
                "bounds ± allowance h a_max{} = ±{}",
                if varies { " (median)" } else { "" },
                chart::sig(1.0 + a, 4)
            ),
        ));
    }
    if beyond {
        entries.push((
            Mark::Hollow(Shape::Diamond, INK),
            "beyond the axis, drawn at the edge".to_string(),
        ));
    }
    let x_label = if wide {
        "(v − v_r)/Δ (–, symlog)".to_string()
    } else {
        "velocity (v − v_r)/Δ (–)".to_string()
    };
    let chart_h = (110 + 58 * g.names.len() as i32).clamp(330, 1100);
    let path = dir.join(file);
    let peaks = Peaks {
        data: &data,
        x: &x,
        y: &y,
        x_label: &x_label,
        allow,
    };
    write_svg(&path, (WIDTH, height(chart_h, &entries)), |root| {
        draw_peaks(root, title, &entries, g, &peaks)
    })?;
    Ok(Figure {
        file: file.into(),
        title: title.into(),
        caption: peak_caption(&data, allow, beyond, wide),
    })
}

/// Per variant, every run's lowest and highest velocity as `(v - v_r) / Delta`, and every
/// run's allowance `h a_max / Delta`.
#[allow(clippy::type_complexity)]
fn normalised_velocities(
    t: &Table,
    g: &Groups,
) -> Result<(Vec<(Vec<f64>, Vec<f64>)>, Vec<f64>), ReportError> {
    let (lo, hi) = (t.f64("v_lo")?, t.f64("v_hi")?);
    let (vmin, vmax) = (t.f64("v_min")?, t.f64("v_max")?);
    let allowance = t.f64("allowance")?;
    // Per variant: normalised lowest and highest velocities.
    let mut allow_rel = Vec::new();
    let data: Vec<(Vec<f64>, Vec<f64>)> = g
        .rows
        .iter()
        .map(|rows| {
            let (mut l, mut h) = (vec![], vec![]);
            for &i in rows {
                let (Some(a), Some(b)) = (vmin[i], vmax[i]) else {
                    continue;
                };
                let (r, d) = ((a + b) / 2.0, (b - a) / 2.0);
                if !(d > 0.0 && d.is_finite() && r.is_finite()) {
                    continue;
                }
                if let Some(v) = lo[i].map(|v| (v - r) / d).filter(|v| v.is_finite()) {
                    l.push(v);
                }
                if let Some(v) = hi[i].map(|v| (v - r) / d).filter(|v| v.is_finite()) {
                    h.push(v);
                }
                if let Some(a) = allowance[i].map(|a| a / d).filter(|a| a.is_finite()) {
                    allow_rel.push(a);
                }
            }
            (l, h)
        })
        .collect();
    Ok((data, allow_rel))
}

/// The velocity axis: every box and whisker, the runs within the limit and the bounds with
/// the allowance (`edge`); symmetric-log when a variant goes far outside (`true`).
fn velocity_axis(data: &[(Vec<f64>, Vec<f64>)], edge: f64) -> (Axis, bool) {
    let vals = data
        .iter()
        .flat_map(|(l, h)| l.iter().chain(h))
        .map(|v| v.clamp(-VELOCITY_AXIS_LIMIT, VELOCITY_AXIS_LIMIT));
    // Every drawn box, whiskers included, fits inside the axis; only single runs beyond
    // both the boxes and the limit are drawn at the edge.
    let boxes: Vec<f64> = data
        .iter()
        .flat_map(|(l, h)| [BoxStats::of(l), BoxStats::of(h)])
        .flatten()
        .flat_map(|b| [b.lo, b.hi])
        .collect();
    let span: Vec<f64> = vals
        .chain([-edge, edge])
        .chain(boxes.iter().copied())
        .collect();
    // One variant far outside (a baseline with whiskers at ±12) would squeeze every other
    // one into a sliver around the bounds: past ±VELOCITY_SYMLOG_FROM the axis turns
    // symmetric-log, linear on the bounds' neighbourhood and logarithmic beyond.
    let wide = chart::finite_range(span.iter().copied())
        .is_some_and(|(lo, hi)| lo.abs().max(hi.abs()) > VELOCITY_SYMLOG_FROM);
    let x = if wide {
        Axis::symlog(span.iter().copied(), (-1.0, 1.0), VELOCITY_SYMLOG_CORE)
    } else {
        Axis::linear(span.iter().copied(), (-1.0, 1.0))
    };
    (x, wide)
}

/// The peak-velocity figure's caption.
fn peak_caption(
    data: &[(Vec<f64>, Vec<f64>)],
    allow: Option<f64>,
    beyond: bool,
    wide: bool,
) -> String {
    format!(
        "Lowest and highest sampled velocity of every run relative to the bounds, \
         (v − v_r)/Δ with v_r = (v_max + v_min)/2 and Δ = (v_max − v_min)/2, so the bounds \
         are at ±1{}; boxes show quartiles and median, whiskers 1.5 IQR, {}{}{}.",
        allow
            .map(|a| format!(
                " and the sampled-data allowance h a_max at ±{}",
                chart::sig(1.0 + a, 4)
            ))
            .unwrap_or_default(),
        dots_words(data.iter().any(|(l, h)| l.len() + h.len() > MAX_DOTS)),
        if beyond {
            format!(
                "; the axis spans every box and whisker and the runs within \
                 ±{VELOCITY_AXIS_LIMIT}, runs beyond it are drawn at its edge"
            )
        } else {
            String::new()
        },
        if wide {
            format!(
                "; the axis is linear on ±{VELOCITY_SYMLOG_CORE} and logarithmic \
                 beyond (symmetric log), so the bounds stay readable beside the widest \
                 excursions"
            )
        } else {
            String::new()
        }
    )
}

/// What the peak-velocity figure draws.
struct Peaks<'a> {
    /// Per variant: normalised lowest and highest velocities.
    data: &'a [(Vec<f64>, Vec<f64>)],
    x: &'a Axis,
    y: &'a Axis,
    x_label: &'a str,
    /// The sampled-data allowance in half-ranges (median over the runs).
    allow: Option<f64>,
}

/// The peak-velocity chart: the bounds and allowance, per variant its dots and boxes.
fn draw_peaks(
    root: &Area,
    title: &str,
    entries: &[(Mark, String)],
    g: &Groups,
    p: &Peaks,
) -> DrawResult {
    let (data, x, y, x_label, allow) = (p.data, p.x, p.y, p.x_label, p.allow);
    let at = |v: f64| x.to(v).unwrap_or(v);
    let (top, bottom) = layout(root, title, entries)?;
    let mut c = chart::chart(&top, x, y, x_label, "")?;
    vline(&mut c, y, at(0.0), RGBColor(170, 170, 170).stroke_width(1))?;
    // The allowance is usually a few thousandths: its thin red dashes run inside the
    // thick black ones of the bounds, so both stay visible.
    for s in [-1.0, 1.0] {
        let b = at(s);
        chart::dashed(&mut c, vec![(b, y.lo), (b, y.hi)], INK.stroke_width(3), 10)?;
        if let Some(a) = allow {
            let v = at(s * (1.0 + a));
            chart::dashed(&mut c, vec![(v, y.lo), (v, y.hi)], ALERT.stroke_width(2), 5)?;
        }
    }
    if data.iter().all(|(l, h)| l.is_empty() && h.is_empty()) {
        empty_note(&mut c, x, y, "no simulated run with velocity bounds")?;
    }
    for (i, (l, h)) in data.iter().enumerate() {
        let slot = y.slot(i);
        strip(
            &mut c,
            &x,
            slot,
            l.iter().chain(h).copied(),
            g.style(i).color,
        )?;
        for side in [l, h] {
            if let Some(b) = BoxStats::of(side) {
                chart::hbox(
                    &mut c,
                    &b.map(|v| x.clamp(at(v))),
                    slot,
                    0.3,
                    g.style(i).color,
                )?;
            }
        }
    }
    legend(&bottom, entries)
}

/// A solid vertical line across the whole chart at data value `v`.
fn vline(c: &mut Chart, y: &Axis, v: f64, style: ShapeStyle) -> DrawResult {
    c.plotting_area()
        .draw(&PathElement::new(vec![(v, y.lo), (v, y.hi)], style))?;
    Ok(())
}

/// The median as text beside a row's dots: right of them, or left when they reach the
/// right edge.
fn median_label(c: &mut Chart, slot: f64, dots: &[f64], text: String) -> DrawResult {
    let Some((lo, hi)) = chart::finite_range(dots.iter().copied()) else {
        return Ok(());
    };
    // Right of the rightmost dot when the text fits before the plot's right edge, else left
    // of the leftmost when it fits there, else on the side with more room (an estimate of
    // the text's width: 0.6 of the font size per character, and the 10 px gap).
    let area = c.plotting_area();
    let (px_hi, _) = area.map_coordinate(&(hi, slot));
    let (px_lo, _) = area.map_coordinate(&(lo, slot));
    let span = area.get_pixel_range().0;
    let width = (text.chars().count() as f64 * chart::NOTE as f64 * 0.6) as i32 + 10;
    let room_right = span.end - px_hi;
    let room_left = px_lo - span.start;
    let right = room_right >= width || (room_left < width && room_right >= room_left);
    let (at, dx, h) = if right {
        (hi, 10, HPos::Left)
    } else {
        (lo, -10, HPos::Right)
    };
    c.plotting_area().draw(
        &(EmptyElement::at((at, slot))
            + Text::new(
                text,
                (dx, 0),
                (chart::FONT, chart::NOTE)
                    .into_font()
                    .color(&RGBColor(90, 90, 90))
                    .pos(Pos::new(h, VPos::Center)),
            )),
    )?;
    Ok(())
}

/// The single runs of one category as jittered dots; values outside the x axis are drawn as
/// hollow diamonds at its edge.
fn strip(
    c: &mut Chart,
    x: &Axis,
    slot: f64,
    vals: impl Iterator<Item = f64>,
    col: RGBColor,
) -> DrawResult {
    let (mut inside, mut outside) = (vec![], vec![]);
    for (k, v) in vals.enumerate() {
        let Some(p) = x.to(v) else { continue };
        let pt = (x.clamp(p), slot + 0.2 * jitter(k));
        if p < x.lo || p > x.hi {
            outside.push(pt);
        } else {
            inside.push(pt);
        }
    }
    draw_markers(c, &thin(inside), Shape::Circle, 3, col.mix(0.45).filled())?;
    draw_markers(c, &outside, Shape::Diamond, 4, col.stroke_width(2))
}

/// At most [`MAX_DOTS`] of `v`, evenly spaced (the boxes summarise every run; the dots only
/// show the spread, and 10,000 of them would make a figure of megabytes).
fn thin<T: Copy>(v: Vec<T>) -> Vec<T> {
    if v.len() <= MAX_DOTS {
        return v;
    }
    let step = v.len().div_ceil(MAX_DOTS);
    v.into_iter().step_by(step).collect()
}

/// The caption's words for the dots, saying when they are a sample.
fn dots_words(thinned: bool) -> String {
    if thinned {
        format!("dots single runs (an even sample of at most {MAX_DOTS} per variant)")
    } else {
        "dots single runs".into()
    }
}

/// Chattering per variant, box and strip on a log axis; zeros are drawn at the axis floor.
pub fn chattering(t: &Table, g: &Groups, dir: &Path) -> Result<Figure, ReportError> {
    let file = "chattering.svg";
    let title = "Chattering per variant";
    let chat = t.f64("chattering")?;
    let data: Vec<Vec<f64>> = g.rows.iter().map(|r| finite(chat, r)).collect();
    let positive = data.iter().flatten().copied().filter(|v| *v > 0.0);
    let min_pos = positive.clone().fold(f64::INFINITY, f64::min);
    let zeros = data.iter().flatten().any(|v| *v <= 0.0);
    // With zeros, leave a decade below the smallest positive value for them.
    let extra = (zeros && min_pos.is_finite()).then_some(min_pos / 10.0);
    let x = Axis::log(positive.chain(extra), (1e-2, 1e2));
    let floor = 10f64.powf(x.lo);
    let y = Axis::categories(&g.names);
    let mut entries = vec![
        (
            Mark::Box(RGBColor(120, 120, 120)),
            "quartiles and median, whiskers 1.5 IQR".to_string(),
        ),
        (
            Mark::Marker(Shape::Circle, RGBColor(120, 120, 120)),
            "one run".into(),
        ),
    ];
    if zeros {
        entries.push((
            Mark::Hollow(Shape::Diamond, INK),
            format!("no chattering (0), drawn at {}", chart::tick_label(floor)),
        ));
    }
    let chart_h = (110 + 50 * g.names.len() as i32).clamp(330, 1000);
    let path = dir.join(file);
    write_svg(&path, (WIDTH, height(chart_h, &entries)), |root| {
        let (top, bottom) = layout(root, title, &entries)?;
        let mut c = chart::chart(&top, &x, &y, "chattering (1/s, log scale)", "")?;
        if data.iter().all(|d| d.is_empty()) {
            empty_note(&mut c, &x, &y, "no chattering recorded")?;
        }
        for (i, d) in data.iter().enumerate() {
            let slot = y.slot(i);
            let lifted: Vec<f64> = d.iter().map(|&v| v.max(floor)).collect();
            type Dots = Vec<(usize, f64)>;
            let (pos, zero): (Dots, Dots) = lifted
                .iter()
                .copied()
                .enumerate()
                .partition(|(k, _)| d[*k] > 0.0);
            let dots = |v: &[(usize, f64)]| -> Vec<(f64, f64)> {
                v.iter()
                    .filter_map(|&(k, v)| Some((x.clamp(x.to(v)?), slot + 0.2 * jitter(k))))
                    .collect()
            };
            draw_markers(
                &c,
                &thin(dots(&pos)),
                Shape::Circle,
                3,
                g.style(i).color.mix(0.45).filled(),
            )?;
            draw_markers(
                &c,
                &dots(&zero),
                Shape::Diamond,
                4,
                g.style(i).color.stroke_width(2),
            )?;
            if let Some(b) = BoxStats::of(&lifted) {
                chart::hbox(
                    &mut c,
                    &b.map(|v| x.clamp(v.log10())),
                    slot,
                    0.3,
                    g.style(i).color,
                )?;
                let logs: Vec<f64> = lifted.iter().filter_map(|&v| x.to(v)).collect();
                // The median of the values as they are (0, not the floor, when most are 0).
                let m = BoxStats::of(d).map_or(b.median, |t| t.median);
                let text = format!("median {}", chart::sig(m, 3));
                median_label(&mut c, slot, &logs, text)?;
            }
        }
        legend(&bottom, &entries)
    })?;
    Ok(Figure {
        file: file.into(),
        title: title.into(),
        caption: format!(
            "Chattering (total variation of the input u per agent per second) of every run on a \
             log axis; boxes show quartiles and median, whiskers 1.5 IQR, {}{}.",
            dots_words(data.iter().any(|d| d.len() > MAX_DOTS)),
            if zeros {
                format!(
                    ", and runs with no chattering at all are drawn at {}",
                    chart::tick_label(floor)
                )
            } else {
                String::new()
            }
        ),
    })
}

/// The consensus tolerance `eps` of the table's sweep (`[tolerances] consensus` in the sweep
/// text of its metadata; the smallest value of a list), the default 1e-2 if the sweep does
/// not set it.
pub(crate) fn consensus_tolerance(t: &Table) -> f64 {
    let num = |c: &toml::Value| c.as_float().or(c.as_integer().map(|i| i as f64));
    t.metadata
        .get(crate::store::keys::SWEEP_TEXT)
        .and_then(|s| s.parse::<toml::Table>().ok())
        .and_then(|v| {
            let c = v.get("tolerances")?.get("consensus")?;
            match c.as_array() {
                Some(xs) => xs.iter().filter_map(num).reduce(f64::min),
                None => num(c),
            }
        })
        .unwrap_or(crate::scenario::Tolerances::default().consensus)
}
