//! `summarize`: per group (default: variant) the convergence, constraint and chattering
//! statistics of a results table. Consensus time is treated as right-censored at the horizon
//! (Kaplan–Meier median and quartiles with Brookmeyer–Crowley intervals, restricted mean with
//! its standard error); every rate carries its Wilson 95 % interval and Monte-Carlo standard
//! error. Definitions: `docs/statistics.md`.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::stats::{
    CensoredSummary, Mean, MedianCi, Obs, Quantile, Rate, censor_time, mean_se, median, median_ci,
    quantile, wilson,
};
use crate::store::keys;
use crate::store::table::{Table, TableError};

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
    /// `consensus_rate` with its Wilson 95 % interval and Monte-Carlo standard error.
    pub consensus: Option<Rate>,
    /// Consensus time as a right-censored time: events at `consensus_time` for converged rows,
    /// censored at the horizon for `not_converged` and `non_finite` rows, other rows left out.
    /// Kaplan–Meier quartiles with 95 % intervals and the restricted mean up to the horizon.
    pub consensus_time_km: CensoredSummary,
    /// Quantiles of `consensus_time` over the converged rows only (type 7), s: conditional on
    /// converging, so not comparable between groups that converge at different rates.
    pub consensus_time_median: Option<f64>,
    pub consensus_time_q1: Option<f64>,
    pub consensus_time_q3: Option<f64>,
    pub consensus_time_p95: Option<f64>,
    /// Share of simulated rows with `v_excess > h a_max` (beyond the sampled-data allowance).
    pub v_beyond_allowance_rate: f64,
    /// Share of simulated rows with any `v_excess > 0`.
    pub v_any_excess_rate: f64,
    /// The two velocity rates with their Wilson intervals (over the simulated rows).
    pub v_beyond_allowance: Option<Rate>,
    pub v_any_excess: Option<Rate>,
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
    /// `conditions_hold_rate` with its Wilson interval (over the rows with conditions).
    pub conditions_hold: Option<Rate>,
    /// Rows whose covering result the paper proves (`proven`), over the rows with conditions,
    /// with its Wilson interval. `None` without conditions or without the column.
    pub proven: Option<Rate>,
    /// Rows a proven result covers with every condition holding (`proven` and
    /// `conditions_hold`), over the rows with conditions: the rows where the theorem promises
    /// something. An unproven extension (the filtered reference with asymmetric bounds, a
    /// switching term other than `sgn`) whose inequalities hold is counted in
    /// `conditions_hold`, never here.
    pub admissible: Option<Rate>,
    /// Rows per outcome.
    pub outcomes: BTreeMap<String, usize>,
    /// Share of the group's rows per outcome, with Wilson intervals.
    pub outcome_rates: BTreeMap<String, Rate>,
    /// `t10` (the first time from which `D <= D(0)/10` for good) as a right-censored time,
    /// treated like consensus time (simulated rows without it censored at the horizon);
    /// `None` for a table without the column.
    pub t10_km: Option<CensoredSummary>,
    /// `t100` (`D <= D(0)/100`) likewise.
    pub t100_km: Option<CensoredSummary>,
    /// Mean `iae` (integral of `D(t)` over the run) with its standard error, over the rows
    /// with a finite value.
    pub iae: Option<Mean>,
    /// Median `control_energy` (`h sum_k sum_i u^2`).
    pub control_energy_median: Option<f64>,
    /// The steady-state disagreement `disagreement_tail` (the mean of `D` over the last tenth
    /// of the horizon): its median over the rows with a value, with the order-statistic 95 %
    /// interval; `None` for a table without the column.
    pub disagreement_tail: Option<MedianCi>,
}

/// A "first time that ..." column as censored observations (see
/// [`consensus_observations`]): simulated rows (converged, not_converged, non_finite) give an
/// event at the column's value or, where it is null, a censoring at the horizon; other rows
/// give `None`. `None` for a table without the column.
pub(crate) fn time_observations(
    t: &Table,
    column: &str,
) -> Result<Option<Vec<Option<Obs>>>, TableError> {
    let Ok(c) = t.f64(column) else {
        return Ok(None);
    };
    let outcome = t.str("outcome")?;
    let per_row = t.f64("horizon").ok();
    let h = horizon(t);
    Ok(Some(
        (0..t.rows)
            .map(|i| {
                let hi = per_row.and_then(|c| c[i]).or(h)?;
                let simulated = matches!(
                    outcome[i].as_deref(),
                    Some("converged") | Some("not_converged") | Some("non_finite")
                );
                censor_time(simulated, c[i], hi)
            })
            .collect(),
    ))
}

