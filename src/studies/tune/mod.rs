//! `consensus-mc tune`: every law's gains chosen by one protocol before it is evaluated, per
//! arm, on scenarios disjoint from the evaluation's (`docs/comparison.md`).
//!
//! A sweep with a `[tuning]` section ([`crate::sweep::spec::TuningSpec`]) names
//!
//! - the **arms** (`[[tuning.arms]]`): each replaces keys of `[limits]` and the whole
//!   `[uncertainty]` block. Every arm keeps the sweep's seed, so run `i` of every arm has the
//!   same graph, initial state and drawn gains (streams 0, 2, 4, 5, 6 and the variants' own do
//!   not depend on the uncertainty or on fixed limits): the arms are a grid axis over the
//!   uncertainty block written as separate results files;
//! - the **candidates**: each `[[variants]]` entry is one law, and the variants it expands
//!   into (its lists, `docs/sweep.md`, *Grids inside a variant*) are its candidates;
//! - the **tuning set**: `tuning.runs` runs drawn from replicates `replicate_offset ..
//!   replicate_offset + runs` (streams `64 (replicate_offset + r) + c`), while the evaluation
//!   uses replicates `0 .. runs`: the two sets of streams are disjoint by construction
//!   (`replicate_offset >= runs` is checked);
//! - the **objective**: statistics compared in order (`"max consensus_rate"`, then
//!   `"min rmst"`, ...), over each candidate's rows of the tuning set; with `velocity_bound`
//!   (default true) a candidate of a law that claims the velocity bound (the paper's tanh,
//!   filtered and rho references) is admissible only if no tuning run exceeded the bound beyond
//!   the sampled-data allowance.
//!
//! Per arm: the tuning sweep (every candidate of every law) runs into `OUT/tuning-ARM.arrow`,
//! one candidate per law is chosen, and the evaluation sweep (each law at its chosen gains,
//! labelled with its entry's label) runs into `OUT/ARM.arrow`, whose metadata carries the
//! tuning record (`consensus_mc.tuning`, JSON). `OUT/tuning.json` holds the record of every
//! arm, `OUT/tuning.md` its tables; [`write_report`] writes the comparison report.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::analysis::compare::{self, Comparison};
use crate::analysis::report::{self as rep, cell, num, pct, rate_ci, sci};
use crate::analysis::summary::{GroupSummary, summarize};
use crate::error::{InputError, OutputError};
use crate::mc::engine::{self, EngineError, Options};
use crate::scenario::LawSpec;
use crate::store::table::{Table, TableError};
use crate::sweep::spec::{ArmSpec, TuningSpec};

pub mod search;
use crate::sweep::{SpecError, Sweep};
use search::{Cma, Constraint};

/// Metadata key of the tuning record in an evaluation file.
pub const TUNING_KEY: &str = "consensus_mc.tuning";
/// Default first replicate of the tuning set.
pub(crate) const DEFAULT_REPLICATE_OFFSET: u64 = 1 << 20;

/// The statistics an objective may name, with what each is.
pub const STATISTICS: [(&str, &str); 10] = [
    ("consensus_rate", "converged runs of all runs"),
    (
        "rmst",
        "restricted mean consensus time up to the horizon (Kaplan-Meier; not converged = censored)",
    ),
    (
        "km_median",
        "Kaplan-Meier median consensus time (beyond the horizon = +inf)",
    ),
    ("t10_rmst", "restricted mean of t10 (D <= D(0)/10 for good)"),
    (
        "t100_rmst",
        "restricted mean of t100 (D <= D(0)/100 for good)",
    ),
    ("iae_mean", "mean integral of the disagreement D(t)"),
    (
        "violation_rate",
        "runs with v_excess beyond the allowance h a_max, of the simulated runs",
    ),
    ("max_v_excess", "largest velocity excess"),
    (
        "chattering_median",
        "median total variation of u per agent per second",
    ),
    ("energy_median", "median control energy h sum u^2"),
];

/// `max` or `min` of one statistic.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ObjectiveTerm {
    pub maximize: bool,
    pub statistic: String,
}

impl ObjectiveTerm {
    fn text(&self) -> String {
        format!(
            "{} {}",
            if self.maximize { "max" } else { "min" },
            self.statistic
        )
    }
}

/// Parses `tuning.objective`.
pub fn objective(terms: &[String]) -> Result<Vec<ObjectiveTerm>, SpecError> {
    if terms.is_empty() {
        return Err(spec_err(
            "tuning.objective",
            "an empty objective cannot rank candidates: give at least one statistic, e.g. [\"max consensus_rate\", \"min rmst\"]",
        ));
    }
    let known = || {
        STATISTICS
            .iter()
            .map(|(n, _)| *n)
            .collect::<Vec<_>>()
            .join(", ")
    };
    terms
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let key = format!("tuning.objective[{i}]");
            let (dir, stat) = t.trim().split_once(' ').ok_or_else(|| {
                spec_err(
                    &key,
                    format!(
                        "`{t}`: expected \"max NAME\" or \"min NAME\" (statistics: {})",
                        known()
                    ),
                )
            })?;
            let maximize = match dir {
                "max" => true,
                "min" => false,
                _ => {
                    return Err(spec_err(
                        &key,
                        format!("`{t}`: the direction is `max` or `min`, not `{dir}`"),
                    ));
                }
            };
            let stat = stat.trim();
            if !STATISTICS.iter().any(|(n, _)| *n == stat) {
                return Err(spec_err(
                    &key,
                    format!("unknown statistic `{stat}` (known: {})", known()),
                ));
            }
            Ok(ObjectiveTerm {
                maximize,
                statistic: stat.to_string(),
            })
        })
        .collect()
}

fn spec_err(key: &str, reason: impl Into<String>) -> SpecError {
    SpecError {
        key: key.to_string(),
        line: None,
        reason: reason.into(),
    }
}

/// The value of `stat` for one group; `None` when it is undefined (no data).
pub fn statistic(g: &GroupSummary, stat: &str) -> Option<f64> {
    let rmst = |c: &Option<crate::stats::CensoredSummary>| {
        c.as_ref().and_then(|c| c.rmst).map(|r| r.estimate)
    };
    match stat {
        "consensus_rate" => Some(g.consensus_rate),
        "rmst" => g.consensus_time_km.rmst.map(|r| r.estimate),
        "km_median" => (g.consensus_time_km.n > 0)
            .then(|| g.consensus_time_km.median.estimate.unwrap_or(f64::INFINITY)),
        "t10_rmst" => rmst(&g.t10_km),
        "t100_rmst" => rmst(&g.t100_km),
        "iae_mean" => g.iae.map(|m| m.mean),
        "violation_rate" => (g.simulated > 0).then_some(g.v_beyond_allowance_rate),
        "max_v_excess" => (g.simulated > 0).then_some(g.max_v_excess),
        "chattering_median" => g.chattering_median,
        "energy_median" => g.control_energy_median,
        _ => None,
    }
}

