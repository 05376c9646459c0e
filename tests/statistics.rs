//! The estimators of `analysis::stats` against published and hand-computed values.
//!
//! - Kaplan–Meier: the 6-MP arm of the Freireich et al. (1963) leukaemia trial (Blood 21,
//!   699–716), the textbook example of Klein & Moeschberger, *Survival Analysis* (2nd ed.,
//!   2003), Example 4.1: product-limit estimates and Greenwood standard errors to four digits;
//!   the log-log band and the Brookmeyer–Crowley median interval as R's
//!   `survfit(Surv(time, status) ~ 1, conf.type = "log-log")` prints them (median 23, 95 %
//!   interval 13 to NA). The placebo arm (no censoring) checks that the estimate is then the
//!   empirical distribution and the restricted mean the plain mean.
//! - Wilson intervals: Newcombe (1998), Statistics in Medicine 17, 857–872, Table I, method 3
//!   (81/263, 15/148, 0/20, 1/29), and the closed forms at 0/n and n/n.
//! - Sign test: exact binomial tails computed by hand.

use consensus_mc::stats::{
    KaplanMeier, Obs, Z95, censor_time, mean_se, paired_censored, sign_test_p, wilson,
};

fn six_mp() -> Vec<Obs> {
    let events = [6.0, 6.0, 6.0, 7.0, 10.0, 13.0, 16.0, 22.0, 23.0];
    let censored = [
        6.0, 9.0, 10.0, 11.0, 17.0, 19.0, 20.0, 25.0, 32.0, 32.0, 34.0, 35.0,
    ];
    events
        .iter()
        .map(|&t| Obs::event(t))
        .chain(censored.iter().map(|&t| Obs::censored(t)))
        .collect()
}

fn placebo() -> Vec<Obs> {
    [
        1, 1, 2, 2, 3, 4, 4, 5, 5, 8, 8, 8, 8, 11, 11, 12, 12, 15, 17, 22, 23,
    ]
    .iter()
    .map(|&t| Obs::event(t as f64))
    .collect()
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tol {tol})");
}

#[test]
fn kaplan_meier_of_the_6mp_arm_matches_the_textbook() {
    let km = KaplanMeier::fit(&six_mp());
    assert_eq!((km.n, km.events), (21, 9));
    // (time, at risk, events, S, Greenwood SE) of Klein & Moeschberger's Example 4.1.
    let table = [
        (6.0, 21.0, 3.0, 0.8571, 0.0764),
        (7.0, 17.0, 1.0, 0.8067, 0.0869),
        (10.0, 15.0, 1.0, 0.7529, 0.0963),
        (13.0, 12.0, 1.0, 0.6902, 0.1068),
        (16.0, 11.0, 1.0, 0.6275, 0.1141),
        (22.0, 7.0, 1.0, 0.5378, 0.1282),
        (23.0, 6.0, 1.0, 0.4482, 0.1346),
    ];
    let event_steps: Vec<_> = km.steps.iter().filter(|s| s.events > 0.0).collect();
    assert_eq!(event_steps.len(), table.len());
    for (st, &(t, n, d, s, se)) in event_steps.iter().zip(&table) {
        assert_eq!((st.time, st.at_risk, st.events), (t, n, d));
        close(st.survival, s, 5e-5, &format!("S({t})"));
        close(km.std_err(t), se, 5e-5, &format!("SE({t})"));
    }
    // Exact products: S(6) = 18/21, S(23) = 18/21 * 16/17 * 14/15 * 11/12 * 10/11 * 6/7 * 5/6.
    close(km.survival(6.5), 18.0 / 21.0, 1e-15, "S(6.5)");
    let s23 =
        18.0 / 21.0 * 16.0 / 17.0 * 14.0 / 15.0 * 11.0 / 12.0 * 10.0 / 11.0 * 6.0 / 7.0 * 5.0 / 6.0;
    close(km.survival(40.0), s23, 1e-15, "S(40)");
    assert_eq!(km.survival(5.999), 1.0);
    assert_eq!(km.std_err(1.0), 0.0);

    // The log-log band as R prints it (three digits).
    let band = km.band();
    let at = |t: f64| *band.iter().find(|b| b.time == t).unwrap();
    for (t, lo, hi) in [
        (6.0, 0.620, 0.952),
        (7.0, 0.563, 0.923),
        (10.0, 0.503, 0.889),
        (13.0, 0.432, 0.849),
        (16.0, 0.368, 0.805),
        (22.0, 0.268, 0.747),
        (23.0, 0.188, 0.680),
    ] {
        close(at(t).lo, lo, 5e-4, &format!("band lo({t})"));
        close(at(t).hi, hi, 5e-4, &format!("band hi({t})"));
    }
    // Hand: S(6) = 6/7, Greenwood 3/(21*18); the log-log band at 6 from its definition.
    let (s, gw): (f64, f64) = (6.0 / 7.0, 3.0 / (21.0 * 18.0));
    let e = (Z95 * gw.sqrt() / s.ln().abs()).exp();
    close(at(6.0).lo, s.powf(e), 1e-14, "band lo(6) by hand");
    close(at(6.0).hi, s.powf(1.0 / e), 1e-14, "band hi(6) by hand");

    // Median 23, Brookmeyer–Crowley interval 13 to beyond the follow-up.
    let med = km.quantile(0.5);
    assert_eq!(
        (med.estimate, med.lo, med.hi),
        (Some(23.0), Some(13.0), None)
    );
    // First quartile (S <= 0.75): 13 (S(10) = 0.7529 > 0.75); interval 6 (lower band
    // 0.620 <= 0.75 at 6) to 22 (where the upper band first falls to 0.747).
    let q1 = km.quantile(0.25);
    assert_eq!(
        (q1.estimate, q1.lo, q1.hi),
        (Some(13.0), Some(6.0), Some(22.0))
    );
    // S never reaches 0.25: the third quartile lies beyond the follow-up.
    assert_eq!(km.quantile(0.75).estimate, None);
}

