//! The rows of one run: draw the scenario once, compute the graph facts once, simulate every
//! variant on it. A run that cannot be drawn, a variant whose scenario is rejected and a
//! simulation that panics each become rows with their outcome, never a lost sweep.

use std::panic::{AssertUnwindSafe, catch_unwind};

use crate::conditions;
use crate::graph::Digraph;
use crate::graph::facts::{GraphFacts, facts};
use crate::graph::spectra::left_null_vector;
use crate::problem::Problem;
use crate::scenario;
use crate::sim::lanes::{LANES, LaneWorkspace, compatible};
use crate::sim::{self, Workspace};
use crate::store::row::{CondSummary, Covariates, Params, Row};
use crate::sweep::{Sweep, Variant, sample};

fn skeleton(s: &Sweep, run: usize, v: &Variant) -> Row {
    Row {
        run: run as u64,
        grid_point: (run / s.runs) as u32,
        replicate: (s.replicate_offset as usize + run % s.runs) as u32,
        seed: s.seed,
        stream_base: sample::stream_base(s.replicate_offset as usize + run % s.runs),
        horizon: s.horizon,
        variant: v.label.clone(),
        variant_base: v.base.clone(),
        absolute: v.absolute,
        reference: v
            .reference
            .map(crate::scenario::ReferenceKind::name)
            .unwrap_or("-")
            .into(),
        switching: v.switching.name().into(),
        switching_phi: v.switching.given_width(),
        law: v.law.name().into(),
        information: v.law.information().describe(),
        ..Row::default()
    }
}

fn panic_message(e: Box<dyn std::any::Any + Send>) -> String {
    e.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| e.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic without message".into())
}

/// Most consecutive runs the engine hands one worker at a time ([`rows_of_group`]): enough
/// for lane groups of eight runs of one graph size when sizes are drawn from a few.
pub const GROUP_RUNS: usize = 4 * LANES;

/// Every variant's row for run `run`, in the sweep's variant order.
pub fn rows_of_run(s: &Sweep, run: usize, ws: &mut Workspace) -> Vec<Row> {
    let mut prep = prepare(s, run, &mut GraphMemo::default());
    for (row, p) in prep.rows.iter_mut().zip(&prep.problems) {
        if let Some(p) = p {
            simulate_one(row, p, ws);
        }
    }
    prep.rows
}

/// Scratch buffers of one worker: the scalar loop's, the lanes' and the graph memo.
#[derive(Debug, Default)]
pub struct Workspaces {
    pub scalar: Workspace,
    pub lanes: LaneWorkspace,
    pub graph: GraphMemo,
}

impl Workspaces {
    /// Workspaces whose step loops stop when `stop` is raised.
    pub(crate) fn with_stop(stop: sim::StopFlag) -> Self {
        let mut ws = Self::default();
        ws.scalar.stop = stop.clone();
        ws.lanes.stop = stop;
        ws
    }
}

/// What a run's preparation computes from its graph alone, kept for the last graph a worker
/// drew: the [`GraphFacts`] (an `O(n^3)` eigenvalue decomposition up to the spectrum limit) and
/// Lemma 1's `omega` for the Lyapunov metric (a dense solve). A sweep with a fixed graph
/// family draws the same graph every run; both are pure functions of the graph and the limit,
/// so reusing them changes no byte of the rows.
#[derive(Debug, Default)]
pub struct GraphMemo {
    key: Option<(Digraph, usize)>,
    facts: Option<GraphFacts>,
    omega: Option<Option<Vec<f64>>>,
}

impl GraphMemo {
    /// Forgets what was kept unless it is for graph `g` and spectrum limit `limit`.
    fn select(&mut self, g: &Digraph, limit: usize) {
        if self.key.as_ref().is_none_or(|(k, l)| k != g || *l != limit) {
            *self = Self {
                key: Some((g.clone(), limit)),
                facts: None,
                omega: None,
            };
        }
    }

    fn facts(&mut self, g: &Digraph, limit: usize) -> GraphFacts {
        self.select(g, limit);
        self.facts.get_or_insert_with(|| facts(g, limit)).clone()
    }