/// One arm of the plan.
#[derive(Debug, Clone)]
pub struct Arm {
    pub name: String,
    pub description: String,
    /// The tuning sweep (every candidate, the tuning replicates) and the evaluation sweep
    /// before the chosen gains are put in (its variants are replaced).
    pub tuning: Sweep,
    table: toml::Table,
}

/// A checked `[tuning]` plan.
#[derive(Debug, Clone)]
pub struct TunePlan {
    pub path: PathBuf,
    pub name: String,
    pub seed: u64,
    /// Evaluation runs per arm.
    pub runs: usize,
    pub tuning_runs: usize,
    pub replicate_offset: u64,
    pub objective: Vec<ObjectiveTerm>,
    pub velocity_bound: bool,
    pub arms: Vec<Arm>,
    /// `Some` for `tuning.method = "cmaes"` (its settings and ranges); `None`: the grid of
    /// each entry's lists.
    pub search: Option<Cma>,
    /// The `[[variants]]` entries as written (one law each; a range replaced by its centre).
    entries: Vec<toml::Table>,
    arm_specs: Vec<ArmSpec>,
}

impl TunePlan {
    /// The entries' labels (one law each).
    fn labels(&self) -> Vec<String> {
        self.entries
            .iter()
            .map(|e| {
                e.get("label")
                    .and_then(|l| l.as_str())
                    .unwrap_or("")
                    .to_string()
            })
            .collect()
    }

    fn spec_of_arm(&self, i: usize) -> &ArmSpec {
        &self.arm_specs[i]
    }
}

fn in_file(path: &Path) -> impl Fn(SpecError) -> InputError + '_ {
    move |e| e.in_file(path)
}

/// Reads and checks a sweep file with a `[tuning]` section.
pub fn plan(path: &Path) -> Result<TunePlan, InputError> {
    let text = InputError::read(path)?;
    plan_text(&text, path)
}

/// [`plan`] of sweep text (`path` for messages).
pub fn plan_text(text: &str, path: &Path) -> Result<TunePlan, InputError> {
    let err = in_file(path);
    // `{ tune = [lo, hi] }` ranges are replaced by their centres before the sweep is read.
    let mut raw: toml::Table = match text.parse() {
        Ok(t) => t,
        // The sweep's reader reports a TOML error with its line.
        Err(e) => {
            let e: toml::de::Error = e;
            return Err(Sweep::parse(text, path)
                .err()
                .unwrap_or_else(|| err(spec_err("", e.message().to_string()))));
        }
    };
    let ranges = search::extract_ranges(&mut raw).map_err(&err)?;
    let has_ranges = ranges.iter().any(|r| !r.is_empty());
    let rewritten;
    let text = if has_ranges {
        rewritten = toml::to_string(&raw).map_err(|e| err(spec_err("variants", e.to_string())))?;
        rewritten.as_str()
    } else {
        text
    };
    let sweep = Sweep::parse(text, path)?;
    let Some(t) = sweep.tuning.clone() else {
        return Err(err(spec_err(
            "tuning",
            "`tune` needs a [tuning] section (runs, objective, [[tuning.arms]]): see docs/comparison.md",
        )));
    };
    check_tuning(&t, &sweep).map_err(&err)?;
    if let Some(a) = sweep.axes.first() {
        return Err(err(spec_err(
            a.key(),
            "a list outside [[variants]] is a grid axis of the sweep; `tune` takes candidates as lists inside [[variants]] and arms as [[tuning.arms]]: give this key one value",
        )));
    }
    let root: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| err(spec_err("", e.message().to_string())))?;
    let entries: Vec<toml::Table> = root
        .get("variants")
        .and_then(|v| v.as_array())
        .map(|a| a.iter().filter_map(|e| e.as_table().cloned()).collect())
        .unwrap_or_default();
    for (i, e) in entries.iter().enumerate() {
        let label = e.get("label").and_then(|l| l.as_str()).unwrap_or("");
        if label.contains('{') {
            return Err(err(spec_err(
                &format!("variants[{i}].label"),
                format!(
                    "`{label}`: `tune` labels each law's evaluated variant with its entry's label, so write it without a template (the candidates get `label[key=value]`)"
                ),
            )));
        }
    }
    let search = search_of(&t, &sweep, ranges).map_err(&err)?;
    let offset = t.replicate_offset.unwrap_or(DEFAULT_REPLICATE_OFFSET);
    let arms = arms_of(&t, &sweep, &root, path, offset)?;
    if let Some(cma) = &search {
        let labels: Vec<String> = entries
            .iter()
            .map(|e| {
                e.get("label")
                    .and_then(|l| l.as_str())
                    .unwrap_or("")
                    .to_string()
            })
            .collect();
        for a in &arms {
            search::check_proven_region(a, cma, &labels).map_err(&err)?;
        }
    }
    Ok(TunePlan {
        search,
        arm_specs: t.arms.clone(),
        path: path.to_path_buf(),
        name: sweep.name.clone(),
        seed: sweep.seed,
        runs: sweep.runs,
        tuning_runs: t.runs,
        replicate_offset: offset,
        objective: objective(&t.objective).map_err(&err)?,
        velocity_bound: t.velocity_bound.unwrap_or(true),
        arms,
        entries,
    })
}

/// The method of `[tuning]`: `None` for the grid (each entry's lists), the CMA-ES settings for
/// `cmaes` (each entry's `{ tune = [lo, hi] }` ranges); a sweep that mixes them is refused.
fn search_of(
    t: &TuningSpec,
    sweep: &Sweep,
    ranges: Vec<Vec<search::Range>>,
) -> Result<Option<Cma>, SpecError> {
    let has_ranges = ranges.iter().any(|r| !r.is_empty());
    match t.method.as_deref() {
        None | Some("grid") => {
            if has_ranges {
                return Err(spec_err(
                    "tuning.method",
                    "a { tune = [lo, hi] } range is searched by CMA-ES: set tuning.method = \"cmaes\" (the grid method takes lists)",
                ));
            }
            Ok(None)
        }
        Some("cmaes") => {
            if let Some(v) = sweep.variants.iter().find(|v| !v.point.is_empty()) {
                return Err(spec_err(
                    "variants",
                    format!(
                        "`{}`: a list is a grid of candidates, which `cmaes` does not take: give its key a range {{ tune = [lo, hi] }} or one value",
                        v.base
                    ),
                ));
            }
            if t.velocity_bound.is_some() {
                return Err(spec_err(
                    "tuning.velocity_bound",
                    "`cmaes` tunes every law under the constraints of tuning.constraints (\"free\", \"bound\"), for every law alike: leave velocity_bound out",
                ));
            }
            search::settings(t, ranges).map(Some)
        }
        Some(m) => Err(spec_err(
            "tuning.method",
            format!("`{m}`: expected \"grid\" (each entry's lists) or \"cmaes\" (its ranges)"),
        )),
    }
}

