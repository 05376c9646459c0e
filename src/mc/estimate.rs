//! What a sweep (or one scenario) will cost before it starts: the agent-steps it simulates
//! and the memory the engine holds, so that a sweep that cannot finish, or cannot fit, is
//! refused with exit 2 before any work instead of aborting or running for ever.
//!
//! The model (an upper estimate of the engine's working set, from the largest graph the
//! sweep can draw; measured peaks are in `docs/reliability.md`):
//! - per worker: the scalar and lane workspaces (about 2.6 kB per agent), the dense spectra
//!   and Lemma 1's solve when `n <= spectrum_limit` (64 n^2 bytes), and the group of up to
//!   eight runs in flight: each run's drawn scenario (40 bytes per edge, 150 per agent) and
//!   one problem per variant (16 bytes per edge, 250 per agent), plus the graph generator's
//!   edge lists and hash set (100 bytes per edge);
//! - shared: one batch of rows (2 kB per row: rows, Arrow arrays, compressed buffers), the
//!   runs of the batch prepared at once before they are grouped into lanes (each run's
//!   compiled problems and rows, at most [`PREPARED_BYTES`] or one lane group per worker),
//!   and the process itself (16 MB).
//!
//! Agent-steps are the expected total `runs x variants x E[n] x steps`.

use crate::sim::lanes::LANES;
use crate::sweep::Sweep;
use crate::sweep::param::{GridAxis, Num};

/// Bytes of prepared runs (compiled problems and rows) the engine holds at once, at most:
/// a record batch's runs are drawn and compiled before they are bucketed into lane groups,
/// in chunks of [`Estimate::prepared_runs`] runs (at least one lane group per worker).
pub const PREPARED_BYTES: f64 = (64u64 << 20) as f64;

/// Default `--max-memory`: 8 GiB.
pub const DEFAULT_MAX_MEMORY: u64 = 8 << 30;
/// Default `--max-agent-steps`: 10^12 (about three hours at 10^8 agent-steps per second).
pub(crate) const DEFAULT_MAX_AGENT_STEPS: f64 = 1e12;

/// The resources a run must stay under (raised by `--max-memory`, `--max-agent-steps`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResourceLimits {
    /// Bytes.
    pub max_memory: u64,
    pub max_agent_steps: f64,
}

impl Default for ResourceLimits {
    fn default() -> Self {
        Self {
            max_memory: DEFAULT_MAX_MEMORY,
            max_agent_steps: DEFAULT_MAX_AGENT_STEPS,
        }
    }
}

/// The cost of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Runs of the whole sweep.
    pub runs: u64,
    /// Rows of the whole sweep (`runs x variants`).
    pub rows: u64,
    /// Time steps of one run.
    pub steps_per_run: u64,
    /// The largest number of agents a run can draw.
    pub n_max: u64,
    /// The expected number of edges of the largest graph.
    pub edges_max: f64,
    /// Expected agent-steps of the whole sweep.
    pub agent_steps: f64,
    /// Bytes held by each worker thread.
    pub memory_per_worker: f64,
    /// Bytes held once (the batch of rows in flight, the process).
    pub memory_shared: f64,
}

impl Estimate {
    /// Bytes with `threads` workers.
    pub fn memory(&self, threads: usize) -> f64 {
        self.memory_shared + threads as f64 * self.memory_per_worker
    }

    /// Expected agent-steps of `runs` of the sweep's runs (a shard).
    pub(crate) fn agent_steps_of(&self, runs: u64) -> f64 {
        if self.runs == 0 {
            0.0
        } else {
            self.agent_steps * runs as f64 / self.runs as f64
        }
    }

    /// Bytes of one prepared run: per variant, its compiled problem (16 bytes per edge,
    /// 250 per agent) and its row (2 kB).
    pub(crate) fn prepared_run_bytes(&self) -> f64 {
        let v = self.rows.checked_div(self.runs).unwrap_or(1).max(1) as f64;
        v * (16.0 * self.edges_max + 250.0 * self.n_max as f64 + 2048.0)
    }

    /// How many runs the engine prepares at once with `threads` workers: as many as fit in
    /// [`PREPARED_BYTES`], but at least one lane group per worker.
    pub fn prepared_runs(&self, threads: usize) -> usize {
        let fit = (PREPARED_BYTES / self.prepared_run_bytes()).floor() as usize;
        fit.max(LANES * threads.max(1))
    }

