//! The trajectory figure of one run, the ensemble figure of `consensus-mc ensemble` (both
//! plotters, SVG backend, drawn with the report's kit in [`crate::analysis::chart`]; a PNG
//! beside the SVG).

use std::path::Path;

use plotters::prelude::*;

use crate::analysis::chart::{self, Axis, Mark};
use crate::error::OutputError;
use crate::sim::Trace;

/// A colour of the categorical palette every figure uses ([`chart::PALETTE`], Okabe–Ito).
pub fn color(i: usize) -> RGBColor {
    chart::color(i)
}

/// Units of a trajectory figure's axes (the manipulator's: rad, rad/s).
#[derive(Debug, Clone, Copy)]
pub struct Units<'a> {
    pub x: &'a str,
    pub v: &'a str,
    pub u: &'a str,
}

/// `x_i - mean_j x_j` at every row of `trace` (the mean over the agents sampled at the row's
/// time): the disagreement, which stays visible when the positions drift together.
pub(crate) fn deviation_from_mean(trace: &Trace) -> Vec<f64> {
    let mut out = vec![0.0; trace.len()];
    let mut start = 0;
    while start < trace.len() {
        let t = trace.t[start];
        let end = start + trace.t[start..].iter().take_while(|s| **s == t).count();
        let mean = trace.x[start..end].iter().sum::<f64>() / (end - start) as f64;
        for k in start..end {
            out[k] = trace.x[k] - mean;
        }
        start = end;
    }
    out
}

/// Most kept samples drawn as dots per agent in the input panel (more are thinned evenly;
/// the envelope band shows every control sample whatever the thinning).
const MAX_INPUT_DOTS: usize = 2500;
/// The shade of the input's envelope over every agent.
const ENVELOPE: RGBColor = RGBColor(200, 200, 200);

/// The input panel's data: per time sample the min and max of every agent's input over the
/// window, and the agents whose kept samples are drawn as dots.
struct InputPanel {
    band: Vec<(f64, f64, f64)>,
    dotted: Vec<usize>,
}

impl InputPanel {
    /// The envelope over the agents of each row's window min and max (rows of one time
    /// sample are consecutive), and the first and last agent as the dotted ones.
    fn of(trace: &Trace, n: usize) -> InputPanel {
        let mut band: Vec<(f64, f64, f64)> = Vec::new();
        for k in 0..trace.len() {
            let (t, lo, hi) = (trace.t[k], trace.lo[k][2], trace.hi[k][2]);
            let (lo, hi) = if lo.is_finite() && hi.is_finite() {
                (lo, hi)
            } else {
                (trace.u[k], trace.u[k])
            };
            match band.last_mut() {
                Some(b) if b.0 == t => {
                    b.1 = b.1.min(lo);
                    b.2 = b.2.max(hi);
                }
                _ => band.push((t, lo, hi)),
            }
        }
        let mut dotted = vec![0];
        if n > 1 {
            dotted.push(n - 1);
        }
        InputPanel { band, dotted }
    }
}