#[test]
fn restricted_mean_of_the_6mp_arm_by_hand() {
    let km = KaplanMeier::fit(&six_mp());
    // int_0^23 S: 6 * 1 + 1 * S(6) + 3 * S(7) + 3 * S(10) + 3 * S(13) + 6 * S(16) + 1 * S(22).
    let s = |t: f64| km.survival(t);
    let by_hand =
        6.0 + s(6.0) + 3.0 * s(7.0) + 3.0 * s(10.0) + 3.0 * s(13.0) + 6.0 * s(16.0) + s(22.0);
    let r = km.rmst(23.0);
    close(r.estimate, by_hand, 1e-12, "RMST(23)");
    close(r.estimate, 17.9092, 5e-5, "RMST(23)");
    // Var = sum_j A_j^2 d_j / (n_j (n_j - d_j)) over the events before 23, A_j = int_{t_j}^23 S.
    let a = |from: f64| -> f64 {
        // S is constant between the event times 6, 7, 10, 13, 16, 22 and the end 23.
        let knots = [6.0, 7.0, 10.0, 13.0, 16.0, 22.0, 23.0];
        knots
            .windows(2)
            .filter(|w| w[0] >= from)
            .map(|w| s(w[0]) * (w[1] - w[0]))
            .sum()
    };
    let var = a(6.0).powi(2) * 3.0 / (21.0 * 18.0)
        + a(7.0).powi(2) / (17.0 * 16.0)
        + a(10.0).powi(2) / (15.0 * 14.0)
        + a(13.0).powi(2) / (12.0 * 11.0)
        + a(16.0).powi(2) / (11.0 * 10.0)
        + a(22.0).powi(2) / (7.0 * 6.0);
    close(r.se, var.sqrt(), 1e-12, "SE RMST(23)");
    close(r.se, 1.5532, 5e-5, "SE RMST(23)");
    // Up to 35 the curve stays at S(23) after 23.
    close(
        km.rmst(35.0).estimate,
        by_hand + 12.0 * s(23.0),
        1e-12,
        "RMST(35)",
    );
}

#[test]
fn without_censoring_the_estimate_is_the_empirical_distribution() {
    let obs = placebo();
    let km = KaplanMeier::fit(&obs);
    // 9 of 21 relapsed before week 8, 13 by week 8: S(8) = 8/21, median 8.
    close(km.survival(7.9), 12.0 / 21.0, 1e-15, "S(7.9)");
    close(km.survival(8.0), 8.0 / 21.0, 1e-15, "S(8)");
    let med = km.quantile(0.5);
    assert_eq!(
        (med.estimate, med.lo, med.hi),
        (Some(8.0), Some(4.0), Some(11.0))
    );
    assert_eq!(km.survival(23.0), 0.0);
    // Restricted mean over the whole follow-up = the mean, 182/21; its SE = the plain SE with
    // the n denominator, sqrt(sum (x - mean)^2) / n.
    let xs: Vec<f64> = obs.iter().map(|o| o.time).collect();
    let mean = xs.iter().sum::<f64>() / 21.0;
    close(mean, 182.0 / 21.0, 1e-12, "mean");
    let r = km.rmst(23.0);
    close(r.estimate, mean, 1e-12, "RMST = mean");
    let ss: f64 = xs.iter().map(|x| (x - mean).powi(2)).sum();
    close(r.se, ss.sqrt() / 21.0, 1e-12, "SE");
    // The last risk set has n = d (S falls to 0): its band is [0, 0], and it adds nothing.
    let last = *km.band().last().unwrap();
    assert_eq!((last.survival, last.lo, last.hi), (0.0, 0.0, 0.0));
}

