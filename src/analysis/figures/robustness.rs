//! The robustness figure of one implementation effect: both rates at each level, the levels
//! as categories.

use std::path::Path;

use plotters::prelude::*;

use super::Figure;
use crate::analysis::chart::{self, Axis, Mark, draw_markers, style, write_svg};
use crate::analysis::error::ReportError;
use crate::stats::Rate;

/// One law's rates at each level of an effect: the consensus rate and the velocity-violation
/// rate, each with its Wilson interval.
pub(crate) type RateCurve = (String, Vec<(Option<Rate>, Option<Rate>)>);

/// How an effect's levels are drawn on the x axis.
pub(crate) struct Levels<'a> {
    /// The level labels, in order.
    pub labels: &'a [String],
    /// The axis description, with the unit of the levels (`(–)` if they have none).
    pub axis: &'a str,
    /// Whether the levels are in order of severity (a grid of one effect) or only
    /// categories (the two worlds).
    pub ordered: bool,
}

/// The robustness figure of one effect: the consensus rate (top) and the share of runs beyond
/// the velocity bound's sampling allowance (bottom) at each level, one colour and marker per
/// law side by side within a level, bars the Wilson 95 % intervals. The levels are
/// categories: evenly spaced, not joined by lines.
pub(crate) fn robustness_curves(
    name: &str,
    levels: &Levels,
    curves: &[RateCurve],
    dir: &Path,
) -> Result<Figure, ReportError> {
    let file = format!("robustness_{name}.svg");
    let title = format!("{name}: consensus and velocity bound");
    // Categories drawn first at the top of a y axis: given reversed, level k sits at x = k.
    let rev: Vec<String> = levels.labels.iter().rev().cloned().collect();
    let x = Axis::categories(&rev);
    let y = Axis::linear_exact(-4.0, 104.0);
    let entries: Vec<(Mark, String)> = curves
        .iter()
        .enumerate()
        .map(|(i, (n, _))| (Mark::Point(style(i).shape, style(i).color), n.clone()))
        .chain(std::iter::once((
            Mark::Text,
            "bars: Wilson 95 % intervals".to_string(),
        )))
        .collect();
    let path = dir.join(&file);
    let k = curves.len().max(1) as f64;
    write_svg(
        &path,
        (chart::WIDTH, super::height(560, &entries)),
        |root| {
            let (top, bottom) = super::layout(root, &title, &entries)?;
            let (upper, lower) = top.split_vertically(250);
            for (panel, area, desc) in [
                (0, &upper, "consensus (%)"),
                (1, &lower, "v violations (%)"),
            ] {
                let x_desc = if panel == 1 { levels.axis } else { "" };
                let mut c = chart::chart(area, &x, &y, x_desc, desc)?;
                if panel == 1 {
                    chart::dashed(
                        &mut c,
                        vec![(x.lo, 5.0), (x.hi, 5.0)],
                        RGBColor(150, 150, 150).stroke_width(1),
                        5,
                    )?;
                }
                for (i, (_, pts)) in curves.iter().enumerate() {
                    let s = style(i);
                    // Side by side within a level, so that equal rates stay visible.
                    let dx = (i as f64 - (k - 1.0) / 2.0) * 0.16 / k.max(2.0) * 2.0;
                    let mut marks = Vec::new();
                    for (lv, (cons, viol)) in pts.iter().enumerate() {
                        let Some(r) = (if panel == 0 { cons } else { viol }) else {
                            continue;
                        };
                        let px = lv as f64 + dx;
                        c.plotting_area().draw(&PathElement::new(
                            vec![(px, 100.0 * r.lo), (px, 100.0 * r.hi)],
                            s.color.stroke_width(2),
                        ))?;
                        marks.push((px, 100.0 * r.rate));
                    }
                    draw_markers(&c, &marks, s.shape, 4, WHITE.filled())?;
                    draw_markers(&c, &marks, s.shape, 4, s.color.stroke_width(2))?;
                }
            }
            chart::legend(&bottom, &entries)
        },
    )?;
    Ok(Figure {
        file,
        caption: format!(
            "Top: the share of runs (%) that reached consensus at each level of {name}; bottom: \
             the share of runs (%) whose velocity left the bounds by more than the sampling \
             allowance h a_max, a violation (dashed: 5 %, the threshold of a broken bound). One colour and marker per law, side by side within a level, bars \
             the Wilson 95 % intervals. {}",
            if levels.ordered {
                "The levels are categories in order of severity, evenly spaced (not to scale) \
                 and not joined: the rate between two levels was not measured."
            } else {
                "The two worlds are categories, not levels of one scale."
            }
        ),
        title,
    })
}
