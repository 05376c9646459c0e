//! `report`: through the real binary on small sweeps, every figure is written, parses as XML,
//! carries its axis labels, and the page states the sweep, seed and commit and shows every
//! figure; on hand-made tables, the report survives nulls, NaN, infinities, zeros, one
//! variant and no rows; and the statistics the figures draw are checked on hand-made samples.

mod common;
use common::{bin, data, run_cli, s, tmpdir};

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use consensus_mc::analysis::figures::{BoxStats, ecdf};
use consensus_mc::analysis::report::{self, ReportError};
use consensus_mc::store::table::{Col, Table};

const FIGURES: [&str; 4] = [
    "consensus_time_km.svg",
    "peak_velocity.svg",
    "chattering.svg",
    "consensus_vs_connectivity.svg",
];

/// Runs `sweep` and reports on it; returns the results file and the report folder.
fn sweep_and_report(sweep: &str, tag: &str) -> (PathBuf, PathBuf) {
    sweep_and_report_at(sweep, tag, None)
}

/// [`sweep_and_report`] with the sweep's horizon replaced by `horizon` (s), so that its runs
/// have time to converge.
fn sweep_and_report_at(sweep: &str, tag: &str, horizon: Option<f64>) -> (PathBuf, PathBuf) {
    let dir = tmpdir(&format!("report-{tag}"));
    let arrow = dir.join(format!("{tag}.arrow"));
    let out = dir.join("report");
    let file = match horizon {
        None => data(sweep),
        Some(h) => {
            let text = std::fs::read_to_string(data(sweep)).unwrap();
            let f = dir.join(sweep);
            std::fs::write(
                &f,
                text.replace("horizon = 4.0", &format!("horizon = {h:?}")),
            )
            .unwrap();
            f
        }
    };
    run_cli(&["run", s(&file), "--quiet", "--out", s(&arrow)]);
    let o = run_cli(&["report", s(&arrow), "--out", s(&out)]);
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(
        msg.contains("README.md"),
        "report says where it wrote: {msg}"
    );
    (arrow, out)
}

/// The text of every `<text>` element of an SVG, after checking that it parses as XML with
/// an `<svg>` root of the expected size.
fn svg_text(path: &Path) -> String {
    let bytes = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    assert!(
        bytes.len() > 3_000 && bytes.len() < 2_000_000,
        "{path:?}: {} bytes",
        bytes.len()
    );
    let doc = roxmltree::Document::parse(&bytes).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg", "{path:?}");
    let width: f64 = root.attribute("width").unwrap().parse().unwrap();
    let height: f64 = root.attribute("height").unwrap().parse().unwrap();
    assert_eq!(
        width,
        consensus_mc::analysis::chart::WIDTH as f64,
        "{path:?}"
    );
    assert!(
        (300.0..=1600.0).contains(&height),
        "{path:?}: height {height}"
    );
    let texts: Vec<&str> = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text())
        .collect();
    assert!(
        texts.len() >= 8,
        "{path:?}: only {} text elements",
        texts.len()
    );
    texts.join("\n")
}

fn assert_page(out: &Path, arrow: &Path, sweep_name: &str, seed: &str, figures: &[&str]) {
    let t = Table::read(arrow).unwrap();
    let page = std::fs::read_to_string(out.join("README.md")).unwrap();
    let commit = &t.metadata["consensus_mc.commit"];
    for needle in [
        format!("`{sweep_name}`"),
        format!("| seed | `{seed}` |"),
        format!("| commit | `{commit}` |"),
        "## Summary per variant".to_string(),
        "## Against the baseline".to_string(),
    ] {
        assert!(page.contains(&needle), "README lacks {needle:?}:\n{page}");
    }
    for f in figures {
        assert!(page.contains(&format!("]({f})")), "README lacks figure {f}");
    }
    let variants: Vec<String> = t
        .str("variant")
        .unwrap()
        .iter()
        .flatten()
        .cloned()
        .collect();
    for v in &variants {
        assert!(
            page.contains(&format!("| `{v}` |")),
            "README lacks variant {v}"
        );
    }
}