/// The three panels of the paper's Fig. 2 for one run, on one time axis (described under
/// the bottom panel only): the disagreement `x_i - mean x` and the velocities `v_i` with the
/// bounds `v_min`, `v_max` (dashed), each agent a line in its colour, and the inputs `u_i`
/// with `±u_max` (dashed): a chattering input drawn as lines would fill the panel, so it is
/// drawn as the envelope of every agent's input (min to max over the control samples between
/// two kept ones, shaded grey) with the kept samples of two agents as dots over it. `note`
/// (if not empty) opens the second legend. Written as SVG with a PNG beside it
/// ([`chart::write_svg`]).
#[allow(clippy::too_many_arguments)]
pub fn trajectories(
    path: &Path,
    title: &str,
    note: &str,
    trace: &Trace,
    n: usize,
    v_bounds: (f64, f64),
    u_max: f64,
    units: Units,
) -> Result<(), OutputError> {
    let (v_min, v_max) = v_bounds;
    // The time axis ends at a round value at or after the last sample (the horizon).
    let last = trace.t.last().copied().unwrap_or(1.0).max(1e-9);
    let unit = 10f64.powf(last.log10().floor()) / 2.0;
    let t_end = (last / unit).ceil() * unit;
    let dev = deviation_from_mean(trace);
    let input = InputPanel::of(trace, n);
    let tx = Axis::linear_exact(0.0, t_end).without_minor();
    let y_dev = Axis::linear(dev.iter().copied(), (-1.0, 1.0)).without_minor();
    let y_v =
        Axis::linear(trace.v.iter().copied().chain([v_min, v_max]), (-1.0, 1.0)).without_minor();
    let far = 10.0 * u_max.abs().max(1e-9);
    let y_u = Axis::linear(
        input
            .band
            .iter()
            .flat_map(|b| [b.1, b.2])
            .chain([-u_max, u_max])
            .filter(|v| v.is_finite() && v.abs() <= far),
        (-1.0, 1.0),
    )
    .without_minor();
    let agents: Vec<(Mark, String)> = (0..n)
        .map(|i| (Mark::Line(color(i)), format!("agent {}", i + 1)))
        .collect();
    let entries = trajectory_keys(note, v_bounds, u_max, &input, &units);
    let agents_h = chart::legend_height(&agents, chart::WIDTH as i32 - 20);
    let legend_h = agents_h + chart::legend_height(&entries, chart::WIDTH as i32 - 20);
    let panel_h = 250;
    let height = (40 + 3 * panel_h + 36 + legend_h) as u32;
    let y_area = [&y_dev, &y_v, &y_u]
        .iter()
        .map(|a| chart::y_area_width(a))
        .max()
        .unwrap_or(60);
    let dev_desc = format!("x_i − x̄ ({})", units.x);
    let v_desc = format!("v_i ({})", units.v);
    let u_desc = format!("u_i ({})", units.u);
    chart::write_svg(path, (chart::WIDTH, height), |root| {
        let body = chart::titled(root, title)?;
        let (_, h) = body.dim_in_pixel();
        let (top, bottom) = body.split_vertically(h as i32 - legend_h);
        let (upper, lowest) = top.split_vertically(2 * panel_h);
        let panels = upper.split_evenly((2, 1));
        // Disagreement and velocities, one line per agent.
        let rows = [
            (&panels[0], &y_dev, &dev_desc, &dev, false),
            (&panels[1], &y_v, &v_desc, &trace.v, true),
        ];
        for (area, y, desc, col, bounded) in rows {
            let mut c = chart::chart_aligned(area, &tx, y, "", desc, y_area)?;
            for i in 0..n {
                c.draw_series(std::iter::once(PathElement::new(
                    trace.series(i, col).collect::<Vec<_>>(),
                    color(i).stroke_width(2),
                )))?;
            }
            if bounded {
                for b in [v_min, v_max] {
                    let pts = vec![(0.0, b), (t_end, b)];
                    chart::dashed(&mut c, pts, chart::INK.stroke_width(3), 10)?;
                }
            }
        }
        let mut c = chart::chart_aligned(&lowest, &tx, &y_u, "time t (s)", &u_desc, y_area)?;
        input_panel(&mut c, trace, &input, &y_u, u_max, t_end)?;
        let (first, second) = bottom.split_vertically(agents_h);
        chart::legend(&first.margin(0, 0, 10, 10), &agents)?;
        chart::legend(&second.margin(0, 6, 10, 10), &entries)
    })
}

/// The keys of the trajectory figure beyond the agents: the note, the bounds, the input's
/// envelope and dots.
fn trajectory_keys(
    note: &str,
    (v_min, v_max): (f64, f64),
    u_max: f64,
    input: &InputPanel,
    units: &Units,
) -> Vec<(Mark, String)> {
    let mut entries: Vec<(Mark, String)> = Vec::new();
    if !note.is_empty() {
        entries.push((Mark::Text, note.to_string()));
    }
    entries.push((
        Mark::Bound(chart::INK),
        format!(
            "bounds v_min = {}, v_max = {} {}; ±u_max = ±{}",
            chart::tick_label(v_min),
            chart::tick_label(v_max),
            units.v,
            chart::tick_label(u_max)
        ),
    ));
    entries.push((
        Mark::Band(ENVELOPE),
        "u: min–max of every u_i between kept samples".into(),
    ));
    for &i in &input.dotted {
        entries.push((
            Mark::Marker(chart::Shape::Circle, color(i)),
            format!("u_{} at the kept samples", i + 1),
        ));
    }
    entries
}

