//! Lanes of runs in lockstep: [`LANES`] runs of the same size and law are stepped together by
//! the one step loop ([`super::step`]) at width [`LANES`], agent by agent, with the state laid
//! out as `[agent][lane]`. Every operation of a run alone is applied to each lane in the same
//! order, so each lane's metrics are bit-for-bit those of the run alone (tested in
//! `tests/lanes.rs`); what changes is that the work of one agent is `LANES` independent,
//! identical computations, which the compiler turns into SIMD instructions (AVX-512 or AVX2
//! when the processor has them, chosen at run time; SSE2 otherwise).
//!
//! This file holds what a group needs beyond the loop: which problems may share a group
//! ([`compatible`]: the same number of agents, plant, limits, law and its math, `gamma_i`,
//! sampling and horizon), the lanes' graphs ([`LaneGraph`]: every lane adds its own neighbour
//! terms in its own CSR order, the missing ones masked) and gains ([`LaneGains`]). Lyapunov
//! weights, initial states and uncertainties of any kind per agent are per lane in the loop's
//! buffers and signal bank. Every law qualifies: [`Law`] is written over [`Real`] and reads its
//! gains and graph through [`Setting`], its controller state (such as the filter of
//! Corollary 1) held per lane. A lane whose state goes non-finite is simulated again alone.

use super::step::{Buffers, Unobserved, lane_problem, run_loop};
use super::{Acc, RunMetrics, finish};
use crate::controller::law::Law;
use crate::controller::{GainsOf, Setting, Topology};
use crate::fastmath::Math;
use crate::graph::Digraph;
use crate::plant::Plant;
use crate::problem::{Gains, Problem};
use crate::real::{F8, M8, Real};

pub use crate::real::LANES;

/// Whether `a` and `b` can share a group with everything but the initial state, the
/// uncertainty realisation and the name equal (one graph: whole-vector neighbour loads).
pub fn shares_structure(a: &Problem, b: &Problem) -> bool {
    a.graph == b.graph
        && a.gains == b.gains
        && a.lyapunov.is_some() == b.lyapunov.is_some()
        && compatible(a, b)
}

/// Whether `a` and `b` can be stepped in one lane group: the same number of agents, plant,
/// limits, law (reference, switching, math mode, `gamma_i`), sampling period, horizon,
/// tolerance and Lyapunov tracking. Graphs, the other gains, the Lyapunov weights, initial
/// states and uncertainties (of any kind, per agent) may differ from lane to lane.
pub fn compatible(a: &Problem, b: &Problem) -> bool {
    a.n() == b.n()
        && a.plant == b.plant
        && a.limits == b.limits
        && a.law == b.law
        && a.reference == b.reference
        && a.switching == b.switching
        && a.gains.gamma == b.gains.gamma
        && a.h == b.h
        && a.steps == b.steps
        && a.consensus_tol == b.consensus_tol
        && a.derived == b.derived
        && a.lyapunov.is_some() == b.lyapunov.is_some()
        && a.math == b.math
        && a.b.len() == b.b.len()
        && a.tau.len() == b.tau.len()
}

/// The graphs of a group, agent by agent: agent `i`'s in-neighbour slots `rp[i]..rp[i + 1]`,
/// as many as its largest in-degree over the lanes; slot `q` holds lane `l`'s `q`-th
/// in-neighbour (in its CSR order) and weight, or is masked off in lane `l` when that lane's
/// agent has fewer. A masked slot leaves the lane's sum untouched (a select, not an added
/// zero: `-0.0 + 0.0` would be `+0.0`), so every lane adds exactly its own terms in its own
/// order. When every lane has the same graph the slots are that graph's CSR and the
/// neighbours' values are loaded as whole vectors.
#[derive(Debug, Clone, Default)]
pub struct LaneGraph {
    n: usize,
    shared: bool,
    rp: Vec<usize>,
    cols: Vec<[u32; LANES]>,
    w: Vec<F8>,
    mask: Vec<M8>,
    deg: Vec<F8>,
}

