//! `consensus-mc sensitivity`: variance-based (Sobol') sensitivity of consensus time and peak
//! `|v|` to the factors a sweep can set per run (`docs/sensitivity.md`).
//!
//! A sweep with a `[sensitivity]` section ([`crate::sweep::spec::SensitivitySpec`]) names
//! `d` factors (sweep key paths with a uniform range) and `N` base samples. The Saltelli
//! design is built from an Owen-scrambled Sobol' sequence (`sobol_burley`, seeded): the
//! matrices `A` (dimensions `0..d`) and `B` (dimensions `d..2d`), and the `d` matrices
//! `A_B^(i)`, `N (d + 2)` design points in the order `A`, `B`, `A_B^(1)`, ..., `A_B^(d)`. They
//! become one derived sweep with `grid = "zip"`: every factor a list of `N (d + 2)` values, so
//! design point `g` is grid point `g`, and the sweep's `runs` are the replicates per point,
//! replicate `r` drawing the same scenario streams at every point (common random numbers).
//! That sweep runs through the engine like any other (`OUT/design.arrow`, a row per run and
//! variant), and per variant and output the value at a design point is the mean over its
//! replicates; [`crate::analysis::sensitivity`] gives the indices and their bootstrap
//! intervals. Writes `OUT/sensitivity.json` (with the evaluations `f_A`, `f_B`, `f_AB`) and
//! `OUT/sensitivity.md`.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::analysis::report::cell;
use crate::analysis::sensitivity::{self as est, Evaluations, Interval};
use crate::error::{InputError, OutputError};
use crate::mc::engine::{self, EngineError, Options};
use crate::store::table::{Table, TableError};
use crate::sweep::{SpecError, Sweep};

/// Metadata key of the design's record in `OUT/design.arrow`.
pub const SENSITIVITY_KEY: &str = "consensus_mc.sensitivity";
/// Default bootstrap resamples.
pub(crate) const DEFAULT_BOOTSTRAP: usize = 1000;
/// Keys that hold one value for the whole sweep (the engine runs one `h` and `T` per sweep),
/// so they cannot be factors.
const SWEEP_WIDE: [&str; 9] = [
    "name",
    "seed",
    "runs",
    "step",
    "horizon",
    "tolerances.sliding",
    "batch_rows",
    "spectrum_limit",
    "replicate_offset",
];
/// Keys that take whole numbers: their design values are whole (see [`Factor::value`]).
const WHOLE: [&str; 6] = [
    "graph.n",
    "graph.extra",
    "graph.root_size",
    "graph.sources",
    "graph.max_in_degree",
    "effects.delay",
];

/// One factor: a sweep key and its uniform range.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Factor {
    pub key: String,
    pub lo: f64,
    pub hi: f64,
    /// A key of whole numbers: each of `lo, lo + 1, ..., hi` with probability
    /// `1 / (hi - lo + 1)`.
    pub whole: bool,
}

impl Factor {
    /// The factor's value at the unit-cube coordinate `u` in `[0, 1)`.
    pub fn value(&self, u: f64) -> f64 {
        if self.whole {
            (self.lo + (u * (self.hi - self.lo + 1.0)).floor()).min(self.hi)
        } else {
            self.lo + (self.hi - self.lo) * u
        }
    }
}

/// A checked `[sensitivity]` study.
#[derive(Debug, Clone)]
pub struct SensitivityPlan {
    pub path: PathBuf,
    pub name: String,
    /// N, the base samples.
    pub samples: usize,
    /// Seed of the Sobol' scrambling and of the bootstrap.
    pub seed: u64,
    pub bootstrap: usize,
    pub factors: Vec<Factor>,
    /// Replicates per design point (the sweep's `runs`).
    pub replicates: usize,
    /// The design points (`N (d + 2)` rows of `d` values, in the order `A`, `B`, `A_B^(i)`).
    pub points: Vec<Vec<f64>>,
    /// The derived, zipped sweep that runs the design.
    pub sweep: Sweep,
}

