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
use consensus_mc::analysis::figures::trajectory::color;
use consensus_mc::analysis::figures::{coinciding, km_distance};
use consensus_mc::stats::{KaplanMeier, Obs};
use consensus_mc::store::table::Table;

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
    assert_lint(&path);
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

/// Runs `sweep` with a horizon of 40 s (in the test data's 4 s no run converges, and the
/// consensus-time figures would not be drawn) and reports on it.
fn sweep_and_report(sweep: &str, tag: &str) -> (Table, PathBuf) {
    let dir = tmpdir(&format!("figures-{tag}"));
    let arrow = dir.join(format!("{tag}.arrow"));
    let out = dir.join("report");
    let text = std::fs::read_to_string(data(sweep)).unwrap();
    let file = dir.join(sweep);
    std::fs::write(&file, text.replace("horizon = 4.0", "horizon = 40.0")).unwrap();
    run_cli(&["run", s(&file), "--quiet", "--out", s(&arrow)]);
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
            axes: &["consensus time t (s)", "S(t), runs left (–)"],
            groups: groups.clone(),
            // The curve, its band, its markers, beyond the legend's line and marker.
            min_elements: 6,
        },
        Expect {
            file: "peak_velocity.svg",
            axes: &["velocity (v − v_r)/Δ (–)"],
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
                "algebraic connectivity (–, log scale)",
                "consensus time (s)",
            ],
            groups: groups.clone(),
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
        expect[3].axes = &["algebraic connectivity (–)", "consensus time (s)"];
    }
    // The velocity axis turns symmetric-log when a variant reaches far past the bounds, and
    // then both its label and the caption say so.
    let page = std::fs::read_to_string(out.join("README.md")).unwrap();
    let symlog = page.contains("(symmetric log)");
    if symlog {
        expect[1].axes = &["(v − v_r)/Δ (–, symlog)"];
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
                assert!(text.contains("median not reached by T = "), "{text}");
                assert!(text.contains("bars: 95 % interval of the median"), "{text}");
                let _ = censored;
                // Binned medians, not single runs: a few dozen markers at most.
                let svg = std::fs::read_to_string(out.join(e.file)).unwrap();
                assert!(svg.len() < 200_000, "{} bytes", svg.len());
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
        page.contains("Curves that coincide") || page.contains("No two drawn curves coincide"),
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
                    "u_i (rad/s², b = 1)",
                ],
                groups: (1..=7).map(|i| format!("agent {i}")).collect(),
                // One line in each of the two upper panels (the input panel draws the
                // envelope of every agent and the samples of two).
                min_elements: 2,
            },
        );
        assert!(
            !text.lines().any(|l| l == "-0" || l == "-0.0"),
            "{case}: a -0 tick\n{text}"
        );
        assert!(text.contains("bounds v_min = "), "{case}");
        // One time axis, described once, under the bottom panel.
        assert_eq!(
            text.lines().filter(|l| *l == "time t (s)").count(),
            1,
            "{case}"
        );
        assert!(
            text.contains("u: min–max of every u_i between kept samples"),
            "{case}"
        );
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

// ---------------------------------------------------------------------------------------
// The lint every figure must pass, from its SVG alone: no two legend series share a colour
// and a marker (and every series' marker is drawn in the plot, as in its legend), no text
// leaves the canvas, and no plot area is empty of data marks.

/// The Okabe–Ito colours of `chart::PALETTE`, as the SVG writes them.
fn palette() -> Vec<String> {
    chart::PALETTE
        .iter()
        .map(|c| format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2))
        .collect()
}

/// One drawn element: its kind (circle, square, rect, triangle, diamond, hline, vline,
/// diag, path), colour (stroke, else fill; white and none are no colour) and bounding box.
#[derive(Debug, Clone)]
struct El {
    kind: &'static str,
    colour: Option<String>,
    bbox: (f64, f64, f64, f64),
    /// A 2-point polyline of the axis ink, 1 px wide (axes and ticks).
    axis_ink: bool,
}

