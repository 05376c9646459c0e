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

use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{Mat, Side};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::summary::consensus_observations;
use super::table::{Col, Table, TableError};

/// The default terms: connectivity and the degree that goes with it.
pub const DEFAULT_COVARIATES: &str = "log(algebraic_connectivity),log(min_in_degree)";

/// Two-sided 95 % normal quantile.
const Z95: f64 = 1.959_963_984_540_054;

/// What to fit.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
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

impl Default for Options {
    fn default() -> Self {
        Options {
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

/// One coefficient of the Cox model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Coefficient {
    pub estimate: f64,
    /// From the observed information.
    pub se: f64,
    pub z: f64,
    /// Two-sided Wald p-value.
    pub p: f64,
    /// Wald 95 % interval.
    pub ci: (f64, f64),
    pub hazard_ratio: f64,
    pub hazard_ratio_ci: (f64, f64),
    /// Mean of the term over the fitted rows.
    pub mean: f64,
}

/// The Cox fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cox {
    pub ties: &'static str,
    pub iterations: usize,
    /// Log partial likelihood at the estimate and at `beta = 0`.
    pub loglik: f64,
    pub loglik_null: f64,
    /// Likelihood-ratio statistic `2 (loglik - loglik_null)`, its degrees of freedom and
    /// chi-square p-value.
    pub lr_stat: f64,
    pub lr_df: usize,
    pub lr_p: f64,
    /// Harrell's concordance index (time-comparable pairs whose earlier consensus has the
    /// larger risk score; ties of the score count one half).
    pub concordance: f64,
    /// By term name (`log(algebraic_connectivity)`, `graph_family=erdos_renyi`).
    pub coefficients: BTreeMap<String, Coefficient>,
    /// The terms in the order of the design, and the covariance matrix in that order.
    pub terms: Vec<String>,
    pub covariance: Vec<Vec<f64>>,
}

/// An estimate with its bootstrap interval.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Interval {
    pub estimate: f64,
    pub ci: (f64, f64),
}

/// The rank correlations over the fitted rows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Association {
    pub x: String,
    pub given: String,
    /// `min(consensus time, horizon)`.
    pub time: &'static str,
    /// Spearman of `x` with the time.
    pub spearman: Interval,
    /// Spearman of `given` with the time.
    pub spearman_given: Interval,
    /// Spearman of `x` with `given`.
    pub x_given: Interval,
    /// Partial Spearman of `x` with the time given `given`.
    pub partial: Interval,
    pub resamples: usize,
    pub seed: u64,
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

/// `COLUMN=V1|V2|...` as [`Options::only`] reads it.
pub fn parse_only(s: &str) -> Option<(String, Vec<String>)> {
    let (c, v) = s.split_once('=')?;
    let values: Vec<String> = v.split('|').map(|x| x.trim().to_string()).collect();
    (!c.trim().is_empty() && values.iter().all(|x| !x.is_empty()))
        .then(|| (c.trim().to_string(), values))
}