fn spec_err(key: &str, reason: impl Into<String>) -> SpecError {
    SpecError {
        key: key.to_string(),
        line: None,
        reason: reason.into(),
    }
}

/// The unit-cube matrices `A` and `B` (`n` rows of `d` values each): dimensions `0..d` and
/// `d..2d` of `sobol_burley`'s Owen-scrambled Sobol' sequence, scrambled with `seed` folded
/// to 32 bits. `n <= 2^16`, `d <= 128` (the crate's length and its 256 dimensions).
pub fn sobol_matrices(n: usize, d: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let s = (seed ^ (seed >> 32)) as u32;
    let row = |j: usize, off: usize| -> Vec<f64> {
        (0..d)
            .map(|i| sobol_burley::sample(j as u32, (off + i) as u32, s) as f64)
            .collect()
    };
    (
        (0..n).map(|j| row(j, 0)).collect(),
        (0..n).map(|j| row(j, d)).collect(),
    )
}

/// The Saltelli design's rows: `A`, then `B`, then each `A_B^(i)` (`A` with column `i` from
/// `B`), `n (d + 2)` rows.
pub fn saltelli_rows(a: &[Vec<f64>], b: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let d = a.first().map_or(0, |r| r.len());
    let mut rows: Vec<Vec<f64>> = a.iter().chain(b).cloned().collect();
    for i in 0..d {
        rows.extend(a.iter().zip(b).map(|(ra, rb)| {
            let mut r = ra.clone();
            r[i] = rb[i];
            r
        }));
    }
    rows
}

/// The evaluations of a design from its per-point outputs `y` (in [`saltelli_rows`] order).
pub fn evaluations(y: &[f64], n: usize, d: usize) -> Evaluations {
    Evaluations {
        f_a: y[..n].to_vec(),
        f_b: y[n..2 * n].to_vec(),
        f_ab: (0..d)
            .map(|i| y[(2 + i) * n..(3 + i) * n].to_vec())
            .collect(),
    }
}

/// Reads and checks a sweep file with a `[sensitivity]` section.
pub fn plan(path: &Path) -> Result<SensitivityPlan, InputError> {
    let text = InputError::read(path)?;
    plan_text(&text, path)
}

/// [`plan`] of sweep text (`path` for messages).
pub fn plan_text(text: &str, path: &Path) -> Result<SensitivityPlan, InputError> {
    let base = Sweep::parse(text, path)?;
    let err = |e: SpecError| e.in_file(path);
    let Some(spec) = base.sensitivity.clone() else {
        return Err(err(spec_err(
            "sensitivity",
            "`sensitivity` needs a [sensitivity] section (samples, [sensitivity.factors]): see docs/sensitivity.md",
        )));
    };
    check_base(&base).map_err(err)?;
    if spec.samples < 2 || !spec.samples.is_power_of_two() || spec.samples > 1 << 16 {
        return Err(err(spec_err(
            "sensitivity.samples",
            format!(
                "{} base samples: give a power of two from 2 to 65536 (the Sobol' sequence's balance needs a power of two, as scipy.stats.sobol_indices does; sobol_burley goes to 2^16)",
                spec.samples
            ),
        )));
    }
    let bootstrap = spec.bootstrap.unwrap_or(DEFAULT_BOOTSTRAP);
    if bootstrap == 0 {
        return Err(err(spec_err(
            "sensitivity.bootstrap",
            "0 resamples give no interval: give at least 1 (default 1000)",
        )));
    }
    let factors = factors(&spec.factors).map_err(err)?;
    let seed = spec.seed.unwrap_or(base.seed);
    let (a, b) = sobol_matrices(spec.samples, factors.len(), seed);
    let points: Vec<Vec<f64>> = saltelli_rows(&a, &b)
        .into_iter()
        .map(|u| u.iter().zip(&factors).map(|(&u, f)| f.value(u)).collect())
        .collect();
    let mut sweep = derived_sweep(text, path, &factors, &points)?;
    let mut plan = SensitivityPlan {
        path: path.to_path_buf(),
        name: base.name.clone(),
        samples: spec.samples,
        seed,
        bootstrap,
        factors,
        replicates: base.runs,
        points,
        sweep: sweep.clone(),
    };
    sweep
        .metadata
        .push((SENSITIVITY_KEY.into(), design_metadata(&plan)));
    plan.sweep = sweep;
    Ok(plan)
}