impl LaneGraph {
    fn load(&mut self, gs: &[&Digraph; LANES]) {
        let n = gs[0].n();
        assert!(gs.iter().all(|g| g.n() == n), "lanes of one graph size");
        self.n = n;
        self.shared = gs.iter().all(|g| *g == gs[0]);
        self.rp.clear();
        self.cols.clear();
        self.w.clear();
        self.mask.clear();
        self.deg.clear();
        self.rp.push(0);
        for i in 0..n {
            let row = |l: usize| gs[l].row_ptr()[i]..gs[l].row_ptr()[i + 1];
            let most = (0..LANES).map(|l| row(l).len()).max().unwrap_or(0);
            for q in 0..most {
                let (mut c, mut w, mut m) = ([i as u32; LANES], F8::splat(0.0), M8::splat(false));
                for l in 0..LANES {
                    let r = row(l);
                    if q < r.len() {
                        c[l] = gs[l].cols32()[r.start + q];
                        // `at` reads `xs[c[l]]` without a check of its own.
                        assert!((c[l] as usize) < n, "in-neighbour outside the graph");
                        w.0[l] = gs[l].weights()[r.start + q];
                        m.set(l, true);
                    }
                }
                self.cols.push(c);
                self.w.push(w);
                self.mask.push(m);
            }
            self.rp.push(self.cols.len());
            self.deg
                .push(F8(std::array::from_fn(|l| gs[l].in_degree(i))));
        }
    }
}

impl Topology<F8> for LaneGraph {
    type Nb = [u32; LANES];
    #[inline(always)]
    fn n(&self) -> usize {
        self.n
    }
    #[inline(always)]
    fn in_degree(&self, i: usize) -> F8 {
        self.deg[i]
    }
    #[inline(always)]
    fn at(&self, j: [u32; LANES], xs: &[F8]) -> F8 {
        if self.shared {
            xs[j[0] as usize]
        } else {
            // One check for the eight loads: every slot's agent is below `n` (`load`).
            assert!(xs.len() >= self.n);
            let flat = xs.as_ptr().cast::<f64>();
            F8(std::array::from_fn(
                #[inline(always)]
                |l| {
                    // SAFETY: `j[l] < n <= xs.len()` and `l < LANES`, so the element is
                    // inside `xs` (an `F8` is `LANES` contiguous `f64`s, `repr(C)`).
                    unsafe { *flat.add(j[l] as usize * LANES + l) }
                },
            ))
        }
    }
    #[inline(always)]
    fn edge_sum(&self, i: usize, mut f: impl FnMut(F8, [u32; LANES]) -> F8) -> F8 {
        let mut s = F8::splat(0.0);
        let r = self.rp[i]..self.rp[i + 1];
        let (cols, w, mask) = (&self.cols[r.clone()], &self.w[r.clone()], &self.mask[r]);
        if self.shared {
            for (&c, &w) in cols.iter().zip(w) {
                s = s + f(w, c);
            }
        } else {
            for ((&c, &w), &m) in cols.iter().zip(w).zip(mask) {
                s = F8::select(m, s + f(w, c), s);
            }
        }
        s
    }
}

/// The gains of a group, one value per lane.
#[derive(Debug, Clone, Default)]
pub struct LaneGains {
    m: F8,
    v_r: F8,
    alpha: Vec<F8>,
    z: Vec<F8>,
    k: Vec<F8>,
    lambda: Vec<F8>,
    c1: Vec<F8>,
    c2: Vec<F8>,
    kap: Vec<F8>,
    gamma: Vec<f64>,
}

impl LaneGains {
    fn load(&mut self, gs: &[&Gains; LANES]) {
        let lanes = |of: fn(&Gains) -> f64| F8(std::array::from_fn(|l| of(gs[l])));
        self.m = lanes(|g| g.m);
        self.v_r = lanes(|g| g.v_r);
        let n = gs[0].z.len();
        for (buf, of) in [
            (&mut self.alpha, (|g| &g.alpha) as fn(&Gains) -> &Vec<f64>),
            (&mut self.z, |g| &g.z),
            (&mut self.k, |g| &g.k),
            (&mut self.lambda, |g| &g.lambda),
            (&mut self.c1, |g| &g.c1),
            (&mut self.c2, |g| &g.c2),
            (&mut self.kap, |g| &g.kap),
        ] {
            buf.clear();
            buf.extend((0..n).map(|i| F8(std::array::from_fn(|l| of(gs[l])[i]))));
        }
        self.gamma.clear();
        self.gamma.extend_from_slice(&gs[0].gamma);
    }
}

