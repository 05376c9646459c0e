//! Every figure the engine writes, checked as a reviewer would: through the real binary on
//! small sweeps (`report`) and on the paper's study (`reproduce`), each SVG parses, carries its
//! axis labels with their units, a legend entry and drawn data for every group (variant or
//! agent), text no smaller than 7.9 pt at single-column width, and has a PNG beside it that
//! decodes to the SVG's size times the PNG scale with ink on it. The statistics only the
//! figures use (coinciding Kaplan–Meier curves, the fitted log axis) are checked on hand-made
//! inputs.

mod common;
use common::{data, run_cli, s, tmpdir};

use std::path::{Path, PathBuf};

use consensus_mc::analysis::chart::{self, Axis, PNG_SCALE, PRINT_WIDTH_PT, WIDTH};
use consensus_mc::analysis::figures::{coinciding, km_distance};
use consensus_mc::analysis::stats::{KaplanMeier, Obs};
use consensus_mc::analysis::table::Table;
use consensus_mc::plot::color;

/// What a figure must show.
struct Expect<'a> {
    file: &'a str,
    /// Axis descriptions (each must appear as a text of its own, units included).
    axes: &'a [&'a str],
    /// Group labels that must appear in the legend or on a categorical axis.
    groups: Vec<String>,
    /// Drawn elements each group's colour must have beyond what its legend entry draws.
    min_elements: usize,
}

/// An SVG parsed once: its texts (with font sizes) and its shapes' colours.
struct Svg {
    width: f64,
    height: f64,
    texts: Vec<(String, f64)>,
    /// (tag, stroke or fill colour, number of points for polylines/polygons).
    shapes: Vec<(String, String, usize)>,
}

fn parse(path: &Path) -> Svg {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg", "{path:?}");
    let num = |a: &str| -> f64 { root.attribute(a).unwrap().parse().unwrap() };
    let mut svg = Svg {
        width: num("width"),
        height: num("height"),
        texts: vec![],
        shapes: vec![],
    };
    for n in doc.descendants().filter(|n| n.is_element()) {
        let tag = n.tag_name().name();
        if tag == "text" {
            let size: f64 = n
                .attribute("font-size")
                .unwrap_or_else(|| panic!("{path:?}: text without font-size"))
                .parse()
                .unwrap();
            svg.texts
                .push((n.text().unwrap_or("").trim().to_string(), size));
        } else if ["polyline", "polygon", "circle", "rect", "line", "path"].contains(&tag) {
            let points = n
                .attribute("points")
                .map(|p| p.split_whitespace().count())
                .unwrap_or(1);
            for a in ["stroke", "fill"] {
                if let Some(c) = n.attribute(a) {
                    svg.shapes
                        .push((tag.to_string(), c.to_ascii_uppercase(), points));
                }
            }
        }
    }
    svg
}

