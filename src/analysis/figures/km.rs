//! The Kaplan–Meier figure of the consensus time: one panel per law family when there are
//! more than [`super::MAX_PER_PANEL`] variants, censoring times as ticks on the curves and
//! the horizon, where the runs that never converged are censored, as a shaded strip.

use std::path::Path;

use plotters::prelude::*;

use super::{Drawing, Figure, Groups, NotDrawn, Stacked, panels, stack, stack_height};
use crate::analysis::chart::{self, Area, Axis, DrawResult, INK, Mark, Shape, draw_markers};
use crate::analysis::error::ReportError;
use crate::stats::{KaplanMeier, Obs};
use crate::store::table::Table;

/// Markers drawn on each Kaplan–Meier curve.
const KM_MARKERS: usize = 6;
/// Two Kaplan–Meier curves closer than this everywhere are said to coincide.
pub(crate) const COINCIDE: f64 = 0.01;
/// Two curves closer than this everywhere hide each other at print size.
pub(crate) const NEARLY_COINCIDE: f64 = 0.03;
/// A figure whose every curve stays at or above this survival is not drawn.
const FLAT: f64 = 0.99;
/// The shade of the censored strip at the horizon.
const CENSORED: RGBColor = RGBColor(225, 225, 225);

/// The Kaplan–Meier estimate of the consensus time's survival curve per variant,
/// `S(t) = P(consensus time > t)` (the share of runs not yet in consensus), with its pointwise
/// 95 % band (log-log transform); runs that did not converge are censored at the horizon
/// ([`crate::analysis::summary::consensus_observations`]). A variant none of whose runs
/// converged is not drawn as a curve (its `S = 1` line would hide the others'): its panel's
/// legend names it; a figure in which no run converged, or every curve stays above
/// S = 0.99, is not drawn.
pub fn consensus_time_km(
    t: &Table,
    g: &Groups,
    horizon: Option<f64>,
    dir: &Path,
) -> Result<Drawing, ReportError> {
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
    let runs: usize = fits.iter().map(|k| k.n).sum();
    let events: usize = fits.iter().map(|k| k.events).sum();
    let not_drawn = |reason: String| {
        Ok(Err(NotDrawn {
            file: file.into(),
            title: title.into(),
            reason,
        }))
    };
    if events == 0 {
        return not_drawn(format!(
            "no run reached consensus (0 of {runs} simulated runs), so every survival curve \
             is S = 1 to the horizon"
        ));
    }
    // Curves that never leave [FLAT, 1] are lines at S = 1 at print size: nothing to see.
    let lowest = fits
        .iter()
        .filter(|k| k.n > 0)
        .map(|k| k.steps.last().map_or(1.0, |s| s.survival))
        .fold(1.0, f64::min);
    if lowest >= FLAT {
        return not_drawn(format!(
            "{events} of {runs} simulated runs reached consensus, so every survival curve \
             stays above S = {} to the horizon (a line at S = 1 at print size; the tables \
             give the counts)",
            chart::tick_label(FLAT)
        ));
    }
    let t_max = fits
        .iter()
        .flat_map(|k| k.steps.iter().map(|s| s.time))
        .filter(|x| x.is_finite())
        .fold(0.0, f64::max);
    let t_end = match horizon {
        Some(h) if h.is_finite() && h > 0.0 => h.max(t_max),
        _ => t_max.max(1e-9),
    };
    // The axis runs 4 % past the horizon: that strip is where the censored runs are.
    let x = Axis::linear_exact(0.0, t_end * 1.04);
    let y = Axis::linear_exact(-0.02, 1.02);
    let ps = panels(g);
    let legends: Vec<Vec<(Mark, String)>> = ps
        .iter()
        .enumerate()
        .map(|(k, p)| km_legend(g, &fits, &p.members, t_end, k + 1 == ps.len()))
        .collect();
    let drawn: Vec<bool> = ps
        .iter()
        .map(|p| p.members.iter().any(|&i| fits[i].events > 0))
        .collect();
    let specs: Vec<Stacked> = ps
        .iter()
        .zip(&legends)
        .zip(&drawn)
        .filter(|(_, d)| **d)
        .map(|((p, l), _)| Stacked {
            subtitle: p.name.clone(),
            chart_h: if ps.len() > 1 { 300 } else { 380 },
            entries: l,
        })
        .collect();
    let shown: Vec<&super::Panel> = ps
        .iter()
        .zip(&drawn)
        .filter(|(_, d)| **d)
        .map(|p| p.0)
        .collect();
    let path = dir.join(file);
    chart::write_svg(&path, (chart::WIDTH, stack_height(&specs)), |root| {
        let areas = stack(root, title, &specs)?;
        let n = areas.len();
        for (k, (area, p)) in areas.iter().zip(&shown).enumerate() {
            let x_desc = if k + 1 == n {
                "consensus time t (s)"
            } else {
                ""
            };
            km_panel(g, area, &x, &y, x_desc, &fits, &p.members, t_end)?;
        }
        Ok(())
    })?;
    Ok(Ok(Figure {
        file: file.into(),
        title: title.into(),
        caption: km_caption(g, &fits, &ps, &drawn, horizon, t_end),
    }))
}

