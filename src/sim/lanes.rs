//! Lanes of runs in lockstep: [`LANES`] runs of the same size and law are stepped together, agent by agent, with the state laid out as
//! `[agent][lane]`. Every operation of [`super::run`] is applied to each lane in the same
//! order, so each lane's metrics are bit-for-bit those of the scalar loop (tested in
//! `tests/lanes.rs`); what changes is that the work of one agent is `LANES` independent,
//! identical computations, which the compiler turns into SIMD instructions (AVX-512 or AVX2
//! when the processor has them, chosen at run time; SSE2 otherwise).
//!
//! A group qualifies when its problems agree on the number of agents, the plant, the limits,
//! the law and its math, `gamma_i`, the sampling and the horizon ([`compatible`]); each lane
//! has its own graph ([`LaneGraph`]: every lane adds its own neighbour terms in its own CSR
//! order, the missing ones masked), its own gains ([`LaneGains`]), Lyapunov weights, initial
//! state and uncertainties of any kind per agent (constants and sums of sines as vectors, the
//! sines masked where a lane has fewer terms; switching and adversarial signals evaluated by
//! [`Signal::eval`] lane by lane). Every law qualifies: [`Law`] is written over [`Real`] and
//! reads its gains and graph through [`Setting`], its controller state (such as the filter of
//! Corollary 1) held per lane. A lane whose state goes non-finite is simulated again by the
//! scalar loop (its metrics stop at the first non-finite sample, which lockstep cannot do
//! cheaply); this changes nothing in its result.

use super::signals::Switch;
use super::{Acc, RunMetrics, disagreement_marks, finish, lyapunov};
use crate::controller::law::Law;
use crate::controller::{GainsOf, Setting, Topology};
use crate::fastmath::{Math, REANCHOR};
use crate::graph::Digraph;
use crate::plant::Plant;
use crate::problem::{Gains, Problem};
use crate::real::{F8, M8, Real};
use crate::uncertainty::Signal;

pub use crate::real::LANES;

type L8 = [f64; LANES];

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
/// ([`compatible`]), the lanes' gains and graphs.
struct LaneSetting<'a> {
    p: &'a Problem,
    gains: &'a LaneGains,
    graph: &'a LaneGraph,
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
        self.gains
    }
    #[inline(always)]
    fn graph(&self) -> &LaneGraph {
        self.graph
    }
}

/// A sinusoidal term of one agent across the lanes; `mask[l]` when lane `l`'s signal for
/// that agent is a sum of sines with that many terms.
#[derive(Debug, Clone)]
struct Term {
    agent: usize,
    mask: M8,
    amp: F8,
    w: L8,
    phase: L8,
    s: F8,
    c: F8,
    cw: F8,
    sw: F8,
}

/// The adversarial signals `level sgn(v - centre)` of one agent across the lanes (`mask[l]`
/// where lane `l`'s signal is one), evaluated as [`Signal::eval`] does: `level` where
/// `v - centre > 0`, `-level` where `< 0`, `0` otherwise (a NaN too).
#[derive(Debug, Clone)]
struct Outward {
    agent: usize,
    mask: M8,
    level: F8,
    centre: F8,
}

/// The switching signals of one agent across the lanes (`mask` where lane `l`'s signal is
/// one): their levels as a vector, refreshed only at a sample that reaches `next`, the
/// earliest next switching time of the lanes. Each lane's level is that of its cursor
/// ([`Switch`], `cursors[range]`: the level [`Signal::eval`] picks).
#[derive(Debug, Clone)]
struct LaneSwitches {
    agent: usize,
    mask: M8,
    level: F8,
    next: f64,
    range: std::ops::Range<usize>,
}

