//! `consensus-mc regress`: consensus time regressed on the graph's covariates, with the runs
//! that did not converge treated as censored at the horizon (never as converging there).
//!
//! - A Cox proportional-hazards model of the hazard of reaching consensus,
//!   `h(t | x) = h0(t) exp(beta' x)`, fitted by Newton–Raphson on Efron's partial likelihood
//!   for tied times (Efron 1977; the default of R's `coxph` and of lifelines'
//!   `CoxPHFitter`), with Wald 95 % intervals `beta ± 1.96 se` from the observed information
//!   (the negative Hessian of the log partial likelihood at the estimate). A positive
//!   coefficient means a larger covariate reaches consensus sooner; `exp(beta)` is the
//!   hazard ratio per unit of the covariate (per `e`-fold for a `log(...)` term).
//! - Spearman's rank correlation of a covariate `x` (default `algebraic_connectivity`) with
//!   the restricted consensus time `min(consensus time, horizon)` (every censored run ties
//!   at the horizon, which is where it was censored), the same for a second covariate
//!   `given` (default `min_in_degree`), the rank correlation of `x` with `given`, and the
//!   partial Spearman correlation of `x` with the time given `given`
//!   `(r_xy - r_xz r_yz) / sqrt((1 - r_xz^2)(1 - r_yz^2))` on the Spearman coefficients,
//!   each with a percentile bootstrap 95 % interval (rows resampled with replacement from a
//!   ChaCha8 generator with a given seed: the same bytes on any machine and thread count).
//! - The rank correlation of `x` with `given` within each stratum (a column's values,
//!   default `grid_point`): how far the design separates them where nothing else varies.
//!
//! The rows fitted are one variant's simulated rows whose conditions hold (`conditions_hold`;
//! the others are counted apart, or kept with `all_rows`) and whose covariates are all
//! defined. A term is `log(COLUMN)` (natural log; a row where the column is not positive is
//! left out and counted), a numeric `COLUMN` as it is, or a text or boolean column, which
//! becomes one indicator per level beside the first in sorted order (the reference level).
//! `mean_edge_weight` (`mean_in_degree n / edges`, the mean `a_ij` of the graph) is a column
//! the results file does not hold but every row with graph facts gives.

use std::collections::{BTreeMap, BTreeSet};

use serde::Serialize;

use super::summary::consensus_observations;
use crate::stats::Obs;
use crate::store::table::{Col, Table, TableError};

mod cox;
mod rank;

use cox::fit_cox;
pub use cox::{Coefficient, Cox};
use rank::associate;
pub use rank::{Association, Bootstrapped, partial, ranks, spearman};

/// The default terms: connectivity and the degree that goes with it.
pub(crate) const DEFAULT_COVARIATES: &str = "log(algebraic_connectivity),log(min_in_degree)";

/// What to fit.
#[derive(Debug, Clone, PartialEq)]
pub struct RegressOptions {
    /// The variant whose rows are fitted (`None`: the table's only variant).
    pub variant: Option<String>,
    /// Terms: `log(COLUMN)`, `COLUMN` (numeric), or a text/boolean column (indicators).
    pub covariates: Vec<String>,
    /// Keep rows whose conditions do not hold (default: fitted rows are inside them).
    pub all_rows: bool,
    /// Fit only the rows whose column has one of these values (`graph_family`,
    /// `["erdos_renyi", "strongly_connected"]`), as `summarize` prints them.
    pub only: Option<(String, Vec<String>)>,
    /// The rank correlations' covariate and the one it is taken given.
    pub x: String,
    pub given: String,
    /// The column whose values are the strata of the per-stratum rank correlation
    /// (`None`: `grid_point` when the table has more than one, else no strata).
    pub strata: Option<String>,
    /// Bootstrap resamples of the rank correlations' intervals, and their seed.
    pub resamples: usize,
    pub seed: u64,
}

impl Default for RegressOptions {
    fn default() -> Self {
        RegressOptions {
            variant: None,
            covariates: DEFAULT_COVARIATES.split(',').map(String::from).collect(),
            all_rows: false,
            only: None,
            x: "algebraic_connectivity".into(),
            given: "min_in_degree".into(),
            strata: None,
            resamples: 2000,
            seed: 1,
        }
    }
}

