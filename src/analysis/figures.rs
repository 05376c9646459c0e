//! The report's figures, one function each, and the statistics they draw (ECDF steps, box
//! statistics). Every figure skips null, NaN and infinite values, draws a note instead of an
//! empty frame when a group has nothing to show, and puts its legend in a strip of its own
//! below the chart so that no legend covers data.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::chart::{
    self, ALERT, Area, Axis, Chart, DrawResult, INK, Mark, Shape, draw_markers, empty_note, legend,
    legend_height, write_svg,
};
use super::error::ReportError;
pub use super::stats::{BoxStats, ecdf};
use super::stats::{KaplanMeier, Obs};
use super::table::Table;
use crate::plot::color;

/// Velocities further than this many half-ranges from the centre of the bounds are drawn at
/// the edge of the peak-velocity figure, so that one wild run does not squeeze the bounds.
pub(crate) const VELOCITY_AXIS_LIMIT: f64 = 3.0;
/// When the peak-velocity axis would reach beyond this many half-ranges, it turns
/// symmetric-log ([`Axis::symlog`]) with a linear core of ±[`VELOCITY_SYMLOG_CORE`].
pub(crate) const VELOCITY_SYMLOG_FROM: f64 = 2.5;
/// The linear core of the symmetric-log peak-velocity axis, in half-ranges of the bounds.
pub const VELOCITY_SYMLOG_CORE: f64 = 1.2;

use super::chart::{Dash, WIDTH};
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
}