/// What the base sweep may not have: grid axes (the design is the grid) and `[stopping]`.
fn check_base(s: &Sweep) -> Result<(), SpecError> {
    if let Some(a) = s.axes.first() {
        return Err(spec_err(
            a.key(),
            "a list outside [[variants]] is a grid axis; `sensitivity` makes the grid of its design: give this key one value (or name it as a factor)",
        ));
    }
    if s.stopping.is_some() {
        return Err(spec_err(
            "stopping",
            "`sensitivity` runs a fixed design of N (d + 2) points: leave [stopping] out",
        ));
    }
    if s.zip {
        return Err(spec_err(
            "grid",
            "`sensitivity` writes the zipped grid of its design itself: leave `grid` out",
        ));
    }
    Ok(())
}

/// The factors' entries with their key paths: `"graph.p" = {...}` as written, or the same
/// key written as nested tables (`graph.p = {...}` unquoted, `[sensitivity.factors.graph]`).
fn flatten(t: &toml::Table, prefix: &str, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        // A table of tables is a level of the key path; anything else (a distribution such
        // as `{ uniform = [lo, hi] }`, or a wrong value) is a factor's entry.
        let distribution = ["uniform", "log_uniform", "normal", "choice"];
        match v.as_table() {
            Some(inner)
                if !inner.is_empty()
                    && inner
                        .iter()
                        .all(|(k, x)| x.is_table() && !distribution.contains(&k.as_str())) =>
            {
                flatten(inner, &key, out)
            }
            _ => out.push((key, v.clone())),
        }
    }
}

/// Reads `[sensitivity.factors]`: `"key.path" = { uniform = [lo, hi] }` (or the key path
/// unquoted), in the alphabetical order of the key paths.
fn factors(table: &toml::Table) -> Result<Vec<Factor>, SpecError> {
    let mut t = Vec::new();
    flatten(table, "", &mut t);
    t.sort_by(|a, b| a.0.cmp(&b.0));
    if t.is_empty() || t.len() > 128 {
        return Err(spec_err(
            "sensitivity.factors",
            format!(
                "{} factors: give 1 to 128 (\"design.k\" = {{ uniform = [0.2, 0.9] }}, ...)",
                t.len()
            ),
        ));
    }
    let mut out = Vec::new();
    for (key, v) in &t {
        let at = format!("sensitivity.factors.\"{key}\"");
        if SWEEP_WIDE.contains(&key.as_str()) {
            return Err(spec_err(
                &at,
                format!(
                    "`{key}` holds one value for the whole sweep (the sweep format has one step and one horizon per sweep), so it cannot vary between runs: run one sensitivity study per value instead"
                ),
            ));
        }
        if key.starts_with("variants") || key.starts_with("sensitivity") || key.is_empty() {
            return Err(spec_err(
                &at,
                "a factor is a key shared by every run, e.g. \"design.k\" or \"graph.p\" (a list inside [[variants]] makes variants, not runs)",
            ));
        }
        let range = v
            .as_table()
            .filter(|t| t.len() == 1)
            .and_then(|t| t.get("uniform"))
            .and_then(|u| u.as_array())
            .filter(|a| a.len() == 2)
            .and_then(|a| Some((num(&a[0])?, num(&a[1])?)));
        let Some((lo, hi)) = range else {
            return Err(spec_err(
                &at,
                "expected { uniform = [lo, hi] }: the factor's range, drawn uniformly",
            ));
        };
        let whole = WHOLE.contains(&key.as_str());
        if !(lo.is_finite() && hi.is_finite() && lo < hi)
            || whole && (lo.fract() != 0.0 || hi.fract() != 0.0)
        {
            return Err(spec_err(
                &at,
                format!(
                    "uniform = [{lo}, {hi}]: need finite lo < hi{}",
                    if whole {
                        ", both whole numbers (the key counts)"
                    } else {
                        ""
                    }
                ),
            ));
        }
        out.push(Factor {
            key: key.clone(),
            lo,
            hi,
            whole,
        });
    }
    Ok(out)
}

