//! Consensus time against algebraic connectivity: per variant the Kaplan–Meier median of
//! each connectivity bin with its interval (never the thousands of single runs), the medians
//! not reached by the horizon drawn in a censored strip above it.

use std::path::Path;

use plotters::prelude::*;

use super::{Drawing, Figure, Groups, NotDrawn, Panel, Stacked, panels, stack, stack_height};
use crate::analysis::chart::{self, Area, Axis, DrawResult, INK, Mark, draw_markers};
use crate::analysis::error::ReportError;
use crate::stats::{KaplanMeier, Obs, Quantile, median, quantile_sorted};
use crate::store::table::Table;

const CENSORED: RGBColor = RGBColor(225, 225, 225);

/// Per variant and bin: (median connectivity of the bin's runs, KM median with its CI).
type Medians = Vec<Vec<(f64, Quantile)>>;

/// The binned medians of consensus time against connectivity.
struct Binned {
    edges: Vec<f64>,
    medians: Medians,
    /// Per variant: runs with a spectrum, and how many converged.
    counts: Vec<(usize, usize)>,
    horizon: f64,
    log: bool,
    lams: Vec<f64>,
}

/// Bins of equal counts of connectivity values over every variant's runs, and per variant
/// the Kaplan–Meier median consensus time of each bin of at least 5 runs.
fn binned(data: &[Vec<(f64, Obs)>], variants: usize) -> Binned {
    let mut sorted: Vec<f64> = data.iter().flatten().map(|p| p.0).collect();
    sorted.sort_by(f64::total_cmp);
    let n_bins = (sorted.len() / variants.max(1) / 40).clamp(2, 8);
    let edges: Vec<f64> = (0..=n_bins)
        .map(|k| quantile_sorted(&sorted, k as f64 / n_bins as f64))
        .collect();
    let bin_of = |l: f64| -> usize {
        edges[1..n_bins]
            .iter()
            .take_while(|e| l >= **e)
            .count()
            .min(n_bins - 1)
    };
    let medians = data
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
                    Some((median(&ls)?, KaplanMeier::fit(&o).quantile(0.5)))
                })
                .collect()
        })
        .collect();
    let horizon = data.iter().flatten().map(|p| p.1.time).fold(0.0, f64::max);
    let log =
        chart::finite_range(sorted.iter().copied()).is_some_and(|(a, b)| a > 0.0 && b / a > 4.0);
    Binned {
        edges,
        medians,
        counts: data
            .iter()
            .map(|d| (d.len(), d.iter().filter(|p| p.1.event).count()))
            .collect(),
        horizon,
        log,
        lams: sorted,
    }
}