    fn omega(&mut self, g: &Digraph, limit: usize) -> Option<Vec<f64>> {
        self.select(g, limit);
        self.omega
            .get_or_insert_with(|| left_null_vector(g).map(|w| w.omega))
            .clone()
    }
}

/// The rows of consecutive runs, in run order: the same rows as [`rows_of_run`] on each run,
/// with each variant simulated in lanes of runs that can share a lane group (same number of
/// agents and law, [`crate::sim::lanes::compatible`]; graphs, gains and uncertainties may
/// differ; bit-for-bit the same metrics). One worker, in order: [`prepare`], [`lane_tasks`],
/// [`simulate_task`] on each task, [`apply`]; the engine runs the same steps on its pool
/// (`mc::engine::rows_of_runs`).
pub fn rows_of_group(s: &Sweep, runs: std::ops::Range<usize>, ws: &mut Workspaces) -> Vec<Row> {
    let mut preps: Vec<Prepared> = runs.map(|r| prepare(s, r, &mut ws.graph)).collect();
    let tasks = lane_tasks(&preps, 1);
    let results: Vec<_> = tasks.iter().map(|t| simulate_task(&preps, t, ws)).collect();
    apply(&mut preps, &tasks, results)
}

/// The runs of one variant simulated together: in lanes when there are several (indices into
/// the prepared runs, at most [`LANES`]), alone otherwise.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LaneTask {
    pub variant: usize,
    pub runs: Vec<usize>,
}

/// What one simulation gives its row: the metrics, or the message of a panic.
pub type Simulated = Result<sim::RunMetrics, String>;

/// The simulations of prepared runs, variant by variant: greedy buckets (in run order) of at
/// most [`LANES`] runs whose problems can share a lane group. When that leaves fewer tasks
/// than `workers` (a few runs of a large graph: `sweeps/peers/n1000.toml` has four), the
/// groups are split into runs alone, so that every worker has one: four runs of 1,000
/// agents in one lane group kept one of two workers idle. The tasks depend on the problems
/// and on `workers`; the rows do not (a lane is bit-for-bit its run alone).
pub fn lane_tasks(preps: &[Prepared], workers: usize) -> Vec<LaneTask> {
    spread(groups(preps), workers)
}

/// [`lane_tasks`] for runs carried from one record batch to the next: a partial group (fewer
/// than [`LANES`] runs) made only of runs from `wait_from` on is left out, to be filled with
/// the next batch's runs; every group with an earlier run is in. The engine gives the
/// runs of the batch just prepared as `wait_from`, so a run waits at most one batch.
pub fn lane_tasks_now(preps: &[Prepared], workers: usize, wait_from: usize) -> Vec<LaneTask> {
    let tasks = groups(preps)
        .into_iter()
        .filter(|t| t.runs.len() == LANES || t.runs[0] < wait_from)
        .collect();
    spread(tasks, workers)
}

/// Greedy buckets, variant by variant and in run order, of at most [`LANES`] runs that can
/// share a lane group; a pair already simulated (its problem taken by [`record`]) is left out.
fn groups(preps: &[Prepared]) -> Vec<LaneTask> {
    let variants = preps.first().map_or(0, |p| p.problems.len());
    let mut tasks = Vec::new();
    for vi in 0..variants {
        let mut open: Vec<LaneTask> = Vec::new();
        for (ri, prep) in preps.iter().enumerate() {
            let Some(p) = &prep.problems[vi] else {
                continue;
            };
            let home = open.iter().position(|t| {
                compatible(preps[t.runs[0]].problems[vi].as_ref().expect("bucketed"), p)
            });
            match home {
                Some(h) => {
                    open[h].runs.push(ri);
                    if open[h].runs.len() == LANES {
                        tasks.push(open.swap_remove(h));
                    }
                }
                None => open.push(LaneTask {
                    variant: vi,
                    runs: vec![ri],
                }),
            }
        }
        tasks.extend(open);
    }
    tasks
}

/// Fewer tasks than workers: each run alone (see [`lane_tasks`]).
fn spread(mut tasks: Vec<LaneTask>, workers: usize) -> Vec<LaneTask> {
    if tasks.len() < workers {
        tasks = tasks
            .into_iter()
            .flat_map(|t| {
                t.runs.into_iter().map(move |r| LaneTask {
                    variant: t.variant,
                    runs: vec![r],
                })
            })
            .collect();
    }
    tasks
}