fn num(v: &toml::Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

/// The sweep that runs the design: `[sensitivity]` gone, `grid = "zip"`, every factor's key
/// the list of its design values. An error in a factor's key names the factor.
fn derived_sweep(
    text: &str,
    path: &Path,
    factors: &[Factor],
    points: &[Vec<f64>],
) -> Result<Sweep, InputError> {
    let err = |key: &str, reason: String| InputError::Spec {
        path: path.to_path_buf(),
        key: key.to_string(),
        line: None,
        reason,
    };
    let mut root: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| err("", e.message().to_string()))?;
    root.remove("sensitivity");
    root.insert("grid".into(), toml::Value::String("zip".into()));
    for (i, f) in factors.iter().enumerate() {
        let at = format!("sensitivity.factors.\"{}\"", f.key);
        let values: Vec<toml::Value> = points
            .iter()
            .map(|p| match f.whole {
                true => toml::Value::Integer(p[i] as i64),
                false => toml::Value::Float(p[i]),
            })
            .collect();
        insert(&mut root, &f.key, toml::Value::Array(values)).map_err(|r| err(&at, r))?;
    }
    let derived = toml::to_string(&root).map_err(|e| err("sensitivity", e.to_string()))?;
    Sweep::parse(&derived, path).map_err(|e| match e {
        InputError::Spec { key, reason, .. } => {
            let factor = factors
                .iter()
                .find(|f| key == f.key || key.starts_with(&format!("{}.", f.key)));
            match factor {
                Some(f) => err(
                    &format!("sensitivity.factors.\"{}\"", f.key),
                    format!(
                        "as a factor over its range [{}, {}]: {key}: {reason}",
                        f.lo, f.hi
                    ),
                ),
                None => err(&key, format!("in the sensitivity design: {reason}")),
            }
        }
        other => other,
    })
}

/// Puts `value` at the dotted `key` of `root`, making the tables on the way.
fn insert(root: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    let mut t = root;
    for p in &parts[..parts.len() - 1] {
        let next = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = next
            .as_table_mut()
            .ok_or_else(|| format!("`{p}` of `{key}` is not a table of the sweep"))?;
    }
    let last = parts[parts.len() - 1];
    if t.get(last).is_some_and(|v| v.is_array()) {
        return Err(format!(
            "`{key}` is already a list (a grid axis): give it one value in the sweep"
        ));
    }
    t.insert(last.to_string(), value);
    Ok(())
}

/// The design as recorded in `OUT/design.arrow`'s metadata (JSON).
fn design_metadata(p: &SensitivityPlan) -> String {
    #[derive(Serialize)]
    struct M<'a> {
        sweep: &'a str,
        samples: usize,
        seed: u64,
        replicates: usize,
        factors: &'a [Factor],
        order: &'static str,
        sequence: &'static str,
    }
    crate::json::to_string_pretty(&M {
        sweep: &p.name,
        samples: p.samples,
        seed: p.seed,
        replicates: p.replicates,
        factors: &p.factors,
        order: ORDER,
        sequence: SEQUENCE,
    })
    .unwrap_or_default()
}

const ORDER: &str = "grid point g: A (g < N), B (N <= g < 2N), A_B^(i) (N (2 + i) <= g < N (3 + i), i from 0 in the factors' order)";
const SEQUENCE: &str = "sobol_burley 0.5: Owen-scrambled Sobol' sequence, A = dimensions 0..d, B = d..2d, scrambling seed = seed ^ (seed >> 32) as 32 bits";

/// The indices of one factor for one output.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FactorIndices {
    pub factor: String,
    pub lo: f64,
    pub hi: f64,
    pub s1: f64,
    pub s1_ci: Interval,
    pub st: f64,
    pub st_ci: Interval,
}