/// Fits the model and the rank correlations of `opts` on `t`.
pub fn regress(t: &Table, opts: &Options) -> Result<Regression, TableError> {
    if t.rows == 0 {
        return Err(TableError::Empty {
            path: t.path.clone(),
        });
    }
    let variants = t.str("variant")?;
    let names: BTreeSet<&str> = variants.iter().flatten().map(String::as_str).collect();
    let variant = match &opts.variant {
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
    };
    if opts.covariates.is_empty() {
        return Err(arg(t, "--covariates", "give at least one term"));
    }
    let terms: Vec<Term> = opts
        .covariates
        .iter()
        .map(|s| parse_term(t, s))
        .collect::<Result<_, _>>()?;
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
    let obs = consensus_observations(t)?;
    let hold = t.bool("conditions_hold").ok();
    let mut excluded = Excluded::default();
    let mut kept = Vec::new();
    let mut of_variant = 0;
    'rows: for i in 0..t.rows {
        if variants[i].as_deref() != Some(variant.as_str()) {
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
        for term in &terms {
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
    for (name, v) in &columns {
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
        horizon: super::summary::horizon(t),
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
        rho_median: super::stats::median(&rhos),
        rho_max: rhos.last().copied(),
        strata,
    })
}

/// Average ranks (1-based; ties share the mean of their ranks).
pub fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|a, b| v[*a].total_cmp(&v[*b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for k in &idx[i..=j] {
            r[*k] = avg;
        }
        i = j + 1;
    }
    r
}

fn pearson(a: &[f64], b: &[f64]) -> Option<f64> {
    let n = a.len() as f64;
    if a.len() < 2 {
        return None;
    }
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    (saa > 0.0 && sbb > 0.0).then(|| sab / (saa * sbb).sqrt())
}

/// Spearman's rank correlation (Pearson's on average ranks); `None` if one side is constant.
pub fn spearman(a: &[f64], b: &[f64]) -> Option<f64> {
    pearson(&ranks(a), &ranks(b))
}

/// The partial correlation of `x` and `y` given `z` from the three pairwise coefficients.
pub fn partial(rxy: f64, rxz: f64, ryz: f64) -> Option<f64> {
    let d = ((1.0 - rxz * rxz) * (1.0 - ryz * ryz)).sqrt();
    (d > 0.0).then(|| (rxy - rxz * ryz) / d)
}

/// (x with y, z with y, x with z, x with y given z), Spearman.
fn four(x: &[f64], z: &[f64], y: &[f64]) -> Option<[f64; 4]> {
    let (rx, rz, ry) = (ranks(x), ranks(z), ranks(y));
    let rxy = pearson(&rx, &ry)?;
    let rzy = pearson(&rz, &ry)?;
    let rxz = pearson(&rx, &rz)?;
    Some([rxy, rzy, rxz, partial(rxy, rxz, rzy)?])
}

fn associate(
    x: &[f64],
    z: &[f64],
    y: &[f64],
    resamples: usize,
    seed: u64,
    xn: &str,
    zn: &str,
) -> Association {
    let point = four(x, z, y).unwrap_or([f64::NAN; 4]);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = x.len();
    let mut draws: [Vec<f64>; 4] = Default::default();
    let (mut bx, mut bz, mut by) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for _ in 0..resamples {
        for k in 0..n {
            let i = rng.random_range(0..n);
            bx[k] = x[i];
            bz[k] = z[i];
            by[k] = y[i];
        }
        if let Some(s) = four(&bx, &bz, &by) {
            for (d, v) in draws.iter_mut().zip(s) {
                d.push(v);
            }
        }
    }
    let interval = |k: usize| {
        let mut d = draws[k].clone();
        d.sort_by(f64::total_cmp);
        Interval {
            estimate: point[k],
            ci: if d.is_empty() {
                (f64::NAN, f64::NAN)
            } else {
                (
                    super::stats::quantile(&d, 0.025).unwrap(),
                    super::stats::quantile(&d, 0.975).unwrap(),
                )
            },
        }
    };
    Association {
        x: xn.to_string(),
        given: zn.to_string(),
        time: "min(consensus_time, horizon)",
        spearman: interval(0),
        spearman_given: interval(1),
        x_given: interval(2),
        partial: interval(3),
        resamples,
        seed,
    }
}

/// Log partial likelihood (Efron's ties), its gradient and the observed information at
/// `beta`, over rows sorted by decreasing time (`order`). The design is centred by the caller.
fn efron(
    time: &[f64],
    event: &[bool],
    x: &[f64],
    p: usize,
    order: &[usize],
    beta: &[f64],
) -> (f64, Vec<f64>, Mat<f64>) {
    let eta: Vec<f64> = (0..time.len())
        .map(|i| (0..p).map(|j| x[i * p + j] * beta[j]).sum())
        .collect();
    // Risk scores relative to the largest, so that exp cannot overflow; the shift cancels in
    // every ratio and is added back to the log of each risk-set sum.
    let shift = eta.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let r: Vec<f64> = eta.iter().map(|e| (e - shift).exp()).collect();
    let mut ll = 0.0;
    let mut grad = vec![0.0; p];
    let mut info = Mat::<f64>::zeros(p, p);
    let (mut s0, mut s1, mut s2) = (0.0, vec![0.0; p], vec![0.0; p * p]);
    let mut k = 0;
    while k < order.len() {
        // Every row at this time enters the risk set (censored rows at t are at risk at t).
        let t0 = time[order[k]];
        let mut end = k;
        while end < order.len() && time[order[end]] == t0 {
            end += 1;
        }
        let (mut d0, mut d1, mut d2, mut d) = (0.0, vec![0.0; p], vec![0.0; p * p], 0usize);
        for &i in &order[k..end] {
            let xi = &x[i * p..(i + 1) * p];
            s0 += r[i];
            for a in 0..p {
                s1[a] += r[i] * xi[a];
                for b in 0..p {
                    s2[a * p + b] += r[i] * xi[a] * xi[b];
                }
            }
            if event[i] {
                d += 1;
                ll += eta[i];
                d0 += r[i];
                for a in 0..p {
                    grad[a] += xi[a];
                    d1[a] += r[i] * xi[a];
                    for b in 0..p {
                        d2[a * p + b] += r[i] * xi[a] * xi[b];
                    }
                }
            }
        }
        for l in 0..d {
            let f = l as f64 / d as f64;
            let a0 = s0 - f * d0;
            ll -= a0.ln() + shift;
            for a in 0..p {
                let m_a = (s1[a] - f * d1[a]) / a0;
                grad[a] -= m_a;
                for b in 0..p {
                    let m_b = (s1[b] - f * d1[b]) / a0;
                    info[(a, b)] += (s2[a * p + b] - f * d2[a * p + b]) / a0 - m_a * m_b;
                }
            }
        }
        k = end;
    }
    (ll, grad, info)
}

/// Newton–Raphson on Efron's partial likelihood from `beta = 0`, halving a step that lowers
/// the likelihood; stops when the step and the change of the log-likelihood are negligible.
fn fit_cox(
    time: &[f64],
    event: &[bool],
    x_raw: &[f64],
    p: usize,
    names: &[String],
) -> Result<Cox, String> {
    let n = time.len();
    let means: Vec<f64> = (0..p)
        .map(|j| (0..n).map(|i| x_raw[i * p + j]).sum::<f64>() / n as f64)
        .collect();
    let x: Vec<f64> = (0..n * p).map(|k| x_raw[k] - means[k % p]).collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|a, b| time[*b].total_cmp(&time[*a]).then(a.cmp(b)));
    let mut beta = vec![0.0; p];
    let (ll0, _, _) = efron(time, event, &x, p, &order, &beta);
    let (mut ll, mut grad, mut info) = efron(time, event, &x, p, &order, &beta);
    let mut iterations = 0;
    let singular = || {
        "the information matrix is singular at the estimate (collinear terms, or a term that \
         separates the events): the model cannot be fitted"
            .to_string()
    };
    loop {
        let llt = info.llt(Side::Lower).map_err(|_| singular())?;
        let g = Mat::from_fn(p, 1, |i, _| grad[i]);
        let step = llt.solve(&g);
        let mut scale = 1.0;
        let mut accepted = None;
        for _ in 0..30 {
            let trial: Vec<f64> = (0..p).map(|j| beta[j] + scale * step[(j, 0)]).collect();
            let (ll_t, g_t, i_t) = efron(time, event, &x, p, &order, &trial);
            if ll_t.is_finite() && ll_t >= ll - 1e-12 * ll.abs().max(1.0) {
                accepted = Some((trial, ll_t, g_t, i_t));
                break;
            }
            scale *= 0.5;
        }
        let Some((trial, ll_t, g_t, i_t)) = accepted else {
            return Err("Newton–Raphson found no step that raises the partial likelihood".into());
        };
        let moved = (0..p)
            .map(|j| (trial[j] - beta[j]).abs())
            .fold(0.0, f64::max);
        let gained = ll_t - ll;
        beta = trial;
        ll = ll_t;
        grad = g_t;
        info = i_t;
        iterations += 1;
        if moved < 1e-10 && gained.abs() < 1e-12 * ll.abs().max(1.0) {
            break;
        }
        if iterations >= 100 {
            return Err("Newton–Raphson did not converge in 100 iterations".into());
        }
        if beta.iter().any(|b| !b.is_finite() || b.abs() > 1e3) {
            return Err(
                "a coefficient diverges (a term separates the runs that converged): the \
                 model cannot be fitted"
                    .into(),
            );
        }
    }
    let cov = info.llt(Side::Lower).map_err(|_| singular())?.inverse();
    let mut coefficients = BTreeMap::new();
    for j in 0..p {
        let (b, se) = (beta[j], cov[(j, j)].sqrt());
        let z = b / se;
        coefficients.insert(
            names[j].clone(),
            Coefficient {
                estimate: b,
                se,
                z,
                p: erfc(z.abs() / std::f64::consts::SQRT_2),
                ci: (b - Z95 * se, b + Z95 * se),
                hazard_ratio: b.exp(),
                hazard_ratio_ci: ((b - Z95 * se).exp(), (b + Z95 * se).exp()),
                mean: means[j],
            },
        );
    }
    let lr_stat = 2.0 * (ll - ll0);
    let score: Vec<f64> = (0..n)
        .map(|i| (0..p).map(|j| x[i * p + j] * beta[j]).sum())
        .collect();
    Ok(Cox {
        ties: "efron",
        iterations,
        loglik: ll,
        loglik_null: ll0,
        lr_stat,
        lr_df: p,
        lr_p: chi2_sf(lr_stat.max(0.0), p),
        concordance: concordance(time, event, &score),
        coefficients,
        terms: names.to_vec(),
        covariance: (0..p)
            .map(|a| (0..p).map(|b| cov[(a, b)]).collect())
            .collect(),
    })
}

