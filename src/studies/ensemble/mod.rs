//! Ensemble summaries over time (`consensus-mc ensemble`): the runs of one variant of a
//! results file re-simulated from its embedded sweep with a trace, each time sample reduced
//! to three quantities, and the quantiles of each over the runs at every time, in the
//! manner of DifferentialEquations.jl's `EnsembleSummary`.
//!
//! The quantities at a kept sample `t_k` of a run's trace ([`crate::sim::Trace`]):
//! - `D`: the disagreement `max_i x_i(t_k) - min_i x_i(t_k)` of the kept sample;
//! - `max_abs_v`: `max_i |v_i|` over the window the sample stands for (the trace's envelope,
//!   so a peak between two kept samples is not missed);
//! - `max_abs_u`: `max_i |u_i|` over the same window.
//!
//! Every run of one sweep has the same step and horizon, so the same decimated time grid
//! (checked). A run whose state went non-finite has no samples after that time (the step
//! loop stops there): it stops contributing, and the count `n` of each time says how many
//! runs contribute. One [`Sketch`] per (time, quantity) holds the values: memory is
//! `O(samples x 3 x Sketch::MAX_BUCKETS)` for the summaries, plus one trace (`samples x
//! agents` rows) per worker thread and the list of selected run indices, whatever the
//! number of runs. The sketches are merged from per-thread partial sums; since a sketch does
//! not depend on the order of its values, the output does not depend on the thread count.

pub mod figure;

use std::ops::Range;
use std::path::{Path, PathBuf};

use arrow_array::{StringArray, UInt64Array};
use rayon::prelude::*;

use super::replay::embedded_sweep;
use crate::analysis::sketch::Sketch;
use crate::error::OutputError;
use crate::mc::engine::EngineError;
use crate::scenario::PlantSpec;
use crate::sim::{Trace, Workspace};
use crate::store;
use crate::sweep::Sweep;

/// The quantities summarised, in CSV order: name and meaning.
pub(crate) const QUANTITIES: [(&str, &str); 3] = [
    ("D", "max_i x_i - min_i x_i at the kept sample"),
    (
        "max_abs_v",
        "max_i |v_i| over the samples the kept one stands for",
    ),
    (
        "max_abs_u",
        "max_i |u_i| over the samples the kept one stands for",
    ),
];

/// The quantile levels reported.
pub(crate) const LEVELS: [f64; 5] = [0.05, 0.25, 0.5, 0.75, 0.95];

/// Most distinct bound values kept for the figure; beyond, only the smallest and largest.
const MAX_BOUNDS: usize = 8;

/// What `ensemble` cannot do, with the file it was asked about.
#[derive(Debug, thiserror::Error)]
pub(crate) enum EnsembleError {
    /// An argument that cannot be used with this file (bad input).
    #[error("{}: {arg}: {reason}", path.display())]
    Argument {
        path: PathBuf,
        arg: String,
        reason: String,
    },
    /// Two runs of the variant do not share one time grid (a file whose sweep is inconsistent).
    #[error("{}: run {run} has a time grid of its own (every run of a sweep shares one)", path.display())]
    Grid { path: PathBuf, run: usize },
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Input(#[from] crate::error::InputError),
}

impl EnsembleError {
    /// The error as its own type where it wraps one the command line already classifies.
    pub(crate) fn into_anyhow(self) -> anyhow::Error {
        match self {
            EnsembleError::Engine(e) => e.into(),
            EnsembleError::Output(e) => e.into(),
            EnsembleError::Input(e) => e.into(),
            e => e.into(),
        }
    }
}

/// What to summarise.
#[derive(Debug, Clone)]
pub(crate) struct EnsembleOptions {
    /// The variant's label.
    pub variant: String,
    /// Only the runs in this range (default: every run of the variant in the file).
    pub runs: Option<Range<usize>>,
    /// Largest number of time samples per run (the trace's decimation).
    pub samples: usize,
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
}

/// Distinct values of a bound over the runs (at most [`MAX_BOUNDS`]; beyond, the smallest
/// and largest with `many` set).
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Bounds {
    pub values: Vec<f64>,
    pub many: bool,
}

impl Bounds {
    /// Adds a value. The smallest and largest values are never dropped, so the result is the
    /// same in any order: every distinct value while there are at most [`MAX_BOUNDS`], else
    /// the smallest and largest.
    fn add(&mut self, v: f64) {
        if let Err(k) = self.values.binary_search_by(|x| x.total_cmp(&v)) {
            self.values.insert(k, v);
        }
        self.many |= self.values.len() > MAX_BOUNDS;
        if self.many && self.values.len() > 2 {
            self.values = vec![self.values[0], self.values[self.values.len() - 1]];
        }
    }