/// The rank correlation of `x` with `given` inside one stratum.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stratum {
    pub stratum: String,
    pub rows: usize,
    /// `None` when one of the two is constant in the stratum.
    pub rho: Option<f64>,
}

/// The per-stratum rank correlations and their spread.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Strata {
    pub column: String,
    pub strata: Vec<Stratum>,
    /// Over the strata with a coefficient: how many, smallest, median, largest.
    pub with_rho: usize,
    pub rho_min: Option<f64>,
    pub rho_median: Option<f64>,
    pub rho_max: Option<f64>,
}

/// Rows the model leaves out, by reason.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Excluded {
    /// Not simulated (invalid scenario, panicked) or with no usable consensus time.
    pub no_observation: usize,
    /// The conditions of the result covering the row do not hold (kept with `all_rows`).
    pub conditions_fail: usize,
    /// A term undefined (a null column, `log` of a value that is not positive).
    pub missing_covariate: usize,
    /// Outside `only`.
    pub not_selected: usize,
}

/// Everything `regress` computes for one variant.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Regression {
    pub file: String,
    pub variant: String,
    pub covariates: Vec<String>,
    /// Rows of the variant, rows fitted, consensus reached among them, censored at the horizon.
    pub rows: usize,
    pub fitted: usize,
    pub events: usize,
    pub censored: usize,
    pub horizon: Option<f64>,
    pub excluded: Excluded,
    /// The rows selected (`COLUMN=V1|V2`), when not all.
    pub only: Option<String>,
    /// Per text/boolean term: its reference level.
    pub reference_levels: BTreeMap<String, String>,
    pub cox: Cox,
    pub association: Association,
    pub strata: Option<Strata>,
}

fn arg(t: &Table, arg: &str, reason: impl Into<String>) -> TableError {
    TableError::Argument {
        path: t.path.clone(),
        arg: arg.to_string(),
        reason: reason.into(),
    }
}

/// A column's value at row `i` as a number (`None`: null, or not numeric).
fn number(t: &Table, column: &str, i: usize) -> Result<Option<f64>, TableError> {
    if column == "mean_edge_weight" {
        let (d, n, e) = (
            number(t, "mean_in_degree", i)?,
            number(t, "n", i)?,
            number(t, "edges", i)?,
        );
        return Ok(match (d, n, e) {
            (Some(d), Some(n), Some(e)) if e > 0.0 => Some(d * n / e),
            _ => None,
        });
    }
    match t.columns.get(column) {
        Some(Col::F64(v)) => Ok(v[i]),
        Some(Col::U64(v)) => Ok(v[i].map(|x| x as f64)),
        Some(_) => Err(arg(t, column, "not a numeric column")),
        None => Err(arg(
            t,
            column,
            "no such column (docs/schema.md lists them; mean_edge_weight is derived)",
        )),
    }
}

/// One term as written.
#[derive(Debug, Clone)]
enum Term {
    Log(String),
    Plain(String),
    Factor(String),
}

fn parse_term(t: &Table, s: &str) -> Result<Term, TableError> {
    let s = s.trim();
    if let Some(inner) = s.strip_prefix("log(").and_then(|r| r.strip_suffix(')')) {
        number(t, inner.trim(), 0)?;
        return Ok(Term::Log(inner.trim().to_string()));
    }
    if s.is_empty() {
        return Err(arg(t, s, "an empty covariate"));
    }
    match t.columns.get(s) {
        Some(Col::Str(_)) | Some(Col::Bool(_)) => Ok(Term::Factor(s.to_string())),
        _ => {
            number(t, s, 0)?;
            Ok(Term::Plain(s.to_string()))
        }
    }
}

/// The fitted rows: times, events and the design matrix (row-major, one row per run).
struct Data {
    time: Vec<f64>,
    event: Vec<bool>,
    x: Vec<f64>,
    names: Vec<String>,
    rows: Vec<usize>,
}

/// `COLUMN=V1|V2|...` as [`RegressOptions::only`] reads it.
pub(crate) fn parse_only(s: &str) -> Option<(String, Vec<String>)> {
    let (c, v) = s.split_once('=')?;
    let values: Vec<String> = v.split('|').map(|x| x.trim().to_string()).collect();
    (!c.trim().is_empty() && values.iter().all(|x| !x.is_empty()))
        .then(|| (c.trim().to_string(), values))
}

