//! `summarize`, `compare` and `check` on small hand-made tables with known answers.

use std::collections::BTreeMap;

use consensus_mc::analysis::check::{self, Verdict};
use consensus_mc::analysis::compare::compare;
use consensus_mc::analysis::summary::summarize;
use consensus_mc::store::table::{Col, Table};

struct R {
    run: u64,
    variant: &'static str,
    ct: Option<f64>,
    v_excess: f64,
    chat: f64,
    energy: f64,
}

fn table(rows: &[R]) -> Table {
    let mut c: BTreeMap<String, Col> = BTreeMap::new();
    let n = rows.len();
    c.insert(
        "run".into(),
        Col::U64(rows.iter().map(|r| Some(r.run)).collect()),
    );
    c.insert(
        "variant".into(),
        Col::Str(rows.iter().map(|r| Some(r.variant.to_string())).collect()),
    );
    c.insert(
        "outcome".into(),
        Col::Str(
            rows.iter()
                .map(|r| {
                    Some(
                        if r.ct.is_some() {
                            "converged"
                        } else {
                            "not_converged"
                        }
                        .to_string(),
                    )
                })
                .collect(),
        ),
    );
    c.insert(
        "consensus_time".into(),
        Col::F64(rows.iter().map(|r| r.ct).collect()),
    );
    c.insert(
        "v_excess".into(),
        Col::F64(rows.iter().map(|r| Some(r.v_excess)).collect()),
    );
    c.insert("allowance".into(), Col::F64(vec![Some(0.01); n]));
    c.insert("u_excess".into(), Col::F64(vec![Some(0.0); n]));
    c.insert(
        "chattering".into(),
        Col::F64(rows.iter().map(|r| Some(r.chat)).collect()),
    );
    c.insert(
        "switch_rate".into(),
        Col::F64(rows.iter().map(|r| Some(r.chat / 2.0)).collect()),
    );
    c.insert(
        "control_energy".into(),
        Col::F64(rows.iter().map(|r| Some(r.energy)).collect()),
    );
    c.insert("sliding_time".into(), Col::F64(vec![Some(1.0); n]));
    c.insert(
        "fixed_time_bound".into(),
        Col::F64((0..n).map(|i| Some(2.0 + i as f64)).collect()),
    );
    c.insert("conditions_hold".into(), Col::Bool(vec![Some(true); n]));
    let mut metadata = BTreeMap::new();
    metadata.insert("consensus_mc.sweep_name".into(), "hand".into());
    metadata.insert("consensus_mc.seed".into(), "1".into());
    metadata.insert("consensus_mc.commit".into(), "abc".into());
    metadata.insert("consensus_mc.sweep_text".into(), "horizon = 40.0\n".into());
    Table {
        path: "hand.arrow".into(),
        rows: n,
        columns: c,
        metadata,
    }
}

/// Baseline `a` and variant `b` on four runs; run 3 converges for neither, run 2 only for a.
fn hand() -> Vec<R> {
    vec![
        R {
            run: 0,
            variant: "a",
            ct: Some(10.0),
            v_excess: 0.0,
            chat: 100.0,
            energy: 5.0,
        },
        R {
            run: 0,
            variant: "b",
            ct: Some(8.0),
            v_excess: 0.02,
            chat: 10.0,
            energy: 4.0,
        },
        R {
            run: 1,
            variant: "a",
            ct: Some(20.0),
            v_excess: 0.0,
            chat: 110.0,
            energy: 6.0,
        },
        R {
            run: 1,
            variant: "b",
            ct: Some(30.0),
            v_excess: 0.005,
            chat: 12.0,
            energy: 7.0,
        },
        R {
            run: 2,
            variant: "a",
            ct: Some(30.0),
            v_excess: 0.0,
            chat: 120.0,
            energy: 7.0,
        },
        R {
            run: 2,
            variant: "b",
            ct: None,
            v_excess: 0.0,
            chat: 14.0,
            energy: 8.0,
        },
        R {
            run: 3,
            variant: "a",
            ct: None,
            v_excess: 0.0,
            chat: 130.0,
            energy: 8.0,
        },
        R {
            run: 3,
            variant: "b",
            ct: None,
            v_excess: 0.0,
            chat: 16.0,
            energy: 9.0,
        },
    ]
}