#[test]
fn report_of_tiny_writes_every_figure() {
    let (arrow, out) = sweep_and_report_at("tiny.toml", "tiny", Some(40.0));
    for f in FIGURES {
        let text = svg_text(&out.join(f));
        let expect: &[&str] = match f {
            "consensus_time_km.svg" => &[
                "consensus time t (s)",
                "S(t), runs left (–)",
                "tanh",
                "S = 0.5",
            ],
            "peak_velocity.svg" => &["(v − v_r)/Δ", "bounds v_min, v_max", "rho_layer"],
            "chattering.svg" => &["(1/s, log scale)", "median", "filtered_k_random"],
            _ => &["algebraic connectivity", "consensus time (s)"],
        };
        for e in expect {
            assert!(text.contains(e), "{f} lacks {e:?}:\n{text}");
        }
    }
    // tiny.toml has a single boundary-layer width: no width figure.
    assert!(!out.join("boundary_layer.svg").exists());
    // Censored statistics with their intervals, and the table by connectivity bins.
    let page = std::fs::read_to_string(out.join("README.md")).unwrap();
    for needle in [
        "KM median ct (s) (95 % CI)",
        "RMST ± SE (s)",
        "Wilson score",
        "Brookmeyer–Crowley",
        "ΔRMST 95 % CI (s)",
        "sign test p (Holm)",
        "Δ consensus rate (95 % CI)",
        "McNemar p (Holm)",
        "## Consensus time by algebraic connectivity",
        "algebraic_connectivity in [",
    ] {
        assert!(page.contains(needle), "README lacks {needle:?}");
    }
    assert_page(&out, &arrow, "tiny", "11", &FIGURES);
}

/// No figure is drawn from no data: in 4 s no run of tiny.toml converges, so neither the
/// Kaplan–Meier figure nor consensus time against connectivity is drawn (not even an older
/// file is left), and the page says why.
#[test]
fn report_without_a_converged_run_draws_no_consensus_figure() {
    let (_, out) = sweep_and_report("tiny.toml", "tiny-4s");
    let page = std::fs::read_to_string(out.join("README.md")).unwrap();
    for f in ["consensus_time_km", "consensus_vs_connectivity"] {
        assert!(!out.join(format!("{f}.svg")).exists(), "{f}");
        assert!(!out.join(format!("{f}.png")).exists(), "{f}");
        assert!(
            page.contains(&format!("(No file `{f}.svg` is written.)")),
            "{page}"
        );
    }
    assert!(
        page.contains("Not drawn: no run reached consensus (0 of 60"),
        "{page}"
    );
    for f in ["peak_velocity.svg", "chattering.svg"] {
        svg_text(&out.join(f));
    }
}

#[test]
fn report_of_several_layer_widths_draws_the_width_figure() {
    let (arrow, out) = sweep_and_report_at("layer_widths.toml", "widths", Some(40.0));
    let mut all = FIGURES.to_vec();
    all.push("boundary_layer.svg");
    for f in &all {
        svg_text(&out.join(f));
    }
    let text = svg_text(&out.join("boundary_layer.svg"));
    for e in [
        "layer width φ",
        "chattering (1/s)",
        "disagreement D(T)",
        "0.01",
        "reference tanh with sgn",
    ] {
        assert!(text.contains(e), "boundary_layer.svg lacks {e:?}:\n{text}");
    }
    assert_page(&out, &arrow, "layer_widths", "11", &all);
}