/// The arms of `[[tuning.arms]]`, each its tuning sweep (on replicates of its own, from
/// `offset`) and its table.
fn arms_of(
    t: &TuningSpec,
    sweep: &Sweep,
    root: &toml::Table,
    path: &Path,
    offset: u64,
) -> Result<Vec<Arm>, InputError> {
    let mut arms = Vec::new();
    for (i, a) in t.arms.iter().enumerate() {
        let table = arm_table(root, a);
        let mut tt = table.clone();
        tt.insert("runs".into(), toml::Value::Integer(t.runs as i64));
        tt.insert(
            "replicate_offset".into(),
            toml::Value::Integer(offset as i64),
        );
        tt.insert(
            "name".into(),
            toml::Value::String(format!("{}-tune-{}", sweep.name, a.name)),
        );
        let tuning = parse_arm(&tt, path, i, a)?;
        arms.push(Arm {
            name: a.name.clone(),
            description: a.description.clone().unwrap_or_default(),
            tuning,
            table,
        });
    }
    Ok(arms)
}

/// What `validate` says of a plan searched by CMA-ES: arms, laws, budget, rows.
pub(crate) fn plan_summary(p: &TunePlan) -> String {
    let Some(c) = &p.search else {
        return String::new();
    };
    let searched = c.ranges.iter().filter(|r| !r.is_empty()).count();
    let laws = c.ranges.len();
    let tunings = p.arms.len() * c.constraints.len();
    let tuning_rows = tunings * searched * c.evaluations * p.tuning_runs;
    let eval_rows = tunings * laws * p.runs;
    format!(
        "sweep `{}` (tune, CMA-ES): {} arms x {} constraints ({}), {laws} laws ({searched} searched), {} evaluations per law ({} generations of {}), {} tuning runs, {} evaluation runs\nrows: {tuning_rows} tuning + {eval_rows} evaluation = {}\nplan checked: ranges, the proven region of the laws that claim the velocity bound, every arm's start point\n",
        p.name,
        p.arms.len(),
        c.constraints.len(),
        c.constraints
            .iter()
            .map(|c| c.name())
            .collect::<Vec<_>>()
            .join(", "),
        c.evaluations,
        c.generations(),
        c.population,
        p.tuning_runs,
        p.runs,
        tuning_rows + eval_rows
    )
}

fn check_tuning(t: &TuningSpec, s: &Sweep) -> Result<(), SpecError> {
    if t.runs == 0 {
        return Err(spec_err(
            "tuning.runs",
            "a tuning budget of zero runs scores no candidate: give at least 1 (the same runs score every candidate of every law)",
        ));
    }
    objective(&t.objective)?;
    if t.arms.is_empty() {
        return Err(spec_err(
            "tuning.arms",
            "no arm: add at least one [[tuning.arms]] entry with a name (and its limits and uncertainty)",
        ));
    }
    let mut seen = std::collections::HashSet::new();
    for (i, a) in t.arms.iter().enumerate() {
        let ok = !a.name.is_empty()
            && a.name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            && a.name != "tuning";
        if !ok || !seen.insert(a.name.clone()) {
            return Err(spec_err(
                &format!("tuning.arms[{i}].name"),
                format!(
                    "`{}` must be unique, non-empty, letters, digits, `_`, `-` (and not `tuning`)",
                    a.name
                ),
            ));
        }
    }
    let offset = t.replicate_offset.unwrap_or(DEFAULT_REPLICATE_OFFSET);
    if offset < s.runs as u64 {
        return Err(spec_err(
            "tuning.replicate_offset",
            format!(
                "{offset} is below the evaluation's runs ({}): tuning replicates {offset}.. would reuse the evaluation's scenarios",
                s.runs
            ),
        ));
    }
    if s.replicate_offset != 0 {
        return Err(spec_err(
            "replicate_offset",
            "a tuned sweep evaluates on replicates 0..runs: leave replicate_offset out (tuning.replicate_offset places the tuning set)",
        ));
    }
    if offset.saturating_add(t.runs as u64) > u32::MAX as u64 {
        return Err(spec_err(
            "tuning.replicate_offset",
            "replicate_offset + runs must stay below 2^32",
        ));
    }
    Ok(())
}

/// The sweep table of an arm: `[limits]` keys and `[uncertainty]` replaced, `[tuning]` gone.
fn arm_table(root: &toml::Table, a: &ArmSpec) -> toml::Table {
    let mut t = root.clone();
    t.remove("tuning");
    if let Some(l) = &a.limits
        && let Some(toml::Value::Table(limits)) = t.get_mut("limits")
    {
        for (k, v) in l {
            limits.insert(k.clone(), v.clone());
        }
    }
    if let Some(u) = &a.uncertainty {
        t.insert("uncertainty".into(), toml::Value::Table(u.clone()));
    }
    t
}

/// Parses an arm's derived sweep; an error in a key the arm replaced names the arm's key.
fn parse_arm(t: &toml::Table, path: &Path, i: usize, a: &ArmSpec) -> Result<Sweep, InputError> {
    let text = toml::to_string(t).map_err(|e| InputError::Spec {
        path: path.to_path_buf(),
        key: format!("tuning.arms[{i}]"),
        line: None,
        reason: e.to_string(),
    })?;
    Sweep::parse(&text, path).map_err(|e| match e {
        InputError::Spec {
            path, key, reason, ..
        } => {
            let own = (key.starts_with("uncertainty") && a.uncertainty.is_some())
                || key
                    .strip_prefix("limits.")
                    .is_some_and(|k| a.limits.as_ref().is_some_and(|l| l.contains_key(k)));
            InputError::Spec {
                path,
                key: if own {
                    format!("tuning.arms[{i}].{key}")
                } else {
                    key
                },
                line: None,
                reason: format!("in arm `{}`: {reason}", a.name),
            }
        }
        other => other,
    })
}

/// One candidate's scores on the tuning set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    pub label: String,
    /// The values of the entry's lists (`law.k_p`, `design.k`, ...).
    pub point: Vec<(String, f64)>,
    pub runs: usize,
    /// Every statistic of [`STATISTICS`] (`null`: undefined; `"inf"` beyond the horizon).
    #[serde(deserialize_with = "non_finite_stats")]
    pub stats: BTreeMap<String, Option<f64>>,
    pub admissible: bool,
    /// 1 = chosen.
    pub rank: usize,
}

