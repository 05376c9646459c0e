//! `compare`: every variant against a baseline, paired by run index (the variants share
//! their scenarios). Runs where one side did not converge are counted, never dropped
//! silently, and the censored comparison keeps them: the difference of restricted mean
//! consensus times with a paired bootstrap interval, and a sign test on who converged first
//! (see `docs/statistics.md`).

use std::collections::BTreeMap;

use serde::Serialize;

use super::summary::{consensus_observations, restriction_time};
use crate::stats::{
    Obs, Rmst, bootstrap_ci, holm, mcnemar_exact_p, median, newcombe_paired, paired_censored,
};
use crate::store::table::{Table, TableError};

/// Fewer pairs than this behind a bootstrap interval and `compare` warns (the interval is
/// then little more than the pairs themselves).
pub(crate) const MIN_PAIRS: usize = 10;

/// Seed of the bootstrap, fixed so that reports are reproducible.
pub(crate) const BOOTSTRAP_SEED: u64 = 0x00C0_FFEE;
/// Bootstrap resamples.
pub(crate) const RESAMPLES: usize = 2000;

/// One variant against the baseline.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Comparison {
    pub variant: String,
    pub baseline: String,
    /// Runs present for both.
    pub pairs: usize,
    pub both_converged: usize,
    pub only_variant_converged: usize,
    pub only_baseline_converged: usize,
    pub neither_converged: usize,
    /// Median of `t_variant - t_baseline` over runs where both converged, s, with a
    /// bootstrap 95 % interval.
    pub time_diff_median: Option<f64>,
    pub time_diff_ci: Option<(f64, f64)>,
    /// Median of `t_variant / t_baseline`, with a bootstrap 95 % interval.
    pub time_ratio_median: Option<f64>,
    pub time_ratio_ci: Option<(f64, f64)>,
    /// Share of both-converged runs where the variant is faster.
    pub share_faster: Option<f64>,
    /// Rate of `v_excess > h a_max`, variant minus baseline (over pairs).
    pub violation_rate_diff: f64,
    /// Median paired difference of chattering and of control energy.
    pub chattering_diff_median: Option<f64>,
    pub energy_diff_median: Option<f64>,
    /// Pairs where both sides have a censored consensus time (simulated on both sides).
    pub censored_pairs: usize,
    /// Restricted mean consensus time up to the horizon of each side over those pairs (s),
    /// with its standard error.
    pub rmst_variant: Option<Rmst>,
    pub rmst_baseline: Option<Rmst>,
    /// `rmst_variant - rmst_baseline` (s; negative: the variant converges sooner on average)
    /// with the standard deviation and the 95 % percentile interval of its paired bootstrap
    /// (runs resampled with replacement, seeded).
    pub rmst_diff: Option<f64>,
    pub rmst_diff_se: Option<f64>,
    pub rmst_diff_ci: Option<(f64, f64)>,
    /// Pairs where the variant converged first (the baseline later or never), where the
    /// baseline did, and where neither did first (same time, or neither converged).
    pub variant_first: usize,
    pub baseline_first: usize,
    pub first_ties: usize,
    /// Exact two-sided sign test of `variant_first` against `baseline_first`.
    pub sign_test_p: Option<f64>,
    /// The same, Holm-adjusted over the family of every variant's sign test in this
    /// comparison (one test per variant against the same baseline).
    pub sign_test_p_holm: Option<f64>,
    /// Consensus rate of the variant minus the baseline's over the pairs (`None` without
    /// pairs), with Newcombe's paired 95 % interval, and the exact McNemar test of `only_variant_converged` against
    /// `only_baseline_converged` (raw and Holm-adjusted over the variants).
    pub consensus_rate_diff: Option<f64>,
    pub consensus_rate_diff_ci: Option<(f64, f64)>,
    pub consensus_mcnemar_p: Option<f64>,
    pub consensus_mcnemar_p_holm: Option<f64>,
    /// Pairs where only the variant, resp. only the baseline, left the velocity bounds by more
    /// than the allowance; the 95 % interval of `violation_rate_diff` (Newcombe's, paired), and the
    /// exact McNemar test (raw and Holm-adjusted over the variants).
    pub violation_only_variant: usize,
    pub violation_only_baseline: usize,
    pub violation_rate_diff_ci: Option<(f64, f64)>,
    pub violation_mcnemar_p: Option<f64>,
    pub violation_mcnemar_p_holm: Option<f64>,
}