#[test]
fn unknown_baseline_is_bad_input() {
    let dir = tmpdir("baseline");
    let arrow = dir.join("tiny.arrow");
    run_cli(&["run", s(&data("tiny.toml")), "--quiet", "--out", s(&arrow)]);
    let o = bin()
        .args(["report", s(&arrow), "--out", s(&dir.join("r"))])
        .args(["--baseline", "nope"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(msg.contains("nope") && msg.contains("rho_layer"), "{msg}");
    // A named baseline that exists is used.
    let t = Table::read(&arrow).unwrap();
    let r = report::write_report(&t, &dir.join("r2"), Some("rho_layer")).unwrap();
    assert_eq!(r.baseline.as_deref(), Some("rho_layer"));
    let page = std::fs::read_to_string(&r.readme).unwrap();
    assert!(page.contains("baseline `rho_layer`"));
    assert!(matches!(
        report::write_report(&t, &dir.join("r3"), Some("nope")),
        Err(ReportError::UnknownBaseline { .. })
    ));
}

/// A results-like table with every column the report reads, from per-row values.
struct Row {
    variant: &'static str,
    switching: &'static str,
    phi: Option<f64>,
    ct: Option<f64>,
    v_lo: Option<f64>,
    v_hi: Option<f64>,
    chat: Option<f64>,
    lam: Option<f64>,
    dis: Option<f64>,
}

fn table(rows: &[Row]) -> Table {
    let n = rows.len();
    let mut c: BTreeMap<String, Col> = BTreeMap::new();
    let f = |v: Vec<Option<f64>>| Col::F64(v);
    let st = |v: Vec<&str>| Col::Str(v.into_iter().map(|s| Some(s.to_string())).collect());
    c.insert("run".into(), Col::U64((0..n as u64).map(Some).collect()));
    c.insert(
        "variant".into(),
        st(rows.iter().map(|r| r.variant).collect()),
    );
    c.insert("law".into(), st(vec!["paper"; n]));
    c.insert("reference".into(), st(vec!["tanh"; n]));
    c.insert(
        "switching".into(),
        st(rows.iter().map(|r| r.switching).collect()),
    );
    c.insert(
        "switching_phi".into(),
        f(rows.iter().map(|r| r.phi).collect()),
    );
    c.insert(
        "outcome".into(),
        st(rows
            .iter()
            .map(|r| {
                if r.ct.is_some() {
                    "converged"
                } else {
                    "not_converged"
                }
            })
            .collect()),
    );
    c.insert(
        "consensus_time".into(),
        f(rows.iter().map(|r| r.ct).collect()),
    );
    c.insert("v_lo".into(), f(rows.iter().map(|r| r.v_lo).collect()));
    c.insert("v_hi".into(), f(rows.iter().map(|r| r.v_hi).collect()));
    c.insert("v_min".into(), f(vec![Some(-1.0); n]));
    c.insert("v_max".into(), f(vec![Some(1.0); n]));
    c.insert("allowance".into(), f(vec![Some(0.01); n]));
    c.insert("v_excess".into(), f(vec![Some(0.0); n]));
    c.insert("u_excess".into(), f(vec![Some(0.0); n]));
    c.insert(
        "chattering".into(),
        f(rows.iter().map(|r| r.chat).collect()),
    );
    c.insert(
        "switch_rate".into(),
        f(rows.iter().map(|r| r.chat).collect()),
    );
    c.insert(
        "algebraic_connectivity".into(),
        f(rows.iter().map(|r| r.lam).collect()),
    );
    c.insert(
        "final_disagreement".into(),
        f(rows.iter().map(|r| r.dis).collect()),
    );
    c.insert("control_energy".into(), f(vec![Some(1.0); n]));
    c.insert("sliding_time".into(), f(vec![None; n]));
    c.insert("fixed_time_bound".into(), f(vec![None; n]));
    c.insert("conditions_hold".into(), Col::Bool(vec![None; n]));
    Table {
        path: "hand.arrow".into(),
        rows: n,
        columns: c,
        metadata: BTreeMap::new(),
    }
}

#[test]
fn report_survives_nulls_nan_zeros_one_variant_and_no_rows() {
    let nasty = |variant, switching, phi| Row {
        variant,
        switching,
        phi,
        ct: Some(f64::NAN),
        v_lo: Some(f64::NEG_INFINITY),
        v_hi: None,
        chat: Some(0.0),
        lam: Some(f64::INFINITY),
        dis: None,
    };
    let ok = |variant, switching, phi, k: f64| Row {
        variant,
        switching,
        phi,
        ct: Some(1.0 + k),
        v_lo: Some(-0.9 + 0.01 * k),
        v_hi: Some(0.95 + 5.0 * k), // far beyond the axis limit for k >= 1
        chat: Some(10f64.powf(k)),
        lam: Some(0.1 * (1.0 + k)),
        dis: Some(1e-3 * (1.0 + k)),
    };
    let cases: Vec<(&str, Vec<Row>, usize)> = vec![
        // No converged run: neither consensus-time figure is drawn (the page says why).
        ("none", vec![], 2),
        ("one-nasty", vec![nasty("a", "sign", None)], 2),
        (
            "one-variant",
            vec![
                ok("a", "sign", None, 0.0),
                nasty("a", "sign", None),
                ok("a", "sign", None, 2.0),
            ],
            // Two runs with a spectrum: no connectivity bin of 5 runs, so no median to draw.
            3,
        ),
        (
            "widths",
            vec![
                ok("s", "sign", None, 0.0),
                ok("w1", "boundary_layer", Some(0.01), 0.5),
                nasty("w1", "boundary_layer", Some(0.01)),
                ok("w2", "boundary_layer", Some(0.1), 1.0),
                nasty("w3", "boundary_layer", Some(f64::NAN)),
                nasty("w4", "boundary_layer", None),
            ],
            // As above: no connectivity bin of 5 runs.
            4,
        ),
    ];
    for (tag, rows, figures) in cases {
        let t = table(&rows);
        let out = tmpdir(&format!("hand-{tag}"));
        let r = report::write_report(&t, &out, None).unwrap_or_else(|e| panic!("{tag}: {e}"));
        assert_eq!(r.figures.len(), figures, "{tag}");
        for f in &r.figures {
            let text = std::fs::read_to_string(f).unwrap();
            roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{tag} {f:?}: {e}"));
            for bad in ["NaN", "\"inf", "-inf"] {
                assert!(!text.contains(bad), "{tag} {f:?} contains {bad}");
            }
        }
        let page = std::fs::read_to_string(&r.readme).unwrap();
        assert!(page.contains("| sweep | `unknown` |"), "{tag}");
    }
}

#[test]
fn ecdf_counts_every_run_and_merges_ties() {
    // Four converged runs of five (one NaN, one missing): steps at 1, 2 (twice) and 3.
    let e = ecdf(&[3.0, 1.0, 2.0, f64::NAN, 2.0], 5);
    assert_eq!(e, vec![(1.0, 0.2), (2.0, 0.6), (3.0, 0.8)]);
    assert!(ecdf(&[], 3).is_empty());
    // `total` below the sample size cannot push a share above 1.
    assert_eq!(ecdf(&[1.0, 1.0], 1), vec![(1.0, 1.0)]);
}

#[test]
fn box_statistics_of_a_hand_made_sample() {
    // 1..=9 and one outlier 100: type-7 quartiles 3.25 and 7.75, IQR 4.5, upper fence 14.5.
    let mut xs: Vec<f64> = (1..=9).map(f64::from).collect();
    xs.push(100.0);
    xs.push(f64::INFINITY); // ignored
    let b = BoxStats::of(&xs).unwrap();
    assert_eq!(b.n, 10);
    assert!((b.q1 - 3.25).abs() < 1e-12, "{b:?}");
    assert!((b.median - 5.5).abs() < 1e-12, "{b:?}");
    assert!((b.q3 - 7.75).abs() < 1e-12, "{b:?}");
    assert_eq!(
        (b.lo, b.hi),
        (1.0, 9.0),
        "whiskers stop at the last value inside the fences"
    );
    let one = BoxStats::of(&[2.0]).unwrap();
    assert_eq!(
        (one.lo, one.q1, one.median, one.q3, one.hi),
        (2.0, 2.0, 2.0, 2.0, 2.0)
    );
    assert!(BoxStats::of(&[f64::NAN]).is_none());
    let l = b.map(f64::log10);
    assert!((l.hi - 9f64.log10()).abs() < 1e-12);
}