impl GainsOf<F8> for LaneGains {
    #[inline(always)]
    fn m(&self) -> F8 {
        self.m
    }
    #[inline(always)]
    fn v_r(&self) -> F8 {
        self.v_r
    }
    #[inline(always)]
    fn alpha(&self, i: usize) -> F8 {
        self.alpha[i]
    }
    #[inline(always)]
    fn z(&self, i: usize) -> F8 {
        self.z[i]
    }
    #[inline(always)]
    fn k(&self, i: usize) -> F8 {
        self.k[i]
    }
    #[inline(always)]
    fn lambda(&self, i: usize) -> F8 {
        self.lambda[i]
    }
    #[inline(always)]
    fn c1(&self, i: usize) -> F8 {
        self.c1[i]
    }
    #[inline(always)]
    fn c2(&self, i: usize) -> F8 {
        self.c2[i]
    }
    #[inline(always)]
    fn kap(&self, i: usize) -> F8 {
        self.kap[i]
    }
    #[inline(always)]
    fn gamma(&self, i: usize) -> f64 {
        self.gamma[i]
    }
}

/// What the law reads of a lane group: lane 0's problem for what the lanes share
/// ([`compatible`]), the lanes' gains and graphs. It owns the gains and graph (moved in from
/// the workspace for the group, and back), so that the step loop reaches them through the one
/// shared reference it is given: the compiler then knows they do not change while the loop
/// stores into its buffers and keeps their addresses in registers (reached through references
/// of their own, the homogeneous n = 7 lanes ran 45 % slower).
struct LaneSetting<'a> {
    p: &'a Problem,
    gains: LaneGains,
    graph: LaneGraph,
}

impl Setting<F8> for LaneSetting<'_> {
    type Gains = LaneGains;
    type Graph = LaneGraph;
    #[inline(always)]
    fn problem(&self) -> &Problem {
        self.p
    }
    #[inline(always)]
    fn gains(&self) -> &LaneGains {
        &self.gains
    }
    #[inline(always)]
    fn graph(&self) -> &LaneGraph {
        &self.graph
    }
}

/// Scratch buffers of one worker for lane groups, reused across groups.
#[derive(Debug, Clone, Default)]
pub struct LaneWorkspace {
    /// Stops the step loop early (the runs' metrics are then incomplete).
    pub stop: super::StopFlag,
    bufs: Buffers<F8>,
    graph: LaneGraph,
    gains: LaneGains,
}

impl LaneWorkspace {
    pub fn new() -> Self {
        Self::default()
    }

    /// Loads the group; lanes past `ps.len()` repeat the last problem (computed, discarded).
    fn reset<L: Law>(&mut self, ps: &[&Problem], law: &L) {
        let lanes: [&Problem; LANES] = std::array::from_fn(|l| lane_problem(ps, l));
        self.bufs.load(ps, law);
        self.graph.load(&lanes.map(|p| &p.graph));
        self.gains.load(&lanes.map(|p| &p.gains));
    }
}

/// The step loop ([`super::step::step_loop`]) at width [`LANES`] on a group of at most
/// [`LANES`] problems that can share a lane group ([`compatible`]). `None` if the group does
/// not qualify; otherwise one entry per problem, `None` where that lane went non-finite (to
/// be simulated alone: its metrics stop at the first non-finite sample, which lockstep cannot
/// do cheaply; this changes nothing in its result).
pub(crate) fn run_lanes<P: Plant, L: Law, M: Math>(
    ps: &[&Problem],
    plant: P,
    law: L,
    ws: &mut LaneWorkspace,
) -> Option<Vec<Option<RunMetrics>>> {
    if ps.is_empty() || ps.len() > LANES || !ps.iter().all(|q| compatible(ps[0], q)) {
        return None;
    }
    ws.reset(ps, &law);
    let LaneWorkspace {
        stop,
        bufs,
        graph,
        gains,
    } = ws;
    let c = LaneSetting {
        p: ps[0],
        gains: std::mem::take(gains),
        graph: std::mem::take(graph),
    };
    let accs: [Acc; LANES] =
        run_loop::<P, L, M, F8, LANES, _, _>(true, ps, &c, plant, law, bufs, stop, &mut Unobserved);
    (*gains, *graph) = (c.gains, c.graph);
    let mut v_final = vec![0.0; ps[0].n()];
    Some(
        (0..ps.len())
            .map(|l| {
                if accs[l].nonfinite_at.is_some() {
                    return None;
                }
                for (o, vi) in v_final.iter_mut().zip(&bufs.v) {
                    *o = vi.0[l];
                }
                Some(finish(ps[l], &accs[l], &v_final))
            })
            .collect(),
    )
}