fn hex(i: usize) -> String {
    let c = color(i);
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

/// Checks one figure; returns its texts joined, for further checks.
fn check(dir: &Path, e: &Expect) -> String {
    let path = dir.join(e.file);
    let svg = parse(&path);
    assert_eq!(svg.width, WIDTH as f64, "{path:?}: width");
    // Readable at single-column width: every text at least 7.9 pt when printed 3.5 in wide.
    for (t, size) in &svg.texts {
        let points = size * PRINT_WIDTH_PT / svg.width;
        assert!(
            points >= 7.9,
            "{path:?}: {t:?} is {points:.2} pt at single-column width"
        );
    }
    let texts: Vec<&str> = svg.texts.iter().map(|t| t.0.as_str()).collect();
    for axis in e.axes {
        assert!(
            texts.contains(axis),
            "{path:?}: no axis label {axis:?} among {texts:#?}"
        );
        // A label with a unit names it in parentheses.
        assert!(axis.contains('(') && axis.ends_with(')'), "{axis:?}");
    }
    for (i, g) in e.groups.iter().enumerate() {
        assert!(
            texts.iter().any(|t| t.starts_with(g.as_str())),
            "{path:?}: no legend entry or label for {g:?} among {texts:#?}"
        );
        let col = hex(i);
        let drawn = svg.shapes.iter().filter(|s| s.1 == col).count();
        assert!(
            drawn >= e.min_elements,
            "{path:?}: group {g:?} ({col}) has {drawn} drawn elements, expected >= {}",
            e.min_elements
        );
    }
    // The PNG beside it: decodes, the SVG's size times the scale, and not blank.
    let png = chart::png_path(&path);
    let bytes = std::fs::read(&png).unwrap_or_else(|e| panic!("{png:?}: {e}"));
    let pix =
        resvg::tiny_skia::Pixmap::decode_png(&bytes).unwrap_or_else(|e| panic!("{png:?}: {e}"));
    assert_eq!(
        (pix.width(), pix.height()),
        (
            (svg.width * PNG_SCALE as f64).round() as u32,
            (svg.height * PNG_SCALE as f64).round() as u32
        ),
        "{png:?}"
    );
    let dark = pix
        .pixels()
        .iter()
        .filter(|p| (p.red() as u32 + p.green() as u32 + p.blue() as u32) < 200)
        .count();
    // Text, axes and ticks in dark ink (the font is embedded, so text is drawn everywhere).
    assert!(
        dark > pix.pixels().len() / 400,
        "{png:?}: only {dark} dark pixels"
    );
    texts.join("\n")
}

fn sweep_and_report(sweep: &str, tag: &str) -> (Table, PathBuf) {
    let dir = tmpdir(&format!("figures-{tag}"));
    let arrow = dir.join(format!("{tag}.arrow"));
    let out = dir.join("report");
    run_cli(&["run", s(&data(sweep)), "--quiet", "--out", s(&arrow)]);
    run_cli(&["report", s(&arrow), "--out", s(&out)]);
    (Table::read(&arrow).unwrap(), out)
}

fn variants(t: &Table) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for x in t.str("variant").unwrap().iter().flatten() {
        if !v.contains(x) {
            v.push(x.clone());
        }
    }
    v
}

fn report_figures(t: &Table, out: &Path, with_layer: bool) {
    let groups = variants(t);
    let mut expect = vec![
        Expect {
            file: "consensus_time_km.svg",
            axes: &["consensus time t (s)", "runs not yet in consensus, S(t)"],
            groups: groups.iter().map(|g| format!("{g}: med")).collect(),
            // The curve, its band, its markers, beyond the legend's line and marker.
            min_elements: 6,
        },
        Expect {
            file: "peak_velocity.svg",
            axes: &["velocity (v − v_r)/Δ (unitless)"],
            groups: groups.clone(),
            min_elements: 6,
        },
        Expect {
            file: "chattering.svg",
            axes: &["chattering (1/s, log scale)"],
            groups: groups.clone(),
            min_elements: 6,
        },
        Expect {
            file: "consensus_vs_connectivity.svg",
            axes: &[
                "algebraic connectivity (unitless, log scale)",
                "consensus time (s)",
            ],
            groups: groups.iter().map(|g| format!("{g}: ")).collect(),
            min_elements: 6,
        },
    ];
    // The connectivity axis is linear when the data span less than a factor 4.
    let lam: Vec<f64> = t
        .f64("algebraic_connectivity")
        .unwrap()
        .iter()
        .flatten()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    let (lo, hi) = chart::finite_range(lam.iter().copied()).unwrap();
    if hi / lo <= 4.0 {
        expect[3].axes = &["algebraic connectivity (unitless)", "consensus time (s)"];
    }
    // The velocity axis turns symmetric-log when a variant reaches far past the bounds, and
    // then both its label and the caption say so.
    let page = std::fs::read_to_string(out.join("README.md")).unwrap();
    let symlog = page.contains("(symmetric log)");
    if symlog {
        expect[1].axes = &["(v − v_r)/Δ (unitless, symlog)"];
    }
    if with_layer {
        expect.push(Expect {
            file: "boundary_layer.svg",
            axes: &[
                "layer width φ (units of e = v − r, log scale)",
                "chattering (1/s)",
                "disagreement D(T) (units of x)",
            ],
            groups: vec!["layer, reference tanh".into()],
            min_elements: 6,
        });
    }
    for e in &expect {
        let text = check(out, e);
        match e.file {
            "consensus_time_km.svg" | "peak_velocity.svg" => {}
            "consensus_vs_connectivity.svg" => {
                // Non-converged runs are shown censored at the horizon iff there are any.
                let outcome = t.str("outcome").unwrap();
                let censored = outcome
                    .iter()
                    .any(|o| matches!(o.as_deref(), Some("not_converged" | "non_finite")));
                assert_eq!(
                    text.contains("not converged: censored at T = "),
                    censored,
                    "{text}"
                );
                assert!(text.contains("KM median per bin"), "{text}");
            }
            "boundary_layer.svg" => {
                assert!(text.contains("consensus tolerance ε = 0.01"), "{text}");
                // Both panels carry the x label.
                let n = text
                    .lines()
                    .filter(|l| l.starts_with("layer width φ"))
                    .count();
                assert_eq!(n, 2, "{text}");
            }
            _ => {}
        }
    }
    // The page's caption of the KM figure says which curves coincide (or that none do).
    let page = std::fs::read_to_string(out.join("README.md")).unwrap();
    assert!(
        page.contains("Curves that coincide") || page.contains("No two curves coincide"),
        "{page}"
    );
}

