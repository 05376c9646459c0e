//! `summarize`: per group (default: variant) the convergence, constraint and chattering
//! statistics of a results table.

use std::collections::BTreeMap;

use serde::Serialize;

use super::stats::{median, quantile};
use super::table::{Table, TableError};

/// Statistics of one group of rows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupSummary {
    /// `column=value` pairs of the grouping columns.
    pub group: String,
    /// Rows in the group.
    pub runs: usize,
    /// Rows that were simulated (not invalid_scenario or panicked).
    pub simulated: usize,
    pub converged: usize,
    /// `converged / runs`.
    pub consensus_rate: f64,
    /// Quantiles of `consensus_time` over converged rows, s.
    pub consensus_time_median: Option<f64>,
    pub consensus_time_q1: Option<f64>,
    pub consensus_time_q3: Option<f64>,
    pub consensus_time_p95: Option<f64>,
    /// Share of simulated rows with `v_excess > h a_max` (beyond the sampled-data allowance).
    pub v_beyond_allowance_rate: f64,
    /// Share of simulated rows with any `v_excess > 0`.
    pub v_any_excess_rate: f64,
    /// Largest `v_excess`.
    pub max_v_excess: f64,
    /// Largest `u_excess` (0 for every law that keeps `|u| <= u_max`).
    pub max_u_excess: f64,
    pub chattering_median: Option<f64>,
    pub switch_rate_median: Option<f64>,
    /// Largest `sliding_time / fixed_time_bound` over rows with both (<= 1: the bound held).
    pub worst_sliding_ratio: Option<f64>,
    /// Share of rows whose conditions held.
    /// `None` when no row of the group has conditions (baselines).
    pub conditions_hold_rate: Option<f64>,
    /// Rows per outcome.
    pub outcomes: BTreeMap<String, usize>,
}

/// Summaries per distinct value of the `by` columns, in order of first appearance.
pub fn summarize(t: &Table, by: &[String]) -> Result<Vec<GroupSummary>, TableError> {
    let outcome = t.str("outcome")?;
    let ct = t.f64("consensus_time")?;
    let v_excess = t.f64("v_excess")?;
    let allowance = t.f64("allowance")?;
    let u_excess = t.f64("u_excess")?;
    let chat = t.f64("chattering")?;
    let sw = t.f64("switch_rate")?;
    let slide = t.f64("sliding_time")?;
    let bound = t.f64("fixed_time_bound")?;
    let holds = t.bool("conditions_hold")?;

    let mut order: Vec<String> = Vec::new();
    let mut rows: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for i in 0..t.rows {
        let key = by
            .iter()
            .map(|c| t.text(c, i).map(|v| format!("{c}={v}")))
            .collect::<Result<Vec<_>, _>>()?
            .join(", ");
        if !rows.contains_key(&key) {
            order.push(key.clone());
        }
        rows.entry(key).or_default().push(i);
    }
    let mut out = Vec::new();
    for key in order {
        let idx = &rows[&key];
        let sim: Vec<usize> = idx
            .iter()
            .copied()
            .filter(|&i| v_excess[i].is_some())
            .collect();
        let times: Vec<f64> = idx
            .iter()
            .filter(|&&i| outcome[i].as_deref() == Some("converged"))
            .filter_map(|&i| ct[i])
            .collect();
        let rate = |f: &dyn Fn(usize) -> bool| {
            if sim.is_empty() {
                0.0
            } else {
                sim.iter().filter(|&&i| f(i)).count() as f64 / sim.len() as f64
            }
        };
        let vals = |c: &[Option<f64>]| -> Vec<f64> { idx.iter().filter_map(|&i| c[i]).collect() };
        let mut outcomes = BTreeMap::new();
        for &i in idx {
            *outcomes
                .entry(outcome[i].clone().unwrap_or_default())
                .or_insert(0) += 1;
        }
        let ratios: Vec<f64> = idx
            .iter()
            .filter_map(|&i| Some(slide[i]? / bound[i]?))
            .collect();
        out.push(GroupSummary {
            group: key.clone(),
            runs: idx.len(),
            simulated: sim.len(),
            converged: times.len(),
            consensus_rate: times.len() as f64 / idx.len() as f64,
            consensus_time_median: median(&times),
            consensus_time_q1: quantile(&times, 0.25),
            consensus_time_q3: quantile(&times, 0.75),
            consensus_time_p95: quantile(&times, 0.95),
            v_beyond_allowance_rate: rate(&|i| {
                v_excess[i].unwrap_or(0.0) > allowance[i].unwrap_or(0.0)
            }),
            v_any_excess_rate: rate(&|i| v_excess[i].unwrap_or(0.0) > 0.0),
            max_v_excess: vals(v_excess).into_iter().fold(0.0, f64::max),
            max_u_excess: vals(u_excess).into_iter().fold(0.0, f64::max),
            chattering_median: median(&vals(chat)),
            switch_rate_median: median(&vals(sw)),
            worst_sliding_ratio: ratios.iter().copied().reduce(f64::max),
            conditions_hold_rate: {
                let known: Vec<bool> = idx.iter().filter_map(|&i| holds[i]).collect();
                (!known.is_empty())
                    .then(|| known.iter().filter(|&&h| h).count() as f64 / known.len() as f64)
            },
            outcomes,
        });
    }
    Ok(out)
}