/// Fits the model and the rank correlations of `opts` on `t`.
pub fn regress(t: &Table, opts: &RegressOptions) -> Result<Regression, TableError> {
    if t.rows == 0 {
        return Err(TableError::Empty {
            path: t.path.clone(),
        });
    }
    let variants = t.str("variant")?;
    let variant = variant_of(t, opts, variants)?;
    if opts.covariates.is_empty() {
        return Err(arg(t, "--covariates", "give at least one term"));
    }
    let terms: Vec<Term> = opts
        .covariates
        .iter()
        .map(|s| parse_term(t, s))
        .collect::<Result<_, _>>()?;
    check_only(t, opts)?;
    let (kept, excluded, of_variant) = kept_rows(t, opts, &terms, &variant, variants)?;
    let (columns, reference_levels) = design_columns(t, opts, &terms, &kept)?;
    let p = columns.len();
    let n = kept.len();
    let mut x = vec![0.0; n * p];
    for (j, (_, v)) in columns.iter().enumerate() {
        for (r, val) in v.iter().enumerate() {
            x[r * p + j] = *val;
        }
    }
    let data = Data {
        time: kept.iter().map(|(_, o)| o.time).collect(),
        event: kept.iter().map(|(_, o)| o.event).collect(),
        x,
        names: columns.iter().map(|(n, _)| n.clone()).collect(),
        rows: kept.iter().map(|(i, _)| *i).collect(),
    };
    let events = data.event.iter().filter(|e| **e).count();
    if events == 0 {
        return Err(arg(
            t,
            "consensus_time",
            format!(
                "none of the {n} rows fitted of `{variant}` reached consensus: no event to fit"
            ),
        ));
    }
    let cox = fit_cox(&data.time, &data.event, &data.x, p, &data.names).map_err(|reason| {
        arg(
            t,
            &opts.covariates.join(","),
            format!("{reason} (over the {n} rows fitted of `{variant}`)"),
        )
    })?;
    let restricted: Vec<f64> = data.time.clone();
    let xs: Vec<f64> = data
        .rows
        .iter()
        .map(|i| number(t, &opts.x, *i).map(|v| v.unwrap()))
        .collect::<Result<_, _>>()?;
    let gs: Vec<f64> = data
        .rows
        .iter()
        .map(|i| number(t, &opts.given, *i).map(|v| v.unwrap()))
        .collect::<Result<_, _>>()?;
    let association = associate(
        &xs,
        &gs,
        &restricted,
        opts.resamples,
        opts.seed,
        &opts.x,
        &opts.given,
    );
    let strata_col = match &opts.strata {
        Some(c) => {
            t.text(c, 0)?;
            Some(c.clone())
        }
        None => t
            .u64("grid_point")
            .ok()
            .filter(|g| g.iter().flatten().collect::<BTreeSet<_>>().len() > 1)
            .map(|_| "grid_point".to_string()),
    };
    let strata = match strata_col {
        Some(c) => Some(strata_of(t, &c, &data.rows, &xs, &gs)?),
        None => None,
    };
    Ok(Regression {
        file: t.path.display().to_string(),
        variant,
        covariates: opts
            .covariates
            .iter()
            .map(|s| s.trim().to_string())
            .collect(),
        rows: of_variant,
        fitted: n,
        events,
        censored: n - events,
        horizon: crate::analysis::summary::horizon(t),
        excluded,
        only: opts
            .only
            .as_ref()
            .map(|(c, v)| format!("{c}={}", v.join("|"))),
        reference_levels,
        cox,
        association,
        strata,
    })
}

/// The variant fitted: the one `--variant` names, or the file's only one.
fn variant_of(
    t: &Table,
    opts: &RegressOptions,
    variants: &[Option<String>],
) -> Result<String, TableError> {
    let names: BTreeSet<&str> = variants.iter().flatten().map(String::as_str).collect();
    Ok(match &opts.variant {
        Some(v) if names.contains(v.as_str()) => v.clone(),
        Some(v) => {
            return Err(arg(
                t,
                "--variant",
                format!(
                    "no variant `{v}` (variants: {})",
                    names.iter().copied().collect::<Vec<_>>().join(", ")
                ),
            ));
        }
        None if names.len() == 1 => names.iter().next().unwrap().to_string(),
        None => {
            return Err(arg(
                t,
                "--variant",
                format!(
                    "the file has {} variants, name one ({})",
                    names.len(),
                    names.iter().copied().collect::<Vec<_>>().join(", ")
                ),
            ));
        }
    })
}