/// The horizon of a results table (the censoring time of consensus time): the sweep's
/// `horizon` from the file's metadata; without it (a hand-made table), the largest finite
/// `consensus_time` of the table.
pub fn horizon(t: &Table) -> Option<f64> {
    let from_sweep = t
        .metadata
        .get(keys::SWEEP_TEXT)
        .and_then(|s| s.parse::<toml::Table>().ok())
        .and_then(|v| match v.get("horizon") {
            Some(toml::Value::Float(h)) => Some(*h),
            Some(toml::Value::Integer(h)) => Some(*h as f64),
            _ => None,
        });
    from_sweep.or_else(|| {
        t.f64("consensus_time")
            .ok()?
            .iter()
            .flatten()
            .copied()
            .filter(|x| x.is_finite())
            .reduce(f64::max)
    })
}

/// The restriction time of the restricted mean of a group of rows: the smallest horizon of the
/// group's rows where the file has a `horizon` column (every run is followed that long), else
/// the table's [`horizon`].
pub(crate) fn restriction_time(t: &Table) -> impl Fn(&[usize]) -> Option<f64> + '_ {
    let per_row = t.f64("horizon").ok();
    let h = horizon(t);
    move |rows: &[usize]| match per_row {
        Some(c) => rows
            .iter()
            .filter_map(|&i| c[i])
            .filter(|x| x.is_finite())
            .reduce(f64::min)
            .or(h),
        None => h,
    }
}

/// The consensus time of every row as a censored observation: converged rows are events at
/// their `consensus_time`; `not_converged` and `non_finite` rows (a run that blew up never
/// converged) are censored at the horizon (the row's `horizon` column where the file has one,
/// else [`horizon`]); rows that were not simulated (`invalid_scenario`, `panicked`) and
/// converged rows without a finite time are `None` (left out, and counted as excluded).
pub fn consensus_observations(t: &Table) -> Result<Vec<Option<Obs>>, TableError> {
    let outcome = t.str("outcome")?;
    let ct = t.f64("consensus_time")?;
    let per_row = t.f64("horizon").ok();
    let h = horizon(t);
    Ok((0..t.rows)
        .map(|i| {
            let hi = per_row.and_then(|c| c[i]).or(h)?;
            match outcome[i].as_deref() {
                Some("converged") => ct[i]
                    .is_some()
                    .then(|| censor_time(true, ct[i], hi))
                    .flatten(),
                Some("not_converged") | Some("non_finite") => censor_time(true, None, hi),
                _ => None,
            }
        })
        .collect())
}

/// One grouping column: its values as text, or `column:q`, a numeric column cut into `q`
/// bins at its type-7 quantiles over the table's rows (`algebraic_connectivity:4`: quartile
/// bins; every variant of a run falls in the run's bin).
/// The most quantile bins `--by column:q` makes (percentiles): beyond, bins hold too few
/// runs for their statistics, and the edges alone would take memory in proportion to `q`.
pub(crate) const MAX_BINS: usize = 100;

enum By {
    Text(String),
    Bins { column: String, edges: Vec<f64> },
}

impl By {
    fn of(t: &Table, spec: &str) -> Result<By, TableError> {
        let Some((column, q)) = spec.rsplit_once(':') else {
            return Ok(By::Text(spec.to_string()));
        };
        let q: usize = match q.parse() {
            Ok(q) if (2..=MAX_BINS).contains(&q) => q,
            _ => {
                return Err(TableError::Argument {
                    path: t.path.clone(),
                    arg: spec.to_string(),
                    reason: format!(
                        "`column:q` takes a bin count q from 2 to {MAX_BINS} (q quantile bins of the column), got `{q}`"
                    ),
                });
            }
        };
        let mut v: Vec<f64> = t
            .f64(column)?
            .iter()
            .flatten()
            .copied()
            .filter(|x| x.is_finite())
            .collect();
        v.sort_by(f64::total_cmp);
        let edges = if v.is_empty() {
            vec![]
        } else {
            (0..=q)
                .map(|k| crate::stats::quantile_sorted(&v, k as f64 / q as f64))
                .collect()
        };
        Ok(By::Bins {
            column: column.to_string(),
            edges,
        })
    }