struct Rec {
    row: usize,
    converged: bool,
    time: Option<f64>,
    violation: bool,
    chattering: Option<f64>,
    energy: Option<f64>,
    obs: Option<Obs>,
}

/// Compares every variant with `baseline`.
pub fn compare(t: &Table, baseline: &str) -> Result<Vec<Comparison>, TableError> {
    let (order, by) = records(t)?;
    let Some(base) = by.get(baseline) else {
        return Err(TableError::Argument {
            path: t.path.clone(),
            arg: format!("--baseline {baseline}"),
            reason: format!(
                "no variant has this label; the file's variants: {}",
                order.join(", ")
            ),
        });
    };
    let restriction = restriction_time(t);
    let mut out: Vec<Comparison> = order
        .iter()
        .filter(|v| *v != baseline)
        .map(|v| compare_one(v, baseline, &by[v], base, &restriction))
        .collect();
    // Each column of tests is one family: every variant against the same baseline.
    let adjust = |get: fn(&Comparison) -> Option<f64>, out: &[Comparison]| {
        holm(&out.iter().map(get).collect::<Vec<_>>())
    };
    let sign = adjust(|c| c.sign_test_p, &out);
    let conv = adjust(|c| c.consensus_mcnemar_p, &out);
    let viol = adjust(|c| c.violation_mcnemar_p, &out);
    for (i, c) in out.iter_mut().enumerate() {
        c.sign_test_p_holm = sign[i];
        c.consensus_mcnemar_p_holm = conv[i];
        c.violation_mcnemar_p_holm = viol[i];
    }
    Ok(out)
}

/// The variants in order of first appearance, and each variant's rows by run.
#[allow(clippy::type_complexity)]
fn records(t: &Table) -> Result<(Vec<String>, BTreeMap<String, BTreeMap<u64, Rec>>), TableError> {
    let run = t.u64("run")?;
    let variant = t.str("variant")?;
    let outcome = t.str("outcome")?;
    let ct = t.f64("consensus_time")?;
    let vx = t.f64("v_excess")?;
    let allow = t.f64("allowance")?;
    let chat = t.f64("chattering")?;
    let energy = t.f64("control_energy")?;
    let obs = consensus_observations(t)?;
    let mut order = Vec::new();
    let mut by: BTreeMap<String, BTreeMap<u64, Rec>> = BTreeMap::new();
    for i in 0..t.rows {
        let v = variant[i].clone().unwrap_or_default();
        if !by.contains_key(&v) {
            order.push(v.clone());
        }
        by.entry(v).or_default().insert(
            run[i].unwrap_or(0),
            Rec {
                row: i,
                converged: outcome[i].as_deref() == Some("converged"),
                time: ct[i],
                violation: vx[i].unwrap_or(0.0) > allow[i].unwrap_or(f64::INFINITY),
                chattering: chat[i],
                energy: energy[i],
                obs: obs[i],
            },
        );
    }
    Ok((order, by))
}

/// What the pairs of one variant and the baseline give, before the statistics.
#[derive(Default)]
struct Pairs {
    viol_both: usize,
    /// Differences and ratios of the consensus times where both converged.
    diffs: Vec<f64>,
    ratios: Vec<f64>,
    faster: usize,
    chat_d: Vec<f64>,
    en_d: Vec<f64>,
    /// Violations of the variant minus those of the baseline.
    viol: i64,
    obs_v: Vec<Obs>,
    obs_b: Vec<Obs>,
    pair_rows: Vec<usize>,
}

/// Walks the runs both have, counting into `c` the concordant and discordant pairs.
fn pairs_of(c: &mut Comparison, rows: &BTreeMap<u64, Rec>, base: &BTreeMap<u64, Rec>) -> Pairs {
    let mut p = Pairs::default();
    for (r, a) in rows {
        let Some(b) = base.get(r) else { continue };
        c.pairs += 1;
        if let (Some(x), Some(y)) = (a.obs, b.obs) {
            p.obs_v.push(x);
            p.obs_b.push(y);
            p.pair_rows.extend([a.row, b.row]);
        }
        p.viol += a.violation as i64 - b.violation as i64;
        match (a.violation, b.violation) {
            (true, true) => p.viol_both += 1,
            (true, false) => c.violation_only_variant += 1,
            (false, true) => c.violation_only_baseline += 1,
            (false, false) => {}
        }
        match (a.converged, b.converged) {
            (true, true) => {
                c.both_converged += 1;
                if let (Some(ta), Some(tb)) = (a.time, b.time) {
                    p.diffs.push(ta - tb);
                    if tb > 0.0 {
                        p.ratios.push(ta / tb);
                    }
                    p.faster += (ta < tb) as usize;
                }
            }
            (true, false) => c.only_variant_converged += 1,
            (false, true) => c.only_baseline_converged += 1,
            (false, false) => c.neither_converged += 1,
        }
        if let (Some(x), Some(y)) = (a.chattering, b.chattering) {
            p.chat_d.push(x - y);
        }
        if let (Some(x), Some(y)) = (a.energy, b.energy) {
            p.en_d.push(x - y);
        }
    }
    p
}