/// Reads the statistics back as [`crate::json`] writes them (`"inf"`, `"-inf"`, `"nan"`).
fn non_finite_stats<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<BTreeMap<String, Option<f64>>, D::Error> {
    let raw: BTreeMap<String, serde_json::Value> = BTreeMap::deserialize(d)?;
    Ok(raw
        .into_iter()
        .map(|(k, v)| {
            let x = match v {
                serde_json::Value::Number(n) => n.as_f64(),
                serde_json::Value::String(s) => match s.as_str() {
                    "inf" => Some(f64::INFINITY),
                    "-inf" => Some(f64::NEG_INFINITY),
                    "nan" => Some(f64::NAN),
                    _ => None,
                },
                _ => None,
            };
            (k, x)
        })
        .collect())
}

/// One law's tuning in one arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LawTuning {
    /// The entry's label: the law's variant label in the evaluation.
    pub law: String,
    pub claims_velocity_bound: bool,
    pub chosen: String,
    pub chosen_point: Vec<(String, f64)>,
    /// Set when no candidate was admissible (the best of all is taken and the note says so).
    pub note: Option<String>,
    pub candidates: Vec<Candidate>,
    /// `cmaes`: the ranges searched (empty for the grid).
    #[serde(default)]
    pub ranges: Vec<search::Range>,
    /// `cmaes`: the chosen values within 1 % of a range's end (`design.k upper`).
    #[serde(default)]
    pub edges: Vec<String>,
}

/// One arm's record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmRecord {
    /// The arm's name, with `-free` or `-bound` under `cmaes` (one record per constraint).
    pub name: String,
    /// The `[[tuning.arms]]` name and, under `cmaes`, the constraint (absent before them).
    #[serde(default)]
    pub arm: String,
    #[serde(default)]
    pub constraint: Option<String>,
    pub description: String,
    pub tuning_file: String,
    pub evaluation_file: String,
    pub tuning_sweep: String,
    pub evaluation_sweep: String,
    pub laws: Vec<LawTuning>,
}

/// The tuning record (`OUT/tuning.json`; one arm's part in each evaluation file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TuningRecord {
    pub sweep: String,
    /// `grid` or `cmaes` (absent in records written before it: grid).
    #[serde(default = "grid")]
    pub method: String,
    /// `cmaes`: evaluations per law and samples per generation.
    #[serde(default)]
    pub evaluations_per_law: usize,
    #[serde(default)]
    pub population: usize,
    pub seed: u64,
    pub objective: Vec<String>,
    pub velocity_bound: bool,
    pub tuning_runs: usize,
    pub evaluation_runs: usize,
    /// Tuning replicates `replicate_offset .. replicate_offset + tuning_runs`; evaluation
    /// replicates `0 .. evaluation_runs`.
    pub replicate_offset: u64,
    /// Candidate-runs simulated for tuning and for the evaluation (all arms).
    pub tuning_rows: usize,
    pub evaluation_rows: usize,
    /// Rows of the tuning and evaluation files with no simulated result (`invalid_scenario`,
    /// `non_finite`, `panicked`): `tune` says how many, and exits 4 when that is every row.
    /// (Absent in records written before it: 0.)
    #[serde(default)]
    pub failed_rows: usize,
    pub arms: Vec<ArmRecord>,
}

fn grid() -> String {
    "grid".into()
}

/// Wall and CPU seconds of each phase (`OUT/timing.json`; not part of any results file,
/// which stay byte-reproducible).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct Timing {
    pub threads: Option<usize>,
    pub tuning_wall_s: f64,
    pub tuning_cpu_s: f64,
    pub evaluation_wall_s: f64,
    pub evaluation_cpu_s: f64,
}

/// CPU seconds (user + system) of this process so far, from `/proc/self/stat` (0 elsewhere).
fn cpu_seconds() -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the command name (which is in parentheses and may hold spaces).
    let rest = s.rsplit_once(')').map(|(_, r)| r).unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    // utime, stime are fields 14, 15 of the line: 12, 13 after the name.
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

/// Errors of [`tune`].
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error(transparent)]
    Table(#[from] TableError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Report(#[from] crate::analysis::report::ReportError),
}

impl TuneError {
    /// The error it wraps (so that the command's exit code is the wrapped error's).
    pub(crate) fn into_inner(self) -> anyhow::Error {
        match self {
            TuneError::Input(e) => e.into(),
            TuneError::Engine(e) => e.into(),
            TuneError::Table(e) => e.into(),
            TuneError::Output(e) => e.into(),
            TuneError::Report(e) => e.into(),
        }
    }
}

/// How to run [`tune`].
#[derive(Debug, Clone)]
pub struct TuneOptions {
    pub out: PathBuf,
    pub threads: Option<usize>,
    pub force: bool,
    /// Keep the complete files of an interrupted `tune` (their sweeps checked) and continue
    /// its partial file, as `run --resume` does.
    pub resume: bool,
    pub progress: bool,
    /// Set by Ctrl-C / SIGTERM: the runs in flight stop, the partial file keeps the complete
    /// batches (exit 130), and `--resume` continues.
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    pub command: String,
}

fn claims_bound(v: &crate::sweep::Variant) -> bool {
    matches!(v.law, LawSpec::Paper)
        && v.reference
            .is_some_and(|r| crate::controller::reference::facts(r).theorem())
}

/// `a` better than `b` under the objective (undefined values rank last).
fn better(obj: &[ObjectiveTerm], a: &Candidate, b: &Candidate) -> std::cmp::Ordering {
    use std::cmp::Ordering;
    if a.admissible != b.admissible {
        return if a.admissible {
            Ordering::Less
        } else {
            Ordering::Greater
        };
    }
    for t in obj {
        let x = a.stats[&t.statistic].filter(|x| !x.is_nan());
        let y = b.stats[&t.statistic].filter(|x| !x.is_nan());
        let o = match (x, y) {
            (Some(x), Some(y)) => {
                if t.maximize {
                    y.total_cmp(&x)
                } else {
                    x.total_cmp(&y)
                }
            }
            (Some(_), None) => Ordering::Less,
            (None, Some(_)) => Ordering::Greater,
            (None, None) => Ordering::Equal,
        };
        if o != Ordering::Equal {
            return o;
        }
    }
    Ordering::Equal
}