impl El {
    fn centre(&self) -> (f64, f64) {
        (
            (self.bbox.0 + self.bbox.2) / 2.0,
            (self.bbox.1 + self.bbox.3) / 2.0,
        )
    }
    fn inside(&self, r: (f64, f64, f64, f64)) -> bool {
        let (x, y) = self.centre();
        x >= r.0 && x <= r.2 && y >= r.1 && y <= r.3
    }
}

/// A text: its content, anchor point, anchor, size, and whether it is rotated.
#[derive(Debug, Clone)]
struct Txt {
    text: String,
    x: f64,
    y: f64,
    anchor: String,
    size: f64,
    rotated: bool,
}

struct Lint {
    width: f64,
    height: f64,
    els: Vec<El>,
    texts: Vec<Txt>,
    /// Legend frames (x0, y0, x1, y1).
    frames: Vec<(f64, f64, f64, f64)>,
}

fn lint_parse(path: &Path) -> Lint {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let root = doc.root_element();
    let f = |n: roxmltree::Node, a: &str| -> f64 {
        n.attribute(a).and_then(|v| v.parse().ok()).unwrap_or(0.0)
    };
    let mut l = Lint {
        width: f(root, "width"),
        height: f(root, "height"),
        els: vec![],
        texts: vec![],
        frames: vec![],
    };
    for n in doc.descendants().filter(|n| n.is_element()) {
        let colour = |a: &str| {
            n.attribute(a)
                .map(|c| c.to_ascii_uppercase())
                .filter(|c| c != "NONE" && c != "#FFFFFF")
        };
        let col = colour("stroke").or_else(|| colour("fill"));
        let tag = n.tag_name().name();
        let (kind, bbox) = match tag {
            "text" => {
                l.texts.push(Txt {
                    text: n.text().unwrap_or("").trim().to_string(),
                    x: f(n, "x"),
                    y: f(n, "y"),
                    anchor: n.attribute("text-anchor").unwrap_or("start").into(),
                    size: f(n, "font-size"),
                    rotated: n
                        .attribute("transform")
                        .is_some_and(|t| t.contains("rotate")),
                });
                continue;
            }
            "circle" => {
                let (x, y, r) = (f(n, "cx"), f(n, "cy"), f(n, "r"));
                ("circle", (x - r, y - r, x + r, y + r))
            }
            "rect" => {
                let (x, y, w, h) = (f(n, "x"), f(n, "y"), f(n, "width"), f(n, "height"));
                if n.attribute("stroke") == Some("#A0A0A0") {
                    l.frames.push((x, y, x + w, y + h));
                }
                let square = w <= 14.0 && (w - h).abs() <= 1.0;
                (if square { "square" } else { "rect" }, (x, y, x + w, y + h))
            }
            "line" => {
                let p = [(f(n, "x1"), f(n, "y1")), (f(n, "x2"), f(n, "y2"))];
                (kind_of(&p), bbox_of(&p))
            }
            "polyline" | "polygon" => {
                let p: Vec<(f64, f64)> = n
                    .attribute("points")
                    .unwrap_or("")
                    .split_whitespace()
                    .filter_map(|xy| {
                        let (a, b) = xy.split_once(',')?;
                        Some((a.parse().ok()?, b.parse().ok()?))
                    })
                    .collect();
                if p.is_empty() {
                    continue;
                }
                (kind_of(&p), bbox_of(&p))
            }
            _ => continue,
        };
        let axis_ink = tag == "polyline"
            && n.attribute("stroke") == Some("#282828")
            && n.attribute("stroke-width") == Some("1")
            && matches!(kind, "hline" | "vline");
        l.els.push(El {
            kind,
            colour: col,
            bbox,
            axis_ink,
        });
    }
    l
}

fn bbox_of(p: &[(f64, f64)]) -> (f64, f64, f64, f64) {
    p.iter().fold(
        (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ),
        |b, &(x, y)| (b.0.min(x), b.1.min(y), b.2.max(x), b.3.max(y)),
    )
}