/// [`super::signals::Bank`] across lanes: the constant part of every agent of every lane, term
/// `j` of agent `i` of every lane side by side (masked in the lanes that have no such term),
/// the adversarial signals as vectors, the switching signals lane by lane (the same level as
/// [`Signal::eval`] picks), and any other signal by [`Signal::eval`] itself.
#[derive(Debug, Clone, Default)]
struct LaneBank {
    base: Vec<F8>,
    terms: Vec<Term>,
    outward: Vec<Outward>,
    switches: Vec<LaneSwitches>,
    /// `(lane, cursor)` of every switching signal, agent by agent.
    cursors: Vec<(usize, Switch)>,
    dynamic: Vec<(usize, usize)>,
}

impl LaneBank {
    /// Compiles one of `b` or `tau` of every lane.
    fn load(&mut self, lanes: &[&[Signal]; LANES], h: f64) {
        let n = lanes[0].len();
        self.base.clear();
        self.base.resize(n, F8::default());
        self.terms.clear();
        self.outward.clear();
        self.switches.clear();
        self.cursors.clear();
        self.dynamic.clear();
        for i in 0..n {
            let first_cursor = self.cursors.len();
            let mut most = 0;
            let mut outward: Option<Outward> = None;
            for l in 0..LANES {
                match &lanes[l][i] {
                    Signal::Constant(c) => self.base[i].0[l] = *c,
                    Signal::Sines { offset, terms } => {
                        self.base[i].0[l] = *offset;
                        most = most.max(terms.len());
                    }
                    Signal::Outward { level, centre } => {
                        let o = outward.get_or_insert(Outward {
                            agent: i,
                            mask: M8::splat(false),
                            level: F8::splat(0.0),
                            centre: F8::splat(0.0),
                        });
                        o.mask.set(l, true);
                        o.level.0[l] = *level;
                        o.centre.0[l] = *centre;
                    }
                    sig @ Signal::Switching { .. } if Switch::new(i, sig).is_some() => {
                        self.cursors
                            .push((l, Switch::new(i, sig).expect("checked")));
                    }
                    _ => self.dynamic.push((i, l)),
                }
            }
            self.outward.extend(outward);
            let range = first_cursor..self.cursors.len();
            if !range.is_empty() {
                let mut set = LaneSwitches {
                    agent: i,
                    mask: M8::splat(false),
                    level: F8::splat(0.0),
                    next: f64::INFINITY,
                    range: range.clone(),
                };
                for (l, c) in &self.cursors[range] {
                    set.mask.set(*l, true);
                    set.level.0[*l] = c.level;
                    set.next = set.next.min(c.next);
                }
                self.switches.push(set);
            }
            for j in 0..most {
                let mut term = Term {
                    agent: i,
                    mask: M8::splat(false),
                    amp: F8::splat(0.0),
                    w: [0.0; LANES],
                    phase: [0.0; LANES],
                    s: F8::splat(0.0),
                    c: F8::splat(0.0),
                    cw: F8::splat(1.0),
                    sw: F8::splat(0.0),
                };
                for l in 0..LANES {
                    if let Signal::Sines { terms, .. } = &lanes[l][i]
                        && let Some(&(amp, w, phase)) = terms.get(j)
                    {
                        term.mask.set(l, true);
                        term.amp.0[l] = amp;
                        term.w[l] = w;
                        term.phase[l] = phase;
                        (term.cw.0[l], term.sw.0[l]) = ((w * h).cos(), (w * h).sin());
                    }
                }
                self.terms.push(term);
            }
        }
    }

    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn fill(
        &mut self,
        fast: bool,
        signals: &[&[Signal]; LANES],
        k: usize,
        t: f64,
        v: &[F8],
        out: &mut [F8],
    ) {
        out.copy_from_slice(&self.base);
        if fast {
            if k.is_multiple_of(REANCHOR) {
                for term in self.terms.iter_mut() {
                    for l in 0..LANES {
                        let arg = term.w[l] * t + term.phase[l];
                        (term.s.0[l], term.c.0[l]) = (arg.sin(), arg.cos());
                    }
                }
            }
            // Whole-lane values (loaded before anything is stored), so that each line is one
            // SIMD operation; a masked lane keeps its value.
            for term in self.terms.iter_mut() {
                let (s, c, cw, sw) = (term.s, term.c, term.cw, term.sw);
                let o = &mut out[term.agent];
                *o = F8::select(term.mask, *o + term.amp * s, *o);
                (term.s, term.c) = (s * cw + c * sw, c * cw - s * sw);
            }
        } else {
            for term in &self.terms {
                let o = &mut out[term.agent].0;
                for l in 0..LANES {
                    if term.mask.get(l) {
                        o[l] += term.amp.0[l] * (term.w[l] * t + term.phase[l]).sin();
                    }
                }
            }
        }
        let zero = F8::splat(0.0);
        for o in &self.outward {
            let d = v[o.agent] - o.centre;
            let value = F8::select(d.gt(zero), o.level, F8::select(d.lt(zero), -o.level, zero));
            out[o.agent] = F8::select(o.mask, value, out[o.agent]);
        }
        for set in self.switches.iter_mut() {
            let i = set.agent;
            if set.next <= t {
                set.next = f64::INFINITY;
                for (l, c) in &mut self.cursors[set.range.clone()] {
                    set.level.0[*l] = c.at_time(&signals[*l][i], t);
                    set.next = set.next.min(c.next);
                }
            }
            out[i] = F8::select(set.mask, set.level, out[i]);
        }
        for &(i, l) in &self.dynamic {
            out[i].0[l] = signals[l][i].eval(t, v[i].0[l]);
        }
    }
}