/// Scores every candidate of a tuning table and chooses one per law (ties on the objective:
/// `min iae_mean`, then `min t100_rmst`; a complete tie: the first candidate in the sweep's
/// order).
pub fn choose(plan: &TunePlan, tuning: &Sweep, t: &Table) -> Result<Vec<LawTuning>, TableError> {
    let groups = summarize(t, &["variant".to_string()])?;
    let by_label: BTreeMap<&str, &GroupSummary> = groups
        .iter()
        .map(|g| (g.group.strip_prefix("variant=").unwrap_or(&g.group), g))
        .collect();
    let mut laws: Vec<LawTuning> = Vec::new();
    for v in &tuning.variants {
        let g = by_label.get(v.label.as_str());
        let stats = search::stats_of(g);
        let claims = claims_bound(v);
        let violations = g.and_then(|g| g.v_beyond_allowance).map(|r| r.count);
        let admissible = !(plan.velocity_bound && claims) || violations == Some(0);
        let c = Candidate {
            label: v.label.clone(),
            point: v.point.clone(),
            runs: g.map(|g| g.runs).unwrap_or(0),
            stats,
            admissible,
            rank: 0,
        };
        match laws.iter_mut().find(|l| l.law == v.base) {
            Some(l) => l.candidates.push(c),
            None => laws.push(LawTuning {
                law: v.base.clone(),
                claims_velocity_bound: claims,
                chosen: String::new(),
                chosen_point: vec![],
                note: None,
                candidates: vec![c],
                ranges: vec![],
                edges: vec![],
            }),
        }
    }
    for l in &mut laws {
        let mut order: Vec<usize> = (0..l.candidates.len()).collect();
        // Stable: ties keep the sweep's order.
        let terms = search::terms(&plan.objective, None);
        order.sort_by(|&a, &b| better(&terms, &l.candidates[a], &l.candidates[b]));
        for (r, &i) in order.iter().enumerate() {
            l.candidates[i].rank = r + 1;
        }
        let best = &l.candidates[order[0]];
        l.chosen = best.label.clone();
        l.chosen_point = best.point.clone();
        if !best.admissible {
            l.note = Some(
                "no candidate kept the velocity bound on every tuning run: the best of all candidates is evaluated".into(),
            );
        }
    }
    Ok(laws)
}

/// The `[[variants]]` entry of a law at its chosen point (lists replaced by the values).
fn chosen_entry(entry: &toml::Table, point: &[(String, f64)]) -> toml::Table {
    let mut e = entry.clone();
    for (key, value) in point {
        let Some((table, k)) = key.split_once('.') else {
            continue;
        };
        if let Some(toml::Value::Table(t)) = e.get_mut(table) {
            t.insert(k.to_string(), toml::Value::Float(*value));
        }
    }
    e
}

/// The evaluation sweep of one arm with each law at its chosen gains.
fn evaluation_sweep(
    plan: &TunePlan,
    arm: &Arm,
    name: &str,
    laws: &[LawTuning],
) -> Result<Sweep, InputError> {
    let mut t = arm.table.clone();
    t.insert(
        "name".into(),
        toml::Value::String(format!("{}-{name}", plan.name)),
    );
    let variants: Vec<toml::Value> = plan
        .entries
        .iter()
        .map(|e| {
            let label = e.get("label").and_then(|l| l.as_str()).unwrap_or("");
            let point = laws
                .iter()
                .find(|l| l.law == label)
                .map(|l| l.chosen_point.as_slice())
                .unwrap_or(&[]);
            toml::Value::Table(chosen_entry(e, point))
        })
        .collect();
    t.insert("variants".into(), toml::Value::Array(variants));
    let text = toml::to_string(&t).map_err(|e| InputError::Spec {
        path: plan.path.clone(),
        key: "variants".into(),
        line: None,
        reason: e.to_string(),
    })?;
    Sweep::parse(&text, &plan.path)
}

fn write_json<T: Serialize>(path: &Path, x: &T) -> Result<(), OutputError> {
    let text = crate::json::to_string_pretty(x).map_err(|e| OutputError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    })?;
    crate::io::write_text(path, &format!("{text}\n"))
}

/// Runs the whole protocol: per arm the tuning set, the choice, the evaluation. Writes
/// `OUT/tuning-ARM.arrow`, `OUT/ARM.arrow`, `OUT/tuning.json`, `OUT/tuning.md` and
/// `OUT/timing.json`.
pub fn tune(plan: &TunePlan, opts: &TuneOptions) -> Result<TuningRecord, TuneError> {
    std::fs::create_dir_all(&opts.out).map_err(|source| OutputError::Io {
        path: opts.out.clone(),
        source,
    })?;
    let mut arms = Vec::new();
    let mut timing = Timing {
        threads: opts.threads,
        ..Timing::default()
    };
    let mut rows = Rows::default();
    let constraints: Vec<Option<Constraint>> = match &plan.search {
        Some(c) => c.constraints.iter().copied().map(Some).collect(),
        None => vec![None],
    };
    for (ai, arm) in plan.arms.iter().enumerate() {
        let run_opts = |out: PathBuf, what: &str| Options {
            threads: opts.threads,
            force: opts.force,
            resume: opts.resume,
            progress: opts.progress,
            stop: opts.stop.clone(),
            ..Options::new(out, format!("{} ({what}, arm {})", opts.command, arm.name))
        };
        for &c in &constraints {
            let (w, cpu) = (Instant::now(), cpu_seconds());
            let (laws, tuning_file) = match (&plan.search, c) {
                (Some(cma), Some(c)) => {
                    let s = search::search_arm(plan, cma, arm, ai, c, opts, &run_opts)?;
                    rows.tuning += s.rows;
                    rows.failed += s.failed;
                    (s.laws, s.files.join(", "))
                }
                _ => {
                    let tfile = opts.out.join(format!("tuning-{}.arrow", arm.name));
                    let (r, f) = run_or_keep(&arm.tuning, &run_opts(tfile.clone(), "tuning"))?;
                    rows.tuning += r;
                    rows.failed += f;
                    let table = Table::read(&tfile)?;
                    (choose(plan, &arm.tuning, &table)?, file_name(&tfile))
                }
            };
            timing.tuning_wall_s += w.elapsed().as_secs_f64();
            timing.tuning_cpu_s += cpu_seconds() - cpu;
            let name = match c {
                Some(c) => format!("{}-{}", arm.name, c.name()),
                None => arm.name.clone(),
            };
            let mut eval = evaluation_sweep(plan, arm, &name, &laws)?;
            let efile = opts.out.join(format!("{name}.arrow"));
            let mut rec = ArmRecord {
                name: name.clone(),
                arm: arm.name.clone(),
                constraint: c.map(|c| c.name().to_string()),
                description: arm.description.clone(),
                tuning_file,
                evaluation_file: file_name(&efile),
                tuning_sweep: arm.tuning.text.clone(),
                evaluation_sweep: eval.text.clone(),
                laws,
            };
            eval.metadata
                .push((TUNING_KEY.into(), arm_metadata(plan, &rec)));
            let (w, cpu) = (Instant::now(), cpu_seconds());
            let (r, f) = run_or_keep(&eval, &run_opts(efile.clone(), "evaluation"))?;
            rows.evaluation += r;
            rows.failed += f;
            timing.evaluation_wall_s += w.elapsed().as_secs_f64();
            timing.evaluation_cpu_s += cpu_seconds() - cpu;
            rec.tuning_sweep.clear();
            rec.evaluation_sweep.clear();
            arms.push(rec);
        }
    }
    let record = TuningRecord {
        sweep: plan.name.clone(),
        method: if plan.search.is_some() {
            "cmaes"
        } else {
            "grid"
        }
        .into(),
        evaluations_per_law: plan.search.as_ref().map_or(0, |c| c.evaluations),
        population: plan.search.as_ref().map_or(0, |c| c.population),
        seed: plan.seed,
        objective: plan.objective.iter().map(ObjectiveTerm::text).collect(),
        velocity_bound: plan.velocity_bound,
        tuning_runs: plan.tuning_runs,
        evaluation_runs: plan.runs,
        replicate_offset: plan.replicate_offset,
        tuning_rows: rows.tuning,
        evaluation_rows: rows.evaluation,
        failed_rows: rows.failed,
        arms,
    };
    write_json(&opts.out.join("tuning.json"), &record)?;
    crate::io::write_text(&opts.out.join("tuning.md"), &tuning_markdown(&record))?;
    write_json(&opts.out.join("timing.json"), &timing)?;
    Ok(record)
}