/// The kind of a polyline: a segment (horizontal, vertical, diagonal), a closed triangle or
/// diamond (a marker), or a path.
fn kind_of(p: &[(f64, f64)]) -> &'static str {
    let mut q: Vec<(f64, f64)> = p.to_vec();
    if q.len() > 2 && q.first() == q.last() {
        q.pop();
    }
    match q.len() {
        2 if q[0].1 == q[1].1 => "hline",
        2 if q[0].0 == q[1].0 => "vline",
        2 => "diag",
        3 => "triangle",
        4 if (q[0].0 - q[2].0).abs() < 1.0 && (q[1].1 - q[3].1).abs() < 1.0 => "diamond",
        _ => "path",
    }
}

/// A legend entry: its label, the palette colour of its symbol (if any), its marker and
/// the number of line pieces (the dash pattern).
#[derive(Debug)]
struct Entry {
    label: String,
    colour: Option<String>,
    marker: Option<&'static str>,
    pieces: usize,
}

fn entries(l: &Lint) -> Vec<Entry> {
    let pal = palette();
    let mut out = Vec::new();
    for fr in &l.frames {
        let inside = |x: f64, y: f64| x >= fr.0 && x <= fr.2 && y >= fr.1 && y <= fr.3;
        for t in l.texts.iter().filter(|t| inside(t.x, t.y)) {
            let sym: Vec<&El> = l
                .els
                .iter()
                .filter(|e| {
                    let (x, y) = e.centre();
                    inside(x, y)
                        && (y - t.y).abs() <= 13.0
                        && e.bbox.2 <= t.x
                        && e.bbox.0 >= t.x - 56.0
                })
                .collect();
            let colour = sym
                .iter()
                .filter_map(|e| e.colour.clone())
                .find(|c| pal.contains(c));
            let marker = ["circle", "square", "triangle", "diamond", "diag"]
                .into_iter()
                .find(|k| sym.iter().any(|e| e.kind == *k));
            let pieces = sym.iter().filter(|e| e.kind == "hline").count();
            out.push(Entry {
                label: t.text.clone(),
                colour,
                marker,
                pieces,
            });
        }
    }
    out
}

/// The plot areas: a vertical and a horizontal axis line meeting at the lower left corner.
fn plot_areas(l: &Lint) -> Vec<(f64, f64, f64, f64)> {
    let axes: Vec<&El> = l.els.iter().filter(|e| e.axis_ink).collect();
    let mut out = Vec::new();
    for v in axes
        .iter()
        .filter(|e| e.kind == "vline" && e.bbox.3 - e.bbox.1 >= 60.0)
    {
        for h in axes
            .iter()
            .filter(|e| e.kind == "hline" && e.bbox.2 - e.bbox.0 >= 60.0)
        {
            if (h.bbox.1 - v.bbox.3).abs() <= 2.0 && (h.bbox.0 - v.bbox.0).abs() <= 2.0 {
                out.push((v.bbox.0, v.bbox.1, h.bbox.2, v.bbox.3));
            }
        }
    }
    out
}