/// Harrell's C: over pairs where the earlier time is an event, the share in which the earlier
/// one has the larger score (ties of the score count one half; a hazard model's higher score
/// means earlier consensus).
fn concordance(time: &[f64], event: &[bool], score: &[f64]) -> f64 {
    let (mut agree, mut pairs) = (0.0, 0.0);
    for i in 0..time.len() {
        if !event[i] {
            continue;
        }
        for j in 0..time.len() {
            if time[j] > time[i] || (time[j] == time[i] && !event[j]) {
                pairs += 1.0;
                agree += if score[i] > score[j] {
                    1.0
                } else if score[i] == score[j] {
                    0.5
                } else {
                    0.0
                };
            }
        }
    }
    if pairs > 0.0 { agree / pairs } else { f64::NAN }
}

/// The complementary error function (W. J. Cody's rational Chebyshev approximations as in
/// Numerical Recipes' `erfc`, fractional error below 1.2e-7): enough for a p-value.
fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t
        * (-z * z - 1.265_512_23
            + t * (1.000_023_68
                + t * (0.374_091_96
                    + t * (0.096_784_18
                        + t * (-0.186_288_06
                            + t * (0.278_868_07
                                + t * (-1.135_203_98
                                    + t * (1.488_515_87
                                        + t * (-0.822_152_23 + t * 0.170_872_77)))))))))
            .exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