#[derive(Default)]
struct Rows {
    tuning: usize,
    evaluation: usize,
    failed: usize,
}

/// Runs the sweep `s` into `opts.out`, or with `--resume` keeps its complete file from an
/// earlier, interrupted `tune` when that file holds this very sweep (same text and seed);
/// the rows of the file either way.
fn run_or_keep(s: &crate::sweep::Sweep, opts: &Options) -> Result<(usize, usize), TuneError> {
    if opts.resume && opts.out.exists() {
        let t = Table::read(&opts.out)?;
        let same = t.metadata.get(crate::store::keys::SWEEP_TEXT) == Some(&s.text)
            && t.metadata.get(crate::store::keys::SEED) == Some(&s.seed.to_string());
        if !same {
            return Err(EngineError::ResumeMismatch {
                path: opts.out.clone(),
                reason:
                    "holds another sweep or seed than this tune's arm: pass --force to run it again"
                        .into(),
            }
            .into());
        }
        let mut failed = engine::Failed::default();
        t.str("outcome")?
            .iter()
            .for_each(|o| failed.add(o.as_deref()));
        return Ok((t.rows, failed.total()));
    }
    let sum = engine::run(s, opts)?;
    Ok((sum.rows, sum.failed.total()))
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The tuning record of one arm as stored in its evaluation file (JSON).
fn arm_metadata(plan: &TunePlan, rec: &ArmRecord) -> String {
    #[derive(Serialize)]
    struct M<'a> {
        sweep: &'a str,
        objective: Vec<String>,
        velocity_bound: bool,
        tuning_runs: usize,
        replicate_offset: u64,
        arm: &'a ArmRecord,
    }
    crate::json::to_string_pretty(&M {
        sweep: &plan.name,
        objective: plan.objective.iter().map(ObjectiveTerm::text).collect(),
        velocity_bound: plan.velocity_bound,
        tuning_runs: plan.tuning_runs,
        replicate_offset: plan.replicate_offset,
        arm: rec,
    })
    .unwrap_or_default()
}

fn point_text(p: &[(String, f64)]) -> String {
    if p.is_empty() {
        return "(fixed)".into();
    }
    p.iter()
        .map(|(k, v)| format!("{k} = {}", value_text(*v)))
        .collect::<Vec<_>>()
        .join(", ")
}

fn stat_cell(x: Option<f64>) -> String {
    match x {
        Some(v) if v.is_infinite() => "> T".into(),
        Some(v) => sci(v),
        None => "–".into(),
    }
}

/// The chosen gains per arm and law, and every candidate's scores, as Markdown.
pub(crate) fn tuning_markdown(r: &TuningRecord) -> String {
    let cmaes = r.method == "cmaes";
    let objective = r
        .objective
        .iter()
        .map(|o| format!("`{o}`"))
        .collect::<Vec<_>>()
        .join(", ");
    let mut s = if cmaes {
        format!(
            "Search: CMA-ES (Hansen & Ostermeier 2001; the default constants of Hansen's tutorial, arXiv:1604.00772) over each law's ranges, from their centre with step size 0.3 of the range (a log range in ln), {} samples per generation, {} evaluations for every law, seeded from the sweep's seed. Ranking (compared in order): under `bound` the velocity violation rate first (every law: a candidate is admissible with no run beyond the allowance `h a_max`), then {objective}, then {} (ties never broken by order unless every one of these is equal). The chosen gains are the best candidate evaluated. Tuning set: {} runs per arm (replicates {} – {}); evaluation: {} runs per arm (replicates 0 – {}), so no scenario is in both. Rows simulated: {} for tuning, {} for the evaluation.\n\n",
            r.population,
            r.evaluations_per_law,
            search::TIE_BREAK
                .iter()
                .map(|t| format!("`min {t}`"))
                .collect::<Vec<_>>()
                .join(", "),
            r.tuning_runs,
            r.replicate_offset,
            r.replicate_offset + r.tuning_runs as u64 - 1,
            r.evaluation_runs,
            r.evaluation_runs.saturating_sub(1),
            r.tuning_rows,
            r.evaluation_rows,
        )
    } else {
        format!(
            "Objective (compared in order): {objective}, then {}; {}. Tuning set: {} runs per arm (replicates {} – {}); evaluation: {} runs per arm (replicates 0 – {}), so no scenario is in both. Rows simulated: {} for tuning, {} for the evaluation.\n\n",
            search::TIE_BREAK
                .iter()
                .map(|t| format!("`min {t}`"))
                .collect::<Vec<_>>()
                .join(", "),
            if r.velocity_bound {
                "candidates of a law that claims the velocity bound (tanh, filtered, rho references) are admissible only with no violation beyond the allowance on the tuning set"
            } else {
                "no velocity constraint"
            },
            r.tuning_runs,
            r.replicate_offset,
            r.replicate_offset + r.tuning_runs as u64 - 1,
            r.evaluation_runs,
            r.evaluation_runs.saturating_sub(1),
            r.tuning_rows,
            r.evaluation_rows,
        )
    };
    s.push_str(&chosen_table(r));
    if cmaes {
        s.push_str(&ranges_table(r));
    }
    for a in &r.arms {
        s.push_str(&candidates_table(r, a, if cmaes { Some(5) } else { None }));
    }
    s
}

