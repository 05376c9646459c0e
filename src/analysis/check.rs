//! `check`: regression tracking of convergence metrics against a reference summary
//! (`results/reference/*.json`), like a test.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::summary::{GroupSummary, summarize};
use crate::store::keys;
use crate::store::table::{Table, TableError};

/// Which way is better for a statistic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Better {
    Higher,
    Lower,
    /// Neither: a difference is only "changed".
    None,
}

/// One tracked statistic with its tolerance `|now - ref| <= abs + rel |ref|`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tracked {
    /// `null` when the statistic does not exist (e.g. no run converged); non-finite values
    /// are written as "inf", "-inf", "nan" (`crate::json`).
    #[serde(deserialize_with = "crate::json::opt_f64")]
    pub value: Option<f64>,
    pub abs: f64,
    pub rel: f64,
    pub better: Better,
}

/// Per-variant statistics of the reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VariantRef {
    pub variant: String,
    pub stats: BTreeMap<String, Tracked>,
}

/// A reference file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RegressionReference {
    pub sweep: String,
    /// [`sweep_hash`] of the sweep text the reference was written from: a results file of an
    /// edited sweep (same name and seed) is refused.
    #[serde(default)]
    pub sweep_hash: String,
    pub seed: String,
    pub commit: String,
    /// Why each kind of tolerance is what it is.
    pub tolerances: BTreeMap<String, String>,
    pub variants: Vec<VariantRef>,
}

impl RegressionReference {
    /// Reads a reference file written by `check --write-reference`.
    pub fn load(path: &std::path::Path) -> Result<Self, crate::error::InputError> {
        use crate::error::InputError;
        let text = InputError::read(path)?;
        serde_json::from_str(&text).map_err(|e| InputError::Parse {
            path: path.to_path_buf(),
            line: e.line(),
            column: e.column(),
            message: format!("not a reference file: {e}"),
        })
    }
}

/// Relative tolerance of continuous statistics: absorbs last-bit differences between math
/// libraries (tanh, pow, sin) in quantiles and medians of per-run values.
pub(crate) const CONTINUOUS_REL: f64 = 1e-9;

fn why() -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert(
        "exact (abs = 0, rel = 0)".into(),
        "counts and rates (runs, converged, outcome counts, violation rates) and the Wilson bounds computed from them: the sweep is deterministic, so on any machine they \
are identical unless the numerics changed; a last-bit difference could only flip one sgn(e) at e = 0 exactly, which the peers' \
cross-check never saw"
            .into(),
    );
    m.insert(
        format!("continuous (rel = {CONTINUOUS_REL:e})"),
        "quantiles of consensus time (over the converged runs, and Kaplan-Meier with the median's interval), the restricted mean and its standard error, medians of chattering and switch rate, worst sliding ratio, max u_excess: per-run values \
agree to about 1e-14 between math libraries (the peers' README), so 1e-9 relative absorbs libm differences and still catches \
any change of the numerics"
            .into(),
    );
    m
}

fn stats_of(g: &GroupSummary) -> BTreeMap<String, Tracked> {
    let exact = |v: f64, better| Tracked {
        value: Some(v),
        abs: 0.0,
        rel: 0.0,
        better,
    };
    let cont = |v: Option<f64>, better| Tracked {
        value: v,
        abs: 0.0,
        rel: CONTINUOUS_REL,
        better,
    };
    let mut m = BTreeMap::new();
    m.insert("runs".into(), exact(g.runs as f64, Better::None));
    m.insert(
        "converged".into(),
        exact(g.converged as f64, Better::Higher),
    );
    m.insert(
        "consensus_rate".into(),
        exact(g.consensus_rate, Better::Higher),
    );
    m.insert(
        "consensus_time_median".into(),
        cont(g.consensus_time_median, Better::Lower),
    );
    // Censored consensus time: Kaplan–Meier quartiles (null beyond the horizon) with the
    // median's interval, restricted mean and its standard error; interval bounds and standard
    // errors have no better direction.
    let km = &g.consensus_time_km;
    for (name, v, better) in [
        ("km_median", km.median.estimate, Better::Lower),
        ("km_median_lo", km.median.lo, Better::None),
        ("km_median_hi", km.median.hi, Better::None),
        ("km_q1", km.q1.estimate, Better::Lower),
        ("km_q3", km.q3.estimate, Better::Lower),
        ("rmst", km.rmst.map(|r| r.estimate), Better::Lower),
        ("rmst_se", km.rmst.map(|r| r.se), Better::None),
    ] {
        m.insert(name.into(), cont(v, better));
    }
    // Wilson bounds: functions of the counts, computed exactly the same on any machine.
    if let Some(r) = g.consensus {
        m.insert("consensus_rate_lo".into(), exact(r.lo, Better::None));
        m.insert("consensus_rate_hi".into(), exact(r.hi, Better::None));
    }
    if let Some(r) = g.v_beyond_allowance {
        m.insert(
            "v_beyond_allowance_rate_hi".into(),
            exact(r.hi, Better::Lower),
        );
    }
    m.insert(
        "consensus_time_q1".into(),
        cont(g.consensus_time_q1, Better::Lower),
    );
    m.insert(
        "consensus_time_q3".into(),
        cont(g.consensus_time_q3, Better::Lower),
    );
    m.insert(
        "consensus_time_p95".into(),
        cont(g.consensus_time_p95, Better::Lower),
    );
    m.insert(
        "v_beyond_allowance_rate".into(),
        exact(g.v_beyond_allowance_rate, Better::Lower),
    );
    m.insert(
        "v_any_excess_rate".into(),
        exact(g.v_any_excess_rate, Better::Lower),
    );
    m.insert(
        "max_u_excess".into(),
        cont(Some(g.max_u_excess), Better::Lower),
    );
    m.insert(
        "chattering_median".into(),
        cont(g.chattering_median, Better::Lower),
    );
    m.insert(
        "switch_rate_median".into(),
        cont(g.switch_rate_median, Better::Lower),
    );
    m.insert(
        "worst_sliding_ratio".into(),
        cont(g.worst_sliding_ratio, Better::Lower),
    );
    for (k, v) in &g.outcomes {
        let better = match k.as_str() {
            "converged" => Better::Higher,
            "non_finite" | "panicked" | "invalid_scenario" => Better::Lower,
            _ => Better::None,
        };
        m.insert(format!("outcome_{k}"), exact(*v as f64, better));
    }
    m
}