/// Scratch buffers of one worker for lane groups, reused across groups.
#[derive(Debug, Clone, Default)]
pub struct LaneWorkspace {
    /// Stops the step loop early (the runs' metrics are then incomplete).
    pub stop: super::StopFlag,
    x: Vec<F8>,
    v: Vec<F8>,
    next_x: Vec<F8>,
    eta: Vec<F8>,
    u: Vec<F8>,
    e: Vec<F8>,
    u_prev: Vec<F8>,
    aux: Vec<F8>,
    b: Vec<F8>,
    tau: Vec<F8>,
    /// The Lyapunov weights of every lane (when tracked).
    ly_w: Vec<F8>,
    b_bank: LaneBank,
    tau_bank: LaneBank,
    graph: LaneGraph,
    gains: LaneGains,
}

impl LaneWorkspace {
    pub fn new() -> Self {
        Self::default()
    }

    /// Loads the group; lanes past `ps.len()` repeat the last problem (computed, discarded).
    fn reset<L: Law>(&mut self, ps: &[&Problem], law: &L) {
        let n = ps[0].n();
        let lanes: [&Problem; LANES] = std::array::from_fn(|l| ps[l.min(ps.len() - 1)]);
        let column = |of: fn(&Problem) -> &[f64]| {
            (0..n).map(move |i| F8(std::array::from_fn(|l| of(lanes[l])[i])))
        };
        self.x.clear();
        self.x.extend(column(|p| &p.x0));
        self.v.clear();
        self.v.extend(column(|p| &p.v0));
        self.ly_w.clear();
        if ps[0].lyapunov.is_some() {
            self.ly_w.extend(column(|p| {
                p.lyapunov.as_deref().expect("tracked in every lane")
            }));
        }
        for buf in [
            &mut self.next_x,
            &mut self.eta,
            &mut self.u,
            &mut self.e,
            &mut self.u_prev,
            &mut self.aux,
            &mut self.b,
            &mut self.tau,
        ] {
            buf.clear();
            buf.resize(n, F8::default());
        }
        let mut aux = vec![0.0; n];
        for l in 0..LANES {
            law.init_aux(lanes[l], &mut aux);
            for (a, &v) in self.aux.iter_mut().zip(&aux) {
                a.0[l] = v;
            }
        }
        let h = ps[0].h;
        self.b_bank.load(&lanes.map(|p| &p.b[..]), h);
        self.tau_bank.load(&lanes.map(|p| &p.tau[..]), h);
        self.graph.load(&lanes.map(|p| &p.graph));
        self.gains.load(&lanes.map(|p| &p.gains));
    }
}