impl Groups {
    pub(crate) fn by_variant(t: &Table) -> Result<Groups, ReportError> {
        let variant = t.str("variant")?;
        let mut g = Groups::default();
        for (i, v) in variant.iter().enumerate() {
            let name = v.clone().unwrap_or_else(|| "(no label)".into());
            match g.names.iter().position(|n| *n == name) {
                Some(k) => g.rows[k].push(i),
                None => {
                    g.names.push(name);
                    g.rows.push(vec![i]);
                }
            }
        }
        Ok(g)
    }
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

/// The Kaplan–Meier estimate of the consensus time's survival curve per variant,
/// `S(t) = P(consensus time > t)` (the share of runs not yet in consensus), with its pointwise
/// 95 % band (log-log transform); runs that did not converge are censored at the horizon
/// ([`crate::analysis::summary::consensus_observations`]).
pub fn consensus_time_km(
    t: &Table,
    g: &Groups,
    horizon: Option<f64>,
    dir: &Path,
) -> Result<Figure, ReportError> {
    let file = "consensus_time_km.svg";
    let title = "Consensus time per variant (Kaplan–Meier)";
    let obs = crate::analysis::summary::consensus_observations(t)?;
    let fits: Vec<KaplanMeier> = g
        .rows
        .iter()
        .map(|rows| {
            let o: Vec<Obs> = rows.iter().filter_map(|&i| obs[i]).collect();
            KaplanMeier::fit(&o)
        })
        .collect();
    let t_max = fits
        .iter()
        .flat_map(|k| k.steps.iter().map(|s| s.time))
        .filter(|x| x.is_finite())
        .fold(0.0, f64::max);
    let x_end = match horizon {
        Some(h) if h.is_finite() && h > 0.0 => h.max(t_max),
        _ if t_max > 0.0 => t_max * 1.05,
        _ => 1.0,
    };
    let mut entries: Vec<(Mark, String)> = g
        .names
        .iter()
        .zip(&fits)
        .enumerate()
        .map(|(i, (n, k))| {
            let med = match k.quantile(0.5).estimate {
                Some(m) => format!("med {}", chart::sig(m, 3)),
                None if k.n > 0 => format!("med > {}", chart::tick_label(x_end)),
                None => "no run".into(),
            };
            (
                Mark::Series(Dash::nth(i), Some(Shape::nth(i)), color(i)),
                format!("{n}: {med}, {}/{}", k.events, k.n),
            )
        })
        .collect();
    entries.push((
        Mark::Dashed(INK),
        "S = 0.5: crosses each curve at its median".into(),
    ));
    // Variants whose curves coincide (e.g. several that never converge), named in the caption
    // since one hides the others.
    let named = |groups: Vec<Vec<usize>>| -> Vec<String> {
        groups
            .iter()
            .filter(|grp| grp.len() > 1)
            .map(|grp| {
                let names: Vec<&str> = grp.iter().map(|&i| g.names[i].as_str()).collect();
                format!("[{}]", names.join(", "))
            })
            .collect()
    };
    let coincide = named(coinciding(&fits, x_end, COINCIDE));
    // Curves close enough to hide each other at print size, though not equal.
    let near: Vec<String> = named(coinciding(&fits, x_end, NEARLY_COINCIDE))
        .into_iter()
        .filter(|grp| !coincide.contains(grp))
        .collect();
    let x = Axis::linear_exact(0.0, x_end);
    let y = Axis::linear_exact(-0.02, 1.02);
    let path = dir.join(file);
    let n_series = fits.len();
    write_svg(&path, (WIDTH, height(480, &entries)), |root| {
        let (top, bottom) = layout(root, title, &entries)?;
        let mut c = chart::chart(
            &top,
            &x,
            &y,
            "consensus time t (s)",
            "runs not yet in consensus, S(t)",
        )?;
        if fits.iter().all(|k| k.events == 0) {
            empty_note(&mut c, &x, &y, "no run reached consensus")?;
        }
        chart::dashed(
            &mut c,
            vec![(0.0, 0.5), (x_end, 0.5)],
            INK.stroke_width(1),
            5,
        )?;
        // Bands first, so that no band covers a curve.
        for (i, k) in fits.iter().enumerate() {
            if k.n == 0 {
                continue;
            }
            let band = k.band();
            let (mut upper, mut lower) = (vec![(0.0, 1.0)], vec![(0.0, 1.0)]);
            let (mut hi, mut lo) = (1.0, 1.0);
            for b in band.iter().filter(|b| b.time <= x_end) {
                upper.extend([(b.time, hi), (b.time, b.hi)]);
                lower.extend([(b.time, lo), (b.time, b.lo)]);
                (hi, lo) = (b.hi, b.lo);
            }
            upper.push((x_end, hi));
            lower.push((x_end, lo));
            lower.reverse();
            upper.extend(lower);
            c.draw_series(std::iter::once(Polygon::new(
                upper,
                color(i).mix(0.10).filled(),
            )))?;
        }
        for (i, k) in fits.iter().enumerate() {
            if k.n == 0 {
                continue;
            }
            let mut pts = vec![(0.0, 1.0)];
            let mut last = 1.0;
            for st in k.steps.iter().filter(|s| s.time <= x_end) {
                pts.push((st.time, last));
                pts.push((st.time, st.survival));
                last = st.survival;
            }
            pts.push((x_end, last));
            chart::line(&mut c, pts, color(i).stroke_width(3), Dash::nth(i))?;
        }
        // Markers on each curve at times staggered per series, so that curves drawn over each
        // other still show every series' marker.
        for (i, k) in fits.iter().enumerate() {
            if k.n == 0 {
                continue;
            }
            let marks: Vec<(f64, f64)> = (0..KM_MARKERS)
                .map(|j| {
                    let t =
                        x_end * (j as f64 + (i as f64 + 0.5) / n_series as f64) / KM_MARKERS as f64;
                    (t, k.survival(t))
                })
                .collect();
            draw_markers(&c, &marks, Shape::nth(i), 5, WHITE.filled())?;
            draw_markers(&c, &marks, Shape::nth(i), 5, color(i).stroke_width(2))?;
        }
        legend(&bottom, &entries)
    })?;
    Ok(Figure {
        file: file.into(),
        title: title.into(),
        caption: format!(
            "Kaplan–Meier estimate of the share of each variant's runs not yet in consensus, \
             S(t) = P(consensus time > t), with its pointwise 95 % band (shaded; log-log \
             transform of the Greenwood variance). Runs that never converged are censored at the \
             horizon{}, so a curve that ends above 0 counts them. Each variant has its own \
             colour, line pattern and marker (markers at times staggered per variant, so that \
             curves drawn over each other stay visible); the thin black dashed line at 0.5 \
             crosses each curve at its median (legend: median in s, runs converged / runs \
             simulated).{}{}",
            horizon
                .map(|h| format!(" ({} s)", chart::tick_label(h)))
                .unwrap_or_default(),
            if coincide.is_empty() {
                format!(
                    " No two curves coincide (every pair differs by more than {} somewhere \
                     in [0, {} s]).",
                    chart::tick_label(COINCIDE),
                    chart::tick_label(x_end)
                )
            } else {
                format!(
                    " Curves that coincide (differing by at most {} at every t in [0, {} s]) \
                     and are drawn over each other: {}.",
                    chart::tick_label(COINCIDE),
                    chart::tick_label(x_end),
                    coincide.join("; ")
                )
            },
            if near.is_empty() {
                String::new()
            } else {
                format!(
                    " Curves within {} of each other everywhere, hard to tell apart at print \
                     size: {}.",
                    chart::tick_label(NEARLY_COINCIDE),
                    near.join("; ")
                )
            }
        ),
    })
}

/// Markers drawn on each Kaplan–Meier curve.
const KM_MARKERS: usize = 6;
/// Two Kaplan–Meier curves closer than this everywhere are said to coincide.
pub(crate) const COINCIDE: f64 = 0.01;
/// Two curves closer than this everywhere hide each other at print size.
pub(crate) const NEARLY_COINCIDE: f64 = 0.03;

/// The largest vertical distance between two Kaplan–Meier step functions over `[0, t_end]`
/// (both are constant between the union of their step times, so checking there is exact).
pub fn km_distance(a: &KaplanMeier, b: &KaplanMeier, t_end: f64) -> f64 {
    a.steps
        .iter()
        .chain(&b.steps)
        .map(|s| s.time)
        .filter(|t| *t <= t_end)
        .chain([0.0])
        .map(|t| (a.survival(t) - b.survival(t)).abs())
        .fold(0.0, f64::max)
}

/// Groups of curves (indices into `fits`, in order) that coincide within `tol` over
/// `[0, t_end]`: a curve joins the first group whose every member is within `tol` of it.
/// Fits without runs are left out.
pub fn coinciding(fits: &[KaplanMeier], t_end: f64, tol: f64) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (i, k) in fits.iter().enumerate().filter(|(_, k)| k.n > 0) {
        match groups
            .iter_mut()
            .find(|grp| grp.iter().all(|&j| km_distance(&fits[j], k, t_end) <= tol))
        {
            Some(grp) => grp.push(i),
            None => groups.push(vec![i]),
        }
    }
    groups
}