#[test]
fn summarize_known_answers() {
    let s = summarize(&table(&hand()), &["variant".to_string()]).unwrap();
    assert_eq!(s.len(), 2);
    let (a, b) = (&s[0], &s[1]);
    assert_eq!((a.group.as_str(), a.runs, a.converged), ("variant=a", 4, 3));
    assert_eq!(a.consensus_rate, 0.75);
    assert_eq!(a.consensus_time_median, Some(20.0));
    assert_eq!(a.consensus_time_q1, Some(15.0)); // type-7 quantile of [10, 20, 30]
    assert_eq!(a.consensus_time_p95, Some(29.0));
    assert_eq!(a.chattering_median, Some(115.0));
    assert_eq!(a.v_any_excess_rate, 0.0);
    assert_eq!((b.converged, b.consensus_rate), (2, 0.5));
    assert_eq!(b.consensus_time_median, Some(19.0));
    assert_eq!(b.v_any_excess_rate, 0.5); // 0.02 and 0.005 > 0
    assert_eq!(b.v_beyond_allowance_rate, 0.25); // only 0.02 > 0.01
    assert_eq!(b.max_v_excess, 0.02);
    assert_eq!(b.outcomes["not_converged"], 2);
    // sliding / bound: rows 0, 2, 4, 6 of a have bounds 2, 4, 6, 8 -> worst 1 / 2.
    assert_eq!(a.worst_sliding_ratio, Some(0.5));

    // Censored at the horizon 40: a = 10, 20, 30, 40+; b = 8, 30, 40+, 40+.
    let (ka, kb) = (&a.consensus_time_km, &b.consensus_time_km);
    assert_eq!(
        (ka.horizon, ka.n, ka.events, ka.censored),
        (Some(40.0), 4, 3, 1)
    );
    assert_eq!(
        (ka.q1.estimate, ka.median.estimate, ka.q3.estimate),
        (Some(10.0), Some(20.0), Some(30.0))
    );
    assert_eq!((kb.median.estimate, kb.q3.estimate), (Some(30.0), None));
    // Restricted means = means of min(t, 40); SE = sqrt(sum (x - mean)^2) / n.
    let (ra, rb) = (ka.rmst.unwrap(), kb.rmst.unwrap());
    assert!((ra.estimate - 25.0).abs() < 1e-12, "{ra:?}");
    assert!((ra.se - 500f64.sqrt() / 4.0).abs() < 1e-12, "{ra:?}");
    assert!((rb.estimate - 29.5).abs() < 1e-12, "{rb:?}");
    // Wilson intervals of 3/4 and of b's velocity excess 2/4 (any) and 1/4 (beyond).
    let w = a.consensus.unwrap();
    assert_eq!((w.count, w.n), (3, 4));
    assert!(
        (w.lo - 0.3006).abs() < 1e-4 && (w.hi - 0.9544).abs() < 1e-4,
        "{w:?}"
    );
    assert_eq!(b.v_any_excess.unwrap().count, 2);
    assert_eq!(b.v_beyond_allowance.unwrap().count, 1);
    assert_eq!(b.outcome_rates["not_converged"].count, 2);
    assert_eq!(a.conditions_hold.unwrap().hi, 1.0);
    // The CSV carries the same, under its documented header.
    let csv = consensus_mc::analysis::summary::csv(&s);
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let first: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(header.len(), first.len(), "{csv}");
    let col = |name: &str| first[header.iter().position(|h| *h == name).unwrap()];
    assert_eq!(col("km_median"), "20");
    assert_eq!(col("rmst"), "25");
    assert_eq!(col("consensus_rate_lo").parse::<f64>().unwrap(), w.lo);
}

