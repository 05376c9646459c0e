//! The effect stage ([`super::effects`]) in lanes: runs with implementation effects stepped
//! [`LANES`] at a time, each lane bit for bit its run alone.
//!
//! Each lane keeps the stage of its run alone, a [`Network`] with its own ring buffers,
//! generators, held messages and actuators, and senses lane by lane exactly as at width one
//! (the same draws in the same order). The law then reads the lanes side by side: the
//! extended columns are `[own n | one per neighbour slot of the group's graph]`
//! ([`LaneGraph`]: agent `i`'s slots are its in-neighbours in each lane's CSR order), lane
//! `l`'s held message of edge `p` in the slot that edge occupies, and [`LaneInbox`] adds a
//! slot's term only in the lanes whose edge has delivered (a select, as a masked slot: the
//! sums are each lane's alone). The actuator is computed lane by lane with the run's own
//! function. Runs in the continuous world do not take lanes: their plant step is scalar
//! (libm, sign changes located one agent at a time), and in lanes it ran slower than alone.

use std::cell::Cell;

use super::effects::{Network, Stage, actuate_one};
use super::lane_graph::{LaneGains, LaneGraph};
use crate::controller::{Setting, Topology};
use crate::problem::Problem;
use crate::real::{F8, LANES, M8, Real};

/// The group's graph as agents with a network read it: slot `q` of agent `i` is entry
/// `n + q` of the extended columns, added in the lanes where it holds a message.
pub(crate) struct LaneInbox<'a> {
    pub graph: LaneGraph,
    pub received: &'a [Cell<M8>],
}

impl Topology<F8> for LaneInbox<'_> {
    type Nb = u32;
    #[inline(always)]
    fn n(&self) -> usize {
        self.graph.n
    }
    #[inline(always)]
    fn in_degree(&self, i: usize) -> F8 {
        self.graph.deg[i]
    }
    #[inline(always)]
    fn at(&self, j: u32, xs: &[F8]) -> F8 {
        xs[j as usize]
    }
    #[inline(always)]
    fn edge_sum(&self, i: usize, mut f: impl FnMut(F8, u32) -> F8) -> F8 {
        let n = self.graph.n;
        let mut s = F8::splat(0.0);
        for q in self.graph.rp[i]..self.graph.rp[i + 1] {
            let m = self.received[q].get();
            s = F8::select(m, s + f(self.graph.w[q], (n + q) as u32), s);
        }
        s
    }
}

/// A group with effects as the law reads it (the gains and graph owned, as in
/// [`super::lanes`]).
pub(crate) struct LaneNetworked<'a> {
    pub p: &'a Problem,
    pub gains: LaneGains,
    pub inbox: LaneInbox<'a>,
}

impl<'a> Setting<F8> for LaneNetworked<'a> {
    type Gains = LaneGains;
    type Graph = LaneInbox<'a>;
    #[inline(always)]
    fn problem(&self) -> &Problem {
        self.p
    }
    #[inline(always)]
    fn gains(&self) -> &LaneGains {
        &self.gains
    }
    #[inline(always)]
    fn graph(&self) -> &LaneInbox<'a> {
        &self.inbox
    }
}

/// The lanes' stages and the extended columns, reused across groups.
#[derive(Debug, Default, Clone)]
pub(crate) struct LaneNetwork {
    nets: Vec<Network>,
    /// Lane `l`'s edge `p` (its CSR order) → its slot in the group's graph.
    slots: Vec<Vec<u32>>,
    xe: Vec<F8>,
    ve: Vec<F8>,
    /// One lane's state.
    xl: Vec<f64>,
    vl: Vec<f64>,
    pub received: Vec<Cell<M8>>,
}

impl LaneNetwork {
    /// Sets the stages up for the lanes' problems (all with effects) on the group's graph.
    pub fn load(&mut self, lanes: &[&Problem; LANES], graph: &LaneGraph) {
        let n = lanes[0].n();
        self.nets.resize_with(LANES, Network::default);
        self.slots.resize_with(LANES, Vec::new);
        for (l, p) in lanes.iter().enumerate() {
            self.nets[l].load(p);
            let rp = p.graph.row_ptr();
            let s = &mut self.slots[l];
            s.clear();
            for i in 0..n {
                s.extend((0..rp[i + 1] - rp[i]).map(|q| (graph.rp[i] + q) as u32));
            }
        }
        let width = n + graph.rp[n];
        let zero = F8::splat(0.0);
        self.xe.clear();
        self.xe.resize(width, zero);
        self.ve.clear();
        self.ve.resize(width, zero);
        self.xl.resize(n, 0.0);
        self.vl.resize(n, 0.0);
        self.received.clear();
        self.received
            .resize(graph.rp[n], Cell::new(M8::splat(false)));
    }
}

/// [`LaneNetwork`] borrowed with the lanes' problems: the stage of the step loop in lanes.
pub(crate) struct LaneRunning<'a> {
    pub net: &'a mut LaneNetwork,
    pub lanes: [&'a Problem; LANES],
    /// The cells the law's [`LaneInbox`] reads (taken out of the [`LaneNetwork`]).
    pub received: &'a [Cell<M8>],
}

impl Stage<F8> for LaneRunning<'_> {
    fn sense<'a>(&'a mut self, k: usize, x: &'a [F8], v: &'a [F8]) -> (&'a [F8], &'a [F8]) {
        let LaneNetwork {
            nets,
            slots,
            xe,
            ve,
            xl,
            vl,
            ..
        } = &mut *self.net;
        let n = xl.len();
        for l in 0..LANES {
            let p = self.lanes[l];
            let e = p.effects.as_ref().expect("a group with effects");
            for i in 0..n {
                xl[i] = x[i].lane(l);
                vl[i] = v[i].lane(l);
            }
            let net = &mut nets[l];
            let cells = std::mem::take(&mut net.received);
            net.sense_run(e, &p.graph, &cells, k, xl, vl);
            for i in 0..n {
                xe[i].set_lane(l, net.xe[i]);
                ve[i].set_lane(l, net.ve[i]);
            }
            for (edge, &q) in slots[l].iter().enumerate() {
                if cells[edge].get() {
                    let q = q as usize;
                    xe[n + q].set_lane(l, net.xe[n + edge]);
                    ve[n + q].set_lane(l, net.ve[n + edge]);
                    let mut m = self.received[q].get();
                    m.set(l, true);
                    self.received[q].set(m);
                }
            }
            net.received = cells;
        }
        (&xe[..], &ve[..])
    }
    fn sensed<'a>(&'a self, _: &'a [F8]) -> &'a [F8] {
        &self.net.xe
    }
    #[inline]
    fn actuate(&mut self, i: usize, u: F8) -> F8 {
        F8(std::array::from_fn(|l| {
            let e = self.lanes[l]
                .effects
                .as_ref()
                .expect("a group with effects");
            actuate_one(e, &mut self.net.nets[l].ua[i], u.lane(l))
        }))
    }
}