/// Per variant, the lowest and highest sampled velocity of every run relative to the bounds:
/// `(v - v_r) / Delta` with `v_r = (v_max + v_min) / 2`, `Delta = (v_max - v_min) / 2`, so the
/// bounds are at -1 and +1.
pub fn peak_velocity(t: &Table, g: &Groups, dir: &Path) -> Result<Figure, ReportError> {
    let file = "peak_velocity.svg";
    let title = "Velocity excursions relative to the bounds";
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
    let allow = BoxStats::of(&allow_rel).map(|b| b.median);
    let varies = BoxStats::of(&allow_rel).is_some_and(|b| b.hi - b.lo > 1e-9 * b.hi.abs());
    let edge = 1.0 + allow.unwrap_or(0.0);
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
    let at = |v: f64| x.to(v).unwrap_or(v);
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
        "(v − v_r)/Δ (unitless, symlog)".to_string()
    } else {
        "velocity (v − v_r)/Δ (unitless)".to_string()
    };
    let chart_h = (110 + 58 * g.names.len() as i32).clamp(330, 1100);
    let path = dir.join(file);
    write_svg(&path, (WIDTH, height(chart_h, &entries)), |root| {
        let (top, bottom) = layout(root, title, &entries)?;
        let mut c = chart::chart(&top, &x, &y, &x_label, "")?;
        vline(&mut c, &y, at(0.0), RGBColor(170, 170, 170).stroke_width(1))?;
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
            empty_note(&mut c, &x, &y, "no simulated run with velocity bounds")?;
        }
        for (i, (l, h)) in data.iter().enumerate() {
            let slot = y.slot(i);
            strip(&mut c, &x, slot, l.iter().chain(h).copied(), color(i))?;
            for side in [l, h] {
                if let Some(b) = BoxStats::of(side) {
                    chart::hbox(&mut c, &b.map(|v| x.clamp(at(v))), slot, 0.3, color(i))?;
                }
            }
        }
        legend(&bottom, &entries)
    })?;
    Ok(Figure {
        file: file.into(),
        title: title.into(),
        caption: format!(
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
        ),
    })
}