/// Simulates one task: its runs in lanes (any lane that went non-finite or a group that
/// panicked again alone, in the scalar loop), one entry per run of the task.
pub fn simulate_task(preps: &[Prepared], t: &LaneTask, ws: &mut Workspaces) -> Vec<Simulated> {
    let problem = |ri: usize| preps[ri].problems[t.variant].as_ref().expect("bucketed");
    let lanes = if t.runs.len() > 1 {
        let ps: Vec<&Problem> = t.runs.iter().map(|&ri| problem(ri)).collect();
        catch_unwind(AssertUnwindSafe(|| sim::simulate_lanes(&ps, &mut ws.lanes))).unwrap_or_else(
            |_| {
                let stop = std::mem::take(&mut ws.lanes.stop);
                ws.lanes = LaneWorkspace::new();
                ws.lanes.stop = stop;
                None
            },
        )
    } else {
        None
    };
    let lanes = lanes.unwrap_or_else(|| vec![None; t.runs.len()]);
    t.runs
        .iter()
        .zip(lanes)
        .map(|(&ri, m)| match m {
            Some(m) => Ok(m),
            // Not in lanes, or its lane went non-finite or panicked: alone.
            None => simulate_alone(problem(ri), &mut ws.scalar),
        })
        .collect()
}

/// Writes the tasks' results into the prepared rows and returns all rows in run order.
pub fn apply(preps: &mut [Prepared], tasks: &[LaneTask], results: Vec<Vec<Simulated>>) -> Vec<Row> {
    record_results(preps, tasks, results);
    take_rows(preps)
}

/// Writes the tasks' results into the prepared rows, and takes each simulated problem out
/// (a later [`lane_tasks_now`] leaves the pair out).
pub(crate) fn record_results(
    preps: &mut [Prepared],
    tasks: &[LaneTask],
    results: Vec<Vec<Simulated>>,
) {
    for (t, res) in tasks.iter().zip(results) {
        for (&ri, r) in t.runs.iter().zip(res) {
            let prep = &mut preps[ri];
            prep.problems[t.variant] = None;
            let row = &mut prep.rows[t.variant];
            match r {
                Ok(m) => record(row, m),
                Err(msg) => {
                    row.outcome = "panicked".into();
                    row.message = Some(msg);
                }
            }
        }
    }
}

/// The rows of prepared runs, in run order.
pub(crate) fn take_rows(preps: &mut [Prepared]) -> Vec<Row> {
    preps
        .iter_mut()
        .flat_map(|p| std::mem::take(&mut p.rows))
        .collect()
}

/// A run's rows before simulation, with each variant's problem where it has one (a variant
/// whose scenario is rejected has its row complete already).
pub struct Prepared {
    rows: Vec<Row>,
    problems: Vec<Option<Problem>>,
}

fn record(row: &mut Row, m: sim::RunMetrics) {
    row.outcome = m.outcome.as_str().into();
    row.metrics = Some(m);
}

fn simulate_one(row: &mut Row, p: &Problem, ws: &mut Workspace) {
    match simulate_alone(p, ws) {
        Ok(m) => record(row, m),
        Err(msg) => {
            row.outcome = "panicked".into();
            row.message = Some(msg);
        }
    }
}

/// One problem in the scalar loop; a panic becomes its message (and fresh scratch buffers).
fn simulate_alone(p: &Problem, ws: &mut Workspace) -> Simulated {
    catch_unwind(AssertUnwindSafe(|| sim::simulate(p, ws, None))).map_err(|e| {
        let stop = std::mem::take(&mut ws.stop);
        *ws = Workspace::new();
        ws.stop = stop;
        panic_message(e)
    })
}