#[test]
fn report_figures_of_tiny() {
    let (t, out) = sweep_and_report("tiny.toml", "tiny");
    report_figures(&t, &out, false);
}

#[test]
fn report_figures_of_layer_widths() {
    let (t, out) = sweep_and_report("layer_widths.toml", "widths");
    report_figures(&t, &out, true);
}

#[test]
fn paper_trajectories() {
    let out = tmpdir("figures-paper").join("paper");
    run_cli(&["reproduce", "--out", s(&out)]);
    for case in [
        "symmetric_unit_weights",
        "symmetric_small_weights",
        "asymmetric_unit_weights",
        "asymmetric_small_weights",
    ] {
        let dir = out.join(case);
        let text = check(
            &dir,
            &Expect {
                file: "trajectories.svg",
                axes: &[
                    "time t (s)",
                    "x_i − x̄ (rad)",
                    "v_i (rad/s)",
                    "u_i (input units)",
                ],
                groups: (1..=7).map(|i| format!("agent {i}")).collect(),
                // One line in each of the three panels and the input's envelope band.
                min_elements: 5,
            },
        );
        assert!(
            !text.lines().any(|l| l == "-0" || l == "-0.0"),
            "{case}: a -0 tick\n{text}"
        );
        assert!(text.contains("bounds v_min = "), "{case}");
        let svg = std::fs::read_to_string(dir.join("trajectories.svg")).unwrap();
        // The bounds are dashed in the plot and in the legend: many short black segments.
        let dashes = svg.matches("stroke=\"#282828\" stroke-width=\"3\"").count();
        assert!(dashes > 40, "{case}: {dashes} bound dashes");
    }
}

fn km(obs: &[(f64, bool)]) -> KaplanMeier {
    let o: Vec<Obs> = obs
        .iter()
        .map(|&(t, e)| if e { Obs::event(t) } else { Obs::censored(t) })
        .collect();
    KaplanMeier::fit(&o)
}