/// A solid vertical line across the whole chart at data value `v`.
fn vline(c: &mut Chart, y: &Axis, v: f64, style: ShapeStyle) -> DrawResult {
    c.plotting_area()
        .draw(&PathElement::new(vec![(v, y.lo), (v, y.hi)], style))?;
    Ok(())
}

/// The median as text beside a row's dots: right of them, or left when they reach the
/// right edge.
fn median_label(c: &mut Chart, x: &Axis, slot: f64, dots: &[f64], text: String) -> DrawResult {
    let Some((lo, hi)) = chart::finite_range(dots.iter().copied()) else {
        return Ok(());
    };
    let right = hi < x.hi - 0.16 * (x.hi - x.lo);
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
                color(i).mix(0.45).filled(),
            )?;
            draw_markers(
                &c,
                &dots(&zero),
                Shape::Diamond,
                4,
                color(i).stroke_width(2),
            )?;
            if let Some(b) = BoxStats::of(&lifted) {
                chart::hbox(&mut c, &b.map(|v| x.clamp(v.log10())), slot, 0.3, color(i))?;
                let logs: Vec<f64> = lifted.iter().filter_map(|&v| x.to(v)).collect();
                // The median of the values as they are (0, not the floor, when most are 0).
                let m = BoxStats::of(d).map_or(b.median, |t| t.median);
                let text = format!("median {}", chart::sig(m, 3));
                median_label(&mut c, &x, slot, &logs, text)?;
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

/// Consensus time of every run against its graph's algebraic connectivity: converged runs
/// at their time, the others censored at the horizon (a distinct marker), and per variant the
/// Kaplan–Meier median of each connectivity bin with its Brookmeyer–Crowley 95 % interval.
pub fn consensus_vs_connectivity(t: &Table, g: &Groups, dir: &Path) -> Result<Figure, ReportError> {
    let file = "consensus_vs_connectivity.svg";
    let title = "Consensus time against algebraic connectivity";
    let lam = t.f64("algebraic_connectivity")?;
    let obs = crate::analysis::summary::consensus_observations(t)?;
    // Per variant: (connectivity, observation) of every simulated run with a spectrum.
    let data: Vec<Vec<(f64, Obs)>> = g
        .rows
        .iter()
        .map(|rows| {
            rows.iter()
                .filter_map(|&i| Some((lam[i].filter(|l| l.is_finite())?, obs[i]?)))
                .filter(|(_, o)| o.time.is_finite())
                .collect()
        })
        .collect();
    let all = || data.iter().flatten();
    let lams = all().map(|p| p.0);
    let log = match chart::finite_range(lams.clone()) {
        Some((a, b)) => a > 0.0 && b / a > 4.0,
        None => false,
    };
    let x = if log {
        Axis::log_fit(lams.clone(), (0.1, 10.0))
    } else {
        Axis::linear(lams.clone(), (0.0, 1.0))
    };
    let y = Axis::linear(all().map(|p| p.1.time).chain([0.0]), (0.0, 1.0));
    let horizon = all()
        .filter(|p| !p.1.event)
        .map(|p| p.1.time)
        .fold(f64::NAN, f64::max);
    // Bins of equal counts of connectivity values over every variant's runs (each run's value
    // appears once per variant, so the bins are the same for every variant).
    let mut sorted: Vec<f64> = lams.collect();
    sorted.sort_by(f64::total_cmp);
    let n_bins = (sorted.len() / g.names.len().max(1) / 40).clamp(2, 8);
    let edges: Vec<f64> = if sorted.is_empty() {
        vec![0.0; n_bins + 1]
    } else {
        (0..=n_bins)
            .map(|k| super::stats::quantile_sorted(&sorted, k as f64 / n_bins as f64))
            .collect()
    };
    let bin_of = |l: f64| -> usize {
        edges[1..n_bins]
            .iter()
            .take_while(|e| l >= **e)
            .count()
            .min(n_bins - 1)
    };
    // Per variant and bin: (median connectivity of the bin's runs, KM median with its CI).
    let medians: Vec<Vec<(f64, super::stats::Quantile)>> = data
        .iter()
        .map(|d| {
            (0..n_bins)
                .filter_map(|b| {
                    let inside: Vec<&(f64, Obs)> = d.iter().filter(|p| bin_of(p.0) == b).collect();
                    if inside.len() < 5 {
                        return None;
                    }
                    let ls: Vec<f64> = inside.iter().map(|p| p.0).collect();
                    let o: Vec<Obs> = inside.iter().map(|p| p.1).collect();
                    Some((
                        super::stats::median(&ls)?,
                        KaplanMeier::fit(&o).quantile(0.5),
                    ))
                })
                .collect()
        })
        .collect();
    let mut entries: Vec<(Mark, String)> = g
        .names
        .iter()
        .zip(&data)
        .enumerate()
        .map(|(i, (n, d))| {
            let conv = d.iter().filter(|p| p.1.event).count();
            (
                Mark::Series(Dash::Solid, Some(Shape::nth(i)), color(i)),
                format!("{n}: {conv}/{} converged", d.len()),
            )
        })
        .collect();
    let any_censored = all().any(|p| !p.1.event);
    if any_censored {
        entries.push((
            Mark::Marker(Shape::Cross, RGBColor(90, 90, 90)),
            format!(
                "not converged: censored at T = {} s",
                chart::tick_label(horizon)
            ),
        ));
    }
    entries.push((
        Mark::Text,
        "lines: KM median per bin, bars 95 % CI".to_string(),
    ));
    let path = dir.join(file);
    write_svg(&path, (WIDTH, height(480, &entries)), |root| {
        let (top, bottom) = layout(root, title, &entries)?;
        let mut c = chart::chart(
            &top,
            &x,
            &y,
            &format!(
                "algebraic connectivity (unitless{})",
                if log { ", log scale" } else { "" }
            ),
            "consensus time (s)",
        )?;
        if data.iter().all(|p| p.is_empty()) {
            empty_note(&mut c, &x, &y, "no simulated run with a computed spectrum")?;
        }
        if horizon.is_finite() {
            chart::dashed(
                &mut c,
                vec![(x.lo, horizon), (x.hi, horizon)],
                RGBColor(150, 150, 150).stroke_width(1),
                5,
            )?;
        }
        // Single runs light, so that the binned medians drawn over them stay readable.
        for (i, d) in data.iter().enumerate() {
            let pt = |p: &&(f64, Obs)| Some((x.to(p.0)?, p.1.time));
            let ev: Vec<(f64, f64)> = d
                .iter()
                .filter(|p| p.1.event)
                .filter_map(|p| pt(&p))
                .collect();
            let cens: Vec<(f64, f64)> = d
                .iter()
                .filter(|p| !p.1.event)
                .filter_map(|p| pt(&p))
                .collect();
            draw_markers(
                &c,
                &thin(ev),
                Shape::nth(i),
                3,
                color(i).mix(0.35).stroke_width(1),
            )?;
            draw_markers(
                &c,
                &thin(cens),
                Shape::Cross,
                3,
                color(i).mix(0.6).stroke_width(1),
            )?;
        }
        for (i, m) in medians.iter().enumerate() {
            let col = color(i);
            let mut line = Vec::new();
            for (l, q) in m {
                let Some(px) = x.to(*l) else { continue };
                let top_end = q.hi.unwrap_or(y.hi);
                if let Some(lo) = q.lo {
                    c.plotting_area().draw(&PathElement::new(
                        vec![(px, lo), (px, top_end.min(y.hi))],
                        col.stroke_width(2),
                    ))?;
                }
                if let Some(e) = q.estimate {
                    line.push((px, e));
                }
            }
            c.draw_series(std::iter::once(PathElement::new(
                line.clone(),
                col.stroke_width(3),
            )))?;
            draw_markers(&c, &line, Shape::nth(i), 5, WHITE.filled())?;
            draw_markers(&c, &line, Shape::nth(i), 5, col.stroke_width(2))?;
        }
        legend(&bottom, &entries)
    })?;
    let thinned = data.iter().any(|d| d.len() > MAX_DOTS);
    Ok(Figure {
        file: file.into(),
        title: title.into(),
        caption: format!(
            "Consensus time of every simulated run against the algebraic connectivity of its \
             graph (smallest real part of a non-zero Laplacian eigenvalue{}), one colour and \
             marker per variant{}; runs that did not converge are censored at the horizon and \
             drawn there as crosses. Lines join each variant's Kaplan–Meier median consensus \
             time in {n_bins} bins of equal run counts over the connectivity (bin edges {}), \
             drawn at the bin's median connectivity, bars its Brookmeyer–Crowley 95 % interval \
             (open to the top where the upper limit is beyond the horizon); a bin where fewer \
             than half the runs converged has no median and no point. The x axis spans the \
             data.",
            if log { ", log axis" } else { "" },
            if thinned {
                format!(" (an even sample of at most {MAX_DOTS} runs per variant and kind drawn)")
            } else {
                String::new()
            },
            edges
                .iter()
                .map(|e| chart::sig(*e, 3))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    })
}

/// One series of the boundary-layer figure: the width, and quartiles of a metric there.
struct LayerPoint {
    phi: f64,
    chat: Option<BoxStats>,
    dis: Option<BoxStats>,
}

/// Median chattering and median final disagreement against the boundary-layer width, one
/// series per reference velocity; `None` unless the table has at least two distinct widths.
pub fn boundary_layer(t: &Table, dir: &Path) -> Result<Option<Figure>, ReportError> {
    let file = "boundary_layer.svg";
    let title = "Layer width: smoothness against precision";
    let switching = t.str("switching")?;
    let phi = t.f64("switching_phi")?;
    let reference = t.str("reference")?;
    let law = t.str("law").ok();
    let (chat, dis) = (t.f64("chattering")?, t.f64("final_disagreement")?);
    let paper = |i: usize| law.is_none_or(|l| l[i].as_deref().is_none_or(|s| s == "paper"));
    let layer: Vec<usize> = (0..t.rows)
        .filter(|&i| switching[i].as_deref() == Some("boundary_layer") && paper(i))
        .filter(|&i| phi[i].is_some_and(|p| p.is_finite() && p > 0.0))
        .collect();
    let mut widths: Vec<f64> = layer.iter().filter_map(|&i| phi[i]).collect();
    widths.sort_by(f64::total_cmp);
    widths.dedup();
    if widths.len() < 2 {
        return Ok(None);
    }
    let mut refs: Vec<String> = Vec::new();
    for &i in &layer {
        let r = reference[i].clone().unwrap_or_else(|| "-".into());
        if !refs.contains(&r) {
            refs.push(r);
        }
    }
    let positive = |v: Vec<f64>| -> Vec<f64> { v.into_iter().filter(|x| *x > 0.0).collect() };
    let series: Vec<Vec<LayerPoint>> = refs
        .iter()
        .map(|r| {
            widths
                .iter()
                .filter_map(|&w| {
                    let rows: Vec<usize> = layer
                        .iter()
                        .copied()
                        .filter(|&i| phi[i] == Some(w))
                        .filter(|&i| reference[i].as_deref().unwrap_or("-") == r)
                        .collect();
                    (!rows.is_empty()).then(|| LayerPoint {
                        phi: w,
                        chat: BoxStats::of(&positive(finite(chat, &rows))),
                        dis: BoxStats::of(&positive(finite(dis, &rows))),
                    })
                })
                .collect()
        })
        .collect();
    // The same reference with sgn switching, the limit phi -> 0, as a dashed level.
    let sign: Vec<(Option<f64>, Option<f64>)> = refs
        .iter()
        .map(|r| {
            let rows: Vec<usize> = (0..t.rows)
                .filter(|&i| switching[i].as_deref() == Some("sign") && paper(i))
                .filter(|&i| reference[i].as_deref() == Some(r.as_str()))
                .collect();
            let med =
                |c: &[Option<f64>]| BoxStats::of(&positive(finite(c, &rows))).map(|b| b.median);
            (med(chat), med(dis))
        })
        .collect();
    let mut entries: Vec<(Mark, String)> = Vec::new();
    for (k, r) in refs.iter().enumerate() {
        entries.push((
            Mark::Series(Dash::Solid, Some(Shape::nth(k)), color(k)),
            format!("layer, reference {r}: median, IQR"),
        ));
        if sign[k].0.is_some() || sign[k].1.is_some() {
            entries.push((
                Mark::Dashed(color(k)),
                format!("reference {r} with sgn (φ → 0)"),
            ));
        }
    }
    // The consensus tolerance eps of the sweep, against which D(T) is judged.
    let eps = consensus_tolerance(t);
    entries.push((
        Mark::Series(Dash::Dot, None, ALERT),
        format!(
            "consensus tolerance ε = {} (bottom)",
            chart::tick_label(eps)
        ),
    ));
    let x = Axis::log_fit(widths.iter().copied(), (1e-3, 1e-1));
    let stats = |f: &dyn Fn(&LayerPoint) -> Option<BoxStats>| -> Vec<f64> {
        series
            .iter()
            .flatten()
            .filter_map(f)
            .flat_map(|b| [b.q1, b.q3])
            .collect()
    };
    let y_chat = Axis::log(
        stats(&|p| p.chat)
            .into_iter()
            .chain(sign.iter().filter_map(|s| s.0)),
        (1e-2, 1e2),
    );
    let y_dis = Axis::log(
        stats(&|p| p.dis)
            .into_iter()
            .chain(sign.iter().filter_map(|s| s.1))
            .chain([eps]),
        (1e-4, 1e0),
    );
    let path = dir.join(file);
    let n_refs = series.len();
    write_svg(&path, (WIDTH, height(820, &entries)), |root| {
        let (top, bottom) = layout(root, title, &entries)?;
        let panels = top.split_evenly((2, 1));
        // Room between the upper panel's axis label and the lower panel's top label.
        let upper = panels[0].margin(0, 12, 0, 0);
        let x_desc = "layer width φ (units of e = v − r, log scale)";
        let y_area = chart::y_area_width(&y_chat).max(chart::y_area_width(&y_dis));
        for (panel, y, desc, pick, level) in [
            (
                &upper,
                &y_chat,
                "chattering (1/s)",
                (&|p: &LayerPoint| p.chat) as &dyn Fn(&LayerPoint) -> Option<BoxStats>,
                0,
            ),
            (
                &panels[1],
                &y_dis,
                "disagreement D(T) (units of x)",
                &|p: &LayerPoint| p.dis,
                1,
            ),
        ] {
            let mut c = chart::chart_aligned(panel, &x, y, x_desc, desc, y_area)?;
            if level == 1
                && let Some(p) = y.to(eps)
            {
                chart::line(
                    &mut c,
                    vec![(x.lo, p), (x.hi, p)],
                    ALERT.stroke_width(2),
                    Dash::Dot,
                )?;
            }
            // Series side by side at each width, so that no bar hides another.
            let span = x.hi - x.lo;
            let cap = 0.012 * span;
            for (k, s) in series.iter().enumerate() {
                let dodge = (k as f64 - (n_refs as f64 - 1.0) / 2.0) * 0.03 * span;
                let col = color(k);
                let lv = if level == 0 { sign[k].0 } else { sign[k].1 };
                if let Some(p) = lv.and_then(|v| y.to(v)) {
                    chart::dashed(&mut c, vec![(x.lo, p), (x.hi, p)], col.stroke_width(2), 9)?;
                }
                let mut line = Vec::new();
                for p in s {
                    let (Some(b), Some(px)) = (pick(p), x.to(p.phi)) else {
                        continue;
                    };
                    let px = px + dodge;
                    let b = b.map(|v| y.clamp(v.log10()));
                    let area = c.plotting_area();
                    let bar = col.stroke_width(2);
                    area.draw(&PathElement::new(vec![(px, b.q1), (px, b.q3)], bar))?;
                    for q in [b.q1, b.q3] {
                        area.draw(&PathElement::new(vec![(px - cap, q), (px + cap, q)], bar))?;
                    }
                    line.push((px, b.median));
                }
                c.draw_series(std::iter::once(PathElement::new(
                    line.clone(),
                    col.stroke_width(3),
                )))?;
                draw_markers(&c, &line, Shape::nth(k), 5, WHITE.filled())?;
                draw_markers(&c, &line, Shape::nth(k), 5, col.stroke_width(2))?;
            }
        }
        legend(&bottom, &entries)
    })?;
    Ok(Some(Figure {
        file: file.into(),
        title: title.into(),
        caption: format!(
            "Median chattering (top) and median final disagreement D(T) = max x − min x at \
             the horizon (bottom) of the boundary-layer runs against the layer width φ ({} \
             widths from {} to {}), bars with caps spanning the interquartile range (series \
             side by side at each width), dashed lines the same reference velocity with sgn \
             switching, the dotted red line the consensus tolerance ε = {} that D(T) is \
             judged against.",
            widths.len(),
            chart::tick_label(widths[0]),
            chart::tick_label(*widths.last().expect("two widths")),
            chart::tick_label(eps)
        ),
    }))
}

/// The consensus tolerance `eps` of the table's sweep (`[tolerances] consensus` in the sweep
/// text of its metadata; the smallest value of a list), the default 1e-2 if the sweep does
/// not set it.
pub(crate) fn consensus_tolerance(t: &Table) -> f64 {
    let num = |c: &toml::Value| c.as_float().or(c.as_integer().map(|i| i as f64));
    t.metadata
        .get(crate::mc::store::keys::SWEEP_TEXT)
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

/// One law's rates at each level of an effect: the consensus rate and the velocity-violation
/// rate, each with its Wilson interval.
pub(crate) type RateCurve = (
    String,
    Vec<(Option<super::stats::Rate>, Option<super::stats::Rate>)>,
);

/// The robustness figure of one effect: the consensus rate (top) and the share of runs beyond
/// the velocity bound's sampling allowance (bottom) at each level, one colour and marker per
/// law, bars the Wilson 95 % intervals; levels evenly spaced in order of severity.
pub(crate) fn robustness_curves(
    name: &str,
    levels: &[String],
    curves: &[RateCurve],
    dir: &Path,
) -> Result<Figure, ReportError> {
    let file = format!("robustness_{name}.svg");
    let title = format!("{name}: consensus and velocity bound");
    // Categories drawn first at the top of a y axis: given reversed, level k sits at x = k.
    let rev: Vec<String> = levels.iter().rev().cloned().collect();
    let x = Axis::categories(&rev);
    let y = Axis::linear_exact(-4.0, 104.0);
    let entries: Vec<(Mark, String)> = curves
        .iter()
        .enumerate()
        .map(|(i, (n, _))| (Mark::LineMarker(Shape::nth(i), color(i)), n.clone()))
        .chain(std::iter::once((
            Mark::Text,
            "bars: Wilson 95 % intervals".to_string(),
        )))
        .collect();
    let path = dir.join(&file);
    let k = curves.len().max(1) as f64;
    write_svg(&path, (WIDTH, height(620, &entries)), |root| {
        let (top, bottom) = layout(root, &title, &entries)?;
        let (upper, lower) = top.split_vertically(310);
        for (panel, area, desc) in [
            (0, &upper, "consensus (%)"),
            (1, &lower, "beyond allowance (%)"),
        ] {
            let x_desc = if panel == 1 {
                format!("{name} (levels in order of severity)")
            } else {
                String::new()
            };
            let mut c = chart::chart(area, &x, &y, &x_desc, desc)?;
            for (i, (_, pts)) in curves.iter().enumerate() {
                let col = color(i);
                // Side by side within a level, so that equal rates stay visible.
                let dx = (i as f64 - (k - 1.0) / 2.0) * 0.08;
                let mut line = Vec::new();
                for (lv, (cons, viol)) in pts.iter().enumerate() {
                    let Some(r) = (if panel == 0 { cons } else { viol }) else {
                        continue;
                    };
                    let px = lv as f64 + dx;
                    c.plotting_area().draw(&PathElement::new(
                        vec![(px, 100.0 * r.lo), (px, 100.0 * r.hi)],
                        col.stroke_width(2),
                    ))?;
                    line.push((px, 100.0 * r.rate));
                }
                c.draw_series(std::iter::once(PathElement::new(
                    line.clone(),
                    col.stroke_width(2),
                )))?;
                draw_markers(&c, &line, Shape::nth(i), 4, WHITE.filled())?;
                draw_markers(&c, &line, Shape::nth(i), 4, col.stroke_width(2))?;
            }
            if panel == 1 {
                chart::dashed(
                    &mut c,
                    vec![(x.lo, 1.0), (x.hi, 1.0)],
                    RGBColor(150, 150, 150).stroke_width(1),
                    5,
                )?;
            }
        }
        legend(&bottom, &entries)
    })?;
    Ok(Figure {
        file,
        caption: format!(
            "Top: the share of runs that reached consensus at each level of {name}; bottom: the \
             share whose velocity left the bounds by more than the sampling allowance h a_max \
             (dashed: 1 %). One colour and marker per law, bars the Wilson 95 % intervals, \
             levels evenly spaced in order of severity (not to scale)."
        ),
        title,
    })
}