fn f(x: Option<f64>, digits: usize) -> String {
    x.map(|v| format!("{v:.digits$}"))
        .unwrap_or_else(|| "-".into())
}

/// A readable table.
pub fn render(s: &[GroupSummary]) -> String {
    let mut out = format!(
        "{:<28} {:>6} {:>7} {:>9} {:>17} {:>9} {:>9} {:>9} {:>10} {:>10} {:>9} {:>8}  outcomes\n",
        "group",
        "runs",
        "conv",
        "ct med",
        "ct IQR",
        "ct p95",
        "v>allow",
        "v>0",
        "max u_exc",
        "chatter",
        "switch/s",
        "slide/T"
    );
    for g in s {
        let iqr = match (g.consensus_time_q1, g.consensus_time_q3) {
            (Some(a), Some(b)) => format!("[{a:.2}, {b:.2}]"),
            _ => "-".into(),
        };
        let outcomes: Vec<String> = g.outcomes.iter().map(|(k, v)| format!("{k}={v}")).collect();
        out.push_str(&format!(
            "{:<28} {:>6} {:>6.1}% {:>9} {:>17} {:>9} {:>8.1}% {:>8.1}% {:>10.2e} {:>10} {:>9} {:>8}  {}\n",
            g.group,
            g.runs,
            100.0 * g.consensus_rate,
            f(g.consensus_time_median, 2),
            iqr,
            f(g.consensus_time_p95, 2),
            100.0 * g.v_beyond_allowance_rate,
            100.0 * g.v_any_excess_rate,
            g.max_u_excess,
            f(g.chattering_median, 2),
            f(g.switch_rate_median, 1),
            f(g.worst_sliding_ratio, 3),
            outcomes.join(" ")
        ));
    }
    out
}

/// CSV with a header row.
pub fn csv(s: &[GroupSummary]) -> String {
    let mut out = String::from(
        "group,runs,simulated,converged,consensus_rate,consensus_time_median,consensus_time_q1,consensus_time_q3,consensus_time_p95,v_beyond_allowance_rate,v_any_excess_rate,max_v_excess,max_u_excess,chattering_median,switch_rate_median,worst_sliding_ratio,conditions_hold_rate,outcomes\n",
    );
    let o = |x: Option<f64>| x.map(|v| v.to_string()).unwrap_or_default();
    for g in s {
        let outcomes: Vec<String> = g.outcomes.iter().map(|(k, v)| format!("{k}={v}")).collect();
        out.push_str(&format!(
            "\"{}\",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},\"{}\"\n",
            g.group.replace('"', "\"\""),
            g.runs,
            g.simulated,
            g.converged,
            g.consensus_rate,
            o(g.consensus_time_median),
            o(g.consensus_time_q1),
            o(g.consensus_time_q3),
            o(g.consensus_time_p95),
            g.v_beyond_allowance_rate,
            g.v_any_excess_rate,
            g.max_v_excess,
            g.max_u_excess,
            o(g.chattering_median),
            o(g.switch_rate_median),
            o(g.worst_sliding_ratio),
            o(g.conditions_hold_rate),
            outcomes.join(" ")
        ));
    }
    out
}