/// The step loop of [`super::run`] on a group of at most [`LANES`] problems that can share a
/// lane group ([`compatible`]). `None` if the group does not qualify; otherwise one entry per problem, `None` where that lane went non-finite (to be
/// simulated by the scalar loop).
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
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the processor has the features the function is compiled for.
            return Some(unsafe { lanes_avx512::<P, L, M>(ps, plant, law, ws) });
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: as above.
            return Some(unsafe { lanes_avx2::<P, L, M>(ps, plant, law, ws) });
        }
    }
    Some(lanes_body::<P, L, M>(ps, plant, law, ws))
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn lanes_avx512<P: Plant, L: Law, M: Math>(
    ps: &[&Problem],
    plant: P,
    law: L,
    ws: &mut LaneWorkspace,
) -> Vec<Option<RunMetrics>> {
    lanes_body::<P, L, M>(ps, plant, law, ws)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn lanes_avx2<P: Plant, L: Law, M: Math>(
    ps: &[&Problem],
    plant: P,
    law: L,
    ws: &mut LaneWorkspace,
) -> Vec<Option<RunMetrics>> {
    lanes_body::<P, L, M>(ps, plant, law, ws)
}

#[inline(always)]
fn lanes_body<P: Plant, L: Law, M: Math>(
    ps: &[&Problem],
    plant: P,
    law: L,
    ws: &mut LaneWorkspace,
) -> Vec<Option<RunMetrics>> {
    let p = ps[0];
    let n = p.n();
    let (h, hh) = (p.h, 0.5 * p.h * p.h);
    let eps = p.consensus_tol;
    let band = p.derived.sliding_band;
    let lyap = p.lyapunov.is_some();
    let signals_b: [&[Signal]; LANES] = std::array::from_fn(|l| &ps[l.min(ps.len() - 1)].b[..]);
    let signals_tau: [&[Signal]; LANES] = std::array::from_fn(|l| &ps[l.min(ps.len() - 1)].tau[..]);
    let c = LaneSetting {
        p,
        gains: &ws.gains,
        graph: &ws.graph,
    };

    // Per-lane accumulators, exactly those of the scalar loop (`-1` = `None` for indices).
    let mut last_bad = [-1i64; LANES];
    let mut last_out = [-1i64; LANES];
    let mut nonfinite_at = [-1i64; LANES];
    let mut v_lo = [f64::INFINITY; LANES];
    let mut v_hi = [f64::NEG_INFINITY; LANES];
    let mut u_peak = [0.0f64; LANES];
    let mut tv = [0.0f64; LANES];
    let mut energy = [0.0f64; LANES];
    let mut switches = [0u64; LANES];
    let mut d_last = [0.0f64; LANES];
    let mut ly = [lyapunov::Tracker::default(); LANES];
    // The disagreement metrics by the scalar loop's own code (`Acc::disagreement`), per lane.
    let mut dis = [Acc::new(); LANES];
    let marks = disagreement_marks(p.steps);
    let mut alive = ps.len();
    let mut k = 0usize;

    loop {
        // State sample k.
        let mut xmin = [f64::INFINITY; LANES];
        let mut xmax = [f64::NEG_INFINITY; LANES];
        // `x - x` is `+0` for a finite `x` and NaN otherwise: the sum is 0 in a lane whose
        // state is finite, NaN in one that is not (float operations that stay in vectors).
        let mut nonfinite = [0.0f64; LANES];
        for (xi, vi) in ws.x[..n].iter().zip(&ws.v[..n]) {
            let (xi, vi) = (&xi.0, &vi.0);
            for l in 0..LANES {
                nonfinite[l] += (xi[l] - xi[l]) + (vi[l] - vi[l]);
                xmin[l] = xmin[l].min(xi[l]);
                xmax[l] = xmax[l].max(xi[l]);
                v_lo[l] = v_lo[l].min(vi[l]);
                v_hi[l] = v_hi[l].max(vi[l]);
            }
        }
        for l in 0..ps.len() {
            if nonfinite[l] != 0.0 && nonfinite_at[l] < 0 {
                nonfinite_at[l] = k as i64;
                alive -= 1;
            }
        }
        if alive == 0 {
            break;
        }
        for l in 0..LANES {
            d_last[l] = xmax[l] - xmin[l];
            if d_last[l] > eps {
                last_bad[l] = k as i64;
            }
            dis[l].d_last = d_last[l];
            dis[l].disagreement(k, &marks);
        }
        if k == p.steps {
            break;
        }
        if k.is_multiple_of(super::STOP_EVERY) && ws.stop.requested() {
            break;
        }

        // Control sample k.
        law.neighbour_sums::<M, F8>(&c, &ws.x[..n], &ws.v[..n], &mut ws.eta[..n]);
        law.gather_aux::<M, F8>(&c, &ws.x[..n], &ws.v[..n], &mut ws.aux[..n]);
        let t = k as f64 * h;
        // The control, and V in agent order in the same loop: the tanh of the reference and
        // the ln cosh of V share their exp when both are computed here.
        let mut pending = F8::splat(0.0);
        if lyap {
            let w = &ws.ly_w[..n];
            for i in 0..n {
                let lc;
                (ws.u[i], ws.e[i], lc) =
                    law.control_ln_cosh::<M>(&c, i, ws.eta[i], ws.x[i], ws.v[i], ws.aux[i]);
                pending = pending + lc * w[i];
            }
        } else {
            for i in 0..n {
                (ws.u[i], ws.e[i], _) =
                    law.control::<M, F8>(&c, i, ws.eta[i], ws.x[i], ws.v[i], ws.aux[i]);
            }
        }
        ws.b_bank
            .fill(M::FAST, &signals_b, k, t, &ws.v[..n], &mut ws.b[..n]);
        ws.tau_bank
            .fill(M::FAST, &signals_tau, k, t, &ws.v[..n], &mut ws.tau[..n]);
        let first = k == 0;
        let mut out = [false; LANES];
        for i in 0..n {
            let (u, e) = (ws.u[i], ws.e[i]);
            let up = if first { u } else { ws.u_prev[i] };
            for l in 0..LANES {
                let (ui, up) = (u.0[l], up.0[l]);
                out[l] |= e.0[l].abs() > band;
                u_peak[l] = u_peak[l].max(ui.abs());
                tv[l] += (ui - up).abs();
                switches[l] += (ui * up < 0.0) as u64;
                energy[l] += ui * ui;
            }
            ws.u_prev[i] = u;
            (ws.next_x[i], ws.v[i]) =
                plant.step_lanes(i, ws.x[i], ws.v[i], u, ws.b[i], ws.tau[i], h, hh);
        }
        for l in 0..LANES {
            if out[l] {
                last_out[l] = k as i64;
            }
        }
        if lyap {
            for l in 0..ps.len() {
                ly[l].sample(pending.0[l], out[l]);
            }
        }
        // The controller state advances with x_k, before the new positions are swapped in.
        law.advance::<M, F8>(&c, &ws.x[..n], &mut ws.aux[..n]);
        std::mem::swap(&mut ws.x, &mut ws.next_x);
        k += 1;
    }

    let opt = |k: i64| (k >= 0).then_some(k as usize);
    let mut v_final = vec![0.0; n];
    (0..ps.len())
        .map(|l| {
            if nonfinite_at[l] >= 0 {
                return None;
            }
            let acc = Acc {
                steps_done: k,
                nonfinite_at: None,
                last_bad: opt(last_bad[l]),
                last_out: opt(last_out[l]),
                d_last: d_last[l],
                v_lo: v_lo[l],
                v_hi: v_hi[l],
                u_peak: u_peak[l],
                tv: tv[l],
                energy: energy[l],
                switches: switches[l],
                ly: ly[l],
                ..dis[l]
            };
            for (o, vi) in v_final.iter_mut().zip(&ws.v) {
                *o = vi.0[l];
            }
            Some(finish(ps[l], &acc, &v_final))
        })
        .collect()
}
