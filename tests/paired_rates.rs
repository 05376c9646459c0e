//! Paired rates and multiplicity (issue 30): Newcombe's interval for a difference of paired
//! proportions covers the true difference about 95 % of the time (by simulation), the exact
//! McNemar test and Holm's adjustment agree with their definitions, and `compare` reports
//! them on a results file as the definitions give them from its rows.

mod common;

use consensus_mc::stats::{holm, mcnemar_exact_p, newcombe_paired};
use rand::{RngExt, SeedableRng};

#[test]
fn holm_adjusts_as_its_definition_says() {
    // Sorted 0.005, 0.01, 0.03, 0.04: times 4, 3, 2, 1 = 0.02, 0.03, 0.06, 0.04, then the
    // running maximum: 0.02, 0.03, 0.06, 0.06.
    let got = holm(&[Some(0.01), Some(0.04), Some(0.03), Some(0.005)]);
    let want = [0.03, 0.06, 0.06, 0.02];
    for (g, w) in got.iter().zip(want) {
        assert!((g.unwrap() - w).abs() < 1e-15, "{got:?}");
    }
    // No test is not a test: left out of the family.
    assert_eq!(
        holm(&[None, Some(0.02), Some(0.5)]),
        vec![None, Some(0.04), Some(0.5)]
    );
    assert_eq!(holm(&[Some(0.6), Some(0.7)]), vec![Some(1.0), Some(1.0)]);
    assert!(holm(&[]).is_empty());
}

#[test]
fn the_exact_mcnemar_test_is_the_binomial_tail_of_the_discordant_pairs() {
    // 5 against 0: 2 (1/2)^5.
    assert!((mcnemar_exact_p(5, 0) - 0.0625).abs() < 1e-15);
    // 8 against 2: 2 P(X <= 2), X ~ Binomial(10, 1/2) = 2 (1 + 10 + 45) / 1024.
    assert!((mcnemar_exact_p(2, 8) - 112.0 / 1024.0).abs() < 1e-15);
    assert_eq!(mcnemar_exact_p(4, 4), 1.0);
    assert_eq!(mcnemar_exact_p(0, 0), 1.0);
}

#[test]
fn newcombes_interval_holds_its_edges() {
    // Equal outcomes on both sides: difference 0, the interval around it.
    let d = newcombe_paired(10, 0, 0, 10).unwrap();
    assert_eq!(d.diff, 0.0);
    assert!(d.lo < 0.0 && d.hi > 0.0);
    // Everything on one side: within [-1, 1], the estimate inside.
    let d = newcombe_paired(0, 0, 40, 0).unwrap();
    assert_eq!(d.diff, -1.0);
    assert!(d.lo >= -1.0 && d.hi < -0.8 && d.lo <= d.diff);
    assert!(newcombe_paired(0, 0, 0, 0).is_none());
    // The interval narrows as the pairs grow (the same proportions, 4x the pairs).
    let (a, b) = (
        newcombe_paired(10, 6, 2, 12).unwrap(),
        newcombe_paired(40, 24, 8, 48).unwrap(),
    );
    assert!(b.hi - b.lo < 0.6 * (a.hi - a.lo));
}

/// Draws `n` pairs of correlated Bernoulli outcomes: a shared uniform `w` decides both sides
/// with probability `rho`, else each side draws its own; the marginals are `p1` and `p2`.
fn pairs(rng: &mut rand_chacha::ChaCha8Rng, n: usize, p1: f64, p2: f64, rho: f64) -> [usize; 4] {
    let mut t = [0usize; 4];
    for _ in 0..n {
        let (x, y) = if rng.random::<f64>() < rho {
            let w: f64 = rng.random();
            (w < p1, w < p2)
        } else {
            (rng.random::<f64>() < p1, rng.random::<f64>() < p2)
        };
        t[match (x, y) {
            (true, true) => 0,
            (true, false) => 1,
            (false, true) => 2,
            (false, false) => 3,
        }] += 1;
    }
    t
}

#[test]
fn newcombes_interval_covers_the_true_difference_about_95_percent_of_the_time() {
    // 4,000 simulated studies per setting: the coverage's Monte-Carlo standard error is
    // sqrt(0.95 0.05 / 4000) = 0.0034, so [0.93, 0.97] is about 6 standard errors wide on
    // each side; Newcombe (1998) reports method 10's coverage close to 0.95 in such settings.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2026);
    for (n, p1, p2, rho) in [
        (60, 0.6, 0.45, 0.5),
        (100, 0.9, 0.8, 0.3),
        (40, 0.5, 0.5, 0.7),
    ] {
        let reps = 4000;
        let mut covered = 0;
        for _ in 0..reps {
            let [a, b, c, d] = pairs(&mut rng, n, p1, p2, rho);
            let r = newcombe_paired(a, b, c, d).unwrap();
            covered += (r.lo <= p1 - p2 && p1 - p2 <= r.hi) as usize;
        }
        let cov = covered as f64 / reps as f64;
        assert!(
            (0.93..=0.97).contains(&cov),
            "n {n}, p1 {p1}, p2 {p2}, rho {rho}: coverage {cov}"
        );
    }
}

#[test]
fn compare_reports_paired_rates_and_holm_from_the_rows() {
    let dir = common::tmpdir("paired_rates");
    let out = dir.join("tiny.arrow");
    let sweep = common::data("tiny.toml");
    common::run_cli(&[
        "run",
        common::s(&sweep),
        "--out",
        common::s(&out),
        "--quiet",
        "--force",
    ]);
    let o = common::run_cli(&["compare", common::s(&out), "--baseline", "tanh", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let cs = v.as_array().expect("one object per variant");
    assert!(cs.len() >= 2);
    let mut raw = Vec::new();
    for c in cs {
        let n = c["pairs"].as_u64().unwrap() as f64;
        let (ov, ob) = (
            c["only_variant_converged"].as_u64().unwrap(),
            c["only_baseline_converged"].as_u64().unwrap(),
        );
        let d = c["consensus_rate_diff"].as_f64().unwrap();
        assert!((d - (ov as f64 - ob as f64) / n).abs() < 1e-15);
        let ci = &c["consensus_rate_diff_ci"];
        assert!(ci[0].as_f64().unwrap() <= d && d <= ci[1].as_f64().unwrap());
        let p = c["consensus_mcnemar_p"].as_f64().unwrap();
        assert_eq!(p, mcnemar_exact_p(ov as usize, ob as usize));
        let (vv, vb) = (
            c["violation_only_variant"].as_u64().unwrap(),
            c["violation_only_baseline"].as_u64().unwrap(),
        );
        assert!(
            (c["violation_rate_diff"].as_f64().unwrap() - (vv as f64 - vb as f64) / n).abs()
                < 1e-12
        );
        raw.push(Some(c["sign_test_p"].as_f64().unwrap()));
    }
    let adjusted = holm(&raw);
    for (c, a) in cs.iter().zip(adjusted) {
        assert_eq!(c["sign_test_p_holm"].as_f64(), a);
    }
}
