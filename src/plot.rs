//! SVG figures (plotters, SVG backend; text is emitted as SVG `<text>`, no system fonts).

use std::path::Path;

use plotters::prelude::*;

use crate::error::OutputError;
use crate::sim::Trace;

const COLORS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// A colour of a categorical palette.
pub fn color(i: usize) -> RGBColor {
    COLORS[i % COLORS.len()]
}

fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-6);
    (lo - pad, hi + pad)
}

/// Positions and velocities of every agent against time, in the manner of the paper's Fig. 2:
/// two stacked panels, the velocity bounds drawn as dashed lines.
pub fn trajectories(
    path: &Path,
    title: &str,
    trace: &Trace,
    n: usize,
    v_min: f64,
    v_max: f64,
) -> Result<(), OutputError> {
    let err = |e: String| OutputError::Plot {
        path: path.to_path_buf(),
        message: e,
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| OutputError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    let root = SVGBackend::new(path, (900, 720)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let root = root
        .titled(title, ("sans-serif", 22))
        .map_err(|e| err(e.to_string()))?;
    let panels = root.split_evenly((2, 1));
    let t_end = trace.t.last().copied().unwrap_or(1.0).max(1e-9);

    let (xlo, xhi) = range(trace.x.iter().copied());
    let mut cx = ChartBuilder::on(&panels[0])
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, xlo..xhi)
        .map_err(|e| err(e.to_string()))?;
    cx.configure_mesh()
        .x_desc("time t (s)")
        .y_desc("position x_i")
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    for i in 0..n {
        let c = color(i);
        cx.draw_series(LineSeries::new(
            trace.series(i, &trace.x),
            c.stroke_width(2),
        ))
        .map_err(|e| err(e.to_string()))?
        .label(format!("agent {}", i + 1))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    cx.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| err(e.to_string()))?;

    let (vlo, vhi) = range(trace.v.iter().copied().chain([v_min, v_max]));
    let mut cv = ChartBuilder::on(&panels[1])
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, vlo..vhi)
        .map_err(|e| err(e.to_string()))?;
    cv.configure_mesh()
        .x_desc("time t (s)")
        .y_desc("velocity v_i")
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    for i in 0..n {
        cv.draw_series(LineSeries::new(
            trace.series(i, &trace.v),
            color(i).stroke_width(2),
        ))
        .map_err(|e| err(e.to_string()))?;
    }
    for (bound, name) in [(v_min, "v_min"), (v_max, "v_max")] {
        cv.draw_series(DashedLineSeries::new(
            vec![(0.0, bound), (t_end, bound)],
            8,
            6,
            BLACK.stroke_width(2),
        ))
        .map_err(|e| err(e.to_string()))?
        .label(format!("{name} = {bound}"))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    }
    cv.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::LowerRight)
        .draw()
        .map_err(|e| err(e.to_string()))?;
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(())
}