#[test]
fn quantile_bins_of_a_numeric_column() {
    let mut t = table(&hand());
    // Runs 0..3 have x = 1, 2, 3, null (both variants of a run share it).
    t.columns.insert(
        "x".into(),
        Col::F64(
            hand()
                .iter()
                .map(|r| [Some(1.0), Some(2.0), Some(3.0), None][r.run as usize])
                .collect(),
        ),
    );
    let s = summarize(&t, &["variant".to_string(), "x:2".to_string()]).unwrap();
    let groups: Vec<(&str, usize)> = s.iter().map(|g| (g.group.as_str(), g.runs)).collect();
    // Type-7 quantiles of [1, 1, 2, 2, 3, 3]: 1, 2, 3; bins [1, 2) and [2, 3]; nulls last.
    assert_eq!(
        groups,
        [
            ("variant=a, x in [1, 2)", 1),
            ("variant=a, x in [2, 3]", 2),
            ("variant=a, x=null", 1),
            ("variant=b, x in [1, 2)", 1),
            ("variant=b, x in [2, 3]", 2),
            ("variant=b, x=null", 1),
        ]
    );
    for bad in ["x:1", "x:many", "variant:2"] {
        assert!(
            summarize(&t, &[bad.to_string()]).is_err(),
            "{bad} must be refused"
        );
    }
}

#[test]
fn a_table_without_a_horizon_censors_at_its_largest_time() {
    let mut t = table(&hand());
    t.metadata.remove("consensus_mc.sweep_text");
    let s = summarize(&t, &["variant".to_string()]).unwrap();
    // Largest consensus time of the table: 30, so a = 10, 20, 30, 30+.
    let k = &s[0].consensus_time_km;
    assert_eq!((k.horizon, k.events), (Some(30.0), 3));
    assert!((k.rmst.unwrap().estimate - 22.5).abs() < 1e-12);
    // Rows that were not simulated are left out and counted.
    let mut rows = hand();
    rows.truncate(6);
    let mut t = table(&rows);
    if let Some(Col::Str(o)) = t.columns.get_mut("outcome") {
        o[0] = Some("invalid_scenario".into());
    }
    let s = summarize(&t, &["variant".to_string()]).unwrap();
    assert_eq!(
        (s[0].consensus_time_km.n, s[0].consensus_time_km.excluded),
        (2, 1)
    );
}

#[test]
fn compare_known_answers_counts_non_converged() {
    let c = compare(&table(&hand()), "a").unwrap();
    assert_eq!(c.len(), 1);
    let c = &c[0];
    assert_eq!(
        (
            c.pairs,
            c.both_converged,
            c.only_variant_converged,
            c.only_baseline_converged,
            c.neither_converged
        ),
        (4, 2, 0, 1, 1)
    );
    assert_eq!(c.time_diff_median, Some(4.0)); // median of [-2, +10]
    assert_eq!(c.time_ratio_median, Some((0.8 + 1.5) / 2.0));
    assert_eq!(c.share_faster, Some(0.5));
    assert_eq!(c.violation_rate_diff, 0.25);
    assert_eq!(c.chattering_diff_median, Some(-102.0)); // diffs -90, -98, -106, -114
    assert_eq!(c.energy_diff_median, Some(1.0)); // diffs -1, 1, 1, 1
    // Censored pairs (horizon 40): b first in run 0, a first in runs 1 and 2 (b never
    // converges in run 2), neither in run 3; restricted means 29.5 and 25.
    assert_eq!(c.censored_pairs, 4);
    assert_eq!((c.variant_first, c.baseline_first, c.first_ties), (1, 2, 1));
    assert_eq!(c.sign_test_p, Some(1.0)); // 2 P(X <= 1), X ~ Bin(3, 1/2) = 1
    assert!((c.rmst_diff.unwrap() - 4.5).abs() < 1e-12);
    let (lo, hi) = c.rmst_diff_ci.unwrap();
    // Paired differences -2, 10, 10, 0: the interval lies inside their range.
    assert!(
        (-2.0..=4.5).contains(&lo) && (4.5..=10.0).contains(&hi),
        "{lo} {hi}"
    );
    let (lo, hi) = c.time_diff_ci.unwrap();
    assert!(
        lo >= -2.0 && hi <= 10.0 && lo <= 4.0 && hi >= 4.0,
        "{lo} {hi}"
    );
    // Seeded: the same interval every time.
    assert_eq!(
        compare(&table(&hand()), "a").unwrap()[0].time_diff_ci,
        c.time_diff_ci
    );
    assert!(compare(&table(&hand()), "zzz").is_err());
}

