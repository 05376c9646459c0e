//! The effect stage of the step loop: what lies between the paper's ideal loop and a digital
//! network of agents (`docs/effects.md`). At each control sample, before the law:
//!
//! 1. every agent measures its own position and velocity, with noise (then the `measure`
//!    step of the per-agent effects of [`crate::effects`]);
//! 2. it sends its measured position, quantised, and velocity to its out-neighbours: each
//!    agent's messages go into a ring buffer of its last `max delay + 1` samples (before
//!    `t = 0`, every slot holds the message of sample 0);
//! 3. on each edge `j -> i` the message of `d_ij` samples ago arrives unless lost; agent `i`
//!    adds noise to the position it receives and holds it until the next arrival. An edge
//!    that has delivered nothing yet adds nothing to agent `i`'s sums.
//!
//! The law then reads the measured own values and the held messages, through the same
//! `Law` methods as the ideal loop: the state columns it is handed are extended by one entry
//! per edge, `[own values of the n agents | held message of each edge, in CSR order]`, and
//! the graph it reads ([`Inbox`]) names in-neighbour `j` of agent `i` by the edge's entry.
//! After the law, the actuator (the per-agent effects of [`crate::effects`], one file each:
//! the lag, then the rate limit) turns the computed input into the one the plant receives;
//! the metrics of `u` are those of the computed input. The effects of the network (steps 2
//! and 3) and the continuous world are written here, in [`Network`] and [`Running`].
//!
//! Each agent draws its noise and its incoming edges' losses (i.i.d., or a Gilbert–Elliott
//! channel per edge whose state is run-time data of the [`Network`], not a type of the loop)
//! from its own ChaCha8 generator
//! (the run's effect stream at word `(i + 1) 2^48`), in a fixed order per sample, so a run is
//! the same for any threads and shards. With every level at zero the stage hands the law
//! exactly the ideal loop's values, and the run is the ideal run bit for bit
//! (`tests/effects.rs`).

use std::cell::Cell;

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::controller::{Setting, Topology};
use crate::graph::Digraph;
use crate::plant::Plant;
use crate::problem::{Effects, Gains, Problem};
use crate::real::Real;
use crate::spec::{NoiseKind, QuantSpec};
use crate::uncertainty::Signal;

/// What the step loop asks of the effects between the state and the law, and between the law
/// and the plant.
pub(crate) trait Stage<T: Real> {
    /// The columns the law reads at sample `k` (positions, velocities), from the state.
    fn sense<'a>(&'a mut self, k: usize, x: &'a [T], v: &'a [T]) -> (&'a [T], &'a [T]);
    /// The positions of the last [`Stage::sense`] (for the controller state's update).
    fn sensed<'a>(&'a self, x: &'a [T]) -> &'a [T];
    /// The input the plant receives when the law computed `u` for agent `i`.
    fn actuate(&mut self, i: usize, u: T) -> T;
    /// Agent `i`'s plant over the step from sample time `t` with the applied input `u`, and
    /// `b`, `tau` the uncertainty at the sample: held over the step unless the stage's world
    /// is continuous.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn plant_step<P: Plant>(
        &self,
        plant: &P,
        i: usize,
        t: f64,
        x: T,
        v: T,
        u: T,
        b: T,
        tau: T,
        h: f64,
        hh: f64,
    ) -> (T, T) {
        let _ = t;
        plant.step(i, x, v, u, b, tau, h, hh)
    }
}

/// The paper's loop: the law reads the state, the plant receives the computed input.
pub(crate) struct Ideal;

impl<T: Real> Stage<T> for Ideal {
    #[inline(always)]
    fn sense<'a>(&'a mut self, _: usize, x: &'a [T], v: &'a [T]) -> (&'a [T], &'a [T]) {
        (x, v)
    }
    #[inline(always)]
    fn sensed<'a>(&'a self, x: &'a [T]) -> &'a [T] {
        x
    }
    #[inline(always)]
    fn actuate(&mut self, _: usize, u: T) -> T {
        u
    }
}

/// The graph as an agent with a network reads it: in-neighbour `j` of agent `i` on edge `p`
/// (CSR slot) is entry `n + p` of the extended columns; an edge without a message yet is
/// skipped.
pub(crate) struct Inbox<'a> {
    g: &'a Digraph,
    received: &'a [Cell<bool>],
}