    /// The group label part of row `i` and, for bins, the bin's index (nulls last).
    fn part(&self, t: &Table, i: usize) -> Result<(String, Option<usize>), TableError> {
        match self {
            By::Text(c) => Ok((format!("{c}={}", t.text(c, i)?), None)),
            By::Bins { column, edges } => {
                let x = t.f64(column)?[i].filter(|x| x.is_finite());
                let (Some(x), false) = (x, edges.is_empty()) else {
                    return Ok((format!("{column}=null"), Some(usize::MAX)));
                };
                let q = edges.len() - 1;
                // Bin k holds [edge_k, edge_{k+1}), the last one both ends.
                let k = edges[1..q].partition_point(|&e| e <= x);
                let close = if k + 1 == q { "]" } else { ")" };
                Ok((
                    format!(
                        "{column} in [{}, {}{close}",
                        sig3(edges[k]),
                        sig3(edges[k + 1])
                    ),
                    Some(k),
                ))
            }
        }
    }
}

fn sig3(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let d = (3 - 1 - x.abs().log10().floor() as i32).max(0) as usize;
    let t = format!("{x:.d$}");
    if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t
    }
}

/// The groups of `by` (see [`summarize`]): their keys in order, and each group's rows.
#[allow(clippy::type_complexity)]
fn groups(
    t: &Table,
    by: &[String],
) -> Result<(Vec<String>, BTreeMap<String, Vec<usize>>), TableError> {
    let mut order: Vec<String> = Vec::new();
    let mut rows: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    let cols: Vec<By> = by.iter().map(|c| By::of(t, c)).collect::<Result<_, _>>()?;
    // Sort keys: the rank of each part (first appearance of a value, or the bin's index).
    let mut ranks: Vec<BTreeMap<String, usize>> = vec![BTreeMap::new(); cols.len()];
    let mut sort_key: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for i in 0..t.rows {
        let mut parts = Vec::with_capacity(cols.len());
        let mut key_rank = Vec::with_capacity(cols.len());
        for (c, rank) in cols.iter().zip(ranks.iter_mut()) {
            let (part, bin) = c.part(t, i)?;
            let next = rank.len();
            key_rank.push(bin.unwrap_or(*rank.entry(part.clone()).or_insert(next)));
            parts.push(part);
        }
        let key = parts.join(", ");
        if !rows.contains_key(&key) {
            order.push(key.clone());
            sort_key.insert(key.clone(), key_rank);
        }
        rows.entry(key).or_default().push(i);
    }
    if cols.iter().any(|c| matches!(c, By::Bins { .. })) {
        order.sort_by(|a, b| sort_key[a].cmp(&sort_key[b]));
    }
    Ok((order, rows))
}