/// `--only COLUMN=V1|V2` names values some row has.
fn check_only(t: &Table, opts: &RegressOptions) -> Result<(), TableError> {
    if let Some((c, values)) = &opts.only {
        let present: BTreeSet<String> = (0..t.rows)
            .map(|i| t.text(c, i))
            .collect::<Result<_, _>>()?;
        if let Some(v) = values.iter().find(|v| !present.contains(*v)) {
            return Err(arg(
                t,
                &format!("--only {c}"),
                format!(
                    "no row has `{v}` (values: {})",
                    present.into_iter().collect::<Vec<_>>().join(", ")
                ),
            ));
        }
    }
    Ok(())
}

/// The rows fitted (with their censored consensus time), the ones left out by reason, and the
/// variant's rows.
#[allow(clippy::type_complexity)]
fn kept_rows(
    t: &Table,
    opts: &RegressOptions,
    terms: &[Term],
    variant: &str,
    variants: &[Option<String>],
) -> Result<(Vec<(usize, Obs)>, Excluded, usize), TableError> {
    let obs = consensus_observations(t)?;
    let hold = t.bool("conditions_hold").ok();
    let mut excluded = Excluded::default();
    let mut kept = Vec::new();
    let mut of_variant = 0;
    'rows: for i in 0..t.rows {
        if variants[i].as_deref() != Some(variant) {
            continue;
        }
        of_variant += 1;
        if let Some((c, values)) = &opts.only {
            if !values.contains(&t.text(c, i)?) {
                excluded.not_selected += 1;
                continue;
            }
        }
        let Some(o) = obs[i] else {
            excluded.no_observation += 1;
            continue;
        };
        if !opts.all_rows && hold.is_some_and(|h| h[i] != Some(true)) {
            excluded.conditions_fail += 1;
            continue;
        }
        for term in terms {
            let ok = match term {
                Term::Log(c) => number(t, c, i)?.is_some_and(|v| v > 0.0 && v.is_finite()),
                Term::Plain(c) => number(t, c, i)?.is_some_and(f64::is_finite),
                Term::Factor(c) => t.text(c, i)? != "null",
            };
            if !ok {
                excluded.missing_covariate += 1;
                continue 'rows;
            }
        }
        for c in [&opts.x, &opts.given] {
            if !number(t, c, i)?.is_some_and(f64::is_finite) {
                excluded.missing_covariate += 1;
                continue 'rows;
            }
        }
        kept.push((i, o));
    }
    Ok((kept, excluded, of_variant))
}

/// The model's columns of the kept rows, one per term (a text column gives one indicator per
/// level beside its reference level), each checked to vary and to be given once.
#[allow(clippy::type_complexity)]
fn design_columns(
    t: &Table,
    opts: &RegressOptions,
    terms: &[Term],
    kept: &[(usize, Obs)],
) -> Result<(Vec<(String, Vec<f64>)>, BTreeMap<String, String>), TableError> {
    let mut reference_levels = BTreeMap::new();
    let mut columns: Vec<(String, Vec<f64>)> = Vec::new();
    for (term, written) in terms.iter().zip(&opts.covariates) {
        match term {
            Term::Log(c) => columns.push((
                format!("log({c})"),
                kept.iter()
                    .map(|(i, _)| number(t, c, *i).map(|v| v.unwrap().ln()))
                    .collect::<Result<_, _>>()?,
            )),
            Term::Plain(c) => columns.push((
                c.clone(),
                kept.iter()
                    .map(|(i, _)| number(t, c, *i).map(|v| v.unwrap()))
                    .collect::<Result<_, _>>()?,
            )),
            Term::Factor(c) => {
                let values: Vec<String> = kept
                    .iter()
                    .map(|(i, _)| t.text(c, *i))
                    .collect::<Result<_, _>>()?;
                let levels: BTreeSet<&String> = values.iter().collect();
                let mut levels = levels.into_iter();
                let Some(reference) = levels.next() else {
                    continue;
                };
                reference_levels.insert(c.clone(), reference.clone());
                let rest: Vec<&String> = levels.collect();
                if rest.is_empty() {
                    return Err(arg(
                        t,
                        written,
                        format!(
                            "takes one value (`{reference}`) over the {} rows fitted: nothing to estimate",
                            kept.len()
                        ),
                    ));
                }
                for l in rest {
                    columns.push((
                        format!("{c}={l}"),
                        values.iter().map(|v| (v == l) as u8 as f64).collect(),
                    ));
                }
            }
        }
    }
    let mut seen = BTreeSet::new();
    for (name, v) in &columns {
        if !seen.insert(name.as_str()) {
            return Err(arg(t, name, "is given twice"));
        }
        if v.windows(2).all(|w| w[0] == w[1]) {
            return Err(arg(
                t,
                name,
                format!(
                    "is constant over the {} rows fitted: the model cannot estimate it",
                    kept.len()
                ),
            ));
        }
    }
    Ok((columns, reference_levels))
}