impl Topology<f64> for Inbox<'_> {
    type Nb = usize;
    #[inline(always)]
    fn n(&self) -> usize {
        self.g.n()
    }
    #[inline(always)]
    fn in_degree(&self, i: usize) -> f64 {
        self.g.in_degree(i)
    }
    #[inline(always)]
    fn at(&self, j: usize, xs: &[f64]) -> f64 {
        xs[j]
    }
    #[inline(always)]
    fn edge_sum(&self, i: usize, mut f: impl FnMut(f64, usize) -> f64) -> f64 {
        let (rp, w, n) = (self.g.row_ptr(), self.g.weights(), self.g.n());
        let mut s = 0.0;
        for p in rp[i]..rp[i + 1] {
            if self.received[p].get() {
                s += f(w[p], n + p);
            }
        }
        s
    }
}

/// A run with effects as the law reads it: its problem and gains, and the [`Inbox`] graph.
pub(crate) struct Networked<'a> {
    pub p: &'a Problem,
    pub inbox: Inbox<'a>,
}

impl<'a> Setting<f64> for Networked<'a> {
    type Gains = Gains;
    type Graph = Inbox<'a>;
    #[inline(always)]
    fn problem(&self) -> &Problem {
        self.p
    }
    #[inline(always)]
    fn gains(&self) -> &Gains {
        &self.p.gains
    }
    #[inline(always)]
    fn graph(&self) -> &Inbox<'a> {
        &self.inbox
    }
}

impl<'a> Networked<'a> {
    pub fn new(p: &'a Problem, received: &'a [Cell<bool>]) -> Self {
        Self {
            p,
            inbox: Inbox {
                g: &p.graph,
                received,
            },
        }
    }
}

/// `q round(x / q)`, or the nearest level `±ratio^j` in logarithmic scale (0 at 0).
#[inline]
pub fn quantise(q: &QuantSpec, x: f64) -> f64 {
    match *q {
        QuantSpec::Uniform { step } => step * (x / step).round(),
        QuantSpec::Logarithmic { ratio } => {
            if x == 0.0 || !x.is_finite() {
                x
            } else {
                let j = (x.abs().ln() / ratio.ln()).round();
                ratio.powf(j).copysign(x)
            }
        }
    }
}

/// One noise draw of level `a` (a standard deviation or a half-width); no draw at level 0.
#[inline]
fn noise(kind: NoiseKind, a: f64, rng: &mut ChaCha8Rng) -> f64 {
    if a == 0.0 {
        return 0.0;
    }
    match kind {
        NoiseKind::Gaussian => {
            let z: f64 = StandardNormal.sample(rng);
            z * a
        }
        NoiseKind::Uniform => (rng.random::<f64>() * 2.0 - 1.0) * a,
    }
}

/// The effect stage of one run: its buffers and generators, reused across runs.
#[derive(Debug, Default, Clone)]
pub(crate) struct Network {
    n: usize,
    /// `[own n | one per edge]`.
    pub(super) xe: Vec<f64>,
    pub(super) ve: Vec<f64>,
    /// `depth x n` messages: slot `k mod depth` holds sample `k`'s.
    hist_x: Vec<f64>,
    hist_v: Vec<f64>,
    depth: usize,
    rngs: Vec<ChaCha8Rng>,
    /// The applied input of each agent.
    pub(super) ua: Vec<f64>,
    pub received: Vec<Cell<bool>>,
    /// The Gilbert–Elliott state of each edge (true: bad), in CSR order; empty without one.
    bad: Vec<bool>,
}

/// [`Network`] borrowed with the run's effects and graph: the stage of the step loop.
pub(crate) struct Running<'a> {
    pub net: &'a mut Network,
    pub e: &'a Effects,
    pub g: &'a Digraph,
    /// The cells the law's [`Inbox`] reads (taken out of the [`Network`] for the run).
    pub received: &'a [Cell<bool>],
    /// The run's `b` and `tau` (read by the plant in the continuous world).
    pub b: &'a [Signal],
    pub tau: &'a [Signal],
    pub continuous: bool,
}

impl Network {
    /// Sets the stage up for `p` (which has effects): nothing received, the actuators at 0.
    pub fn load(&mut self, p: &Problem) {
        let e = p.effects.as_ref().expect("a run with effects");
        let (n, m) = (p.n(), p.graph.cols32().len());
        self.n = n;
        self.depth = e.max_delay() as usize + 1;
        self.xe.clear();
        self.xe.resize(n + m, 0.0);
        self.ve.clear();
        self.ve.resize(n + m, 0.0);
        self.hist_x.clear();
        self.hist_x.resize(self.depth * n, 0.0);
        self.hist_v.clear();
        self.hist_v.resize(self.depth * n, 0.0);
        self.rngs.clear();
        let (seed, stream) = (e.spec.seed, e.spec.stream);
        self.rngs.extend(
            (0..n).map(|i| crate::scenario::effect_stream(seed, stream, (i as u128 + 1) << 48)),
        );
        self.ua.clear();
        self.ua.resize(n, 0.0);
        self.received.clear();
        self.received.resize(m, Cell::new(false));
        self.bad.clear();
        if e.burst.is_some() {
            self.bad.resize(m, false);
        }
    }
}

