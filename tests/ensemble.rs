//! `consensus-mc ensemble` (issue 33): the quantile sketch against exact quantiles, the
//! summaries of a small sweep against its results file, the same bytes for any thread count,
//! and bad input.

mod common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use common::{bin, data, run_cli, s, tmpdir};
use consensus_mc::analysis::sketch::Sketch;
use consensus_mc::store::table::Table;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The order statistic the sketch promises to approximate: 0-based rank `floor(q (n - 1))`.
fn exact(sorted: &[f64], q: f64) -> f64 {
    sorted[(q * (sorted.len() - 1) as f64).floor() as usize]
}

/// Checks every quantile of `sk` (with at most `max_buckets` buckets) against the exact one
/// of `values`: within the relative accuracy for values less than `max_buckets - 2` buckets
/// below the largest, and at most that far below it otherwise (the collapsed low end).
fn assert_within(sk: &Sketch, values: &[f64], max_buckets: i32, case: &str) {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let alpha = sk.alpha();
    let gamma = (1.0 + alpha) / (1.0 - alpha);
    let floor = sorted[sorted.len() - 1] / gamma.powi(max_buckets - 2);
    for k in 0..=100 {
        let q = k as f64 / 100.0;
        let (got, want) = (sk.quantile(q).unwrap(), exact(&sorted, q));
        if want == 0.0 || want > floor {
            assert!(
                (got - want).abs() <= alpha * want * (1.0 + 1e-9),
                "{case}: q = {q}: sketch {got}, exact {want} (n = {})",
                values.len()
            );
        } else {
            assert!(
                got <= floor * gamma,
                "{case}: q = {q}: collapsed {got} above {floor}"
            );
        }
    }
}

/// Values of one random case: log-uniform over up to 30 decades (beyond the 17.8 decades of
/// 2048 buckets, so the collapse is exercised too), some exact zeros, and sometimes only a
/// few distinct values (ties).
fn draw(rng: &mut ChaCha8Rng) -> Vec<f64> {
    let n = rng.random_range(1..1500);
    let (lo, hi) = (rng.random_range(-15.0..3.0), rng.random_range(3.0..15.0));
    let zeros = rng.random_range(0.0..0.3);
    let distinct: Vec<f64> = (0..rng.random_range(1..6))
        .map(|_| 10f64.powf(rng.random_range(lo..hi)))
        .collect();
    let ties = rng.random_bool(0.25);
    (0..n)
        .map(|_| {
            if rng.random_bool(zeros) {
                0.0
            } else if ties {
                distinct[rng.random_range(0..distinct.len())]
            } else {
                10f64.powf(rng.random_range(lo..hi))
            }
        })
        .collect()
}

/// The property: on 300 random cases every quantile (levels 0 to 1 by 0.01) is within the
/// stated relative accuracy (1 %) of the exact order statistic (within the sketch's span
/// below its largest value), and a sketch built from the
/// values split in three parts, each in shuffled order, and merged is the same sketch.
#[test]
fn sketch_quantiles_are_within_one_percent_of_the_exact_ones_and_merging_changes_nothing() {
    let mut rng = ChaCha8Rng::seed_from_u64(33);
    for case in 0..300 {
        let values = draw(&mut rng);
        let mut whole = Sketch::new();
        for v in &values {
            assert!(whole.add(*v));
        }
        assert_eq!(whole.count(), values.len() as u64);
        assert!(whole.buckets() <= Sketch::MAX_BUCKETS);
        assert_within(
            &whole,
            &values,
            Sketch::MAX_BUCKETS as i32,
            &format!("case {case}"),
        );

        let mut parts = [Sketch::new(), Sketch::new(), Sketch::new()];
        let mut order: Vec<usize> = (0..values.len()).collect();
        for i in (1..order.len()).rev() {
            order.swap(i, rng.random_range(0..=i));
        }
        for i in order {
            parts[rng.random_range(0..3)].add(values[i]);
        }
        let [a, b, c] = parts;
        let mut merged = c;
        merged.merge(&a);
        merged.merge(&b);
        assert_eq!(
            merged, whole,
            "case {case}: merged parts differ from the whole"
        );
    }
}

