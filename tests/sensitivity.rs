//! `consensus-mc sensitivity` (docs/sensitivity.md): the estimators on the Ishigami function
//! against its closed-form indices, the Saltelli design's structure, the study end to end
//! through the binary (files, JSON, the same indices for any thread count, `--resume`), the
//! zipped grid of `run`, and bad `[sensitivity]` input as errors naming the file and key.
//! The agreement with `scipy.stats.sobol_indices` on the same evaluations is
//! tests/python/test_sensitivity.py (run by .ci/run).

use std::path::{Path, PathBuf};
use std::process::Command;

use consensus_mc::analysis::sensitivity::{Evaluations, bootstrap, indices, ishigami};
use consensus_mc::studies::sensitivity::{self, evaluations, saltelli_rows, sobol_matrices};

const PI: f64 = std::f64::consts::PI;
/// Ishigami (a = 7, b = 0.1): S = (0.3139, 0.4424, 0), ST = (0.5576, 0.4424, 0.2437).
const S1: [f64; 3] = [0.3139, 0.4424, 0.0];
const ST: [f64; 3] = [0.5576, 0.4424, 0.2437];

fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/release/consensus-mc")
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn ishigami_design(n: usize, seed: u64) -> Evaluations {
    let (a, b) = sobol_matrices(n, 3, seed);
    let y: Vec<f64> = saltelli_rows(&a, &b)
        .iter()
        .map(|u| ishigami(&u.iter().map(|&u| -PI + 2.0 * PI * u).collect::<Vec<_>>()))
        .collect();
    evaluations(&y, n, 3)
}

#[test]
fn the_estimators_give_the_ishigami_indices() {
    let e = ishigami_design(1 << 14, 1);
    let s = indices(&e);
    for i in 0..3 {
        assert!(
            (s.first[i] - S1[i]).abs() < 0.01,
            "S1[{i}] = {} vs {}",
            s.first[i],
            S1[i]
        );
        assert!(
            (s.total[i] - ST[i]).abs() < 0.01,
            "ST[{i}] = {} vs {}",
            s.total[i],
            ST[i]
        );
    }
    // Var f = a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2 = 13.8446.
    assert!((s.variance - 13.8446).abs() < 0.2, "V = {}", s.variance);
}

#[test]
fn the_bootstrap_intervals_cover_the_ishigami_indices() {
    let e = ishigami_design(1 << 11, 3);
    let (first, total) = bootstrap(&e, 300, 5).expect("intervals");
    for i in 0..3 {
        assert!(
            first[i].lo <= S1[i] + 0.005 && S1[i] - 0.005 <= first[i].hi,
            "S1[{i}] {:?}",
            first[i]
        );
        assert!(
            total[i].lo <= ST[i] && ST[i] <= total[i].hi,
            "ST[{i}] {:?}",
            total[i]
        );
        assert!(first[i].hi - first[i].lo < 0.2 && total[i].hi - total[i].lo < 0.2);
    }
    // Seeded: the same intervals again.
    assert_eq!(bootstrap(&e, 300, 5), Some((first, total)));
}

#[test]
fn a_constant_output_has_null_indices_and_the_design_has_its_structure() {
    let e = Evaluations {
        f_a: vec![2.0; 4],
        f_b: vec![2.0; 4],
        f_ab: vec![vec![2.0; 4]; 2],
    };
    let s = indices(&e);
    assert_eq!(
        (s.first, s.total, s.variance),
        (vec![0.0; 2], vec![0.0; 2], 0.0)
    );
    // No base row at all: no index (NaN), not a null one.
    let s = indices(&e.subset(&[]));
    assert!(s.first.iter().chain(&s.total).all(|x| x.is_nan()) && s.variance.is_nan());
    let (a, b) = sobol_matrices(8, 2, 9);
    let rows = saltelli_rows(&a, &b);
    assert_eq!(rows.len(), 8 * 4);
    for j in 0..8 {
        assert_eq!(rows[j], a[j]);
        assert_eq!(rows[8 + j], b[j]);
        assert_eq!(rows[16 + j], vec![b[j][0], a[j][1]]);
        assert_eq!(rows[24 + j], vec![a[j][0], b[j][1]]);
        assert!(a[j].iter().chain(&b[j]).all(|&u| (0.0..1.0).contains(&u)));
    }
    // A Sobol' sequence is balanced: each half of [0, 1) holds half the points of a
    // dimension.
    assert_eq!(a.iter().filter(|r| r[0] < 0.5).count(), 4);
    assert_ne!(sobol_matrices(8, 2, 10).0, a, "the seed scrambles");
}