/// Draws run `run` and builds each variant's row skeleton and problem.
pub fn prepare(s: &Sweep, run: usize, memo: &mut GraphMemo) -> Prepared {
    let drawn = match catch_unwind(|| sample::draw(s, run)) {
        Ok(Ok(d)) => d,
        Ok(Err(msg)) => return Prepared::invalid(s, run, "invalid_scenario", msg),
        Err(e) => return Prepared::invalid(s, run, "panicked", panic_message(e)),
    };
    let gfacts = memo.facts(&drawn.graph, s.spectrum_limit);
    let mut rows = Vec::with_capacity(s.variants.len());
    let mut problems = Vec::with_capacity(s.variants.len());
    for (vi, var) in s.variants.iter().enumerate() {
        let mut row = skeleton(s, run, var);
        row.graph_family = Some(drawn.family.clone());
        row.graph = Some(gfacts.clone());
        row.b_kind = Some(drawn.b_kind.clone());
        row.tau_kind = Some(drawn.tau_kind.clone());
        row.covariates = Some(Covariates {
            initial_disagreement: drawn.initial_disagreement,
            graph_p: drawn.graph_p,
            graph_extra: drawn.graph_extra,
            b_counts: drawn.b_counts,
            tau_counts: drawn.tau_counts,
        });
        let (sc, fr) = sample::variant_scenario(s, &drawn, vi);
        row.limits = Some(sc.limits.clone());
        row.fractions = Some(fr);
        let mut p = match scenario::validate(&sc) {
            Ok(p) => p,
            Err(e) => {
                row.outcome = "invalid_scenario".into();
                row.message = Some(e.to_string());
                rows.push(row);
                problems.push(None);
                continue;
            }
        };
        if let Some(width) = var
            .switching
            .layer_width(p.h, p.limits.b_min, &p.gains.alpha)
        {
            row.switching_phi = Some(width);
        }
        if s.lyapunov {
            sim::lyapunov::attach_with(&mut p, s.spectrum_limit, |g| {
                memo.omega(g, s.spectrum_limit)
            });
        }
        let g = &p.gains;
        let fold = |xs: &[f64]| {
            xs.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                })
        };
        let ((alpha_min, alpha_max), (z_min, z_max), (k_min, k_max)) =
            (fold(&g.alpha), fold(&g.z), fold(&g.k));
        let (gamma_min, gamma_max) = fold(&g.gamma);
        row.params = Some(Params {
            m: g.m,
            alpha_min,
            alpha_max,
            z_min,
            z_max,
            k_min,
            k_max,
            gamma_min,
            gamma_max,
        });
        row.effects = p.effects.as_ref().map(|e| crate::store::row::EffectFacts {
            spec: e.spec.clone(),
            mean_delay: if e.delays.is_empty() {
                0.0
            } else {
                e.delays.iter().map(|&d| d as f64).sum::<f64>() / e.delays.len() as f64
            },
            max_delay: e.max_delay(),
        });
        let c = conditions::evaluate(&p);
        row.conditions = Some(CondSummary {
            result: c.result.to_string(),
            proven: c.proven,
            graph_holds: c.graph_holds,
            all_hold: c.theorem.then(|| c.all_hold()),
            min_rel_margin: c
                .inequalities
                .iter()
                .map(|q| {
                    if q.rhs.is_finite() {
                        q.margin / q.rhs.abs().max(f64::MIN_POSITIVE)
                    } else {
                        f64::INFINITY
                    }
                })
                .fold(f64::INFINITY, f64::min),
            fixed_time_bound: c.fixed_time.bound,
            fixed_time_bound_worst: c.fixed_time.bound_worst,
        });
        rows.push(row);
        problems.push(Some(p));
    }
    Prepared { rows, problems }
}

impl Prepared {
    /// Variants still to simulate.
    pub fn pending(&self) -> usize {
        self.problems.iter().filter(|p| p.is_some()).count()
    }

    fn invalid(s: &Sweep, run: usize, outcome: &str, msg: String) -> Self {
        Prepared {
            rows: invalid(s, run, outcome, msg),
            problems: vec![None; s.variants.len()],
        }
    }
}

fn invalid(s: &Sweep, run: usize, outcome: &str, msg: String) -> Vec<Row> {
    s.variants
        .iter()
        .map(|v| {
            let mut r = skeleton(s, run, v);
            r.outcome = outcome.into();
            r.message = Some(msg.clone());
            r
        })
        .collect()
}