/// With few buckets the lowest collapse; the result still does not depend on the order, and
/// the quantiles within `max_buckets` buckets of the largest keep their accuracy.
#[test]
fn a_collapsed_sketch_is_order_independent_and_accurate_near_its_maximum() {
    let mut rng = ChaCha8Rng::seed_from_u64(34);
    let values: Vec<f64> = (0..2000)
        .map(|_| 10f64.powf(rng.random_range(-20.0..10.0)))
        .collect();
    let (mut up, mut down) = (Sketch::with(0.01, 64), Sketch::with(0.01, 64));
    let mut sorted = values.clone();
    sorted.sort_by(f64::total_cmp);
    for v in &sorted {
        up.add(*v);
    }
    for v in sorted.iter().rev() {
        down.add(*v);
    }
    assert_eq!(up, down);
    assert!(up.buckets() <= 64);
    assert_within(&up, &values, 64, "64 buckets");
    assert!(!up.add(f64::NAN) && !up.add(-1.0) && !up.add(f64::INFINITY));
    assert_eq!(up.count(), 2000);
}

/// The results file of `tests/data/tiny.toml` (20 runs, 3 variants), run once per test binary.
fn tiny() -> &'static PathBuf {
    static FILE: OnceLock<PathBuf> = OnceLock::new();
    FILE.get_or_init(|| {
        let dir = tmpdir("ensemble-tiny");
        let file = dir.join("tiny.arrow");
        run_cli(&["run", s(&data("tiny.toml")), "--out", s(&file), "--quiet"]);
        file
    })
}

/// One CSV line: (t, quantity, n, [q05, q25, q50, q75, q95]).
type Line = (f64, String, u64, Vec<f64>);

fn read_csv(dir: &Path) -> Vec<Line> {
    let text = std::fs::read_to_string(dir.join("ensemble.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,quantity,n,q05,q25,q50,q75,q95"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 8, "{l}");
            (
                f[0].parse().unwrap(),
                f[1].to_string(),
                f[2].parse().unwrap(),
                f[3..].iter().map(|x| x.parse().unwrap()).collect(),
            )
        })
        .collect()
}

fn ensemble(file: &Path, args: &[&str], out: &Path) -> std::process::Output {
    let mut all = vec!["ensemble", s(file), "--out", s(out)];
    all.extend_from_slice(args);
    run_cli(&all)
}

/// At t = 0 the disagreement of every run is the results file's `initial_disagreement`, so
/// each quantile of D there is the file's exact one within the sketch's 1 %; every time
/// sample counts every run (none of tiny.toml's goes non-finite), and three quantities at
/// each time.
#[test]
fn d_at_t0_matches_the_initial_disagreement_column_and_counts_are_the_runs() {
    let file = tiny();
    let t = Table::read(file).unwrap();
    let (variant, d0) = (
        t.str("variant").unwrap(),
        t.f64("initial_disagreement").unwrap(),
    );
    let dir = tmpdir("ensemble-d0");
    for label in ["tanh", "rho_layer", "filtered_k_random"] {
        let mut col: Vec<f64> = (0..t.rows)
            .filter(|&i| variant[i].as_deref() == Some(label))
            .map(|i| d0[i].unwrap())
            .collect();
        col.sort_by(f64::total_cmp);
        assert_eq!(col.len(), 20);
        let out = dir.join(label);
        let o = ensemble(file, &["--variant", label, "--samples", "100"], &out);
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(
            stdout.contains(&format!("variant {label}: 20 runs")),
            "{stdout}"
        );
        let csv = read_csv(&out);
        assert_eq!(csv.len() % 3, 0);
        assert!(csv.len() / 3 >= 100, "{} lines", csv.len());
        let (t0, quantity, n, q) = &csv[0];
        assert_eq!((*t0, quantity.as_str(), *n), (0.0, "D", 20));
        for (got, level) in q.iter().zip([0.05, 0.25, 0.5, 0.75, 0.95]) {
            let want = exact(&col, level);
            assert!(
                (got - want).abs() <= Sketch::ALPHA * want * (1.0 + 1e-9),
                "{label}: q{level}: {got} vs initial_disagreement {want}"
            );
        }
        assert!(
            csv.iter().all(|l| l.2 == 20),
            "{label}: a count differs from 20 runs"
        );
        for w in csv.chunks(3) {
            let names: Vec<&str> = w.iter().map(|l| l.1.as_str()).collect();
            assert_eq!(names, ["D", "max_abs_v", "max_abs_u"]);
            assert!(w.iter().all(|l| l.0 == w[0].0));
            // Quantiles ascend with their level.
            assert!(w.iter().all(|l| l.3.windows(2).all(|p| p[0] <= p[1])));
        }
        for f in ["ensemble.svg", "ensemble.png"] {
            assert!(std::fs::metadata(out.join(f)).unwrap().len() > 1000, "{f}");
        }
    }
    // A range of runs: the counts are its runs.
    let out = dir.join("range");
    ensemble(
        file,
        &["--variant", "tanh", "--runs", "3..8", "--samples", "50"],
        &out,
    );
    assert!(read_csv(&out).iter().all(|l| l.2 == 5));
}