    /// One line for the progress display.
    pub fn describe(&self, runs: u64, threads: usize) -> String {
        format!(
            "estimate: {runs} runs, {} agent-steps, {} of memory with {threads} threads",
            si(self.agent_steps_of(runs)),
            bytes(self.memory(threads))
        )
    }

    /// Refuses a run of `runs` runs on `threads` workers above `limits`.
    pub fn check(
        &self,
        runs: u64,
        threads: usize,
        limits: &ResourceLimits,
    ) -> Result<(), LimitError> {
        let mem = self.memory(threads);
        if !(mem <= limits.max_memory as f64) {
            return Err(LimitError {
                what: "memory",
                estimate: bytes(mem),
                limit: bytes(limits.max_memory as f64),
                flag: "--max-memory",
                hint: format!(
                    "largest graph {} agents and about {} edges, {threads} threads",
                    self.n_max,
                    si(self.edges_max)
                ),
            });
        }
        // Whatever the limit says, memory the machine does not have cannot be allocated (an
        // allocation failure would abort the process with its partial file and lock left).
        if let Some(total) = machine_memory()
            && !(mem <= total as f64)
        {
            return Err(LimitError {
                what: "memory",
                estimate: bytes(mem),
                limit: format!("{} (this machine's memory)", bytes(total as f64)),
                flag: "fewer --threads or a smaller sweep",
                hint: format!(
                    "largest graph {} agents and about {} edges, {threads} threads",
                    self.n_max,
                    si(self.edges_max)
                ),
            });
        }
        let steps = self.agent_steps_of(runs);
        if !(steps <= limits.max_agent_steps) {
            return Err(LimitError {
                what: "agent-steps",
                estimate: si(steps),
                limit: si(limits.max_agent_steps),
                flag: "--max-agent-steps",
                hint: format!(
                    "{runs} runs x {} variants x about {:.0} agents x {} steps",
                    self.rows.checked_div(self.runs).unwrap_or(0),
                    steps
                        / (runs.max(1) as f64 * (self.rows / self.runs.max(1)).max(1) as f64)
                        / self.steps_per_run.max(1) as f64,
                    self.steps_per_run
                ),
            });
        }
        Ok(())
    }
}

/// The machine's memory in bytes (`MemTotal` of `/proc/meminfo`; `None` where there is none).
pub(crate) fn machine_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let kib: u64 = text
        .lines()
        .find_map(|l| l.strip_prefix("MemTotal:"))?
        .trim()
        .strip_suffix("kB")?
        .trim()
        .parse()
        .ok()?;
    kib.checked_mul(1024)
}

/// An estimate above a limit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "the estimated {what} ({estimate}; {hint}) exceed the limit of {limit}; raise it with {flag} if this is intended"
)]
pub struct LimitError {
    pub what: &'static str,
    pub estimate: String,
    pub limit: String,
    pub flag: &'static str,
    pub hint: String,
}

/// A count in plain digits below 10^4, else as `1.23e7`.
pub fn si(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x < 1e4 {
        return format!("{x:.0}");
    }
    format!("{x:.2e}")
}

/// A byte count in binary units (`1.5 GiB`).
pub fn bytes(x: f64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB"];
    let mut v = x;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < units.len() {
        v /= 1024.0;
        u += 1;
    }
    if u + 1 == units.len() && v >= 1024.0 {
        return format!("{x:.2e} B");
    }
    format!("{v:.1} {}", units[u])
}

/// Largest value a parameter can take.
fn max_of(n: &Num, axes: &[GridAxis]) -> f64 {
    crate::sweep::bounds(n, axes).1
}

/// Expected value of a parameter over grid points and draws.
fn mean_of(n: &Num, axes: &[GridAxis]) -> f64 {
    let mean = |xs: &[f64]| xs.iter().sum::<f64>() / xs.len().max(1) as f64;
    match n {
        Num::Fixed(x) => *x,
        Num::Grid(a) => match &axes[*a] {
            GridAxis::Num { values, .. } => mean(values),
            GridAxis::Text { .. } => f64::NAN,
        },
        Num::Uniform(a, b) => (a + b) / 2.0,
        Num::LogUniform(a, b) => {
            if a == b {
                *a
            } else {
                (b - a) / (b.ln() - a.ln())
            }
        }
        Num::Normal { mean, lo, hi, .. } => mean.clamp(*lo, *hi),
        Num::Choice(xs) => mean(xs),
    }
}

