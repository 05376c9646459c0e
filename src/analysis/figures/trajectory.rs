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
pub(crate) fn band(t: &[f64], lo: &[f64], hi: &[f64], y: &Axis) -> Vec<(f64, f64)> {
    let at = |v: f64| y.clamp(y.to(v).unwrap_or(y.lo));
    let mut pts: Vec<(f64, f64)> = t.iter().zip(hi).map(|(t, v)| (*t, at(*v))).collect();
    pts.extend(t.iter().zip(lo).rev().map(|(t, v)| (*t, at(*v))));
    pts
}