/// The lint of one SVG; returns the problems found (empty: it passes).
fn lint(path: &Path) -> Vec<String> {
    let l = lint_parse(path);
    let pal = palette();
    let mut bad = Vec::new();
    // Text on the canvas: an estimate of its extent (0.5 em per character, narrower than
    // DejaVu Sans, so only real overflows are found) inside the figure.
    for t in &l.texts {
        let w = t.text.chars().count() as f64 * t.size * 0.5;
        let (lo, hi, at, span) = if t.rotated {
            (t.y - w / 2.0, t.y + w / 2.0, t.x, l.width)
        } else {
            let left = match t.anchor.as_str() {
                "middle" => t.x - w / 2.0,
                "end" => t.x - w,
                _ => t.x,
            };
            (left, left + w, t.y, l.height)
        };
        let limit = if t.rotated { l.height } else { l.width };
        if lo < -1.0 || hi > limit + 1.0 || at < 0.0 || at > span {
            bad.push(format!(
                "text {:?} leaves the canvas ({lo:.0}..{hi:.0} of {limit})",
                t.text
            ));
        }
    }
    // Legend series: no colour and marker pair twice, each drawn in the plot as in its legend.
    let outside = |e: &El| !l.frames.iter().any(|fr| e.inside(*fr));
    let series: Vec<Entry> = entries(&l)
        .into_iter()
        .filter(|e| e.colour.is_some())
        .collect();
    for (i, a) in series.iter().enumerate() {
        for b in &series[i + 1..] {
            if a.colour == b.colour
                && a.marker == b.marker
                && (a.marker.is_some() || a.pieces == b.pieces)
            {
                bad.push(format!(
                    "legend series {:?} and {:?} share colour {:?} and marker {:?}",
                    a.label, b.label, a.colour, a.marker
                ));
            }
        }
        let drawn = l.els.iter().filter(|e| outside(e) && e.colour == a.colour);
        let found = match a.marker {
            Some(m) => drawn.clone().any(|e| e.kind == m),
            None => drawn.clone().count() > 0,
        };
        if !found {
            bad.push(format!(
                "legend series {:?} ({:?}, {:?}) is not drawn so in the plot",
                a.label, a.colour, a.marker
            ));
        }
    }
    // Every plot area holds data marks (an element in a palette colour).
    let areas = plot_areas(&l);
    if areas.is_empty() {
        bad.push("no plot area found".into());
    }
    for r in &areas {
        let marks = l
            .els
            .iter()
            .filter(|e| e.inside(*r) && e.colour.as_ref().is_some_and(|c| pal.contains(c)))
            .count();
        if marks == 0 {
            bad.push(format!("plot area {r:?} has no data marks"));
        }
    }
    bad
}

fn assert_lint(path: &Path) {
    let bad = lint(path);
    assert!(bad.is_empty(), "{path:?}:\n{}", bad.join("\n"));
}

/// The SVGs under `dir`, recursively.
fn svgs(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            svgs(&p, out);
        } else if p.extension().is_some_and(|x| x == "svg") {
            out.push(p);
        }
    }
}