/// One variant against the baseline, on the runs both have (Holm's adjustment is the caller's).
fn compare_one(
    v: &str,
    baseline: &str,
    rows: &BTreeMap<u64, Rec>,
    base: &BTreeMap<u64, Rec>,
    restriction: &impl Fn(&[usize]) -> Option<f64>,
) -> Comparison {
    let mut c = Comparison {
        variant: v.to_string(),
        baseline: baseline.into(),
        ..Comparison::default()
    };
    let p = pairs_of(&mut c, rows, base);
    c.time_diff_median = median(&p.diffs);
    c.time_diff_ci = bootstrap_ci(&p.diffs, median, RESAMPLES, BOOTSTRAP_SEED);
    c.time_ratio_median = median(&p.ratios);
    c.time_ratio_ci = bootstrap_ci(&p.ratios, median, RESAMPLES, BOOTSTRAP_SEED);
    c.share_faster = (c.both_converged > 0).then(|| p.faster as f64 / c.both_converged as f64);
    c.violation_rate_diff = if c.pairs > 0 {
        p.viol as f64 / c.pairs as f64
    } else {
        0.0
    };
    c.chattering_diff_median = median(&p.chat_d);
    c.energy_diff_median = median(&p.en_d);
    let tau = restriction(&p.pair_rows);
    if let Some(pc) =
        tau.and_then(|tau| paired_censored(&p.obs_v, &p.obs_b, tau, RESAMPLES, BOOTSTRAP_SEED))
    {
        c.censored_pairs = pc.pairs;
        c.rmst_variant = Some(pc.rmst_a);
        c.rmst_baseline = Some(pc.rmst_b);
        c.rmst_diff = Some(pc.diff);
        c.rmst_diff_se = pc.diff_se;
        c.rmst_diff_ci = pc.diff_ci;
        c.variant_first = pc.a_first;
        c.baseline_first = pc.b_first;
        c.first_ties = pc.ties;
        c.sign_test_p = Some(pc.sign_p);
    }
    let conv = newcombe_paired(
        c.both_converged,
        c.only_variant_converged,
        c.only_baseline_converged,
        c.neither_converged,
    );
    c.consensus_rate_diff = conv.map(|d| d.diff);
    c.consensus_rate_diff_ci = conv.map(|d| (d.lo, d.hi));
    let (vv, vb) = (c.violation_only_variant, c.violation_only_baseline);
    c.violation_rate_diff_ci =
        newcombe_paired(p.viol_both, vv, vb, c.pairs - p.viol_both - vv - vb).map(|d| (d.lo, d.hi));
    if c.pairs > 0 {
        c.consensus_mcnemar_p = Some(mcnemar_exact_p(
            c.only_variant_converged,
            c.only_baseline_converged,
        ));
        c.violation_mcnemar_p = Some(mcnemar_exact_p(vv, vb));
    }
    c
}

/// A p-value in a table: three significant digits, or `<1e-16`.
pub(crate) fn p_text(p: Option<f64>) -> String {
    match p {
        Some(p) if p < 1e-16 => "<1e-16".into(),
        Some(p) if p < 1e-3 => format!("{p:.2e}"),
        Some(p) => format!("{p:.3}"),
        None => "-".into(),
    }
}

/// A paired rate difference in percent with its interval: `+12.5% [3.1, 21.0]`.
fn rate_diff(d: Option<f64>, ci: Option<(f64, f64)>) -> String {
    match (d, ci) {
        (Some(d), Some((lo, hi))) => {
            format!("{:+.1}% [{:.1}, {:.1}]", 100.0 * d, 100.0 * lo, 100.0 * hi)
        }
        _ => "-".into(),
    }
}