#[test]
fn censoring_at_one_horizon_gives_the_mean_of_the_capped_times() {
    // The engine's case: every censoring at the horizon T = 10. Then S is the share of runs
    // not yet converged, and the restricted mean is the mean of min(time, T).
    let obs = [
        Obs::event(0.0),
        Obs::event(2.0),
        Obs::event(2.0),
        Obs::event(7.5),
        Obs::event(10.0),
        Obs::censored(10.0),
        Obs::censored(10.0),
    ];
    let km = KaplanMeier::fit(&obs);
    close(km.survival(0.0), 6.0 / 7.0, 1e-15, "S(0)");
    close(km.survival(10.0), 2.0 / 7.0, 1e-15, "S(10)");
    let r = km.rmst(10.0);
    close(
        r.estimate,
        (0.0 + 2.0 + 2.0 + 7.5 + 10.0 + 10.0 + 10.0) / 7.0,
        1e-12,
        "RMST",
    );
    // The event at the horizon comes before the censorings there.
    assert_eq!(km.quantile(5.0 / 7.0).estimate, Some(10.0));
    assert_eq!(km.quantile(0.9).estimate, None);
    // Median: S(2) = 4/7 > 0.5, S(7.5) = 3/7 <= 0.5.
    assert_eq!(km.quantile(0.5).estimate, Some(7.5));
    // Non-finite and negative times are ignored.
    let mut more = obs.to_vec();
    more.push(Obs::event(f64::NAN));
    more.push(Obs::censored(f64::INFINITY));
    more.push(Obs::event(-1.0));
    assert_eq!(KaplanMeier::fit(&more), km);
    // An empty fit: S = 1, no quantile, restricted mean tau with SE 0.
    let none = KaplanMeier::fit(&[]);
    assert_eq!(none.quantile(0.5).estimate, None);
    assert_eq!(none.rmst(10.0).estimate, 10.0);
    assert_eq!(none.rmst(10.0).se, 0.0);
}

#[test]
fn censor_time_rules() {
    assert_eq!(censor_time(true, Some(3.0), 10.0), Some(Obs::event(3.0)));
    assert_eq!(censor_time(true, None, 10.0), Some(Obs::censored(10.0)));
    assert_eq!(censor_time(true, Some(12.0), 10.0), Some(Obs::event(10.0)));
    assert_eq!(censor_time(true, Some(f64::NAN), 10.0), None);
    assert_eq!(censor_time(true, Some(-1.0), 10.0), None);
    assert_eq!(censor_time(false, Some(3.0), 10.0), None);
    assert_eq!(censor_time(true, None, f64::NAN), None);
}

#[test]
fn wilson_intervals_match_newcombe_and_the_closed_forms() {
    for (k, n, lo, hi) in [
        (81, 263, 0.2553, 0.3662),
        (15, 148, 0.0624, 0.1605),
        (0, 20, 0.0, 0.1611),
        (1, 29, 0.0061, 0.1718),
    ] {
        let r = wilson(k, n).unwrap();
        close(r.lo, lo, 5e-5, &format!("{k}/{n} lo"));
        close(r.hi, hi, 5e-5, &format!("{k}/{n} hi"));
        close(r.rate, k as f64 / n as f64, 0.0, "rate");
        let p = k as f64 / n as f64;
        close(r.se, (p * (1.0 - p) / n as f64).sqrt(), 1e-15, "se");
    }
    // 0/n: [0, z^2 / (n + z^2)]; n/n: [n / (n + z^2), 1].
    let z2 = Z95 * Z95;
    for n in [1usize, 3, 10, 750, 100_000] {
        let zero = wilson(0, n).unwrap();
        assert_eq!((zero.lo, zero.rate, zero.se), (0.0, 0.0, 0.0));
        close(zero.hi, z2 / (n as f64 + z2), 1e-15, "0/n hi");
        let all = wilson(n, n).unwrap();
        assert_eq!((all.hi, all.rate), (1.0, 1.0));
        close(all.lo, n as f64 / (n as f64 + z2), 1e-15, "n/n lo");
    }
    // 0/10: 0 to 0.2775 (the "rule of three" gives 0.3); 10/10: 0.7225 to 1.
    close(wilson(0, 10).unwrap().hi, 0.2775, 5e-5, "0/10");
    close(wilson(10, 10).unwrap().lo, 0.7225, 5e-5, "10/10");
    // Symmetric in k <-> n - k, and a proper interval around the rate.
    for (k, n) in [(1, 7), (3, 10), (669, 750)] {
        let (a, b) = (wilson(k, n).unwrap(), wilson(n - k, n).unwrap());
        close(a.lo, 1.0 - b.hi, 1e-14, "symmetry");
        assert!(a.lo < a.rate && a.rate < a.hi);
    }
    assert!(wilson(0, 0).is_none());
}

