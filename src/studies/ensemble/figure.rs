//! The ensemble figure of `consensus-mc ensemble`: quantile bands of `D`, `max |v_i|` and
//! `max |u_i|` over time (plotters, SVG backend, drawn with the report's kit in
//! [`crate::analysis::chart`]; a PNG beside the SVG), and the folder it is written into.

use std::path::Path;

use plotters::prelude::*;

use crate::analysis::chart::{self, Axis, Mark};
use crate::analysis::figures::trajectory::{band, color};
use crate::error::OutputError;

/// The ensemble figure of `consensus-mc ensemble` ([`crate::studies::ensemble`]): three panels on
/// one time axis, the disagreement `D(t)` (log scale), `max_i |v_i|` with the velocity bounds
/// `v_max` and `|v_min|` (dashed) and `max_i |u_i|` with `u_max` (dashed); in each the 5–95 %
/// band of the runs (light), the 25–75 % band (darker) and the median (line), up to the last
/// time at which a run contributes. Written as SVG with a PNG beside it.
pub(crate) fn ensemble(
    path: &Path,
    e: &crate::studies::ensemble::Ensemble,
) -> Result<(), OutputError> {
    let (live, q) = quantile_series(e);
    let t = &e.t[..live];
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
    let entries = legend_entries(e, col);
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

/// The number of leading times at which every quantity has a run contributing, and per
/// quantity the 5, 25, 50, 75 and 95 % quantiles over those times.
fn quantile_series(e: &crate::studies::ensemble::Ensemble) -> (usize, Vec<[Vec<f64>; 5]>) {
    let live = (0..e.t.len())
        .take_while(|&k| e.sketches[k].iter().all(|s| s.count() > 0))
        .count();
    let q = (0..3)
        .map(|j| {
            let rows: Vec<[f64; 5]> = (0..live)
                .map(|k| e.quantiles(k, j).unwrap_or([f64::NAN; 5]))
                .collect();
            std::array::from_fn(|l| rows.iter().map(|r| r[l]).collect())
        })
        .collect();
    (live, q)
}

/// The legend: the median, the bands, the bounds and how many runs contribute.
fn legend_entries(e: &crate::studies::ensemble::Ensemble, col: RGBColor) -> Vec<(Mark, String)> {
    use crate::studies::ensemble::Bounds;
    let bounds_text = |b: &Bounds| {
        let v: Vec<String> = b.values.iter().map(|v| chart::tick_label(*v)).collect();
        if b.many {
            format!("{} to {}", v[0], v[v.len() - 1])
        } else {
            v.join(", ")
        }
    };
    vec![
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
    ]
}

/// Writes `ensemble.csv`, `ensemble.svg` and `ensemble.png` of `e` into `dir` (created if
/// need be); returns the paths written.
pub(crate) fn write_ensemble(
    dir: &Path,
    e: &crate::studies::ensemble::Ensemble,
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