/// A p-value and its Holm-adjusted value: `0.012 (0.036)`.
fn p_holm(p: Option<f64>, holm: Option<f64>) -> String {
    match p {
        Some(_) => format!("{} ({})", p_text(p), p_text(holm)),
        None => "-".into(),
    }
}

/// A readable table.
pub fn render(cs: &[Comparison]) -> String {
    let f = |x: Option<f64>| x.map(|v| format!("{v:.3}")).unwrap_or_else(|| "-".into());
    let ci = |x: Option<(f64, f64)>| {
        x.map(|(a, b)| format!("[{a:.3}, {b:.3}]"))
            .unwrap_or_else(|| "-".into())
    };
    use super::text::{Align::*, table};
    let header = [
        ("variant vs baseline", Left),
        ("pairs", Right),
        ("converged: both/only v/only b/neither", Right),
        ("d conv. rate [95% CI]", Right),
        ("McNemar p (Holm)", Right),
        ("dRMST", Right),
        ("dRMST 95% CI", Right),
        ("first: v/b/tie", Right),
        ("sign p (Holm)", Right),
        ("dt median", Right),
        ("dt 95% CI", Right),
        ("ratio", Right),
        ("ratio 95% CI", Right),
        ("v faster", Right),
        ("d violations [95% CI]", Right),
        ("McNemar p (Holm)", Right),
        ("d chattering", Right),
        ("d energy", Right),
    ];
    let rows: Vec<Vec<String>> = cs
        .iter()
        .map(|c| {
            vec![
                format!("{} vs {}", c.variant, c.baseline),
                c.pairs.to_string(),
                format!(
                    "{}/{}/{}/{}",
                    c.both_converged,
                    c.only_variant_converged,
                    c.only_baseline_converged,
                    c.neither_converged
                ),
                rate_diff(c.consensus_rate_diff, c.consensus_rate_diff_ci),
                p_holm(c.consensus_mcnemar_p, c.consensus_mcnemar_p_holm),
                f(c.rmst_diff),
                ci(c.rmst_diff_ci),
                format!("{}/{}/{}", c.variant_first, c.baseline_first, c.first_ties),
                p_holm(c.sign_test_p, c.sign_test_p_holm),
                f(c.time_diff_median),
                ci(c.time_diff_ci),
                f(c.time_ratio_median),
                ci(c.time_ratio_ci),
                c.share_faster
                    .map(|x| format!("{:.1}%", 100.0 * x))
                    .unwrap_or_else(|| "-".into()),
                rate_diff(
                    (c.pairs > 0).then_some(c.violation_rate_diff),
                    c.violation_rate_diff_ci,
                ),
                p_holm(c.violation_mcnemar_p, c.violation_mcnemar_p_holm),
                f(c.chattering_diff_median),
                f(c.energy_diff_median),
            ]
        })
        .collect();
    let mut s = table(&header, &rows);
    // A percentile bootstrap from a handful of pairs only repeats them (one pair gives
    // `[x, x]`): said, not hidden.
    for c in cs {
        for (what, n, shown) in [
            ("dRMST", c.censored_pairs, c.rmst_diff_ci.is_some()),
            ("dt and ratio", c.both_converged, c.time_diff_ci.is_some()),
        ] {
            if shown && n < MIN_PAIRS {
                s.push_str(&format!(
                    "warning: {} vs {}: the {what} intervals rest on {n} pair{} (fewer than {MIN_PAIRS}): a bootstrap from so few pairs is no confidence interval\n",
                    c.variant,
                    c.baseline,
                    if n == 1 { "" } else { "s" }
                ));
            }
        }
    }
    s.push_str(&super::text::wrap(
        "dRMST: restricted mean consensus time (up to the horizon, every pair kept; a run that did not converge counts as the horizon), variant minus baseline, s, with a paired bootstrap 95 % interval; d conv. rate: consensus rate, variant minus baseline, over the pairs, with Newcombe's paired 95 % interval (method 10); McNemar p: exact McNemar test of the discordant pairs (converged on one side only; beside d violations: violated on one side only); first: v/b/tie: pairs where the variant / the baseline converged first / neither; sign p: exact two-sided sign test; (Holm): the p-value Holm-adjusted over this table's variants, one family per column; dt, ratio, v faster: over the pairs where both converged (medians, bootstrap 95 % intervals); d violations: rate of v_excess > h a_max, variant minus baseline, with Newcombe's paired 95 % interval; d chattering, d energy: medians of the paired differences.\n",
    ));
    s
}