/// The input panel: the envelope band, the dotted agents' kept samples, the bounds.
fn input_panel(
    c: &mut chart::Chart,
    trace: &Trace,
    input: &InputPanel,
    y_u: &Axis,
    u_max: f64,
    t_end: f64,
) -> chart::DrawResult {
    let clamp = |v: f64| y_u.clamp(v);
    let mut band: Vec<(f64, f64)> = input.band.iter().map(|b| (b.0, clamp(b.2))).collect();
    band.extend(input.band.iter().rev().map(|b| (b.0, clamp(b.1))));
    if !band.is_empty() {
        c.draw_series(std::iter::once(Polygon::new(band, ENVELOPE.filled())))?;
    }
    for b in [-u_max, u_max] {
        let pts = vec![(0.0, b), (t_end, b)];
        chart::dashed(c, pts, chart::INK.stroke_width(3), 10)?;
    }
    for &i in &input.dotted {
        let pts: Vec<(f64, f64)> = trace
            .series(i, &trace.u)
            .map(|(t, u)| (t, clamp(u)))
            .collect();
        let step = pts.len().div_ceil(MAX_INPUT_DOTS).max(1);
        let pts: Vec<(f64, f64)> = pts.into_iter().step_by(step).collect();
        chart::draw_markers(c, &pts, chart::Shape::Circle, 2, color(i).filled())?;
    }
    Ok(())
}

/// A band between two quantile series: `(t, hi)` forward, `(t, lo)` back, in plot
/// coordinates of `y` (a value the axis cannot show, zero on a log axis, at its bottom).
fn band(t: &[f64], lo: &[f64], hi: &[f64], y: &Axis) -> Vec<(f64, f64)> {
    let at = |v: f64| y.clamp(y.to(v).unwrap_or(y.lo));
    let mut pts: Vec<(f64, f64)> = t.iter().zip(hi).map(|(t, v)| (*t, at(*v))).collect();
    pts.extend(t.iter().zip(lo).rev().map(|(t, v)| (*t, at(*v))));
    pts
}