    fn merge(&mut self, other: &Bounds) {
        self.many |= other.many;
        for v in &other.values {
            self.add(*v);
        }
    }
}

/// The summaries of one variant's runs.
#[derive(Debug, Clone)]
pub(crate) struct Ensemble {
    pub file: PathBuf,
    pub variant: String,
    /// The runs asked for (sorted).
    pub runs: Vec<usize>,
    /// Runs that could not be simulated (their scenario is invalid), with the reason.
    pub skipped: Vec<(usize, String)>,
    /// Runs whose state went non-finite before the horizon (they stop contributing there).
    pub non_finite: Vec<usize>,
    /// The time of each sample (s).
    pub t: Vec<f64>,
    /// One sketch per time sample and quantity ([`QUANTITIES`] order).
    pub sketches: Vec<[Sketch; 3]>,
    /// `v_max` and `-v_min` over the runs (the bounds of `|v_i|` from above and below).
    pub v_bounds: Bounds,
    /// `u_max` over the runs.
    pub u_bounds: Bounds,
    /// Units of position, velocity and input (`x units` for the double integrator's
    /// position, whatever unit the scenario is written in; rad for the manipulator).
    pub units: [&'static str; 3],
}

/// Per-thread partial sums of an ensemble.
#[derive(Default)]
struct Acc {
    t: Vec<f64>,
    sketches: Vec<[Sketch; 3]>,
    skipped: Vec<(usize, String)>,
    non_finite: Vec<usize>,
    /// The smallest run added (what a grid mismatch found in a merge names).
    first: Option<usize>,
    /// A run whose time grid differs from the others'.
    grid: Option<usize>,
    v_bounds: Bounds,
    u_bounds: Bounds,
    manipulator: bool,
}

/// One run reduced: its times and quantities up to its last finite sample.
struct Series {
    run: usize,
    t: Vec<f64>,
    q: Vec<[f64; 3]>,
    /// The trace ended before the horizon's last sample (non-finite state) or held a
    /// non-finite value.
    non_finite: bool,
    limits: (f64, f64, f64),
    manipulator: bool,
}

impl Acc {
    fn grow(&mut self, t: &[f64]) -> bool {
        let common = self.t.len().min(t.len());
        if self.t[..common]
            .iter()
            .zip(&t[..common])
            .any(|(a, b)| a.to_bits() != b.to_bits())
        {
            return false;
        }
        if t.len() > self.t.len() {
            self.t.extend_from_slice(&t[self.t.len()..]);
            self.sketches.resize_with(self.t.len(), Default::default);
        }
        true
    }

    fn add(mut self, r: Result<Series, (usize, String)>) -> Self {
        let s = match r {
            Ok(s) => s,
            Err(e) => {
                self.skipped.push(e);
                return self;
            }
        };
        self.first = Some(self.first.map_or(s.run, |f| f.min(s.run)));
        if !self.grow(&s.t) {
            self.mismatch(Some(s.run));
            return self;
        }
        for (k, q) in s.q.iter().enumerate() {
            for (j, v) in q.iter().enumerate() {
                self.sketches[k][j].add(*v);
            }
        }
        if s.non_finite {
            self.non_finite.push(s.run);
        }
        let (v_min, v_max, u_max) = s.limits;
        self.v_bounds.add(v_max);
        self.v_bounds.add(-v_min);
        self.u_bounds.add(u_max);
        self.manipulator |= s.manipulator;
        self
    }

    fn mismatch(&mut self, run: Option<usize>) {
        if let Some(r) = run {
            self.grid = Some(self.grid.map_or(r, |g| g.min(r)));
        }
    }