/// Summaries per distinct value of the `by` columns (`column:q` cuts a numeric column into `q`
/// quantile bins), in order of first appearance (with bins: by value, then by bin).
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
    // Older files have no `proven` column: then nothing is known to be admissible.
    let proven_col = t.bool("proven").ok();
    let obs = consensus_observations(t)?;
    let restriction = restriction_time(t);
    let t10 = time_observations(t, "t10")?;
    let t100 = time_observations(t, "t100")?;
    let iae = t.f64("iae").ok();
    let energy = t.f64("control_energy").ok();
    let tail = t.f64("disagreement_tail").ok();

    let (order, rows) = groups(t, by)?;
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
        let wilson_of =
            |f: &dyn Fn(usize) -> bool| wilson(sim.iter().filter(|&&i| f(i)).count(), sim.len());
        let beyond = |i: usize| v_excess[i].unwrap_or(0.0) > allowance[i].unwrap_or(0.0);
        let any = |i: usize| v_excess[i].unwrap_or(0.0) > 0.0;
        let group_obs: Vec<Obs> = idx.iter().filter_map(|&i| obs[i]).collect();
        let excluded = idx.len() - group_obs.len();
        let known: Vec<bool> = idx.iter().filter_map(|&i| holds[i]).collect();
        let held = known.iter().filter(|&&h| h).count();
        let (proven, admissible) = match proven_col {
            Some(pc) => {
                let with: Vec<usize> = idx
                    .iter()
                    .copied()
                    .filter(|&i| holds[i].is_some())
                    .collect();
                let pr = |i: usize| pc[i] == Some(true);
                (
                    wilson(with.iter().filter(|&&i| pr(i)).count(), with.len()),
                    wilson(
                        with.iter()
                            .filter(|&&i| pr(i) && holds[i] == Some(true))
                            .count(),
                        with.len(),
                    ),
                )
            }
            None => (None, None),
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
            consensus: wilson(times.len(), idx.len()),
            consensus_time_km: CensoredSummary::of(&group_obs, restriction(idx), excluded),
            consensus_time_median: median(&times),
            consensus_time_q1: quantile(&times, 0.25),
            consensus_time_q3: quantile(&times, 0.75),
            consensus_time_p95: quantile(&times, 0.95),
            v_beyond_allowance_rate: rate(&beyond),
            v_any_excess_rate: rate(&any),
            v_beyond_allowance: wilson_of(&beyond),
            v_any_excess: wilson_of(&any),
            max_v_excess: vals(v_excess).into_iter().fold(0.0, f64::max),
            max_u_excess: vals(u_excess).into_iter().fold(0.0, f64::max),
            chattering_median: median(&vals(chat)),
            switch_rate_median: median(&vals(sw)),
            worst_sliding_ratio: ratios.iter().copied().reduce(f64::max),
            conditions_hold_rate: (!known.is_empty()).then(|| held as f64 / known.len() as f64),
            conditions_hold: wilson(held, known.len()),
            proven,
            admissible,
            outcome_rates: outcomes
                .iter()
                .filter_map(|(k, &v)| Some((k.clone(), wilson(v, idx.len())?)))
                .collect(),
            outcomes,
            t10_km: t10.as_ref().map(|o| censored_of(o, idx, restriction(idx))),
            t100_km: t100.as_ref().map(|o| censored_of(o, idx, restriction(idx))),
            iae: iae.and_then(|c| mean_se(&vals(c))),
            control_energy_median: energy.and_then(|c| median(&vals(c))),
            disagreement_tail: tail.and_then(|c| median_ci(&vals(c))),
        });
    }
    Ok(out)
}

fn censored_of(obs: &[Option<Obs>], idx: &[usize], horizon: Option<f64>) -> CensoredSummary {
    let o: Vec<Obs> = idx.iter().filter_map(|&i| obs[i]).collect();
    CensoredSummary::of(&o, horizon, idx.len() - o.len())
}

/// A mean and its standard error, `12.3 ± 0.4`.
pub(crate) fn mean_text(m: &Option<Mean>, digits: usize) -> String {
    match m {
        Some(Mean {
            mean, se: Some(se), ..
        }) => format!("{mean:.digits$} ± {se:.digits$}"),
        Some(Mean { mean, se: None, .. }) => format!("{mean:.digits$}"),
        None => "-".into(),
    }
}

/// The Kaplan–Meier median and the restricted mean of an optional censored time,
/// `3.21 / 4.05 ± 0.10`.
pub(crate) fn censored_text(c: &Option<CensoredSummary>, digits: usize) -> String {
    match c {
        Some(c) if c.n > 0 => format!(
            "{} / {}",
            time_or_beyond(c.median.estimate, c, digits),
            rmst_text(c, digits)
        ),
        _ => "-".into(),
    }
}

fn f(x: Option<f64>, digits: usize) -> String {
    x.map(|v| format!("{v:.digits$}"))
        .unwrap_or_else(|| "-".into())
}

/// A time of a censored summary: the value, `>H` when it lies beyond the horizon `H`, `-`
/// without data.
pub(crate) fn time_or_beyond(x: Option<f64>, c: &CensoredSummary, digits: usize) -> String {
    match (x, c.horizon) {
        (Some(v), _) => format!("{v:.digits$}"),
        (None, Some(h)) if c.n > 0 => format!(">{h}"),
        _ => "-".into(),
    }
}