/// Consensus time against the graph's algebraic connectivity: per variant the Kaplan–Meier
/// median consensus time of each connectivity bin with its Brookmeyer–Crowley 95 % interval,
/// one panel per law family when there are more than [`super::MAX_PER_PANEL`] variants; not
/// drawn when no run has a spectrum or no bin has a median (fewer than half its runs
/// converged).
pub fn consensus_vs_connectivity(
    t: &Table,
    g: &Groups,
    dir: &Path,
) -> Result<Drawing, ReportError> {
    let file = "consensus_vs_connectivity.svg";
    let title = "Consensus time against algebraic connectivity";
    let lam = t.f64("algebraic_connectivity")?;
    let obs = crate::analysis::summary::consensus_observations(t)?;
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
    let runs: usize = data.iter().map(|d| d.len()).sum();
    let converged = data.iter().flatten().filter(|p| p.1.event).count();
    let not_drawn = |reason: String| {
        Ok(Err(NotDrawn {
            file: file.into(),
            title: title.into(),
            reason,
        }))
    };
    if runs == 0 {
        return not_drawn("no simulated run has a computed spectrum".into());
    }
    if converged == 0 {
        return not_drawn(format!(
            "no run reached consensus (0 of {runs} simulated runs with a spectrum), so no \
             bin has a median consensus time"
        ));
    }
    let b = binned(&data, g.names.len());
    if b.medians
        .iter()
        .flatten()
        .all(|(_, q)| q.estimate.is_none())
    {
        return not_drawn(format!(
            "{converged} of {runs} simulated runs with a spectrum reached consensus, fewer than \
             half in every connectivity bin of every variant, so no bin has a median \
             consensus time"
        ));
    }
    let x = if b.log {
        Axis::log_fit(b.lams.iter().copied(), (0.1, 10.0))
    } else {
        Axis::linear(b.lams.iter().copied(), (0.0, 1.0))
    };
    // 10 % above the horizon: the strip of the medians not reached by it.
    let y = Axis::linear_exact(0.0, b.horizon * 1.1);
    let ps = panels(g);
    let legends: Vec<Vec<(Mark, String)>> = ps
        .iter()
        .enumerate()
        .map(|(k, p)| conn_legend(g, &b, p, k + 1 == ps.len()))
        .collect();
    let specs: Vec<Stacked> = ps
        .iter()
        .zip(&legends)
        .map(|(p, l)| Stacked {
            subtitle: p.name.clone(),
            chart_h: if ps.len() > 1 { 300 } else { 380 },
            entries: l,
        })
        .collect();
    let x_desc = format!(
        "algebraic connectivity (–{})",
        if b.log { ", log scale" } else { "" }
    );
    let path = dir.join(file);
    chart::write_svg(&path, (chart::WIDTH, stack_height(&specs)), |root| {
        let areas = stack(root, title, &specs)?;
        let n = areas.len();
        for (k, (area, p)) in areas.iter().zip(&ps).enumerate() {
            let xd = if k + 1 == n { x_desc.as_str() } else { "" };
            conn_panel(g, area, (&x, &y), xd, &b, &p.members)?;
        }
        Ok(())
    })?;
    Ok(Ok(Figure {
        file: file.into(),
        title: title.into(),
        caption: format!(
            "Kaplan–Meier median consensus time of each variant's runs in {} bins of equal run \
             counts over the algebraic connectivity of the graph (smallest real part of a \
             non-zero Laplacian eigenvalue{}; bin edges {}), drawn at the bin's median \
             connectivity, bars the Brookmeyer–Crowley 95 % interval{}. Runs that did not \
             converge are censored at the horizon T = {} s; a bin where fewer than half the runs \
             converged has no median and is drawn as a hollow marker in the grey strip above T, \
             an interval open to the top reaches into it. Single runs are not drawn. Runs converged \
             of runs with a spectrum: {}.",
            b.edges.len() - 1,
            if b.log { ", log axis" } else { "" },
            b.edges
                .iter()
                .map(|e| chart::sig(*e, 3))
                .collect::<Vec<_>>()
                .join(", "),
            if ps.len() > 1 {
                "; one panel per law family"
            } else {
                ""
            },
            chart::tick_label(b.horizon),
            g.names
                .iter()
                .zip(&b.counts)
                .map(|(n, (runs, conv))| format!("{n} {conv}/{runs}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }))
}

fn conn_legend(g: &Groups, b: &Binned, p: &Panel, last: bool) -> Vec<(Mark, String)> {
    let mut entries: Vec<(Mark, String)> = p
        .members
        .iter()
        .map(|&i| {
            let s = g.style(i);
            (
                Mark::Series(chart::Dash::Solid, Some(s.shape), s.color),
                g.names[i].clone(),
            )
        })
        .collect();
    if last {
        entries.push((
            Mark::Band(CENSORED),
            format!(
                "median not reached by T = {} s",
                chart::tick_label(b.horizon)
            ),
        ));
        entries.push((Mark::Text, "bars: 95 % interval of the median".into()));
    }
    entries
}

fn conn_panel(
    g: &Groups,
    area: &Area,
    (x, y): (&Axis, &Axis),
    x_desc: &str,
    b: &Binned,
    members: &[usize],
) -> DrawResult {
    let mut c = chart::chart(area, x, y, x_desc, "consensus time (s)")?;
    c.plotting_area().draw(&Rectangle::new(
        [(x.lo, b.horizon), (x.hi, y.hi)],
        CENSORED.filled(),
    ))?;
    chart::dashed(
        &mut c,
        vec![(x.lo, b.horizon), (x.hi, b.horizon)],
        INK.stroke_width(1),
        5,
    )?;
    let span = x.hi - x.lo;
    let m = members.len() as f64;
    let strip = b.horizon * 1.05;
    for (j, &i) in members.iter().enumerate() {
        let s = g.style(i);
        let dodge = (j as f64 - (m - 1.0) / 2.0) * 0.012 * span;
        let (mut line, mut open) = (Vec::new(), Vec::new());
        for (l, q) in &b.medians[i] {
            let Some(px) = x.to(*l).map(|p| p + dodge) else {
                continue;
            };
            let top = q.hi.unwrap_or(y.hi).min(y.hi);
            if let Some(lo) = q.lo {
                c.plotting_area().draw(&PathElement::new(
                    vec![(px, lo), (px, top)],
                    s.color.stroke_width(2),
                ))?;
            }
            match q.estimate {
                Some(e) => line.push((px, e)),
                None => open.push((px, strip)),
            }
        }
        c.draw_series(std::iter::once(PathElement::new(
            line.clone(),
            s.color.stroke_width(2),
        )))?;
        draw_markers(&c, &line, s.shape, 5, WHITE.filled())?;
        draw_markers(&c, &line, s.shape, 5, s.color.stroke_width(2))?;
        draw_markers(&c, &open, s.shape, 5, s.color.stroke_width(2))?;
    }
    Ok(())
}