    fn merge(mut self, o: Acc) -> Self {
        if self.grow(&o.t) {
            for (k, s) in o.sketches.iter().enumerate() {
                for j in 0..3 {
                    self.sketches[k][j].merge(&s[j]);
                }
            }
        } else {
            self.mismatch(o.first);
        }
        self.mismatch(o.grid);
        if let Some(f) = o.first {
            self.first = Some(self.first.map_or(f, |g| g.min(f)));
        }
        self.skipped.extend(o.skipped);
        self.non_finite.extend(o.non_finite);
        self.v_bounds.merge(&o.v_bounds);
        self.u_bounds.merge(&o.u_bounds);
        self.manipulator |= o.manipulator;
        self
    }
}

/// The runs of `label` the results file holds, sorted, read from its `run` and `variant`
/// columns batch by batch.
fn runs_in_file(file: &Path, label: &str) -> Result<Vec<usize>, EnsembleError> {
    let arrow = |source| {
        EnsembleError::Output(OutputError::Arrow {
            path: file.into(),
            source,
        })
    };
    let mut runs = Vec::new();
    for b in store::open_file(file)? {
        let b = b.map_err(arrow)?;
        let run = b
            .column_by_name("run")
            .and_then(|c| c.as_any().downcast_ref::<UInt64Array>().cloned());
        let var = b
            .column_by_name("variant")
            .and_then(|c| c.as_any().downcast_ref::<StringArray>().cloned());
        let (Some(run), Some(var)) = (run, var) else {
            return Err(EnsembleError::Argument {
                path: file.into(),
                arg: "FILE".into(),
                reason: "no `run` (UInt64) and `variant` (Utf8) columns: not a results file".into(),
            });
        };
        for i in 0..b.num_rows() {
            if var.value(i) == label {
                runs.push(run.value(i) as usize);
            }
        }
    }
    runs.sort_unstable();
    runs.dedup();
    Ok(runs)
}

/// Each kept sample of a trace reduced to the three [`QUANTITIES`]: the times, the values,
/// and whether a non-finite value ended the series (the samples from that one on are left
/// out: the run stops contributing there).
///
/// ```
/// use consensus_mc::{sim::Trace, studies::ensemble::reduce_trace};
/// let mut tr = Trace::new(10);
/// for (k, x) in [[0.0, 2.0], [0.5, 1.0], [f64::NAN, 1.0]].iter().enumerate() {
///     for (i, xi) in x.iter().enumerate() {
///         tr.push(k as f64, i, *xi, 0.1 * i as f64, -1.0, 0.0, 0.0);
///     }
/// }
/// tr.lo[2][1] = -0.7; // a velocity peak between kept samples, in the window envelope
/// let (t, q, non_finite) = reduce_trace(&tr);
/// assert_eq!(t, [0.0, 1.0]);
/// assert_eq!(q[0], [2.0, 0.1, 1.0]);
/// assert_eq!(q[1], [0.5, 0.7, 1.0]);
/// assert!(non_finite);
/// ```
pub fn reduce_trace(tr: &Trace) -> (Vec<f64>, Vec<[f64; 3]>, bool) {
    let (mut t, mut q) = (Vec::new(), Vec::new());
    let mut start = 0;
    while start < tr.len() {
        let tk = tr.t[start];
        let end = start + tr.t[start..].iter().take_while(|x| **x == tk).count();
        let (mut lo, mut hi, mut mv, mut mu) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64, 0.0f64);
        let mut finite = true;
        for k in start..end {
            let (x, l, h) = (tr.x[k], tr.lo[k], tr.hi[k]);
            finite &= x.is_finite() && l[1..3].iter().chain(&h[1..3]).all(|y| y.is_finite());
            lo = lo.min(x);
            hi = hi.max(x);
            mv = mv.max(l[1].abs()).max(h[1].abs());
            mu = mu.max(l[2].abs()).max(h[2].abs());
        }
        if !finite {
            return (t, q, true);
        }
        t.push(tk);
        q.push([hi - lo, mv, mu]);
        start = end;
    }
    (t, q, false)
}

/// Re-simulates run `run` of variant `v` with a trace of at most `samples` samples and reduces
/// each sample (see the module docs); `Err` names a run whose scenario cannot be simulated.
fn reduce(
    s: &Sweep,
    v: usize,
    run: usize,
    samples: usize,
    ws: &mut Workspace,
) -> Result<Series, (usize, String)> {
    let drawn = crate::sweep::sample::draw(s, run).map_err(|m| (run, m))?;
    let (sc, _) = crate::sweep::sample::variant_scenario(s, &drawn, v);
    let p = crate::scenario::validate(&sc).map_err(|e| (run, e.to_string()))?;
    let mut tr = Trace::new(samples);
    crate::sim::simulate(&p, ws, Some(&mut tr));
    let expected = p.steps.div_ceil(p.steps.div_ceil(tr.max_samples).max(1));
    let (t, q, mut non_finite) = reduce_trace(&tr);
    non_finite |= t.len() < expected;
    let l = &p.limits;
    Ok(Series {
        run,
        t,
        q,
        non_finite,
        limits: (l.v_min, l.v_max, l.u_max),
        manipulator: matches!(sc.plant, PlantSpec::Manipulator { .. }),
    })
}

/// The ensemble summaries of `opts.variant`'s runs of the results file `file`.
pub(crate) fn ensemble(file: &Path, opts: &EnsembleOptions) -> Result<Ensemble, EnsembleError> {
    let s = embedded_sweep(file)?;
    let v = s
        .variant_index(&opts.variant)
        .map_err(|_| EnsembleError::Argument {
            path: file.into(),
            arg: "--variant".into(),
            reason: format!(
                "no variant `{}`; the variants are {}",
                opts.variant,
                s.variants
                    .iter()
                    .map(|v| v.label.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        })?;
    let bad = |arg: &str, reason: String| EnsembleError::Argument {
        path: file.into(),
        arg: arg.into(),
        reason,
    };
    if opts.samples == 0 {
        return Err(bad("--samples", "must be at least 1".into()));
    }
    let mut runs = runs_in_file(file, &opts.variant)?;
    if let Some(r) = &opts.runs {
        if r.is_empty() {
            return Err(bad(
                "--runs",
                format!("{}..{} is an empty range of runs", r.start, r.end),
            ));
        }
        let held = match (runs.first(), runs.last()) {
            (Some(a), Some(b)) => format!("it holds runs {a} to {b} of `{}`", opts.variant),
            _ => format!("it holds no run of `{}`", opts.variant),
        };
        runs.retain(|i| r.contains(i));
        if runs.is_empty() {
            return Err(bad(
                "--runs",
                format!("no run of {}..{} in the file; {held}", r.start, r.end),
            ));
        }
    }
    if runs.is_empty() {
        return Err(bad(
            "--variant",
            format!("the file holds no row of `{}`", opts.variant),
        ));
    }
    let threads = opts
        .threads
        .unwrap_or_else(crate::mc::engine::default_threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| EngineError::Pool {
            threads,
            message: e.to_string(),
        })?;
    let samples = opts.samples;
    let acc = pool.install(|| {
        runs.par_iter()
            .map_init(Workspace::new, |ws, &run| reduce(&s, v, run, samples, ws))
            .fold(Acc::default, Acc::add)
            .reduce(Acc::default, Acc::merge)
    });
    if let Some(run) = acc.grid {
        return Err(EnsembleError::Grid {
            path: file.into(),
            run,
        });
    }
    let (mut skipped, mut non_finite) = (acc.skipped, acc.non_finite);
    skipped.sort();
    non_finite.sort_unstable();
    Ok(Ensemble {
        file: file.into(),
        variant: opts.variant.clone(),
        runs,
        skipped,
        non_finite,
        t: acc.t,
        sketches: acc.sketches,
        v_bounds: acc.v_bounds,
        u_bounds: acc.u_bounds,
        units: if acc.manipulator {
            ["rad", "rad/s", "u units"]
        } else {
            ["x units", "x units/s", "u units"]
        },
    })
}

impl Ensemble {
    /// The quantiles at [`LEVELS`] of quantity `j` at sample `k` (`None` where no run
    /// contributes).
    pub(crate) fn quantiles(&self, k: usize, j: usize) -> Option<[f64; 5]> {
        let s = &self.sketches[k][j];
        let mut out = [0.0; 5];
        for (o, q) in out.iter_mut().zip(LEVELS) {
            *o = s.quantile(q)?;
        }
        Some(out)
    }

    /// The CSV: `t, quantity, n, q05, q25, q50, q75, q95`, one line per time and quantity
    /// (empty quantiles where `n` is 0); numbers in Rust's shortest round-trip form.
    pub(crate) fn csv(&self) -> String {
        let mut out = String::from("t,quantity,n,q05,q25,q50,q75,q95\n");
        for k in 0..self.t.len() {
            for (j, (name, _)) in QUANTITIES.iter().enumerate() {
                let n = self.sketches[k][j].count();
                let qs = match self.quantiles(k, j) {
                    Some(q) => q.map(|v| format!("{v:?}")).join(","),
                    None => ",,,,".into(),
                };
                out.push_str(&format!("{:?},{name},{n},{qs}\n", self.t[k]));
            }
        }
        out
    }

    /// The table printed on stdout: every quantity at six evenly spaced sample times.
    pub(crate) fn render(&self) -> String {
        use crate::analysis::chart::sig;
        use crate::analysis::text::{Align, table};
        let r = Align::Right;
        let last = self.t.len().saturating_sub(1);
        let mut at: Vec<usize> = (0..6).map(|i| i * last / 5).collect();
        at.dedup();
        let mut rows = Vec::new();
        for k in at {
            for (j, (name, _)) in QUANTITIES.iter().enumerate() {
                let mut row = vec![
                    sig(self.t[k], 4),
                    name.to_string(),
                    self.sketches[k][j].count().to_string(),
                ];
                match self.quantiles(k, j) {
                    Some(q) => row.extend(q.map(|v| sig(v, 3))),
                    None => row.extend(std::iter::repeat_n("-".to_string(), 5)),
                }
                rows.push(row);
            }
        }
        let mut text = format!(
            "{} variant {}: {} runs ({} not simulated, {} non-finite before the horizon), {} samples; quantiles within {} % (relative)\n",
            self.file.display(),
            self.variant,
            self.runs.len(),
            self.skipped.len(),
            self.non_finite.len(),
            self.t.len(),
            sig(Sketch::ALPHA * 100.0, 3)
        );
        text.push_str(&table(
            &[
                ("t (s)", r),
                ("quantity", Align::Left),
                ("n", r),
                ("q05", r),
                ("q25", r),
                ("q50", r),
                ("q75", r),
                ("q95", r),
            ],
            &rows,
        ));
        text
    }
}
