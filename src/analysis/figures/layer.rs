//! The layer-width figure: median chattering and final disagreement against the width of
//! the boundary layer, per reference velocity.

use std::path::Path;

use plotters::prelude::*;

use super::{BoxStats, Figure, finite};
use crate::analysis::chart::{
    self, ALERT, Area, Axis, Dash, DrawResult, Mark, draw_markers, style, write_svg,
};
use crate::analysis::error::ReportError;
use crate::store::table::Table;

/// One series of the boundary-layer figure: the width, and quartiles of a metric there.
struct LayerPoint {
    phi: f64,
    chat: Option<BoxStats>,
    dis: Option<BoxStats>,
}

/// The boundary-layer runs of the paper's law per reference velocity and width, and the
/// same reference with sgn switching.
struct Layer {
    widths: Vec<f64>,
    refs: Vec<String>,
    series: Vec<Vec<LayerPoint>>,
    /// Per reference: median chattering and disagreement with sgn switching (φ → 0).
    sign: Vec<(Option<f64>, Option<f64>)>,
}

/// The data of the figure; `None` unless the table has at least two distinct widths.
fn layer_data(t: &Table) -> Result<Option<Layer>, ReportError> {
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
    Ok(Some(Layer {
        widths,
        refs,
        series,
        sign,
    }))
}

/// Median chattering and median final disagreement against the boundary-layer width, one
/// series per reference velocity; `None` unless the table has at least two distinct widths.
pub fn boundary_layer(t: &Table, dir: &Path) -> Result<Option<Figure>, ReportError> {
    let file = "boundary_layer.svg";
    let title = "Layer width: smoothness against precision";
    let Some(l) = layer_data(t)? else {
        return Ok(None);
    };
    let Layer {
        widths,
        refs,
        series,
        sign,
    } = &l;
    // Medians at two widths are points, not a line: a line would suggest a trend.
    let joined = widths.len() >= 3;
    let mut entries: Vec<(Mark, String)> = Vec::new();
    for (k, r) in refs.iter().enumerate() {
        let s = style(k);
        entries.push((
            if joined {
                Mark::Series(Dash::Solid, Some(s.shape), s.color)
            } else {
                Mark::Point(s.shape, s.color)
            },
            format!("layer, reference {r}: median, IQR"),
        ));
        if sign[k].0.is_some() || sign[k].1.is_some() {
            entries.push((
                Mark::Dashed(s.color),
                format!("reference {r} with sgn (φ → 0)"),
            ));
        }
    }
    // The consensus tolerance eps of the sweep, against which D(T) is judged.
    let eps = super::consensus_tolerance(t);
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
    write_svg(
        &path,
        (chart::WIDTH, super::height(820, &entries)),
        |root| draw(root, title, &entries, &l, &x, (&y_chat, &y_dis), eps),
    )?;
    Ok(Some(Figure {
        file: file.into(),
        title: title.into(),
        caption: format!(
            "Median chattering (top) and median final disagreement D(T) = max x − min x at \
             the horizon (bottom) of the boundary-layer runs against the layer width φ ({} \
             widths from {} to {}), bars with caps spanning the interquartile range (series \
             side by side at each width{}), dashed lines the same reference velocity with sgn \
             switching, the dotted red line the consensus tolerance ε = {} that D(T) is \
             judged against.",
            widths.len(),
            chart::tick_label(widths[0]),
            chart::tick_label(*widths.last().expect("two widths")),
            if joined {
                ", medians joined in order of width"
            } else {
                "; two widths only, so the medians are not joined: a line would suggest a trend"
            },
            chart::tick_label(eps),
        ),
    }))
}

/// The two panels and the legend.
fn draw(
    root: &Area,
    title: &str,
    entries: &[(Mark, String)],
    l: &Layer,
    x: &Axis,
    (y_chat, y_dis): (&Axis, &Axis),
    eps: f64,
) -> DrawResult {
    let (series, sign) = (&l.series, &l.sign);
    let n_refs = series.len();
    let joined = l.widths.len() >= 3;
    let (top, bottom) = super::layout(root, title, entries)?;
    let panels = top.split_evenly((2, 1));
    // Room between the upper panel's axis label and the lower panel's top label.
    let upper = panels[0].margin(0, 12, 0, 0);
    let x_desc = "layer width φ (units of e = v − r, log scale)";
    let y_area = chart::y_area_width(y_chat).max(chart::y_area_width(y_dis));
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
        let mut c = chart::chart_aligned(panel, x, y, x_desc, desc, y_area)?;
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
            let col = style(k).color;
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
            if joined {
                c.draw_series(std::iter::once(PathElement::new(
                    line.clone(),
                    col.stroke_width(3),
                )))?;
            }
            draw_markers(&c, &line, style(k).shape, 5, WHITE.filled())?;
            draw_markers(&c, &line, style(k).shape, 5, col.stroke_width(2))?;
        }
    }
    chart::legend(&bottom, entries)
}