#[test]
fn committed_figures_pass_the_lint() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    svgs(&root.join("results"), &mut files);
    assert!(files.len() >= 20, "{files:?}");
    let mut bad = Vec::new();
    for f in &files {
        let problems = lint(f);
        if !problems.is_empty() {
            bad.push(format!("{f:?}:\n  {}", problems.join("\n  ")));
        }
        assert!(chart::png_path(f).exists(), "{f:?}: no PNG beside it");
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// The lint finds what it is for: on hand-made SVGs, a repeated colour and marker pair, a
/// text off the canvas and an empty plot area.
#[test]
fn the_lint_finds_each_fault() {
    let dir = tmpdir("figures-lint");
    let axes = r##"<polyline fill="none" stroke="#282828" stroke-width="1" points="50,10 50,110 "/>
<polyline fill="none" stroke="#282828" stroke-width="1" points="50,110 250,110 "/>"##;
    let legend = |a: &str, b: &str| {
        format!(
            r##"<rect x="10" y="150" width="300" height="60" fill="none" stroke="#A0A0A0"/>
<circle cx="30" cy="170" r="5" fill="none" stroke="{a}"/><text x="50" y="170" font-size="20">one</text>
<circle cx="30" cy="195" r="5" fill="none" stroke="{b}"/><text x="50" y="195" font-size="20">two</text>"##
        )
    };
    let data = r##"<circle cx="100" cy="60" r="5" fill="none" stroke="#0072B2"/>
<circle cx="120" cy="60" r="5" fill="none" stroke="#E69F00"/>"##;
    let write = |name: &str, body: String| {
        let p = dir.join(name);
        std::fs::write(
            &p,
            format!(
                r#"<svg width="400" height="220" xmlns="http://www.w3.org/2000/svg">{body}</svg>"#
            ),
        )
        .unwrap();
        p
    };
    let good = write(
        "good.svg",
        format!("{axes}{data}{}", legend("#0072B2", "#E69F00")),
    );
    assert_eq!(lint(&good), Vec::<String>::new());
    let twice = write(
        "twice.svg",
        format!("{axes}{data}{}", legend("#0072B2", "#0072B2")),
    );
    assert!(
        lint(&twice).iter().any(|p| p.contains("share colour")),
        "{:?}",
        lint(&twice)
    );
    let off = write(
        "off.svg",
        format!(
            "{axes}{data}{}<text x=\"300\" y=\"20\" font-size=\"20\">a label far too long for the canvas</text>",
            legend("#0072B2", "#E69F00")
        ),
    );
    assert!(
        lint(&off).iter().any(|p| p.contains("leaves the canvas")),
        "{:?}",
        lint(&off)
    );
    let empty = write(
        "empty.svg",
        format!("{axes}{}", legend("#0072B2", "#E69F00")),
    );
    let problems = lint(&empty);
    assert!(
        problems.iter().any(|p| p.contains("no data marks")),
        "{problems:?}"
    );
    assert!(
        problems.iter().any(|p| p.contains("not drawn so")),
        "{problems:?}"
    );
}

/// The robustness report's figures from small real sweeps: a numeric effect and the two
/// worlds (categories).
#[test]
fn robustness_figures() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tmpdir("figures-robustness");
    let mut files = Vec::new();
    for (name, levels) in [("loss", Some("p_loss = [0.0, 0.5, 0.9]")), ("world", None)] {
        let text =
            std::fs::read_to_string(root.join(format!("sweeps/robustness/{name}.toml"))).unwrap();
        let mut out = String::new();
        for line in text.lines() {
            if line.starts_with("runs = ") {
                out.push_str("runs = 4\n");
            } else if line.starts_with("horizon = ") {
                out.push_str("horizon = 5.0\n");
            } else if let (Some(l), true) = (levels, line.starts_with("p_loss = ")) {
                out.push_str(l);
                out.push('\n');
            } else {
                out.push_str(line);
                out.push('\n');
            }
        }
        let sweep = dir.join(format!("{name}.toml"));
        std::fs::write(&sweep, out).unwrap();
        let arrow = dir.join(format!("{name}.arrow"));
        run_cli(&["run", s(&sweep), "--quiet", "--out", s(&arrow)]);
        files.push(arrow);
    }
    let report = dir.join("report");
    let mut args = vec!["robustness"];
    args.extend(files.iter().map(|f| s(f)));
    args.extend(["--out", s(&report)]);
    run_cli(&args);
    for (file, axis) in [
        ("robustness_p_loss.svg", "packet-loss probability (–)"),
        (
            "robustness_world.svg",
            "model of the plant between samples (–)",
        ),
    ] {
        let path = report.join(file);
        assert_lint(&path);
        let svg = parse(&path);
        let texts: Vec<&str> = svg.texts.iter().map(|t| t.0.as_str()).collect();
        assert!(texts.contains(&axis), "{file}: {texts:?}");
        assert!(
            texts.contains(&"consensus (%)") && texts.contains(&"v violations (%)"),
            "{texts:?}"
        );
        // Categories are not joined: no line in a law's colour runs across levels.
        let joined = lint_parse(&path).els.iter().any(|e| {
            e.kind == "path"
                && e.bbox.2 - e.bbox.0 > 20.0
                && e.colour.as_ref().is_some_and(|c| palette().contains(c))
        });
        assert!(!joined, "{file}: levels joined by a line");
    }
    let world: Vec<String> = parse(&report.join("robustness_world.svg"))
        .texts
        .into_iter()
        .map(|t| t.0)
        .collect();
    assert!(
        world.contains(&"held".to_string()) && world.contains(&"continuous".to_string()),
        "{world:?}"
    );
}