/// Upper tail of the chi-square distribution with `k` degrees of freedom: the regularised
/// upper incomplete gamma `Q(k/2, x/2)` by its series or continued fraction.
fn chi2_sf(x: f64, k: usize) -> f64 {
    let a = k as f64 / 2.0;
    let x = x / 2.0;
    if x <= 0.0 {
        return 1.0;
    }
    let lga = ln_gamma(a);
    if x < a + 1.0 {
        let (mut sum, mut del, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..1000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        1.0 - sum * (-x + a * x.ln() - lga).exp()
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (-x + a * x.ln() - lga).exp() * h
    }
}

/// Lanczos' approximation of `ln Gamma(a)`, `a > 0`.
fn ln_gamma(a: f64) -> f64 {
    const G: [f64; 6] = [
        76.180_091_729_471_46,
        -86.505_320_329_416_77,
        24.014_098_240_830_91,
        -1.231_739_572_450_155,
        0.120_865_097_386_617_9e-2,
        -0.539_523_938_495_3e-5,
    ];
    let mut y = a;
    let tmp = a + 5.5;
    let tmp = tmp - (a + 0.5) * tmp.ln();
    let mut ser = 1.000_000_000_190_015;
    for g in G {
        y += 1.0;
        ser += g / y;
    }
    -tmp + (2.506_628_274_631_000_5 * ser / a).ln()
}

/// The terms a report fits: of log algebraic connectivity, log minimum in-degree, log n,
/// log mean edge weight and the graph family, those that vary among the rows with a positive
/// connectivity; `None` when fewer than eight rows have one or the connectivity or the degree
/// does not vary (then there is nothing to separate).
pub fn report_terms(t: &Table) -> Option<Vec<String>> {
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

fn fmt(x: f64, d: usize) -> String {
    super::report::num(Some(x), d)
}

/// A p-value; below 1e-16 (beyond what the double-precision tails resolve) as `<1e-16`.
fn pval(p: f64) -> String {
    if p < 1e-16 {
        "<1e-16".into()
    } else {
        super::report::sci(p)
    }
}

/// The fit as Markdown: the coefficients' table, the rank correlations and the strata.
pub fn markdown(r: &Regression) -> String {
    let mut s = format!(
        "Cox proportional-hazards model of reaching consensus, `{}`{}: {} runs fitted ({} reached consensus, {} censored at the horizon{}); left out: {} whose conditions do not hold, {} with a covariate undefined, {} without an observation. Efron's ties, Newton–Raphson ({} iterations); Wald 95 % intervals from the observed information. A positive coefficient means sooner consensus: the hazard ratio is per unit of the term (per e-fold of a `log(...)` term), with the other terms held fixed{}. Likelihood-ratio test against no covariate: χ² = {} on {} df, p = {}; concordance {}.\n\n",
        super::report::cell(&r.variant),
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
            super::report::cell(name),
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
                super::report::cell(&x.stratum),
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

    /// The `aml` data (Miller 1981; R's `survival::aml`): weeks to relapse of acute myelogenous
    /// leukaemia, maintained chemotherapy (x = 0) or not (x = 1); `false` marks a censored time.
    fn aml() -> (Vec<f64>, Vec<bool>, Vec<f64>) {
        let maintained = [
            (9.0, true),
            (13.0, true),
            (13.0, false),
            (18.0, true),
            (23.0, true),
            (28.0, false),
            (31.0, true),
            (34.0, true),
            (45.0, false),
            (48.0, true),
            (161.0, false),
        ];
        let not = [
            (5.0, true),
            (5.0, true),
            (8.0, true),
            (8.0, true),
            (12.0, true),
            (16.0, false),
            (23.0, true),
            (27.0, true),
            (30.0, true),
            (33.0, true),
            (43.0, true),
            (45.0, true),
        ];
        let mut t = vec![];
        let mut e = vec![];
        let mut x = vec![];
        for (g, rows) in [(0.0, &maintained[..]), (1.0, &not[..])] {
            for (ti, ei) in rows {
                t.push(*ti);
                e.push(*ei);
                x.push(g);
            }
        }
        (t, e, x)
    }

    #[test]
    fn cox_reproduces_the_published_aml_fit() {
        // R: coxph(Surv(time, status) ~ x, data = aml) (Efron): coef 0.9155, se 0.5119,
        // likelihood-ratio test 3.38 on 1 df (Therneau & Grambsch's example; printed in the
        // survival package's documentation).
        let (t, e, x) = aml();
        let c = fit_cox(&t, &e, &x, 1, &["x".into()]).unwrap();
        let b = &c.coefficients["x"];
        assert!((b.estimate - 0.9155).abs() < 5e-4, "{}", b.estimate);
        assert!((b.se - 0.5119).abs() < 5e-4, "{}", b.se);
        assert!((c.lr_stat - 3.38).abs() < 5e-3, "{}", c.lr_stat);
        assert!((c.lr_p - 0.0658).abs() < 5e-4, "{}", c.lr_p);
    }

    #[test]
    fn one_covariate_two_rows_solves_by_hand() {
        // Two events at 1 and 2, x = 1 then 0: the partial likelihood is
        // e^b / (e^b + 1) * 1, maximised at b = +inf: the fit must refuse it, not report it.
        let r = fit_cox(&[1.0, 2.0], &[true, true], &[1.0, 0.0], 1, &["x".into()]);
        assert!(r.is_err());
        // Three rows: events at 1 (x = 1), 2 (x = 0), 3 (x = 1): L(b) = e^b/(2e^b+1) *
        // 1/(1+e^b); d/db log L = 0 at e^b = 1/sqrt(2), b = -ln 2 / 2.
        let c = fit_cox(
            &[1.0, 2.0, 3.0],
            &[true, true, true],
            &[1.0, 0.0, 1.0],
            1,
            &["x".into()],
        )
        .unwrap();
        let b = c.coefficients["x"].estimate;
        assert!((b + std::f64::consts::LN_2 / 2.0).abs() < 1e-9, "{b}");
    }

    #[test]
    fn cox_recovers_the_effects_of_a_simulated_model() {
        // Exponential times with hazard exp(0.7 x1 - 0.4 x2), x1, x2 standard normal-ish,
        // administrative censoring at t = 1.5: the estimates lie within 4 SE of the truth and
        // have the truth's signs.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let n = 3000;
        let (mut t, mut e, mut x) = (vec![], vec![], vec![]);
        for _ in 0..n {
            let x1: f64 = rng.random_range(-1.5..1.5);
            let x2: f64 = rng.random_range(-1.5..1.5);
            let u: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
            let ti = -u.ln() / (0.7 * x1 - 0.4 * x2).exp();
            t.push(ti.min(1.5));
            e.push(ti < 1.5);
            x.extend([x1, x2]);
        }
        let c = fit_cox(&t, &e, &x, 2, &["x1".into(), "x2".into()]).unwrap();
        let (b1, b2) = (&c.coefficients["x1"], &c.coefficients["x2"]);
        assert!(b1.estimate > 0.0 && b2.estimate < 0.0);
        assert!((b1.estimate - 0.7).abs() < 4.0 * b1.se, "{b1:?}");
        assert!((b2.estimate + 0.4).abs() < 4.0 * b2.se, "{b2:?}");
        assert!(b1.ci.0 > 0.0 && b2.ci.1 < 0.0);
        assert!(c.concordance > 0.6);
    }

    #[test]
    fn ranks_average_ties_and_spearman_reads_monotone_relations() {
        assert_eq!(ranks(&[3.0, 1.0, 3.0, 2.0]), vec![3.5, 1.0, 3.5, 2.0]);
        let a = [1.0, 2.0, 3.0, 4.0, 5.0];
        let b = [1.0, 8.0, 27.0, 64.0, 125.0];
        assert_eq!(spearman(&a, &b), Some(1.0));
        let c: Vec<f64> = b.iter().map(|v| -v).collect();
        assert_eq!(spearman(&a, &c), Some(-1.0));
        assert_eq!(spearman(&a, &[1.0; 5]), None);
        // d^2 = (0, 1, 1, 0, 0)... hand: ranks (1,2,3,4,5) and (1,3,2,4,5): 1 - 6*2/(5*24).
        let r = spearman(&a, &[1.0, 3.0, 2.0, 4.0, 5.0]).unwrap();
        assert!((r - 0.9).abs() < 1e-12, "{r}");
    }

    #[test]
    fn partial_correlation_removes_a_common_cause() {
        // y and x both follow z, x has no effect of its own: the partial correlation is near
        // zero while the plain one is large.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let n = 2000;
        let z: Vec<f64> = (0..n).map(|_| rng.random_range(0.0..1.0)).collect();
        let x: Vec<f64> = z.iter().map(|z| z + rng.random_range(-0.1..0.1)).collect();
        let y: Vec<f64> = z.iter().map(|z| -z + rng.random_range(-0.1..0.1)).collect();
        let a = associate(&x, &z, &y, 200, 3, "x", "z");
        assert!(a.spearman.estimate < -0.8, "{a:?}");
        assert!(a.partial.estimate.abs() < 0.1, "{a:?}");
        assert!(a.partial.ci.0 < a.partial.estimate && a.partial.estimate < a.partial.ci.1);
        // Same seed, same intervals.
        assert_eq!(a, associate(&x, &z, &y, 200, 3, "x", "z"));
        assert_eq!(partial(0.5, 0.0, 0.0), Some(0.5));
    }

    #[test]
    fn the_tails_match_known_values() {
        assert!((erfc(1.959_963_984_540_054 / std::f64::consts::SQRT_2) - 0.05).abs() < 1e-7);
        assert!((chi2_sf(3.841_458_820_694_124, 1) - 0.05).abs() < 1e-9);
        assert!((chi2_sf(5.991_464_547_107_979, 2) - 0.05).abs() < 1e-9);
        assert!((chi2_sf(0.5, 3) - 0.918_891_411_654_676_4).abs() < 1e-9);
    }
}