impl Network {
    /// Steps 1 to 3 of the module at sample `k` from the state `(x, v)` of one run: the
    /// measured own values and the held messages into `xe`, `ve`, the edges that have
    /// delivered into `received`.
    pub(super) fn sense_run(
        &mut self,
        e: &Effects,
        g: &Digraph,
        received: &[Cell<bool>],
        k: usize,
        x: &[f64],
        v: &[f64],
    ) {
        let Network {
            n,
            xe,
            ve,
            hist_x,
            hist_v,
            depth,
            rngs,
            bad,
            ..
        } = self;
        let (n, depth) = (*n, *depth);
        // 1. Own measurements.
        for i in 0..n {
            let (mut xm, mut vm) = (x[i], v[i]);
            if let Some((kind, [sx, sv, _])) = e.noise {
                xm += noise(kind, sx, &mut rngs[i]);
                vm += noise(kind, sv, &mut rngs[i]);
            }
            (xm, vm) = e.agent.measure(xm, vm);
            xe[i] = xm;
            ve[i] = vm;
        }
        // 2. Messages sent at sample k (at k = 0 also every slot before it).
        let slots = if k == 0 {
            0..depth
        } else {
            k % depth..k % depth + 1
        };
        for s in slots {
            for j in 0..n {
                hist_x[s * n + j] = match &e.quantiser {
                    Some(q) => quantise(q, xe[j]),
                    None => xe[j],
                };
                hist_v[s * n + j] = ve[j];
            }
        }
        // 3. Arrivals, agent by agent in CSR order.
        let (rp, cols) = (g.row_ptr(), g.cols32());
        for i in 0..n {
            for p in rp[i]..rp[i + 1] {
                let lost = match &e.burst {
                    None => e.p_loss > 0.0 && rngs[i].random::<f64>() < e.p_loss,
                    Some(ge) => {
                        // The edge's state moves (at sample 0: drawn from the stationary
                        // law), then the message is lost with the state's probability.
                        let u = rngs[i].random::<f64>();
                        let b = if k == 0 {
                            u < ge.pi_bad()
                        } else if bad[p] {
                            u >= ge.p_bad_good
                        } else {
                            u < ge.p_good_bad
                        };
                        bad[p] = b;
                        let l = if b { ge.loss_bad } else { ge.loss_good };
                        l > 0.0 && rngs[i].random::<f64>() < l
                    }
                };
                if lost {
                    continue;
                }
                let s = (k + depth - e.delays[p] as usize) % depth;
                let j = cols[p] as usize;
                let mut xr = hist_x[s * n + j];
                if let Some((kind, [_, _, sr])) = e.noise {
                    xr += noise(kind, sr, &mut rngs[i]);
                }
                xe[n + p] = xr;
                ve[n + p] = hist_v[s * n + j];
                received[p].set(true);
            }
        }
    }
}

/// The actuator of one agent: the per-agent effects of the list (`crate::effects`: the
/// actuator's dynamics such as the lag, then its limits such as the rate limit), from the
/// applied input `ua` (updated).
#[inline]
pub(super) fn actuate_one(e: &Effects, ua: &mut f64, u: f64) -> f64 {
    let applied = e.agent.actuate(*ua, u);
    *ua = applied;
    applied
}

impl Stage<f64> for Running<'_> {
    fn sense<'a>(&'a mut self, k: usize, x: &'a [f64], v: &'a [f64]) -> (&'a [f64], &'a [f64]) {
        self.net.sense_run(self.e, self.g, self.received, k, x, v);
        (&self.net.xe[..], &self.net.ve[..])
    }
    fn sensed<'a>(&'a self, _: &'a [f64]) -> &'a [f64] {
        &self.net.xe
    }
    #[inline]
    fn actuate(&mut self, i: usize, u: f64) -> f64 {
        actuate_one(self.e, &mut self.net.ua[i], u)
    }
    #[inline]
    fn plant_step<P: Plant>(
        &self,
        plant: &P,
        i: usize,
        t: f64,
        x: f64,
        v: f64,
        u: f64,
        b: f64,
        tau: f64,
        h: f64,
        hh: f64,
    ) -> (f64, f64) {
        if self.continuous {
            plant.step_world(i, x, v, u, &self.b[i], &self.tau[i], t, h)
        } else {
            plant.step(i, x, v, u, b, tau, h, hh)
        }
    }
}