fn run_cli(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(bin())
        .args(args)
        .current_dir(root())
        .output()
        .expect("run the binary (cargo build --release first)");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cmc-sensitivity-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn the_quick_study_runs_end_to_end_and_its_indices_do_not_depend_on_threads() {
    let quick = root().join("sweeps/sensitivity_quick.toml");
    let plan = sensitivity::plan(&quick).expect("the quick sweep reads");
    let (n, d) = (plan.samples, plan.factors.len());
    let dir = tmp("quick");
    let one = dir.join("one");
    let (code, md, err) = run_cli(&[
        "sensitivity",
        quick.to_str().unwrap(),
        "--out",
        one.to_str().unwrap(),
        "--quiet",
        "--threads",
        "1",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        md.contains("| factor | range | S1 | S1 95 % CI | ST | ST 95 % CI |"),
        "{md}"
    );
    assert_eq!(
        md,
        std::fs::read_to_string(one.join("sensitivity.md")).unwrap()
    );
    let t = consensus_mc::store::table::Table::read(&one.join("design.arrow")).unwrap();
    assert_eq!(
        t.rows,
        n * (d + 2) * plan.replicates * plan.sweep.variants.len()
    );
    assert!(t.metadata.contains_key(sensitivity::SENSITIVITY_KEY));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(one.join("sensitivity.json")).unwrap())
            .unwrap();
    assert_eq!(json["design_points"], n * (d + 2));
    let outputs = json["outputs"].as_array().unwrap();
    assert_eq!(outputs.len(), 2 * plan.sweep.variants.len());
    for o in outputs {
        assert_eq!(o["indices"].as_array().unwrap().len(), d);
        assert_eq!(o["evaluations"]["f_ab"].as_array().unwrap().len(), d);
        assert_eq!(o["evaluations"]["f_a"].as_array().unwrap().len(), n);
        for f in o["indices"].as_array().unwrap() {
            let (s1, lo, hi) = (&f["s1"], &f["s1_ci"]["lo"], &f["s1_ci"]["hi"]);
            assert!(s1.is_number() && lo.as_f64() <= hi.as_f64(), "{f}");
        }
    }
    // Two threads: the same file, the same indices.
    let two = dir.join("two");
    let (code, md2, err) = run_cli(&[
        "sensitivity",
        quick.to_str().unwrap(),
        "--out",
        two.to_str().unwrap(),
        "--quiet",
        "--threads",
        "2",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        std::fs::read(one.join("sensitivity.json")).unwrap(),
        std::fs::read(two.join("sensitivity.json")).unwrap()
    );
    assert_eq!(md, md2);
    // --resume keeps the complete design file and computes the same indices again; a second
    // run without it refuses to overwrite.
    let (code, md3, err) = run_cli(&[
        "sensitivity",
        quick.to_str().unwrap(),
        "--out",
        one.to_str().unwrap(),
        "--quiet",
        "--resume",
    ]);
    assert_eq!((code, md3), (0, md), "{err}");
    let (code, _, err) = run_cli(&[
        "sensitivity",
        quick.to_str().unwrap(),
        "--out",
        one.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 2, "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// The quick sweep with its `[sensitivity]` section replaced.
fn with_section(section: &str) -> String {
    let text = std::fs::read_to_string(root().join("sweeps/sensitivity_quick.toml")).unwrap();
    let start = text.find("[sensitivity]").unwrap();
    let end = text.find("[plant]").unwrap();
    format!("{}{section}\n\n{}", &text[..start], &text[end..])
}

fn plan_error(text: &str) -> String {
    sensitivity::plan_text(text, Path::new("bad.toml"))
        .map(|_| ())
        .expect_err("refused")
        .to_string()
}

#[test]
fn bad_sensitivity_input_names_the_file_key_and_reason() {
    let cases: [(&str, &str, &str); 9] = [
        (
            "[sensitivity]\nsamples = 6\n[sensitivity.factors]\n\"design.k\" = { uniform = [0.3, 1.0] }",
            "sensitivity.samples",
            "power of two",
        ),
        (
            "[sensitivity]\nsamples = 8\n[sensitivity.factors]\n\"step\" = { uniform = [1e-3, 2e-3] }",
            "sensitivity.factors.\"step\"",
            "whole sweep",
        ),
        (
            "[sensitivity]\nsamples = 8\n[sensitivity.factors]\n\"horizon\" = { uniform = [10, 20] }",
            "sensitivity.factors.\"horizon\"",
            "whole sweep",
        ),
        (
            "[sensitivity]\nsamples = 8\n[sensitivity.factors]\n\"design.k\" = { log_uniform = [0.3, 1.0] }",
            "sensitivity.factors.\"design.k\"",
            "uniform = [lo, hi]",
        ),
        (
            "[sensitivity]\nsamples = 8\n[sensitivity.factors]\n\"design.k\" = { uniform = [1.0, 0.3] }",
            "sensitivity.factors.\"design.k\"",
            "lo < hi",
        ),
        (
            "[sensitivity]\nsamples = 8\n[sensitivity.factors]\n\"graph.n\" = { uniform = [4.5, 8] }",
            "sensitivity.factors.\"graph.n\"",
            "whole numbers",
        ),
        (
            "[sensitivity]\nsamples = 8\n[sensitivity.factors]\n\"graph.q\" = { uniform = [0.2, 0.6] }",
            "sensitivity.factors.\"graph.q\"",
            "unknown field",
        ),
        (
            "[sensitivity]\nsamples = 8\n[sensitivity.factors]\n\"design.alpha\" = { uniform = [0.5, 1.5] }",
            "sensitivity.factors.\"design.alpha\"",
            "[0.5, 1.5]",
        ),
        (
            "[sensitivity]\nsamples = 8\nbootstrap = 0\n[sensitivity.factors]\n\"design.k\" = { uniform = [0.3, 1.0] }",
            "sensitivity.bootstrap",
            "at least 1",
        ),
    ];
    for (section, key, reason) in cases {
        let msg = plan_error(&with_section(section));
        assert!(
            msg.starts_with("bad.toml") && msg.contains(key) && msg.contains(reason),
            "{section}: {msg}"
        );
    }
    // A key path may be written unquoted (nested tables): the same factors, in the same
    // (alphabetical) order.
    let quoted = "[sensitivity]\nsamples = 8\n[sensitivity.factors]\n\"graph.p\" = { uniform = [0.2, 0.6] }\n\"design.k\" = { uniform = [0.3, 1.0] }";
    let bare = "[sensitivity]\nsamples = 8\n[sensitivity.factors]\ngraph.p = { uniform = [0.2, 0.6] }\ndesign.k = { uniform = [0.3, 1.0] }";
    let plan = |t: &str| sensitivity::plan_text(&with_section(t), Path::new("q.toml")).unwrap();
    let (q, b) = (plan(quoted), plan(bare));
    assert_eq!(q.factors, b.factors);
    assert_eq!(q.factors[0].key, "design.k");
    assert_eq!(q.points, b.points);
    let msg = plan_error(&with_section(""));
    assert!(
        msg.contains("sensitivity: ") && msg.contains("[sensitivity] section"),
        "{msg}"
    );
    // A key already a grid axis.
    let text = with_section(
        "[sensitivity]\nsamples = 8\n[sensitivity.factors]\n\"design.k\" = { uniform = [0.3, 1.0] }",
    )
    .replace("p = 0.3", "p = [0.3, 0.4]");
    let msg = plan_error(&text);
    assert!(
        msg.contains("graph.p") && msg.contains("grid axis"),
        "{msg}"
    );
    // Through the binary: exit 2 with the message.
    let dir = tmp("bad");
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        with_section(
            "[sensitivity]\nsamples = 8\n[sensitivity.factors]\n\"step\" = { uniform = [1e-3, 2e-3] }",
        ),
    )
    .unwrap();
    let (code, _, err) = run_cli(&[
        "sensitivity",
        bad.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("bad.toml") && err.contains("\"step\""),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_list_of_consensus_tolerances_is_a_grid_axis_and_a_drawn_one_is_refused() {
    let base = std::fs::read_to_string(root().join("sweeps/sensitivity_quick.toml")).unwrap();
    let start = base.find("[sensitivity]").unwrap();
    let end = base.find("[plant]").unwrap();
    let plain = format!("{}{}", &base[..start], &base[end..]);
    let with = |eps: &str| {
        plain.replace(
            "[plant]",
            &format!("[tolerances]\nconsensus = {eps}\n\n[plant]"),
        )
    };
    let s =
        consensus_mc::sweep::Sweep::parse(&with("[0.001, 0.1]"), Path::new("eps.toml")).unwrap();
    assert_eq!(s.grid_points(), 2);
    let eps: Vec<f64> = (0..s.total_runs())
        .map(|r| s.scenario_of(r, None).unwrap().tolerances.consensus)
        .collect();
    assert_eq!(eps, vec![0.001, 0.1]);
    // A fixed value is every run's; none gives the default.
    let s = consensus_mc::sweep::Sweep::parse(&with("0.02"), Path::new("eps.toml")).unwrap();
    assert_eq!(s.scenario_of(0, None).unwrap().tolerances.consensus, 0.02);
    let s = consensus_mc::sweep::Sweep::parse(&plain, Path::new("eps.toml")).unwrap();
    assert_eq!(s.scenario_of(0, None).unwrap().tolerances.consensus, 1e-2);
    for (eps, reason) in [
        ("{ uniform = [0.001, 0.1] }", "not a distribution"),
        ("[0.01, 0.0]", "> 0"),
        ("-1.0", "> 0"),
    ] {
        let msg = consensus_mc::sweep::Sweep::parse(&with(eps), Path::new("eps.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("eps.toml")
                && msg.contains("tolerances.consensus")
                && msg.contains(reason),
            "{eps}: {msg}"
        );
    }
}

#[test]
fn a_zipped_grid_reads_the_lists_side_by_side() {
    let base = std::fs::read_to_string(root().join("sweeps/sensitivity_quick.toml")).unwrap();
    let start = base.find("[sensitivity]").unwrap();
    let end = base.find("[plant]").unwrap();
    let text = format!("grid = \"zip\"\n{}{}", &base[..start], &base[end..])
        .replace("p = 0.3", "p = [0.3, 0.4, 0.5]")
        .replace("n = 6", "n = [4, 5, 6]");
    let s = consensus_mc::sweep::Sweep::parse(&text, Path::new("zip.toml")).unwrap();
    assert_eq!(s.grid_points(), 3);
    assert_eq!(s.coords(2), vec![2, 2]);
    let product = text.replace("grid = \"zip\"\n", "");
    let p = consensus_mc::sweep::Sweep::parse(&product, Path::new("zip.toml")).unwrap();
    assert_eq!(p.grid_points(), 9);
    let uneven = text.replace("n = [4, 5, 6]", "n = [4, 5]");
    let msg = consensus_mc::sweep::Sweep::parse(&uneven, Path::new("zip.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("zip.toml") && msg.contains("side by side"),
        "{msg}"
    );
}