/// The identity of a sweep text: FNV-1a (64 bits) of its bytes, as `fnv1a64:<hex>`. Any
/// edit of the file (a value, a variant, a comment) changes it.
pub fn sweep_hash(text: &str) -> String {
    let h = text.bytes().fold(0xcbf29ce484222325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x100000001b3)
    });
    format!("fnv1a64:{h:016x}")
}

/// Builds the reference of a results table (refused for a table without rows: a reference
/// of nothing would pass anything).
pub fn reference_of(t: &Table) -> Result<RegressionReference, TableError> {
    if t.rows == 0 {
        return Err(TableError::Empty {
            path: t.path.clone(),
        });
    }
    let groups = summarize(t, &["variant".to_string()])?;
    Ok(RegressionReference {
        sweep: t
            .metadata
            .get(keys::SWEEP_NAME)
            .cloned()
            .unwrap_or_default(),
        sweep_hash: sweep_hash(
            t.metadata
                .get(keys::SWEEP_TEXT)
                .map(|s| s.as_str())
                .unwrap_or(""),
        ),
        seed: t.metadata.get(keys::SEED).cloned().unwrap_or_default(),
        commit: t.metadata.get(keys::COMMIT).cloned().unwrap_or_default(),
        tolerances: why(),
        variants: groups
            .iter()
            .map(|g| VariantRef {
                variant: g.group.trim_start_matches("variant=").to_string(),
                stats: stats_of(g),
            })
            .collect(),
    })
}

/// Verdict of one statistic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Same,
    Better,
    Worse,
    Changed,
}

/// One line of a check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Line {
    pub variant: String,
    pub statistic: String,
    pub reference: Option<f64>,
    pub now: Option<f64>,
    pub verdict: Verdict,
}

/// The result of a check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    /// What was compared with what (the builds of the reference and of the file).
    pub notes: Vec<String>,
    /// Problems that fail the check by themselves (sweep, sweep text or seed mismatch, a
    /// variant or tracked statistic the reference does not cover).
    pub mismatches: Vec<String>,
    pub lines: Vec<Line>,
}

impl Check {
    /// Passes: no mismatch and nothing worse beyond its tolerance.
    pub fn passed(&self) -> bool {
        self.mismatches.is_empty() && self.lines.iter().all(|l| l.verdict != Verdict::Worse)
    }
}

fn verdict(t: &Tracked, now: Option<f64>) -> Verdict {
    match (t.value, now) {
        (None, None) => Verdict::Same,
        // Equal infinities, or NaN on both sides (read back from "inf", "nan"), are the same.
        (Some(r), Some(n)) if r == n || (r.is_nan() && n.is_nan()) => Verdict::Same,
        (Some(r), Some(n)) if (n - r).abs() <= t.abs + t.rel * r.abs() => Verdict::Same,
        (Some(r), Some(n)) => match t.better {
            Better::Higher if n > r => Verdict::Better,
            Better::Lower if n < r => Verdict::Better,
            Better::None => Verdict::Changed,
            _ => Verdict::Worse,
        },
        // A statistic appearing or disappearing (e.g. no run converged any more).
        (Some(_), None) => match t.better {
            Better::None => Verdict::Changed,
            _ => Verdict::Worse,
        },
        (None, Some(_)) => Verdict::Changed,
    }
}