/// A panel's legend: its drawn curves, the variants with no converged run (named, not
/// drawn), and in the last panel the keys of the median line, the ticks and the strip.
fn km_legend(
    g: &Groups,
    fits: &[KaplanMeier],
    members: &[usize],
    t_end: f64,
    last: bool,
) -> Vec<(Mark, String)> {
    let mut entries: Vec<(Mark, String)> = members
        .iter()
        .filter(|&&i| fits[i].events > 0)
        .map(|&i| {
            let s = g.style(i);
            (
                Mark::Series(s.dash, Some(s.shape), s.color),
                g.names[i].clone(),
            )
        })
        .collect();
    let flat: Vec<&str> = members
        .iter()
        .filter(|&&i| fits[i].n > 0 && fits[i].events == 0)
        .map(|&i| g.names[i].as_str())
        .collect();
    if !flat.is_empty() {
        entries.push((
            Mark::Text,
            format!(
                "not drawn, no run converged (S = 1 to {} s):",
                chart::tick_label(t_end)
            ),
        ));
        for line in wrap(&flat.join(", "), 48) {
            entries.push((Mark::Text, format!("  {line}")));
        }
    }
    if last {
        entries.push((
            Mark::Dashed(INK),
            "S = 0.5: crosses a curve at its median".into(),
        ));
        entries.push((
            Mark::Marker(Shape::Tick, INK),
            "censoring time (tick)".into(),
        ));
        entries.push((
            Mark::Band(CENSORED),
            format!(
                "censored at the horizon, T = {} s",
                chart::tick_label(t_end)
            ),
        ));
    }
    entries
}

/// `s` cut into lines of at most `width` characters at spaces.
pub(crate) fn wrap(s: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = vec![String::new()];
    for w in s.split(' ') {
        let cur = lines.last_mut().expect("one line");
        if !cur.is_empty() && cur.chars().count() + 1 + w.chars().count() > width {
            lines.push(w.to_string());
        } else {
            if !cur.is_empty() {
                cur.push(' ');
            }
            cur.push_str(w);
        }
    }
    lines
}

/// One panel: the censored strip, the median line, and per drawn variant its band, curve,
/// staggered markers and censoring ticks.
#[allow(clippy::too_many_arguments)]
fn km_panel(
    g: &Groups,
    area: &Area,
    x: &Axis,
    y: &Axis,
    x_desc: &str,
    fits: &[KaplanMeier],
    members: &[usize],
    t_end: f64,
) -> DrawResult {
    let mut c = chart::chart(area, x, y, x_desc, "S(t), runs left (–)")?;
    c.plotting_area().draw(&Rectangle::new(
        [(t_end, y.lo), (x.hi, y.hi)],
        CENSORED.filled(),
    ))?;
    chart::dashed(
        &mut c,
        vec![(0.0, 0.5), (t_end, 0.5)],
        INK.stroke_width(1),
        5,
    )?;
    let drawn: Vec<usize> = members
        .iter()
        .copied()
        .filter(|&i| fits[i].events > 0)
        .collect();
    // Bands first, so that no band covers a curve.
    for &i in &drawn {
        let mut upper = vec![(0.0, 1.0)];
        let mut lower = vec![(0.0, 1.0)];
        let (mut hi, mut lo) = (1.0, 1.0);
        for b in fits[i].band().iter().filter(|b| b.time <= t_end) {
            upper.extend([(b.time, hi), (b.time, b.hi)]);
            lower.extend([(b.time, lo), (b.time, b.lo)]);
            (hi, lo) = (b.hi, b.lo);
        }
        upper.push((t_end, hi));
        lower.push((t_end, lo));
        lower.reverse();
        upper.extend(lower);
        c.draw_series(std::iter::once(Polygon::new(
            upper,
            g.style(i).color.mix(0.10).filled(),
        )))?;
    }
    for (j, &i) in drawn.iter().enumerate() {
        let (k, s) = (&fits[i], g.style(i));
        let mut pts = vec![(0.0, 1.0)];
        let mut last = 1.0;
        let mut ticks = Vec::new();
        for st in k.steps.iter().filter(|s| s.time <= t_end) {
            pts.push((st.time, last));
            pts.push((st.time, st.survival));
            last = st.survival;
            if st.censored > 0.0 {
                ticks.push((st.time, st.survival));
            }
        }
        pts.push((t_end, last));
        chart::line(&mut c, pts, s.color.stroke_width(3), s.dash)?;
        // Markers at times staggered per series, so that curves drawn over each other still
        // show every series' marker.
        let marks: Vec<(f64, f64)> = (0..KM_MARKERS)
            .map(|m| {
                let t =
                    t_end * (m as f64 + (j as f64 + 0.5) / drawn.len() as f64) / KM_MARKERS as f64;
                (t, k.survival(t))
            })
            .collect();
        draw_markers(&c, &marks, s.shape, 5, WHITE.filled())?;
        draw_markers(&c, &marks, s.shape, 5, s.color.stroke_width(2))?;
        draw_markers(&c, &ticks, Shape::Tick, 5, s.color.stroke_width(2))?;
    }
    Ok(())
}