#[test]
fn means_and_their_standard_errors() {
    let m = mean_se(&[1.0, 2.0, 3.0, 4.0, f64::NAN]).unwrap();
    assert_eq!((m.n, m.mean), (4, 2.5));
    // s^2 = 5/3, se = sqrt(5/3 / 4).
    close(m.se.unwrap(), (5.0f64 / 12.0).sqrt(), 1e-15, "se");
    assert_eq!(mean_se(&[7.0]).unwrap().se, None);
    assert!(mean_se(&[f64::INFINITY]).is_none());
}

#[test]
fn sign_test_exact_tails() {
    // Binomial(10, 1/2): P(X <= 0) = 1/1024, P(X <= 2) = 56/1024.
    close(sign_test_p(0, 10), 2.0 / 1024.0, 1e-15, "0 vs 10");
    close(sign_test_p(10, 0), 2.0 / 1024.0, 1e-15, "10 vs 0");
    close(sign_test_p(2, 8), 112.0 / 1024.0, 1e-14, "2 vs 8");
    assert_eq!(sign_test_p(5, 5), 1.0);
    assert_eq!(sign_test_p(0, 0), 1.0);
    // Binomial(20, 1/2): P(X <= 5) = 21700 / 2^20.
    close(
        sign_test_p(5, 15),
        2.0 * 21700.0 / 1048576.0,
        1e-14,
        "5 vs 15",
    );
    // Large n stays finite and in (0, 1].
    let p = sign_test_p(4900, 5100);
    assert!(p > 0.0 && p <= 1.0, "{p}");
    assert!(sign_test_p(0, 2000) < 1e-300);
}

#[test]
fn paired_comparison_keeps_censored_pairs() {
    // Horizon 10. Pairs (variant, baseline): the variant converges first in runs 0, 2, 3 (in
    // run 3 the baseline never converges), the baseline first in run 1, neither in run 4.
    let tau = 10.0;
    let a = [
        Obs::event(2.0),
        Obs::event(6.0),
        Obs::event(1.0),
        Obs::event(9.0),
        Obs::censored(tau),
    ];
    let b = [
        Obs::event(3.0),
        Obs::event(5.0),
        Obs::event(4.0),
        Obs::censored(tau),
        Obs::censored(tau),
    ];
    let p = paired_censored(&a, &b, tau, 2000, 7).unwrap();
    assert_eq!(p.pairs, 5);
    assert_eq!((p.a_first, p.b_first, p.ties), (3, 1, 1));
    close(p.sign_p, 2.0 * 5.0 / 16.0, 1e-15, "sign test 3 vs 1");
    // Every censoring at tau: restricted means are the means of the capped times.
    close(
        p.rmst_a.estimate,
        (2.0 + 6.0 + 1.0 + 9.0 + 10.0) / 5.0,
        1e-12,
        "a",
    );
    close(
        p.rmst_b.estimate,
        (3.0 + 5.0 + 4.0 + 10.0 + 10.0) / 5.0,
        1e-12,
        "b",
    );
    close(p.diff, -0.8, 1e-12, "diff");
    // Paired differences are -1, 1, -3, -1, 0: the bootstrap interval lies within their range
    // and is the same for the same seed.
    let (lo, hi) = p.diff_ci.unwrap();
    assert!(
        (-3.0..=-0.8).contains(&lo) && (-0.8..=1.0).contains(&hi),
        "{lo} {hi}"
    );
    assert!(p.diff_se.unwrap() > 0.0);
    assert_eq!(paired_censored(&a, &b, tau, 2000, 7), Some(p));
    // The bootstrap SE of a mean of 5 paired differences is near the plug-in
    // sqrt(sum (d - mean)^2 / 5) / sqrt(5) = sqrt(8.8 / 25) = 0.593.
    close(p.diff_se.unwrap(), 0.593, 0.04, "bootstrap SE");
    // The two sides swapped: the difference changes sign, the counts swap.
    let q = paired_censored(&b, &a, tau, 2000, 7).unwrap();
    assert_eq!((q.a_first, q.b_first), (1, 3));
    close(q.diff, 0.8, 1e-12, "swapped");
    assert!(paired_censored(&[], &[], tau, 10, 1).is_none());
}