/// Compares a results table with a reference.
pub fn check(t: &Table, r: &RegressionReference) -> Result<Check, TableError> {
    let now = reference_of(t)?;
    let mut c = Check {
        notes: vec![format!(
            "reference written from build {}; results file from build {}",
            r.commit, now.commit
        )],
        mismatches: vec![],
        lines: vec![],
    };
    if r.sweep_hash.is_empty() {
        c.mismatches.push(
            "the reference records no sweep hash (written by an older build): regenerate it with --write-reference".into(),
        );
    } else if now.sweep_hash != r.sweep_hash {
        c.mismatches.push(format!(
            "the sweep text differs from the reference's ({} vs {}): the sweep was edited; regenerate the reference if that was intended",
            now.sweep_hash, r.sweep_hash
        ));
    }
    for vn in &now.variants {
        match r.variants.iter().find(|v| v.variant == vn.variant) {
            None => c.mismatches.push(format!(
                "variant `{}` of the results file is not in the reference",
                vn.variant
            )),
            Some(vr) => {
                for name in vn.stats.keys() {
                    if !name.starts_with("outcome_") && !vr.stats.contains_key(name) {
                        c.mismatches.push(format!(
                            "the reference does not track `{name}` of variant `{}`",
                            vn.variant
                        ));
                    }
                }
            }
        }
    }
    if now.sweep != r.sweep {
        c.mismatches.push(format!(
            "sweep `{}` differs from the reference's `{}`",
            now.sweep, r.sweep
        ));
    }
    if now.seed != r.seed {
        c.mismatches.push(format!(
            "seed {} differs from the reference's {}",
            now.seed, r.seed
        ));
    }
    for vr in &r.variants {
        let Some(vn) = now.variants.iter().find(|v| v.variant == vr.variant) else {
            c.mismatches.push(format!(
                "variant `{}` of the reference is missing",
                vr.variant
            ));
            continue;
        };
        for (name, tr) in &vr.stats {
            let n = vn.stats.get(name).and_then(|s| s.value);
            // An outcome that no longer occurs counts as 0.
            let n = if n.is_none() && name.starts_with("outcome_") {
                Some(0.0)
            } else {
                n
            };
            c.lines.push(Line {
                variant: vr.variant.clone(),
                statistic: name.clone(),
                reference: tr.value,
                now: n,
                verdict: verdict(tr, n),
            });
        }
        for (name, tn) in &vn.stats {
            if !vr.stats.contains_key(name) {
                let zero = Tracked {
                    value: name.starts_with("outcome_").then_some(0.0),
                    ..tn.clone()
                };
                c.lines.push(Line {
                    variant: vr.variant.clone(),
                    statistic: name.clone(),
                    reference: zero.value,
                    now: tn.value,
                    verdict: verdict(&zero, tn.value),
                });
            }
        }
    }
    Ok(c)
}

/// A readable report of a check.
pub fn render(c: &Check) -> String {
    let f = |x: Option<f64>| {
        x.map(|v| format!("{v:.10}"))
            .unwrap_or_else(|| "null".into())
    };
    let mut s = String::new();
    for n in &c.notes {
        s.push_str(&super::text::wrap(&format!("{n}\n")));
    }
    for m in &c.mismatches {
        s.push_str(&super::text::wrap(&format!("MISMATCH: {m}\n")));
    }
    use super::text::{Align::*, table};
    let mut rows = Vec::new();
    for l in &c.lines {
        // Counts (runs, converged, outcome counts) as integers, everything else in full.
        let count = l.statistic == "runs"
            || l.statistic == "converged"
            || l.statistic.starts_with("outcome_");
        let f = |x: Option<f64>| match x {
            Some(v) if count && v.fract() == 0.0 && v.abs() < 1e15 => format!("{v:.0}"),
            x => f(x),
        };
        let d = match (l.reference, l.now) {
            (Some(a), Some(b)) if count => format!("{:+}", b - a),
            (Some(a), Some(b)) => format!("{:+.3e}", b - a),
            _ => "-".into(),
        };
        let v = match l.verdict {
            Verdict::Same => "same",
            Verdict::Better => "better",
            Verdict::Worse => "WORSE",
            Verdict::Changed => "changed",
        };
        rows.push(vec![
            l.variant.clone(),
            l.statistic.clone(),
            f(l.reference),
            f(l.now),
            d,
            v.to_string(),
        ]);
    }
    s.push_str(&table(
        &[
            ("variant", Left),
            ("statistic", Left),
            ("reference", Right),
            ("now", Right),
            ("difference", Right),
            ("verdict", Left),
        ],
        &rows,
    ));
    s.push_str(if c.passed() {
        "check passed\n"
    } else {
        "check FAILED\n"
    });
    s
}
