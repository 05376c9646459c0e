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
//! sampling and horizon); the lanes' graphs and gains are in [`super::lane_graph`]. Lyapunov
//! weights, initial states and uncertainties of any kind per agent are per lane in the loop's
//! buffers and signal bank. Every law qualifies: [`Law`] is written over [`Real`] and reads its
//! gains and graph through [`Setting`], its controller state (such as the filter of
//! Corollary 1) held per lane. A lane whose state goes non-finite is simulated again alone.

use super::lane_effects::{LaneInbox, LaneNetwork, LaneNetworked, LaneRunning};
pub use super::lane_graph::{LaneGains, LaneGraph};
use super::step::{Buffers, Isa, Unobserved, Vector, lane_problem, vector_available};
use super::{Acc, RunMetrics, finish};
use crate::controller::Setting;
use crate::controller::law::Law;
use crate::fastmath::Math;
use crate::fastmath::MathMode;
use crate::plant::Plant;
use crate::problem::Problem;
use crate::real::F8;

pub use crate::real::LANES;

/// Whether `a` and `b` can share a group with everything but the initial state, the
/// uncertainty realisation and the name equal (one graph: whole-vector neighbour loads).
pub fn shares_structure(a: &Problem, b: &Problem) -> bool {
    a.graph == b.graph
        && a.gains == b.gains
        && a.lyapunov.is_some() == b.lyapunov.is_some()
        && a.plant == b.plant
        && compatible(a, b)
}

/// Whether `a` and `b` can be stepped in one lane group: the same number of agents, plant
/// kind (the arms' `phi_i`, `g_i` may differ: `plant::LaneArms`), limits, law (reference, switching, math mode, `gamma_i`), sampling period, horizon,
/// tolerance, Lyapunov tracking, and effects or none (in the held world). Graphs, the other gains, the Lyapunov
/// weights, initial states, uncertainties (of any kind, per agent) and the implementation
/// effects ([`super::lane_effects`]) may differ from lane to lane.
pub fn compatible(a: &Problem, b: &Problem) -> bool {
    eligible(a)
        && eligible(b)
        && a.n() == b.n()
        && std::mem::discriminant(&a.plant) == std::mem::discriminant(&b.plant)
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
        && a.effects.is_some() == b.effects.is_some()
        && !continuous(a)
        && !continuous(b)
}

/// Whether `p` can run in lanes at all: fast math (an exact run's libm calls go lane by lane
/// anyway, and it runs alone), on a processor where the lanes' copies of the step loop run
/// ([`vector_available`]: AVX2 on x86-64).
pub fn eligible(p: &Problem) -> bool {
    p.math == MathMode::Fast
        && vector_available()
        && !matches!(p.plant, crate::problem::PlantParams::External(_))
}

/// Whether `p` runs in the continuous world (alone: see [`super::lane_effects`]).
fn continuous(p: &Problem) -> bool {
    p.effects
        .as_ref()
        .is_some_and(|e| e.spec.world == crate::spec::World::Continuous)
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
    net: LaneNetwork,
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
/// [`LANES`] problems that can share a lane group ([`compatible`]), with or without
/// implementation effects, compiled for AVX2 ([`Vector`]). `None` if the group does
/// not qualify; otherwise one entry per problem, `None` where that lane went non-finite (to
/// be simulated alone: its metrics stop at the first non-finite sample, which lockstep cannot
/// do cheaply; this changes nothing in its result).
pub(crate) fn run_lanes<P: Plant, L: Law, M: Math>(
    ps: &[&Problem],
    plant: P,
    law: L,
    ws: &mut LaneWorkspace,
) -> Option<Vec<Option<RunMetrics>>> {
    if ps.first()?.effects.is_none() {
        return run_lanes_ideal::<P, L, M>(ps, plant, law, ws);
    }
    if ps.len() > LANES || !ps.iter().all(|q| compatible(ps[0], q)) {
        return None;
    }
    ws.reset(ps, &law);
    let LaneWorkspace {
        stop,
        bufs,
        graph,
        gains,
        net,
    } = ws;
    let lanes: [&Problem; LANES] = std::array::from_fn(|l| lane_problem(ps, l));
    net.load(&lanes, graph);
    let received = std::mem::take(&mut net.received);
    let c = LaneNetworked {
        p: ps[0],
        gains: std::mem::take(gains),
        inbox: LaneInbox {
            graph: std::mem::take(graph),
            received: &received,
        },
    };
    let mut stage = LaneRunning {
        net,
        lanes,
        received: &received,
    };
    let accs = Vector::run::<P, L, M, F8, LANES, _, _, _>(
        true,
        ps,
        &c,
        plant,
        law,
        bufs,
        stop,
        &mut Unobserved,
        &mut stage,
    );
    (*gains, *graph) = (c.gains, c.inbox.graph);
    net.received = received;
    Some(metrics(ps, &accs, bufs))
}

/// [`run_lanes`] for a group without implementation effects: the only stage this compiles.
pub(crate) fn run_lanes_ideal<P: Plant, L: Law, M: Math>(
    ps: &[&Problem],
    plant: P,
    law: L,
    ws: &mut LaneWorkspace,
) -> Option<Vec<Option<RunMetrics>>> {
    if ps.is_empty()
        || ps.len() > LANES
        || ps[0].effects.is_some()
        || !ps.iter().all(|q| compatible(ps[0], q))
    {
        return None;
    }
    ws.reset(ps, &law);
    let LaneWorkspace {
        stop,
        bufs,
        graph,
        gains,
        ..
    } = ws;
    let c = LaneSetting {
        p: ps[0],
        gains: std::mem::take(gains),
        graph: std::mem::take(graph),
    };
    let accs = Vector::run::<P, L, M, F8, LANES, _, _, _>(
        true,
        ps,
        &c,
        plant,
        law,
        bufs,
        stop,
        &mut Unobserved,
        &mut super::effects::Ideal,
    );
    (*gains, *graph) = (c.gains, c.graph);
    Some(metrics(ps, &accs, bufs))
}

/// Each lane's metrics, `None` where the lane went non-finite.
fn metrics(ps: &[&Problem], accs: &Acc<F8>, bufs: &Buffers<F8>) -> Vec<Option<RunMetrics>> {
    let mut v_final = vec![0.0; ps[0].n()];
    (0..ps.len())
        .map(|l| {
            let acc = accs.lane(l);
            if acc.nonfinite_at[0].is_some() {
                return None;
            }
            for (o, vi) in v_final.iter_mut().zip(&bufs.v) {
                *o = vi.0[l];
            }
            Some(finish(ps[l], &acc, &v_final))
        })
        .collect()
}