fn value_text(v: f64) -> String {
    if v == 0.0 || (1e-3..1e4).contains(&v.abs()) {
        let t = format!("{v:.4}");
        let t = t.trim_end_matches('0').trim_end_matches('.');
        t.to_string()
    } else {
        format!("{v:.3e}")
    }
}

fn chosen_table(r: &TuningRecord) -> String {
    let mut s = String::from("### Chosen gains\n\n| law | candidates | admissible |");
    for a in &r.arms {
        s.push_str(&format!(" {} |", cell(&a.name)));
    }
    s.push_str(&format!(
        "\n|---|---:|---:|{}\n",
        "---|".repeat(r.arms.len())
    ));
    if let Some(first) = r.arms.first() {
        for (i, l) in first.laws.iter().enumerate() {
            let adm: Vec<String> = r
                .arms
                .iter()
                .map(|a| {
                    a.laws[i]
                        .candidates
                        .iter()
                        .filter(|c| c.admissible)
                        .count()
                        .to_string()
                })
                .collect();
            s.push_str(&format!(
                "| `{}` | {} | {} |",
                cell(&l.law),
                l.candidates.len(),
                adm.join(" / ")
            ));
            for a in &r.arms {
                let lt = &a.laws[i];
                let edges = if lt.edges.is_empty() {
                    String::new()
                } else {
                    format!(" (on the edge: {})", lt.edges.join(", "))
                };
                let none = if lt.note.is_some() && !lt.candidates.is_empty() {
                    " (none admissible)"
                } else {
                    ""
                };
                s.push_str(&format!(
                    " {}{none}{edges} |",
                    cell(&point_text(&lt.chosen_point)),
                ));
            }
            s.push('\n');
        }
    }
    s.push_str("\nadmissible: per arm, in the order of the columns.\n");
    s
}

fn ranges_table(r: &TuningRecord) -> String {
    let mut s = String::from(
        "\n### Ranges searched\n\n\"On the edge\" above: the chosen value lies within 1 % of the range's width (in ln for a log range) of an end, so the optimum may lie beyond the range.\n\n| law | key | range | scale |\n|---|---|---|---|\n",
    );
    if let Some(first) = r.arms.first() {
        for l in &first.laws {
            for g in &l.ranges {
                s.push_str(&format!(
                    "| `{}` | `{}` | {} – {} | {} |\n",
                    cell(&l.law),
                    cell(&g.key),
                    value_text(g.lo),
                    value_text(g.hi),
                    if g.log { "log" } else { "linear" }
                ));
            }
        }
    }
    s
}

fn candidates_table(r: &TuningRecord, a: &ArmRecord, top: Option<usize>) -> String {
    let which = match top {
        Some(k) => {
            format!("the {k} best of each law's candidates (every candidate is in `tuning.json`)")
        }
        None => "every candidate".into(),
    };
    let mut s = format!(
        "\n### Candidates, arm `{}`\n\nOn the tuning set ({} runs), {which}; rank 1 is chosen. rmst, t10_rmst, t100_rmst in s (restricted to the horizon), violation rate of the simulated runs.\n\n| law | candidate | rank | admissible | consensus rate | rmst | km_median | t10_rmst | t100_rmst | iae_mean | violation rate | max v excess | chattering median | energy median |\n|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
        cell(&a.name),
        r.tuning_runs
    );
    for l in &a.laws {
        let mut cs: Vec<&Candidate> = l.candidates.iter().collect();
        if let Some(k) = top {
            cs.sort_by_key(|c| c.rank);
            cs.truncate(k);
        }
        for c in cs {
            let st = |n: &str| c.stats.get(n).copied().flatten();
            s.push_str(&format!(
                "| `{}` | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                cell(&l.law),
                cell(&point_text(&c.point)),
                c.rank,
                if c.admissible { "yes" } else { "no" },
                st("consensus_rate").map(pct).unwrap_or_else(|| "–".into()),
                num(st("rmst"), 2),
                stat_cell(st("km_median")),
                num(st("t10_rmst"), 2),
                num(st("t100_rmst"), 2),
                stat_cell(st("iae_mean")),
                st("violation_rate").map(pct).unwrap_or_else(|| "–".into()),
                stat_cell(st("max_v_excess")),
                stat_cell(st("chattering_median")),
                stat_cell(st("energy_median")),
            ));
        }
    }
    s
}

/// Reads `OUT/tuning.json`.
pub fn read_record(out: &Path) -> Result<TuningRecord, InputError> {
    let path = out.join("tuning.json");
    let text = std::fs::read_to_string(&path).map_err(|source| InputError::Read {
        path: path.clone(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|e| InputError::Parse {
        path,
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    })
}

/// The per-arm table of the comparison: every law at its tuned gains on held-out scenarios.
pub(crate) fn arm_markdown(s: &[GroupSummary]) -> String {
    let mut out = String::from(
        "| law | runs | consensus (95 % CI) | KM median ct (s) (95 % CI) | RMST ± SE (s) | t10 KM median / RMST ± SE (s) | t100 KM median / RMST ± SE (s) | IAE mean ± SE | v > allow. (95 % CI) | max v excess | chattering median (1/s) | control energy median |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for g in s {
        let name = g.group.strip_prefix("variant=").unwrap_or(&g.group);
        let km = &g.consensus_time_km;
        let median = if km.n == 0 {
            "–".into()
        } else {
            format!(
                "{} ({} – {})",
                rep::km_time(km.median.estimate, km),
                rep::km_time(km.median.lo, km),
                rep::km_time(km.median.hi, km)
            )
        };
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            cell(name),
            g.runs,
            rate_ci(&g.consensus),
            median,
            km.rmst
                .map(|r| format!("{:.2} ± {:.2}", r.estimate, r.se))
                .unwrap_or_else(|| "–".into()),
            rep::censored_cell(&g.t10_km),
            rep::censored_cell(&g.t100_km),
            match g.iae {
                Some(m) => format!("{} ± {}", sci(m.mean), m.se.map(sci).unwrap_or_default()),
                None => "–".into(),
            },
            rate_ci(&g.v_beyond_allowance),
            sci(g.max_v_excess),
            g.chattering_median.map(sci).unwrap_or_else(|| "–".into()),
            g.control_energy_median
                .map(sci)
                .unwrap_or_else(|| "–".into()),
        ));
    }
    out
}