/// A quantile and its interval as `est [lo, hi]`.
pub(crate) fn quantile_text(q: &Quantile, c: &CensoredSummary, digits: usize) -> String {
    if c.n == 0 {
        return "-".into();
    }
    format!(
        "{} [{}, {}]",
        time_or_beyond(q.estimate, c, digits),
        time_or_beyond(q.lo, c, digits),
        time_or_beyond(q.hi, c, digits)
    )
}

/// A rate and its Wilson interval in percent, `89.2% [86.8, 91.3]`.
pub(crate) fn rate_text(r: &Option<Rate>) -> String {
    match r {
        Some(r) => format!(
            "{:.1}% [{:.1}, {:.1}]",
            100.0 * r.rate,
            100.0 * r.lo,
            100.0 * r.hi
        ),
        None => "-".into(),
    }
}

/// The restricted mean and its standard error, `31.20 ± 0.45`.
pub(crate) fn rmst_text(c: &CensoredSummary, digits: usize) -> String {
    match c.rmst {
        Some(r) => format!("{:.digits$} ± {:.digits$}", r.estimate, r.se),
        None => "-".into(),
    }
}

/// A readable table. Intervals are 95 %: Wilson for the rates, Brookmeyer–Crowley (log-log)
/// for the Kaplan–Meier median; `>H`: beyond the horizon `H`.
pub fn render(s: &[GroupSummary]) -> String {
    use super::text::{Align::*, table};
    let header = [
        ("group", Left),
        ("runs", Right),
        ("consensus rate [95% CI]", Right),
        ("KM median time [95% CI]", Right),
        ("RMST ± SE", Right),
        ("median time (converged)", Right),
        ("v beyond allowance [95% CI]", Right),
        ("v any excess", Right),
        ("max u excess", Right),
        ("chattering", Right),
        ("switches/s", Right),
        ("sliding/H", Right),
        ("t10 KM median / RMST", Right),
        ("t100 KM median / RMST", Right),
        ("IAE ± SE", Right),
        ("outcomes", Left),
    ];
    let rows: Vec<Vec<String>> = s
        .iter()
        .map(|g| {
            let outcomes: Vec<String> =
                g.outcomes.iter().map(|(k, v)| format!("{k}={v}")).collect();
            let km = &g.consensus_time_km;
            vec![
                g.group.clone(),
                g.runs.to_string(),
                rate_text(&g.consensus),
                quantile_text(&km.median, km, 2),
                rmst_text(km, 2),
                f(g.consensus_time_median, 2),
                rate_text(&g.v_beyond_allowance),
                format!("{:.1}%", 100.0 * g.v_any_excess_rate),
                format!("{:.2e}", g.max_u_excess),
                f(g.chattering_median, 2),
                f(g.switch_rate_median, 1),
                f(g.worst_sliding_ratio, 3),
                censored_text(&g.t10_km, 2),
                censored_text(&g.t100_km, 2),
                mean_text(&g.iae, 2),
                outcomes.join(" "),
            ]
        })
        .collect();
    let mut out = table(&header, &rows);
    out.push_str(&super::text::wrap(
        "consensus rate: converged of all runs; KM: Kaplan-Meier, not converged = censored at the horizon (s); RMST: restricted mean consensus time up to the horizon (s); median time (converged): over the converged runs only (s); v beyond allowance: runs with v_excess > h a_max of the simulated runs; v any excess: runs with any v_excess > 0; chattering, switches/s: medians; sliding/H: the worst run's sliding time over the horizon H; t10, t100: first time from which D <= D(0)/10, D(0)/100 for good, censored at the horizon like consensus time (Kaplan-Meier median / RMST ± SE, s); IAE: mean integral of D(t) ± SE. Intervals 95 %: Wilson (rates), Brookmeyer-Crowley log-log (median); >H: beyond the horizon H.\n",
    ));
    out
}