/// Expected edge count of a graph of `n` agents drawn from the sweep's families (the
/// largest over the families it can draw).
fn edges_for(s: &Sweep, n: f64) -> f64 {
    let g = &s.graph;
    let pairs = n * (n - 1.0).max(0.0);
    let extra = match (&g.p, &g.extra) {
        (Some(p), _) => max_of(p, &s.axes) * pairs,
        (None, Some(e)) => max_of(e, &s.axes),
        (None, None) => 0.0,
    };
    g.family
        .values(&s.axes)
        .iter()
        .map(|f| match *f {
            "strongly_connected" | "spanning_tree" | "no_spanning_tree" => 2.0 * n + extra,
            "erdos_renyi" => max_of(g.p.as_ref().unwrap_or(&Num::Fixed(0.0)), &s.axes) * pairs,
            "complete" => pairs,
            "bidirectional_ring" => 2.0 * n,
            "circulant" => n * g.offsets.len() as f64,
            "paper7" => 10.0,
            _ => n,
        })
        .fold(0.0, f64::max)
}

/// Per-worker bytes for graphs of `n` agents and `e` edges, `v` variants.
fn worker_bytes(n: f64, e: f64, v: f64, spectrum_limit: usize) -> f64 {
    let dense = if n <= spectrum_limit as f64 {
        64.0 * n * n
    } else {
        0.0
    };
    let per_run = (40.0 * e + 150.0 * n) + v * (16.0 * e + 250.0 * n);
    2600.0 * n + dense + LANES as f64 * per_run + 100.0 * e + (64 << 10) as f64
}

/// The cost of the whole sweep (see the module docs for the model).
///
/// ```
/// let s = consensus_mc::sweep::Sweep::load("sweeps/ci.toml".as_ref()).unwrap();
/// let e = consensus_mc::mc::engine::estimate(&s);
/// assert_eq!(e.runs, 40);
/// assert_eq!(e.rows, 40 * s.variants.len() as u64);
/// assert!(e.memory(2) < consensus_mc::mc::estimate::DEFAULT_MAX_MEMORY as f64);
/// ```
pub fn estimate(s: &Sweep) -> Estimate {
    let runs = s.total_runs() as u64;
    let v = s.variants.len() as u64;
    let steps = (s.horizon / s.step).round();
    let n_max = max_of(&s.graph.n, &s.axes).round().max(1.0);
    let n_mean = mean_of(&s.graph.n, &s.axes).round().max(1.0);
    let n_max = if s.graph.family.values(&s.axes).contains(&"paper7") {
        n_max.max(7.0)
    } else {
        n_max
    };
    let edges_max = edges_for(s, n_max);
    let rows_per_batch = (s.runs_per_batch() as u64).saturating_mul(v) as f64;
    let mut e = Estimate {
        runs,
        rows: runs.saturating_mul(v),
        steps_per_run: steps as u64,
        n_max: n_max as u64,
        edges_max,
        agent_steps: runs as f64 * v as f64 * n_mean * steps,
        memory_per_worker: worker_bytes(n_max, edges_max, v as f64, s.spectrum_limit),
        memory_shared: (16u64 << 20) as f64 + 2048.0 * rows_per_batch,
    };
    // The prepared runs of one chunk of a batch: up to PREPARED_BYTES here; a chunk raised to
    // one lane group per worker is in the per-worker share (a lane group's problems).
    let held = (PREPARED_BYTES / e.prepared_run_bytes())
        .floor()
        .min(s.runs_per_batch() as f64);
    e.memory_shared += held * e.prepared_run_bytes();
    e
}

/// The cost of one scenario's simulation (`simulate`): `n x steps` agent-steps, and the
/// memory of one worker plus a trace of `trace_samples` samples.
pub(crate) fn estimate_scenario(
    sc: &crate::scenario::Scenario,
    trace_samples: Option<usize>,
) -> Estimate {
    let n = sc.graph.n as f64;
    let e = sc.graph.edges.len() as f64;
    let steps = if sc.step > 0.0 && sc.horizon > 0.0 {
        (sc.horizon / sc.step).round()
    } else {
        0.0
    };
    let trace = trace_samples.map_or(0.0, |t| t as f64 * n * 56.0);
    Estimate {
        runs: 1,
        rows: 1,
        steps_per_run: steps as u64,
        n_max: sc.graph.n as u64,
        edges_max: e,
        agent_steps: n * steps,
        memory_per_worker: 2600.0 * n
            + if n <= crate::graph::spectra::DEFAULT_SPECTRUM_LIMIT as f64 {
                64.0 * n * n
            } else {
                0.0
            }
            + 100.0 * e,
        memory_shared: (16u64 << 20) as f64 + trace,
    }
}