#[test]
fn coinciding_curves_are_found_from_the_data() {
    let never = km(&[(10.0, false); 20]);
    let never_too = km(&[(10.0, false); 50]);
    let fast: Vec<(f64, bool)> = (1..=20).map(|k| (k as f64 * 0.4, true)).collect();
    let a = km(&fast);
    // Each time 0.001 later: the same curve to within far less than 0.01.
    let b = km(&fast.iter().map(|&(t, e)| (t + 1e-3, e)).collect::<Vec<_>>());
    // One run of twenty more not converging: 0.05 apart at the end.
    let mut slower = fast.clone();
    slower[19] = (10.0, false);
    let c = km(&slower);
    assert_eq!(km_distance(&never, &never_too, 10.0), 0.0);
    assert!((km_distance(&a, &c, 10.0) - 0.05).abs() < 1e-12);
    assert!((km_distance(&a, &b, 10.0) - 0.05).abs() < 1e-12);
    // a and b differ by one step at each event time (0.05) for 1 ms: not within 0.01.
    let groups = coinciding(
        &[never.clone(), a.clone(), never_too, c.clone()],
        10.0,
        0.01,
    );
    assert_eq!(groups, vec![vec![0, 2], vec![1], vec![3]]);
    // With a looser tolerance, a and c coincide too.
    let groups = coinciding(&[never, a, c], 10.0, 0.06);
    assert_eq!(groups, vec![vec![0], vec![1, 2]]);
}

#[test]
fn fitted_log_axis_spans_the_data() {
    let ax = Axis::log_fit([0.17, 0.5, 1.8], (0.1, 10.0));
    assert!(ax.lo > 0.15f64.log10() && ax.lo < 0.17f64.log10(), "{ax:?}");
    assert!(ax.hi < 2.0f64.log10() && ax.hi > 1.8f64.log10(), "{ax:?}");
    let labels: Vec<String> = ax.ticks.iter().map(|&p| ax.label(p)).collect();
    assert_eq!(labels, ["0.2", "0.5", "1"]);
    assert!(ax.minor.is_empty());
}

#[test]
fn symmetric_log_axis_keeps_the_core_linear() {
    let ax = Axis::symlog([-12.0, 0.3, 11.0], (-1.0, 1.0), 1.2);
    assert!(ax.is_symlog());
    // Linear inside ±1.2: the bounds at ±1 stay where a linear axis puts them.
    assert_eq!(ax.to(1.0), Some(1.0));
    assert_eq!(ax.to(-0.5), Some(-0.5));
    // One decade past the core per 1.2 of plot coordinate, continuous at the core's edge.
    assert!((ax.to(12.0).unwrap() - 2.4).abs() < 1e-12);
    assert!((ax.to(-12.0).unwrap() + 2.4).abs() < 1e-12);
    assert!((ax.to(1.2 + 1e-9).unwrap() - 1.2).abs() < 1e-8);
    // Spans the data, padded by 4 % of its span.
    assert!(ax.lo < -2.4 && ax.lo > -2.6, "{ax:?}");
    assert!(ax.hi > 2.4 && ax.hi < 2.6, "{ax:?}");
    // Labels read back the data values: the bounds and 0 in the core, then 2 and 10 (the
    // data reach past a decade beyond the core, so 5 would crowd 10).
    let labels: Vec<String> = ax.ticks.iter().map(|&p| ax.label(p)).collect();
    assert_eq!(labels, ["-10", "-2", "-1", "0", "1", "2", "10"]);
    // Within a decade of the core: 2 and 5.
    let mid = Axis::symlog([-5.0, 5.0], (-1.0, 1.0), 1.2);
    let labels: Vec<String> = mid.ticks.iter().map(|&p| mid.label(p)).collect();
    assert_eq!(labels, ["-5", "-2", "-1", "0", "1", "2", "5"]);
    // A core-only range has no log ticks.
    let narrow = Axis::symlog([-1.0, 1.0], (-1.0, 1.0), 1.2);
    let labels: Vec<String> = narrow.ticks.iter().map(|&p| narrow.label(p)).collect();
    assert_eq!(labels, ["-1", "-0.5", "0", "0.5", "1"]);
}