fn strata_of(
    t: &Table,
    column: &str,
    rows: &[usize],
    xs: &[f64],
    gs: &[f64],
) -> Result<Strata, TableError> {
    // Strata in the order of the column's numeric value where it is numeric, else as text.
    let mut by: BTreeMap<(u64, String), Vec<usize>> = BTreeMap::new();
    for (k, i) in rows.iter().enumerate() {
        let label = t.text(column, *i)?;
        let key = match t.columns.get(column) {
            Some(Col::U64(v)) => v[*i].unwrap_or(u64::MAX),
            _ => 0,
        };
        by.entry((key, label)).or_default().push(k);
    }
    let strata: Vec<Stratum> = by
        .into_iter()
        .map(|((_, label), ks)| {
            let a: Vec<f64> = ks.iter().map(|k| xs[*k]).collect();
            let b: Vec<f64> = ks.iter().map(|k| gs[*k]).collect();
            Stratum {
                stratum: format!("{column}={label}"),
                rows: ks.len(),
                rho: spearman(&a, &b),
            }
        })
        .collect();
    let mut rhos: Vec<f64> = strata.iter().filter_map(|s| s.rho).collect();
    rhos.sort_by(f64::total_cmp);
    Ok(Strata {
        column: column.to_string(),
        with_rho: rhos.len(),
        rho_min: rhos.first().copied(),
        rho_median: crate::stats::median(&rhos),
        rho_max: rhos.last().copied(),
        strata,
    })
}

/// The terms a report fits: of log algebraic connectivity, log minimum in-degree, log n,
/// log mean edge weight and the graph family, those that vary among the rows with a positive
/// connectivity; `None` when fewer than eight rows have one or the connectivity or the degree
/// does not vary (then there is nothing to separate).
pub(crate) fn report_terms(t: &Table) -> Option<Vec<String>> {
    let lam = t.f64("algebraic_connectivity").ok()?;
    let rows: Vec<usize> = (0..t.rows)
        .filter(|i| lam[*i].is_some_and(|v| v > 0.0 && v.is_finite()))
        .collect();
    if rows.len() < 8 {
        return None;
    }
    let varies = |c: &str| -> bool {
        let vals: BTreeSet<String> = rows.iter().filter_map(|i| t.text(c, *i).ok()).collect();
        let vals: BTreeSet<String> = match c {
            "mean_edge_weight" => rows
                .iter()
                .filter_map(|i| number(t, c, *i).ok().flatten())
                .map(|v| format!("{v:.12e}"))
                .collect(),
            _ => vals,
        };
        vals.len() > 1
    };
    if !varies("algebraic_connectivity") || !varies("min_in_degree") {
        return None;
    }
    let mut terms = vec![
        "log(algebraic_connectivity)".to_string(),
        "log(min_in_degree)".to_string(),
    ];
    for (c, term) in [
        ("n", "log(n)"),
        ("mean_edge_weight", "log(mean_edge_weight)"),
        ("graph_family", "graph_family"),
    ] {
        if varies(c) {
            terms.push(term.to_string());
        }
    }
    Some(terms)
}

// The page's number formats, as the report writes them (`report` reads this module, so it
// is not read back from there).
fn fmt(x: f64, d: usize) -> String {
    if x.is_finite() {
        format!("{x:.d$}")
    } else {
        "–".into()
    }
}