/// Under `cmaes`, every law tuned free and under the bound, side by side on each arm's
/// evaluation runs (the same scenarios; two evaluation files).
fn bound_cost_markdown(record: &TuningRecord, reports: &[ArmReport]) -> String {
    let mut s = String::from(
        "## What the velocity bound costs\n\nEach law tuned twice on the same tuning set with the same budget: `free` (no constraint) and `bound` (ranked first by its velocity violations, for every law), then each evaluated at its chosen gains on the same held-out runs. The two rows of a law differ only in the constraint of the search. Rates with Wilson 95 % intervals, RMST ± SE.\n\n| arm | law | tuning | chosen gains | consensus (95 % CI) | RMST ± SE (s) | v > allow. (95 % CI) |\n|---|---|---|---|---:|---:|---:|\n",
    );
    let mut arms: Vec<&str> = Vec::new();
    for a in &record.arms {
        if !arms.contains(&a.arm.as_str()) {
            arms.push(&a.arm);
        }
    }
    for arm in arms {
        let Some(first) = record.arms.iter().find(|a| a.arm == arm) else {
            continue;
        };
        for (i, l) in first.laws.iter().enumerate() {
            for (a, rep) in record
                .arms
                .iter()
                .zip(reports)
                .filter(|(a, _)| a.arm == arm)
            {
                let g = rep
                    .summary
                    .iter()
                    .find(|g| g.group.strip_prefix("variant=") == Some(l.law.as_str()));
                let lt = &a.laws[i];
                s.push_str(&format!(
                    "| `{}` | `{}` | {} | {} | {} | {} | {} |\n",
                    cell(arm),
                    cell(&l.law),
                    a.constraint.as_deref().unwrap_or("–"),
                    cell(&point_text(&lt.chosen_point)),
                    g.map(|g| rate_ci(&g.consensus))
                        .unwrap_or_else(|| "–".into()),
                    g.and_then(|g| g.consensus_time_km.rmst)
                        .map(|r| format!("{:.2} ± {:.2}", r.estimate, r.se))
                        .unwrap_or_else(|| "–".into()),
                    g.map(|g| rate_ci(&g.v_beyond_allowance))
                        .unwrap_or_else(|| "–".into()),
                ));
            }
        }
    }
    s.push('\n');
    s
}

/// What [`write_report`] computed, per arm (for tests and the command's message).
#[derive(Debug, Clone)]
pub struct ArmReport {
    pub arm: String,
    pub summary: Vec<GroupSummary>,
    pub comparison: Vec<Comparison>,
}

/// Writes the comparison report `dir/README.md` (and `dir/ARM/` with each arm's standard
/// report and figures, `dir/tuning.md`) from the results folder `out` of [`tune`]; the paired
/// differences are against `baseline` (e.g. `tanh_sign`).
pub fn write_report(out: &Path, dir: &Path, baseline: &str) -> Result<Vec<ArmReport>, TuneError> {
    let record = read_record(out)?;
    std::fs::create_dir_all(dir).map_err(|source| OutputError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let timing: Option<Timing> = std::fs::read_to_string(out.join("timing.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let mut page = format!("# Comparison: sweep `{}`\n\n", cell(&record.sweep));
    let mut reports = Vec::new();
    let mut commit = String::from("unknown");
    let mut sections = String::new();
    for a in &record.arms {
        let t = Table::read(&out.join(&a.evaluation_file))?;
        if let Some(c) = t.metadata.get(crate::store::keys::COMMIT) {
            commit = c.clone();
        }
        let summary = summarize(&t, &["variant".to_string()])?;
        let comparison = compare::compare(&t, baseline)?;
        crate::analysis::report::write_report(&t, &dir.join(&a.name), Some(baseline))?;
        sections.push_str(&format!(
            "## Arm `{}`\n\n{}\n\nEvery law at the gains chosen for this arm, on {} held-out runs (figures and the full tables: [`{}/`]({}/README.md)).\n\n{}\n### Paired against `{}`\n\n{}\n",
            cell(&a.name),
            a.description,
            record.evaluation_runs,
            a.name,
            a.name,
            arm_markdown(&summary),
            cell(baseline),
            rep::compare_markdown(&comparison)
        ));
        reports.push(ArmReport {
            arm: a.name.clone(),
            summary,
            comparison,
        });
    }
    if record.method == "cmaes" {
        sections.push_str(&bound_cost_markdown(&record, &reports));
    }
    page.push_str("| | |\n|---|---|\n");
    page.push_str(&format!("| sweep | `{}` |\n| seed | `{}` |\n| commit | `{}` |\n| arms | {} |\n| evaluation | {} runs per arm, replicates 0 – {} |\n| tuning | {} runs per arm, replicates {} – {} |\n| objective | {} |\n| rows simulated | {} tuning + {} evaluation |\n",
        cell(&record.sweep),
        record.seed,
        cell(&commit),
        record.arms.iter().map(|a| format!("`{}`", a.name)).collect::<Vec<_>>().join(", "),
        record.evaluation_runs,
        record.evaluation_runs.saturating_sub(1),
        record.tuning_runs,
        record.replicate_offset,
        record.replicate_offset + record.tuning_runs as u64 - 1,
        record.objective.iter().map(|o| format!("`{o}`")).collect::<Vec<_>>().join(", "),
        record.tuning_rows,
        record.evaluation_rows,
    ));
    if let Some(tm) = &timing {
        page.push_str(&format!(
            "| cost (this machine) | tuning {:.0} s wall / {:.0} s CPU, evaluation {:.0} s wall / {:.0} s CPU{} |\n",
            tm.tuning_wall_s,
            tm.tuning_cpu_s,
            tm.evaluation_wall_s,
            tm.evaluation_cpu_s,
            tm.threads.map(|t| format!(", {t} threads")).unwrap_or_default()
        ));
    }
    page.push_str(
        "\nHow to read it: every law's gains were chosen per arm by the same protocol (its candidates or its search with the same budget, the same tuning runs, the same ranking; `docs/comparison.md`), then every law ran at its chosen gains on the held-out evaluation runs, which share their graphs, initial states and drawn gains across arms. Consensus time, t10 and t100 are right-censored at the horizon (Kaplan–Meier median with its Brookmeyer–Crowley 95 % interval, restricted mean ± SE); rates carry Wilson 95 % intervals; IAE is a mean ± SE; the paired table keeps every pair (ΔRMST with a paired bootstrap 95 % interval, sign test on who converged first; paired differences of the consensus and violation rates with Newcombe's 95 % interval and the exact McNemar test; every p-value also Holm-adjusted over the laws of the arm). Definitions: `docs/statistics.md`.\n\n## Tuning\n\n",
    );
    page.push_str(&tuning_markdown(&record));
    page.push('\n');
    page.push_str(&sections);
    crate::io::write_text(&dir.join("README.md"), &page)?;
    crate::io::write_text(&dir.join("tuning.md"), &tuning_markdown(&record))?;
    Ok(reports)
}