/// The outputs analysed, each a value per run: its name, unit and definition.
pub(crate) const OUTPUTS: [(&str, &str, &str); 2] = [
    (
        "restricted_consensus_time",
        "s",
        "min(consensus time, T): a run not converged by the horizon T (not_converged, non_finite) counts as T",
    ),
    (
        "peak_abs_v",
        "",
        "max |v| over the run (a non_finite run has none)",
    ),
];

/// One output of one variant: its indices and the evaluations they come from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OutputIndices {
    pub variant: String,
    pub output: String,
    pub definition: String,
    /// Runs of the variant (every design point's replicates).
    pub runs: usize,
    /// Runs not converged by the horizon (censored at T): the same for both outputs.
    pub censored_runs: usize,
    pub censored_fraction: f64,
    /// Base rows N, and those left out because one of their `d + 2` points had a replicate
    /// without a value (not simulated, or no value of this output).
    pub base_rows: usize,
    pub base_rows_dropped: usize,
    /// Mean and variance `V` of the output over `f_A` and `f_B` (the rows used).
    pub mean: f64,
    pub variance: f64,
    pub indices: Vec<FactorIndices>,
    /// The values the indices are computed from (one per base row used; the mean over the
    /// replicates of each design point), for checking against other implementations.
    pub evaluations: Evaluations,
}

/// What `sensitivity` writes to `OUT/sensitivity.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensitivityRecord {
    pub sweep: String,
    pub commit: String,
    pub seed: u64,
    pub samples: usize,
    pub replicates: usize,
    pub design_points: usize,
    pub runs_total: usize,
    pub bootstrap: usize,
    pub factors: Vec<Factor>,
    pub order: String,
    pub sequence: String,
    pub results_file: String,
    pub outputs: Vec<OutputIndices>,
}

/// The value of `output` for each row of `t` (`None`: no value).
fn output_values(t: &Table, output: &str) -> Result<Vec<Option<f64>>, TableError> {
    let outcome = t.str("outcome")?;
    let horizon = t.f64("horizon")?;
    let col = match output {
        "restricted_consensus_time" => t.f64("consensus_time")?,
        _ => t.f64("peak_abs_v")?,
    };
    Ok((0..t.rows)
        .map(|r| {
            let o = outcome[r].as_deref().unwrap_or("");
            let x = col[r].filter(|x| x.is_finite());
            match (output, o) {
                ("restricted_consensus_time", "converged") => {
                    x.zip(horizon[r]).map(|(x, h)| x.min(h))
                }
                ("restricted_consensus_time", "not_converged" | "non_finite") => horizon[r],
                (_, "converged" | "not_converged") => x,
                _ => None,
            }
        })
        .collect())
}

/// The indices of every output of every variant of the design's results `t`.
pub(crate) fn analyse(plan: &SensitivityPlan, t: &Table) -> Result<Vec<OutputIndices>, TableError> {
    let (n, d, reps) = (plan.samples, plan.factors.len(), plan.replicates);
    let points = plan.points.len();
    let run = t.u64("run")?;
    let variant = t.str("variant")?;
    let outcome = t.str("outcome")?;
    let mut out = Vec::new();
    for v in &plan.sweep.variants {
        let rows: Vec<usize> = (0..t.rows)
            .filter(|&r| variant[r].as_deref() == Some(v.label.as_str()))
            .collect();
        let censored = rows
            .iter()
            .filter(|&&r| matches!(outcome[r].as_deref(), Some("not_converged" | "non_finite")))
            .count();
        for (name, _, definition) in OUTPUTS {
            let values = output_values(t, name)?;
            // Per design point: the sum over its replicates, and how many had a value.
            let mut sum = vec![0.0; points];
            let mut count = vec![0usize; points];
            for &r in &rows {
                let g = run[r].unwrap_or(u64::MAX) as usize / reps;
                if let (Some(x), true) = (values[r], g < points) {
                    sum[g] += x;
                    count[g] += 1;
                }
            }
            let y: Vec<Option<f64>> = (0..points)
                .map(|g| (count[g] == reps).then(|| sum[g] / reps as f64))
                .collect();
            let keep: Vec<usize> = (0..n)
                .filter(|&j| (0..d + 2).all(|k| y[k * n + j].is_some()))
                .collect();
            let full: Vec<f64> = y.iter().map(|x| x.unwrap_or(f64::NAN)).collect();
            let e = evaluations(&full, n, d).subset(&keep);
            out.push(indices_of(
                plan,
                v.label.clone(),
                name,
                definition,
                e,
                rows.len(),
                censored,
            ));
        }
    }
    Ok(out)
}