fn line<'a>(c: &'a check::Check, variant: &str, stat: &str) -> &'a check::Line {
    c.lines
        .iter()
        .find(|l| l.variant == variant && l.statistic == stat)
        .unwrap()
}

#[test]
fn check_verdicts_and_exit() {
    let base = table(&hand());
    let reference = check::reference_of(&base).unwrap();
    let same = check::check(&base, &reference).unwrap();
    assert!(
        same.passed() && same.lines.iter().all(|l| l.verdict == Verdict::Same),
        "{}",
        check::render(&same)
    );

    // Worse: b's run 1 no longer converges.
    let mut rows = hand();
    rows[3].ct = None;
    let c = check::check(&table(&rows), &reference).unwrap();
    assert_eq!(line(&c, "b", "converged").verdict, Verdict::Worse);
    assert_eq!(line(&c, "b", "consensus_rate").verdict, Verdict::Worse);
    // b's Kaplan-Meier median (30) is now beyond the horizon, its restricted mean longer.
    assert_eq!(line(&c, "b", "km_median").verdict, Verdict::Worse);
    assert_eq!(line(&c, "b", "km_median").now, None);
    assert_eq!(line(&c, "b", "rmst").verdict, Verdict::Worse);
    assert!(!c.passed());

    // Better: a's consensus is faster (lower median), and lower chattering.
    let mut rows = hand();
    rows[2].ct = Some(15.0);
    rows[2].chat = 50.0;
    let c = check::check(&table(&rows), &reference).unwrap();
    assert_eq!(
        line(&c, "a", "consensus_time_median").verdict,
        Verdict::Better
    );
    assert_eq!(line(&c, "a", "chattering_median").verdict, Verdict::Better);
    assert!(c.passed(), "{}", check::render(&c));

    // Tolerance edge: a relative change of 0.5e-9 is the same, 2e-9 is worse.
    for (factor, verdict) in [(1.0 + 0.5e-9, Verdict::Same), (1.0 + 2e-9, Verdict::Worse)] {
        let mut rows = hand();
        rows[2].ct = Some(20.0 * factor);
        let c = check::check(&table(&rows), &reference).unwrap();
        assert_eq!(
            line(&c, "a", "consensus_time_median").verdict,
            verdict,
            "factor {factor}"
        );
        assert_eq!(c.passed(), verdict == Verdict::Same);
    }

    // Sweep or seed mismatch fails by itself.
    let mut other = table(&hand());
    other
        .metadata
        .insert("consensus_mc.seed".into(), "2".into());
    let c = check::check(&other, &reference).unwrap();
    assert!(!c.passed() && c.mismatches.iter().any(|m| m.contains("seed")));
    let mut other = table(&hand());
    other
        .metadata
        .insert("consensus_mc.sweep_name".into(), "else".into());
    assert!(!check::check(&other, &reference).unwrap().passed());

    // A new outcome category (a non-finite run) is worse.
    let mut t = table(&hand());
    if let Some(Col::Str(o)) = t.columns.get_mut("outcome") {
        o[7] = Some("non_finite".into());
    }
    let c = check::check(&t, &reference).unwrap();
    assert_eq!(line(&c, "b", "outcome_non_finite").verdict, Verdict::Worse);
}