/// The ensemble figure of `consensus-mc ensemble` ([`crate::mc::ensemble`]): three panels on
/// one time axis, the disagreement `D(t)` (log scale), `max_i |v_i|` with the velocity bounds
/// `v_max` and `|v_min|` (dashed) and `max_i |u_i|` with `u_max` (dashed); in each the 5–95 %
/// band of the runs (light), the 25–75 % band (darker) and the median (line), up to the last
/// time at which a run contributes. Written as SVG with a PNG beside it.
pub(crate) fn ensemble(path: &Path, e: &crate::mc::ensemble::Ensemble) -> Result<(), OutputError> {
    use crate::mc::ensemble::Bounds;
    // Quantiles per quantity, over the prefix of times at which some run contributes.
    let live = (0..e.t.len())
        .take_while(|&k| e.sketches[k].iter().all(|s| s.count() > 0))
        .count();
    let t = &e.t[..live];
    let q: Vec<[Vec<f64>; 5]> = (0..3)
        .map(|j| {
            let rows: Vec<[f64; 5]> = (0..live)
                .map(|k| e.quantiles(k, j).unwrap_or([f64::NAN; 5]))
                .collect();
            std::array::from_fn(|l| rows.iter().map(|r| r[l]).collect())
        })
        .collect();
    let last = t.last().copied().unwrap_or(1.0).max(1e-9);
    let unit = 10f64.powf(last.log10().floor()) / 2.0;
    let t_end = (last / unit).ceil() * unit;
    let tx = Axis::linear_exact(0.0, t_end).without_minor();
    let all = |j: usize| q[j].iter().flatten().copied().collect::<Vec<f64>>();
    let y_d = Axis::log(all(0), (1e-3, 1.0));
    let y_v = Axis::linear(
        all(1)
            .into_iter()
            .chain([0.0])
            .chain(e.v_bounds.values.iter().copied()),
        (0.0, 1.0),
    )
    .without_minor();
    let y_u = Axis::linear(
        all(2)
            .into_iter()
            .chain([0.0])
            .chain(e.u_bounds.values.iter().copied()),
        (0.0, 1.0),
    )
    .without_minor();
    let [ux, uv, uu] = e.units;
    let col = color(0);
    let bounds_text = |b: &Bounds| {
        let v: Vec<String> = b.values.iter().map(|v| chart::tick_label(*v)).collect();
        if b.many {
            format!("{} to {}", v[0], v[v.len() - 1])
        } else {
            v.join(", ")
        }
    };
    let entries: Vec<(Mark, String)> = vec![
        (Mark::Line(col), "median over the runs".into()),
        (
            Mark::Box(col),
            "shaded: 25–75 % (darker), 5–95 % of runs".into(),
        ),
        (
            Mark::Bound(chart::INK),
            format!(
                "bounds v_max, |v_min|: {}; u_max: {}",
                bounds_text(&e.v_bounds),
                bounds_text(&e.u_bounds)
            ),
        ),
        (
            Mark::Text,
            format!(
                "{} runs; {} stop early (non-finite)",
                e.runs.len() - e.skipped.len(),
                e.non_finite.len()
            ),
        ),
    ];
    let legend_h = chart::legend_height(&entries, chart::WIDTH as i32 - 20);
    let panel_h = 300;
    let height = (40 + 3 * panel_h + legend_h) as u32;
    let y_area = [&y_d, &y_v, &y_u]
        .iter()
        .map(|a| chart::y_area_width(a))
        .max()
        .unwrap_or(60);
    let descs = [
        format!("D(t) ({ux})"),
        format!("max |v_i| ({uv})"),
        format!("max |u_i| ({uu})"),
    ];
    let title = chart::shorten_middle(&format!("ensemble of {}", e.variant), 60);
    chart::write_svg(path, (chart::WIDTH, height), |root| {
        let body = chart::titled(root, &title)?;
        let (_, h) = body.dim_in_pixel();
        let (top, bottom) = body.split_vertically(h as i32 - legend_h);
        let panels = top.split_evenly((3, 1));
        for (j, y) in [&y_d, &y_v, &y_u].into_iter().enumerate() {
            // One time axis: described under the bottom panel only.
            let x_desc = if j == 2 { "time t (s)" } else { "" };
            let mut c = chart::chart_aligned(&panels[j], &tx, y, x_desc, &descs[j], y_area)?;
            if live > 0 {
                let [q05, q25, q50, q75, q95] = &q[j];
                c.draw_series(std::iter::once(Polygon::new(
                    band(t, q05, q95, y),
                    col.mix(0.18).filled(),
                )))?;
                c.draw_series(std::iter::once(Polygon::new(
                    band(t, q25, q75, y),
                    col.mix(0.42).filled(),
                )))?;
                let median: Vec<(f64, f64)> = t
                    .iter()
                    .zip(q50)
                    .map(|(t, v)| (*t, y.clamp(y.to(*v).unwrap_or(y.lo))))
                    .collect();
                c.draw_series(std::iter::once(PathElement::new(
                    median,
                    col.stroke_width(2),
                )))?;
            } else {
                chart::empty_note(&mut c, &tx, y, "no run contributes")?;
            }
            let bounds: &[f64] = match j {
                1 => &e.v_bounds.values,
                2 => &e.u_bounds.values,
                _ => &[],
            };
            for b in bounds.iter().filter(|b| **b > 0.0) {
                chart::dashed(
                    &mut c,
                    vec![(0.0, *b), (t_end, *b)],
                    chart::INK.stroke_width(3),
                    10,
                )?;
            }
        }
        chart::legend(&bottom.margin(0, 6, 10, 10), &entries)
    })
}

/// Writes `ensemble.csv`, `ensemble.svg` and `ensemble.png` of `e` into `dir` (created if
/// need be); returns the paths written.
pub(crate) fn write_ensemble(
    dir: &Path,
    e: &crate::mc::ensemble::Ensemble,
) -> Result<Vec<std::path::PathBuf>, OutputError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError::Io {
        path: dir.into(),
        source,
    })?;
    let csv = dir.join("ensemble.csv");
    crate::io::write_text(&csv, &e.csv())?;
    let svg = dir.join("ensemble.svg");
    ensemble(&svg, e)?;
    Ok(vec![csv, svg.clone(), chart::png_path(&svg)])
}