fn indices_of(
    plan: &SensitivityPlan,
    variant: String,
    output: &str,
    definition: &str,
    e: Evaluations,
    runs: usize,
    censored: usize,
) -> OutputIndices {
    let s = est::indices(&e);
    let ci = est::bootstrap(&e, plan.bootstrap, plan.seed);
    let none = Interval {
        lo: f64::NAN,
        hi: f64::NAN,
    };
    let all: Vec<f64> = e.f_a.iter().chain(&e.f_b).copied().collect();
    let indices = plan
        .factors
        .iter()
        .enumerate()
        .map(|(i, f)| FactorIndices {
            factor: f.key.clone(),
            lo: f.lo,
            hi: f.hi,
            s1: s.first[i],
            s1_ci: ci.as_ref().map_or(none, |c| c.0[i]),
            st: s.total[i],
            st_ci: ci.as_ref().map_or(none, |c| c.1[i]),
        })
        .collect();
    OutputIndices {
        variant,
        output: output.to_string(),
        definition: definition.to_string(),
        runs,
        censored_runs: censored,
        censored_fraction: if runs == 0 {
            f64::NAN
        } else {
            censored as f64 / runs as f64
        },
        base_rows: plan.samples,
        base_rows_dropped: plan.samples - e.rows(),
        mean: all.iter().sum::<f64>() / all.len() as f64,
        variance: s.variance,
        indices,
        evaluations: e,
    }
}