/// Text safe inside a Markdown table cell.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// A p-value: three decimals from 0.01, else three significant digits; below 1e-16 as
/// `<1e-16`, as `compare` writes them (the number below that says nothing more).
fn pval(p: f64) -> String {
    if !p.is_finite() {
        "–".into()
    } else if p < 1e-16 {
        "<1e-16".into()
    } else if p >= 1e-2 {
        format!("{p:.3}")
    } else {
        format!("{p:.2e}")
    }
}

/// The fit as Markdown: the coefficients' table, the rank correlations and the strata.
pub(crate) fn markdown(r: &Regression) -> String {
    let mut s = format!(
        "Cox proportional-hazards model of reaching consensus, `{}`{}: {} runs fitted ({} reached consensus, {} censored at the horizon{}); left out: {} whose conditions do not hold, {} with a covariate undefined, {} without an observation. Efron's ties, Newton–Raphson ({} iterations); Wald 95 % intervals from the observed information. A positive coefficient means sooner consensus: the hazard ratio is per unit of the term (per e-fold of a `log(...)` term), with the other terms held fixed{}. Likelihood-ratio test against no covariate: χ² = {} on {} df, p = {}; concordance {}.\n\n",
        cell(&r.variant),
        r.only
            .as_ref()
            .map(|o| format!(" (only `{o}`)"))
            .unwrap_or_default(),
        r.fitted,
        r.events,
        r.censored,
        r.horizon.map(|h| format!(" of {h} s")).unwrap_or_default(),
        r.excluded.conditions_fail,
        r.excluded.missing_covariate,
        r.excluded.no_observation,
        r.cox.iterations,
        if r.reference_levels.is_empty() {
            String::new()
        } else {
            format!(
                "; reference levels: {}",
                r.reference_levels
                    .iter()
                    .map(|(k, v)| format!("`{k}` = `{v}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        },
        fmt(r.cox.lr_stat, 1),
        r.cox.lr_df,
        pval(r.cox.lr_p),
        fmt(r.cox.concordance, 3),
    );
    s.push_str(
        "| term | coefficient | 95 % CI | SE | z | p | hazard ratio (95 % CI) |\n|---|---:|---:|---:|---:|---:|---:|\n",
    );
    for name in &r.cox.terms {
        let c = &r.cox.coefficients[name];
        s.push_str(&format!(
            "| `{}` | {} | {} – {} | {} | {} | {} | {} ({} – {}) |\n",
            cell(name),
            fmt(c.estimate, 3),
            fmt(c.ci.0, 3),
            fmt(c.ci.1, 3),
            fmt(c.se, 3),
            fmt(c.z, 2),
            pval(c.p),
            fmt(c.hazard_ratio, 3),
            fmt(c.hazard_ratio_ci.0, 3),
            fmt(c.hazard_ratio_ci.1, 3),
        ));
    }
    let a = &r.association;
    s.push_str(&format!(
        "\nRank correlations over the same runs, with percentile bootstrap 95 % intervals ({} resamples of runs, seed {}); the time is {} (a censored run ties at the horizon, where it was censored).\n\n| correlation | estimate | 95 % CI |\n|---|---:|---:|\n",
        a.resamples, a.seed, a.time
    ));
    for (label, i) in [
        (format!("Spearman `{}`, time", a.x), &a.spearman),
        (format!("Spearman `{}`, time", a.given), &a.spearman_given),
        (format!("Spearman `{}`, `{}`", a.x, a.given), &a.x_given),
        (
            format!("partial Spearman `{}`, time given `{}`", a.x, a.given),
            &a.partial,
        ),
    ] {
        s.push_str(&format!(
            "| {} | {} | {} – {} |\n",
            label,
            fmt(i.estimate, 3),
            fmt(i.ci.0, 3),
            fmt(i.ci.1, 3)
        ));
    }
    if let Some(st) = &r.strata {
        s.push_str(&format!(
            "\nSpearman's correlation of `{}` with `{}` inside each stratum of `{}` ({} strata with both varying): smallest {}, median {}, largest {}.\n\n| stratum | runs | rho |\n|---|---:|---:|\n",
            a.x,
            a.given,
            st.column,
            st.with_rho,
            st.rho_min.map_or("–".into(), |v| fmt(v, 3)),
            st.rho_median.map_or("–".into(), |v| fmt(v, 3)),
            st.rho_max.map_or("–".into(), |v| fmt(v, 3)),
        ));
        for x in &st.strata {
            s.push_str(&format!(
                "| `{}` | {} | {} |\n",
                cell(&x.stratum),
                x.rows,
                x.rho.map_or("– (one side constant)".into(), |v| fmt(v, 3))
            ));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hand-made table: 12 runs of one variant, a converged run's time falling with its
    /// connectivity (not in order), two runs not converged (censored at the 50 s horizon), one run outside its
    /// conditions and one without a connectivity.
    fn table() -> Table {
        let n = 12;
        let lam: Vec<Option<f64>> = (0..n)
            .map(|i| (i != 11).then(|| 0.1 + 0.05 * i as f64))
            .collect();
        let deg: Vec<Option<f64>> = (0..n)
            .map(|i| Some(0.5 + 0.1 * ((i * 7) % 5) as f64))
            .collect();
        // Falling with the connectivity, not in order (no term separates the events).
        let times = [40.0, 22.0, 35.0, 18.0, 30.0, 26.0, 12.0, 20.0, 9.0, 15.0];
        let ct: Vec<Option<f64>> = (0..n).map(|i| (i >= 2).then(|| times[i - 2])).collect();
        let outcome = (0..n)
            .map(|i| Some(if i >= 2 { "converged" } else { "not_converged" }.to_string()))
            .collect();
        let mut t = Table {
            path: "t.arrow".into(),
            rows: n,
            ..Default::default()
        };
        let cols = [
            ("variant", Col::Str(vec![Some("v".to_string()); n])),
            ("outcome", Col::Str(outcome)),
            ("consensus_time", Col::F64(ct)),
            ("horizon", Col::F64(vec![Some(50.0); n])),
            (
                "conditions_hold",
                Col::Bool((0..n).map(|i| Some(i != 5)).collect()),
            ),
            ("algebraic_connectivity", Col::F64(lam)),
            ("min_in_degree", Col::F64(deg)),
            (
                "graph_family",
                Col::Str(
                    (0..n)
                        .map(|i| Some(["b", "a"][i % 2].to_string()))
                        .collect(),
                ),
            ),
        ];
        for (k, c) in cols {
            t.columns.insert(k.to_string(), c);
        }
        t
    }

    fn opts(terms: &str) -> RegressOptions {
        RegressOptions {
            covariates: terms.split(',').map(String::from).collect(),
            resamples: 50,
            ..Default::default()
        }
    }

    #[test]
    fn rows_are_counted_apart_and_censoring_stays_censoring() {
        let r = regress(&table(), &opts("log(algebraic_connectivity),graph_family")).unwrap();
        assert_eq!((r.rows, r.fitted), (12, 10));
        assert_eq!(r.excluded.conditions_fail, 1);
        assert_eq!(r.excluded.missing_covariate, 1);
        assert_eq!((r.events, r.censored), (8, 2));
        assert_eq!(r.reference_levels["graph_family"], "a");
        assert_eq!(
            r.cox.terms,
            ["log(algebraic_connectivity)", "graph_family=b"]
        );
        // More connected runs converge sooner here: the coefficient is positive.
        assert!(r.cox.coefficients["log(algebraic_connectivity)"].estimate > 0.0);
        // Kept with all_rows.
        let all = RegressOptions {
            all_rows: true,
            ..opts("log(algebraic_connectivity)")
        };
        assert_eq!(regress(&table(), &all).unwrap().fitted, 11);
    }

    #[test]
    fn bad_terms_are_errors_naming_the_term() {
        let e = |terms: &str| regress(&table(), &opts(terms)).unwrap_err().to_string();
        assert!(
            e("log(nope)").contains("`nope`: no such column"),
            "{}",
            e("log(nope)")
        );
        assert!(e("horizon").contains("`horizon`: is constant"));
        let twice = e("log(min_in_degree),log(min_in_degree)");
        assert!(twice.contains("is given twice"), "{twice}");
        let v = regress(
            &table(),
            &RegressOptions {
                variant: Some("w".into()),
                ..opts("log(min_in_degree)")
            },
        )
        .unwrap_err()
        .to_string();
        assert!(v.contains("no variant `w` (variants: v)"), "{v}");
        assert_eq!(
            parse_only("graph_family=a|b"),
            Some(("graph_family".into(), vec!["a".into(), "b".into()]))
        );
        assert_eq!(parse_only("graph_family"), None);
    }
}