/// The CSV columns of [`csv`], in order.
pub const CSV_HEADER: &str = "group,runs,simulated,converged,consensus_rate,consensus_rate_lo,consensus_rate_hi,consensus_rate_se,\
km_n,km_events,km_censored,km_excluded,km_horizon,km_median,km_median_lo,km_median_hi,km_q1,km_q1_lo,km_q1_hi,km_q3,km_q3_lo,km_q3_hi,rmst,rmst_se,\
consensus_time_median,consensus_time_q1,consensus_time_q3,consensus_time_p95,\
v_beyond_allowance_rate,v_beyond_allowance_rate_lo,v_beyond_allowance_rate_hi,v_beyond_allowance_rate_se,\
v_any_excess_rate,v_any_excess_rate_lo,v_any_excess_rate_hi,v_any_excess_rate_se,\
max_v_excess,max_u_excess,chattering_median,switch_rate_median,worst_sliding_ratio,\
conditions_hold_rate,conditions_hold_rate_lo,conditions_hold_rate_hi,conditions_hold_rate_se,outcomes,\
t10_km_median,t10_km_median_lo,t10_km_median_hi,t10_rmst,t10_rmst_se,\
t100_km_median,t100_km_median_lo,t100_km_median_hi,t100_rmst,t100_rmst_se,\
iae_mean,iae_se,control_energy_median,\
proven_rate,proven_rate_lo,proven_rate_hi,proven_rate_se,\
admissible_rate,admissible_rate_lo,admissible_rate_hi,admissible_rate_se";

/// CSV with a header row ([`CSV_HEADER`]). An empty Kaplan–Meier quantile or bound with
/// `km_n > 0` lies beyond the horizon (`km_horizon`).
pub fn csv(s: &[GroupSummary]) -> String {
    let mut out = format!("{CSV_HEADER}\n");
    let o = |x: Option<f64>| x.map(|v| v.to_string()).unwrap_or_default();
    let r = |x: &Option<Rate>| match x {
        Some(r) => format!("{},{},{}", r.lo, r.hi, r.se),
        None => ",,".into(),
    };
    let q = |x: &Quantile| format!("{},{},{}", o(x.estimate), o(x.lo), o(x.hi));
    let c = |x: &Option<CensoredSummary>| match x {
        Some(c) => format!(
            "{},{},{}",
            q(&c.median),
            o(c.rmst.map(|r| r.estimate)),
            o(c.rmst.map(|r| r.se))
        ),
        None => ",,,,".into(),
    };
    for g in s {
        let outcomes: Vec<String> = g.outcomes.iter().map(|(k, v)| format!("{k}={v}")).collect();
        let km = &g.consensus_time_km;
        out.push_str(&format!(
            "\"{}\",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},\"{}\",{},{},{},{},{},{},{}\n",
            g.group.replace('"', "\"\""),
            g.runs,
            g.simulated,
            g.converged,
            g.consensus_rate,
            r(&g.consensus),
            km.n,
            km.events,
            km.censored,
            km.excluded,
            o(km.horizon),
            q(&km.median),
            q(&km.q1),
            q(&km.q3),
            o(km.rmst.map(|x| x.estimate)),
            o(km.rmst.map(|x| x.se)),
            format_args!(
                "{},{},{},{}",
                o(g.consensus_time_median),
                o(g.consensus_time_q1),
                o(g.consensus_time_q3),
                o(g.consensus_time_p95)
            ),
            format_args!("{},{}", g.v_beyond_allowance_rate, r(&g.v_beyond_allowance)),
            format_args!("{},{}", g.v_any_excess_rate, r(&g.v_any_excess)),
            g.max_v_excess,
            g.max_u_excess,
            o(g.chattering_median),
            o(g.switch_rate_median),
            o(g.worst_sliding_ratio),
            format_args!("{},{}", o(g.conditions_hold_rate), r(&g.conditions_hold)),
            outcomes.join(" "),
            c(&g.t10_km),
            c(&g.t100_km),
            o(g.iae.map(|m| m.mean)),
            o(g.iae.and_then(|m| m.se)),
            o(g.control_energy_median),
            rate_cells(&g.proven),
            rate_cells(&g.admissible)
        ));
    }
    out
}

/// A rate as the four CSV cells `rate,lo,hi,se` (empty without one).
fn rate_cells(x: &Option<Rate>) -> String {
    match x {
        Some(r) => format!("{},{},{},{}", r.rate, r.lo, r.hi, r.se),
        None => ",,,".into(),
    }
}