/// Errors of [`sensitivity`].
#[derive(Debug, thiserror::Error)]
pub enum SensitivityError {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error(transparent)]
    Table(#[from] TableError),
    #[error(transparent)]
    Output(#[from] OutputError),
}

impl SensitivityError {
    /// The error it wraps (so that the command's exit code is the wrapped error's).
    pub(crate) fn into_inner(self) -> anyhow::Error {
        match self {
            SensitivityError::Input(e) => e.into(),
            SensitivityError::Engine(e) => e.into(),
            SensitivityError::Table(e) => e.into(),
            SensitivityError::Output(e) => e.into(),
        }
    }
}

/// How to run [`sensitivity`].
#[derive(Debug, Clone)]
pub struct SensitivityOptions {
    pub out: PathBuf,
    pub threads: Option<usize>,
    pub force: bool,
    /// Keep a complete `OUT/design.arrow` of this very design, or continue its partial file.
    pub resume: bool,
    pub progress: bool,
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    pub command: String,
}

/// Runs the design into `OUT/design.arrow` (or keeps it with `--resume` when it holds this
/// very design), computes the indices and writes `OUT/sensitivity.json` and
/// `OUT/sensitivity.md`.
pub fn sensitivity(
    plan: &SensitivityPlan,
    opts: &SensitivityOptions,
) -> Result<SensitivityRecord, SensitivityError> {
    std::fs::create_dir_all(&opts.out).map_err(|source| OutputError::Io {
        path: opts.out.clone(),
        source,
    })?;
    let file = opts.out.join("design.arrow");
    let keep = opts.resume && file.exists() && {
        let t = Table::read(&file)?;
        if t.metadata.get(crate::store::keys::SWEEP_TEXT) != Some(&plan.sweep.text) {
            return Err(EngineError::ResumeMismatch {
                path: file.clone(),
                reason: "holds another design: pass --force to run it again".into(),
            }
            .into());
        }
        true
    };
    if !keep {
        let o = Options {
            threads: opts.threads,
            force: opts.force,
            resume: opts.resume,
            progress: opts.progress,
            stop: opts.stop.clone(),
            ..Options::new(file.clone(), opts.command.clone())
        };
        engine::run(&plan.sweep, &o)?;
    }
    let t = Table::read(&file)?;
    let record = SensitivityRecord {
        sweep: plan.name.clone(),
        commit: t
            .metadata
            .get(crate::store::keys::COMMIT)
            .cloned()
            .unwrap_or_else(|| "unknown".into()),
        seed: plan.seed,
        samples: plan.samples,
        replicates: plan.replicates,
        design_points: plan.points.len(),
        runs_total: plan.sweep.total_runs(),
        bootstrap: plan.bootstrap,
        factors: plan.factors.clone(),
        order: ORDER.into(),
        sequence: SEQUENCE.into(),
        results_file: "design.arrow".into(),
        outputs: analyse(plan, &t)?,
    };
    let json = crate::json::to_string_pretty(&record).map_err(|e| OutputError::Io {
        path: opts.out.join("sensitivity.json"),
        source: std::io::Error::other(e),
    })?;
    crate::io::write_text(&opts.out.join("sensitivity.json"), &format!("{json}\n"))?;
    crate::io::write_text(&opts.out.join("sensitivity.md"), &markdown(&record))?;
    Ok(record)
}

fn ci_text(c: &Interval) -> String {
    if c.lo.is_nan() {
        return "–".into();
    }
    format!("[{:.3}, {:.3}]", c.lo, c.hi)
}

/// The study's tables as Markdown: one table per variant and output.
pub(crate) fn markdown(r: &SensitivityRecord) -> String {
    let mut s = format!(
        "# Sensitivity: sweep `{}`\n\n| | |\n|---|---|\n| commit | `{}` |\n| factors | {} |\n| base samples N | {} |\n| design points N (d + 2) | {} |\n| replicates per point | {} (the same scenarios at every point) |\n| runs | {} per variant |\n| design | {} |\n| seed | {} (Sobol' scrambling and bootstrap) |\n| intervals | percentile 95 %, {} bootstrap resamples of the base rows |\n\n",
        cell(&r.sweep),
        cell(&r.commit),
        r.factors
            .iter()
            .map(|f| format!(
                "`{}` in [{}, {}]{}",
                f.key,
                f.lo,
                f.hi,
                if f.whole { " (whole)" } else { "" }
            ))
            .collect::<Vec<_>>()
            .join(", "),
        r.samples,
        r.design_points,
        r.replicates,
        r.runs_total,
        cell(&r.sequence),
        r.seed,
        r.bootstrap,
    );
    s.push_str("S1: first-order index (Saltelli 2010), ST: total index (Jansen); each the share of the output's variance over the factor ranges. The value at a design point is the mean of the output over its replicates. Definitions: docs/sensitivity.md.\n");
    for o in &r.outputs {
        let unit = OUTPUTS.iter().find(|x| x.0 == o.output).map_or("", |x| x.1);
        s.push_str(&format!(
            "\n## `{}`: `{}`\n\n{}. Mean {:.4}{}, variance {:.4e} (over f_A and f_B); {} of {} base rows used ({} left out: a point without a value); {} of {} runs ({:.1} %) not converged by the horizon (censored, counted as T in the restricted time).\n\n| factor | range | S1 | S1 95 % CI | ST | ST 95 % CI |\n|---|---|---:|---:|---:|---:|\n",
            cell(&o.variant),
            o.output,
            o.definition,
            o.mean,
            if unit.is_empty() { String::new() } else { format!(" {unit}") },
            o.variance,
            o.base_rows - o.base_rows_dropped,
            o.base_rows,
            o.base_rows_dropped,
            o.censored_runs,
            o.runs,
            100.0 * o.censored_fraction,
        ));
        for f in &o.indices {
            s.push_str(&format!(
                "| `{}` | [{}, {}] | {:.3} | {} | {:.3} | {} |\n",
                cell(&f.factor),
                f.lo,
                f.hi,
                f.s1,
                ci_text(&f.s1_ci),
                f.st,
                ci_text(&f.st_ci),
            ));
        }
    }
    s
}