/// The CSV, SVG and PNG are the same bytes with one thread and with two.
#[test]
fn one_and_two_threads_write_the_same_bytes() {
    let file = tiny();
    let dir = tmpdir("ensemble-threads");
    for th in ["1", "2"] {
        ensemble(
            file,
            &["--variant", "rho_layer", "--threads", th],
            &dir.join(th),
        );
    }
    for f in ["ensemble.csv", "ensemble.svg", "ensemble.png"] {
        let a = std::fs::read(dir.join("1").join(f)).unwrap();
        let b = std::fs::read(dir.join("2").join(f)).unwrap();
        assert!(a == b, "{f} differs between --threads 1 and 2");
    }
}

/// Bad input exits 2 and names the file: an unknown variant (listing the valid ones), an
/// empty range of runs, a range with no run of the file, a file that does not exist; nothing
/// is written.
#[test]
fn bad_input_exits_2_with_the_file_named() {
    let file = tiny();
    let dir = tmpdir("ensemble-bad");
    for (args, says) in [
        (
            vec!["--variant", "nope"],
            "no variant `nope`; the variants are tanh, rho_layer, filtered_k_random",
        ),
        (
            vec!["--variant", "tanh", "--runs", "4..4"],
            "4..4 is an empty range",
        ),
        (
            vec!["--variant", "tanh", "--runs", "9..2"],
            "9..2 is an empty range",
        ),
        (
            vec!["--variant", "tanh", "--runs", "50..60"],
            "no run of 50..60 in the file",
        ),
    ] {
        let out = dir.join("out");
        let mut all = vec!["ensemble", s(file), "--out", s(&out)];
        all.extend_from_slice(&args);
        let o = bin().args(&all).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(s(file)),
            "{args:?}: the file is not named: {err}"
        );
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!out.join("ensemble.csv").exists());
    }
    let o = bin()
        .args([
            "ensemble",
            "/nonexistent/x.arrow",
            "--variant",
            "tanh",
            "--out",
            s(&dir.join("o")),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("/nonexistent/x.arrow: cannot read"), "{err}");
}

/// A trace reduced: `D` from the kept sample, `max |v_i|` from the window envelope (a peak
/// between kept samples counts), and a non-finite value ends the run's series (it stops
/// contributing from that time on: the counts of later times leave it out).
#[test]
fn a_trace_reduces_to_d_and_envelope_maxima_and_stops_at_a_non_finite_value() {
    use consensus_mc::sim::Trace;
    use consensus_mc::studies::ensemble::reduce_trace;
    let mut tr = Trace::new(10);
    let xs = [
        [0.0, 2.0, -1.0],
        [0.5, 1.0, 0.25],
        [0.1, 0.2, 0.3],
        [f64::INFINITY, 0.0, 0.0],
    ];
    for (k, x) in xs.iter().enumerate() {
        for (i, xi) in x.iter().enumerate() {
            tr.push(
                k as f64 * 0.5,
                i,
                *xi,
                0.1 * i as f64,
                -1.0 + 0.5 * k as f64,
                0.0,
                0.0,
            );
        }
    }
    // Row 4 is sample 1, agent 1: a velocity and an input peak between the kept samples.
    tr.lo[4][1] = -0.9;
    tr.hi[4][2] = 1.75;
    let (t, q, non_finite) = reduce_trace(&tr);
    assert_eq!(t, [0.0, 0.5, 1.0]);
    assert_eq!(q[0], [3.0, 0.2, 1.0]);
    assert_eq!(q[1], [0.75, 0.9, 1.75]);
    assert_eq!(q[2][1], 0.2);
    assert!((q[2][0] - 0.2).abs() < 1e-15 && q[2][2] == 0.0);
    assert!(non_finite);
    // Without the non-finite sample: every sample, and finite.
    tr.x[9] = 0.0;
    let (t, _, non_finite) = reduce_trace(&tr);
    assert_eq!((t.len(), non_finite), (4, false));
}