/// The caption: what is drawn, which variants are not, which curves coincide.
fn km_caption(
    g: &Groups,
    fits: &[KaplanMeier],
    ps: &[super::Panel],
    drawn: &[bool],
    horizon: Option<f64>,
    t_end: f64,
) -> String {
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
    // Curves that coincide among the drawn ones (the never-converged are not drawn).
    let live: Vec<KaplanMeier> = fits
        .iter()
        .map(|k| {
            if k.events > 0 {
                k.clone()
            } else {
                KaplanMeier::fit(&[])
            }
        })
        .collect();
    let coincide = named(coinciding(&live, t_end, COINCIDE));
    let near: Vec<String> = named(coinciding(&live, t_end, NEARLY_COINCIDE))
        .into_iter()
        .filter(|grp| !coincide.contains(grp))
        .collect();
    let medians: Vec<String> = g
        .names
        .iter()
        .zip(fits)
        .filter(|(_, k)| k.n > 0)
        .map(|(n, k)| match k.quantile(0.5).estimate {
            Some(m) => format!("{n} {} s ({}/{})", chart::sig(m, 3), k.events, k.n),
            None => format!(
                "{n} > {} s ({}/{})",
                chart::tick_label(t_end),
                k.events,
                k.n
            ),
        })
        .collect();
    let skipped: Vec<&str> = ps
        .iter()
        .zip(drawn)
        .filter(|(_, d)| !**d)
        .map(|(p, _)| p.name.as_str())
        .collect();
    format!(
        "Kaplan–Meier estimate of the share of each variant's runs not yet in consensus, \
         S(t) = P(consensus time > t), with its pointwise 95 % band (shaded; log-log transform \
         of the Greenwood variance){}. Runs that never converged are censored at the \
         horizon{} (the grey strip; ticks mark censoring times), so a curve that ends above 0 \
         counts them; a variant none of whose runs converged is named in its panel's legend \
         instead of drawn as a line at S = 1. Each variant has its own colour, line pattern \
         and marker (markers at times staggered per variant); the thin black dashed line at \
         0.5 crosses each curve at its median. Medians (runs converged / simulated): {}.{}{}{}",
        if ps.len() > 1 {
            ", one panel per law family"
        } else {
            ""
        },
        horizon
            .map(|h| format!(" ({} s)", chart::tick_label(h)))
            .unwrap_or_default(),
        medians.join("; "),
        if skipped.is_empty() {
            String::new()
        } else {
            format!(
                " Panels not drawn, no run of theirs converged: {}.",
                skipped.join(", ")
            )
        },
        if coincide.is_empty() {
            format!(
                " No two drawn curves coincide (every pair differs by more than {} somewhere \
                 in [0, {} s]).",
                chart::tick_label(COINCIDE),
                chart::tick_label(t_end)
            )
        } else {
            format!(
                " Curves that coincide (differing by at most {} at every t in [0, {} s]) and \
                 are drawn over each other: {}.",
                chart::tick_label(COINCIDE),
                chart::tick_label(t_end),
                coincide.join("; ")
            )
        },
        if near.is_empty() {
            String::new()
        } else {
            format!(
                " Curves within {} of each other everywhere, hard to tell apart at print size: \
                 {}.",
                chart::tick_label(NEARLY_COINCIDE),
                near.join("; ")
            )
        }
    )
}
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
