//! The one step loop: one run (`T = f64`, a lane of one) or [`crate::real::LANES`] runs in
//! lockstep (`T = F8`), the same code at either width. Per sample: the state sample's checks
//! and disagreement metrics, the law's neighbour sums and every agent's control, the
//! uncertainty banks, the Lyapunov terms if tracked, then one ordered pass for the metrics
//! and the plant step (sums in agent order: the same bytes on any machine and thread count).
//! Each lane's accumulators are those of its run alone, so a lane's metrics are bit-for-bit
//! those of the run at width one.
//!
//! What differs with the width is only how a few things are computed, never what:
//! finiteness (a `bool` per run at width one; at width eight `x - x` summed per lane, float
//! operations that stay in vectors), and the Lyapunov sum (at width one `ln cosh` into a
//! buffer then summed in agent order, so the control loop has no reduction and vectorises
//! across agents; at width eight in the control loop, sharing the `exp` of the reference's
//! tanh).

use super::StopFlag;
use super::acc::{Acc, ControlAgent, Marks, StateAgent, StateSample, disagreement_marks};
use super::effects::Stage;
use super::signals::Bank;
use super::trace::Trace;
use crate::controller::law::Law;
use crate::controller::{GainsOf, Setting};
use crate::fastmath::Math;
use crate::plant::Plant;
use crate::problem::Problem;
use crate::real::Real;
use crate::uncertainty::Signal;

/// The buffers of the step loop at one width, reused across runs (nothing is allocated per
/// step), laid out `[agent]` of `T` (one run, or `[agent][lane]`).
#[derive(Debug, Clone)]
pub(crate) struct Buffers<T: Real> {
    pub x: Vec<T>,
    pub v: Vec<T>,
    next_x: Vec<T>,
    eta: Vec<T>,
    u: Vec<T>,
    e: Vec<T>,
    r: Vec<T>,
    u_prev: Vec<T>,
    aux: Vec<T>,
    b: Vec<T>,
    tau: Vec<T>,
    /// `ln cosh(k_i eta_i / m)` of the sample (width one, when tracked).
    lc: Vec<T>,
    /// The Lyapunov weights (when tracked).
    ly_w: Vec<T>,
    /// One lane's auxiliary state, as `Law::init_aux` writes it.
    aux0: Vec<f64>,
    b_bank: Bank<T>,
    tau_bank: Bank<T>,
}

impl<T: Real> Default for Buffers<T> {
    fn default() -> Self {
        Self {
            x: Vec::new(),
            v: Vec::new(),
            next_x: Vec::new(),
            eta: Vec::new(),
            u: Vec::new(),
            e: Vec::new(),
            r: Vec::new(),
            u_prev: Vec::new(),
            aux: Vec::new(),
            b: Vec::new(),
            tau: Vec::new(),
            lc: Vec::new(),
            ly_w: Vec::new(),
            aux0: Vec::new(),
            b_bank: Bank::default(),
            tau_bank: Bank::default(),
        }
    }
}

/// The problem of each lane: `ps[l]`, lanes past `ps.len()` repeating the last (computed,
/// discarded).
#[inline(always)]
pub(crate) fn lane_problem<'a>(ps: &[&'a Problem], l: usize) -> &'a Problem {
    ps[l.min(ps.len() - 1)]
}

impl<T: Real> Buffers<T> {
    /// Loads the initial state, auxiliary state, Lyapunov weights and uncertainties of the
    /// lanes' problems (`1..=T::WIDTH` of them).
    pub fn load<L: Law>(&mut self, ps: &[&Problem], law: &L) {
        let n = ps[0].n();
        let column = |buf: &mut Vec<T>, of: &dyn Fn(&Problem) -> &[f64]| {
            buf.clear();
            buf.extend((0..n).map(|i| T::from_lanes(|l| of(lane_problem(ps, l))[i])));
        };
        column(&mut self.x, &|p| &p.x0);
        column(&mut self.v, &|p| &p.v0);
        self.ly_w.clear();
        if ps[0].lyapunov.is_some() {
            column(&mut self.ly_w, &|p| {
                p.lyapunov.as_deref().expect("tracked in every lane")
            });
        }
        let zero = T::splat(0.0);
        for buf in [
            &mut self.next_x,
            &mut self.eta,
            &mut self.u,
            &mut self.e,
            &mut self.r,
            &mut self.u_prev,
            &mut self.aux,
            &mut self.b,
            &mut self.tau,
            &mut self.lc,
        ] {
            buf.clear();
            buf.resize(n, zero);
        }
        self.aux0.clear();
        self.aux0.resize(n, 0.0);
        for l in 0..T::WIDTH {
            law.init_aux(lane_problem(ps, l), &mut self.aux0);
            for (a, &v) in self.aux.iter_mut().zip(&self.aux0) {
                a.set_lane(l, v);
            }
        }
        let h = ps[0].h;
        let lanes = |of: fn(&Problem) -> &[Signal]| -> Vec<&[Signal]> {
            (0..T::WIDTH).map(|l| of(lane_problem(ps, l))).collect()
        };
        self.b_bank.load(&lanes(|p| &p.b), h);
        self.tau_bank.load(&lanes(|p| &p.tau), h);
    }
}

/// What the step loop shows an observer at every control sample (the trace of one run).
pub(crate) trait Observer<T> {
    /// Whether the observer wants `r` (otherwise it is not stored: less traffic).
    fn active(&self) -> bool;
    #[allow(clippy::too_many_arguments)]
    fn observe(&mut self, k: usize, t: f64, x: &[T], v: &[T], u: &[T], e: &[T], r: &[T]);
}

/// No observer (lanes, and runs without a trace).
pub(crate) struct Unobserved;

impl<T> Observer<T> for Unobserved {
    #[inline(always)]
    fn active(&self) -> bool {
        false
    }
    #[inline(always)]
    fn observe(&mut self, _: usize, _: f64, _: &[T], _: &[T], _: &[T], _: &[T], _: &[T]) {}
}

/// A run's trace, fed every control sample and keeping every `stride`-th.
pub(crate) struct Traced<'a> {
    pub trace: &'a mut Trace,
    pub stride: usize,
}

impl Observer<f64> for Option<Traced<'_>> {
    #[inline(always)]
    fn active(&self) -> bool {
        self.is_some()
    }
    #[inline(always)]
    fn observe(&mut self, k: usize, t: f64, x: &[f64], v: &[f64], u: &[f64], e: &[f64], r: &[f64]) {
        if let Some(Traced { trace, stride }) = self {
            trace.observe(x, v, u, e, r);
            if k.is_multiple_of(*stride) {
                for i in 0..x.len() {
                    trace.push(t, i, x[i], v[i], u[i], e[i], r[i]);
                }
            }
        }
    }
}

/// The step loop over the lanes' problems `ps` (`1..=W` of them, `W = T::WIDTH`), with the
/// law reading its gains and graph through `c`, from the state `bufs` was loaded with.
/// Returns the lanes' accumulators (lanes past `ps.len()` are discarded); a lane whose state
/// went non-finite has `nonfinite_at` set, its other accumulators valid up to that sample
/// only when it is the only lane (`W = 1`: the loop stops there; in lanes the others go on
/// and that lane is simulated again alone). Each piece it calls is inlined into it
/// (`#[inline(always)]`: a piece left out of line would lose the copy's target features).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn step_loop<P, L, M, T, const W: usize, S, O, E>(
    ps: &[&Problem],
    c: &S,
    plant: P,
    law: L,
    bufs: &mut Buffers<T>,
    stop: &StopFlag,
    obs: &mut O,
    fx: &mut E,
) -> Acc<T>
where
    P: Plant,
    L: Law,
    M: Math,
    T: Real,
    S: Setting<T>,
    O: Observer<T>,
    E: Stage<T>,
{
    debug_assert_eq!(T::WIDTH, W);
    let p = ps[0];
    let n = p.n();
    p.gains.check_len(n);
    let h = p.h;
    let lyap = p.lyapunov.is_some();
    let signals_b: [&[Signal]; W] = std::array::from_fn(|l| &lane_problem(ps, l).b[..]);
    let signals_tau: [&[Signal]; W] = std::array::from_fn(|l| &lane_problem(ps, l).tau[..]);
    let Buffers {
        x,
        v,
        next_x,
        eta,
        u,
        e,
        r,
        u_prev,
        aux,
        b,
        tau,
        lc,
        ly_w,
        b_bank,
        tau_bank,
        ..
    } = bufs;

    // The accumulators (`sim::acc`): whole values of `T` over agents and samples, the
    // indices and the disagreement and Lyapunov records per lane.
    let mut acc = Acc::<T>::new();
    let marks = disagreement_marks(p.steps);
    let mut alive = ps.len();
    let mut k = 0usize;

    loop {
        // State sample k.
        if !state_sample(
            &mut acc,
            k,
            &x[..n],
            &v[..n],
            ps.len(),
            &mut alive,
            p,
            &marks,
        ) {
            break;
        }
        if k == p.steps {
            break;
        }
        if k.is_multiple_of(super::STOP_EVERY) && stop.requested() {
            break;
        }

        // Control sample k. First every agent's control, then the uncertainty, then metrics
        // and the plant in agent order.
        // What the law reads: the state, or with effects the measured state and the
        // neighbours' held messages (`super::effects`).
        let (xm, vm) = fx.sense(k, &x[..n], &v[..n]);
        law.neighbour_sums::<M, T>(c, xm, vm, &mut eta[..n]);
        law.gather_aux::<M, T>(c, xm, vm, &mut aux[..n]);
        let t = k as f64 * h;
        let columns = (&xm[..n], &vm[..n], &eta[..n], &aux[..n]);
        let outs = (&mut u[..n], &mut e[..n], &mut r[..n]);
        let mut pending = control_pass::<M, T, L, S>(
            &law,
            c,
            n,
            lyap && W > 1,
            obs.active(),
            columns,
            &ly_w[..],
            outs,
        );
        b_bank.fill(M::FAST, &signals_b, k, t, &v[..n], &mut b[..n]);
        tau_bank.fill(M::FAST, &signals_tau, k, t, &v[..n], &mut tau[..n]);
        if lyap && W == 1 {
            pending = lyapunov_sum::<M, T, S>(c, n, &mut lc[..], &eta[..], &ly_w[..]);
        }
        obs.observe(k, t, &x[..n], &v[..n], &u[..n], &e[..n], &r[..n]);
        let state = (&x[..n], &mut v[..n], &mut next_x[..n]);
        let inputs = (&u[..n], &e[..n], &b[..n], &tau[..n], &mut u_prev[..n]);
        metrics_and_plant(&mut acc, fx, &plant, p, k, t, n, state, inputs);
        if lyap {
            acc.lyapunov(pending, ps.len());
        }
        law.advance::<M, T>(c, fx.sensed(&x[..n]), &mut aux[..n]);
        std::mem::swap(x, next_x);
        k += 1;
    }
    acc.steps_done = k;
    acc
}

/// State sample `k` (`x`, `v` of `n` agents): its finiteness, the `state` accumulators, and
/// for a sample with a live lane `D_k`, the `sample` accumulators and the disagreement
/// metrics. Whether the loop goes on (some lane is still finite).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
// `x - x` is the finiteness test of the lanes (see the module).
#[allow(clippy::eq_op)]
fn state_sample<T: Real>(
    acc: &mut Acc<T>,
    k: usize,
    x: &[T],
    v: &[T],
    lanes: usize,
    alive: &mut usize,
    p: &Problem,
    marks: &Marks,
) -> bool {
    let wide = T::WIDTH > 1;
    let mut xmin = T::splat(f64::INFINITY);
    let mut xmax = T::splat(f64::NEG_INFINITY);
    let mut finite = true;
    // `x - x` is `+0` for a finite `x` and NaN otherwise (used in lanes, see the module).
    let mut nonfinite = T::splat(0.0);
    acc.begin_state();
    for (i, (&xi, &vi)) in x.iter().zip(v).enumerate() {
        if !wide {
            finite &= xi.lane(0).is_finite() & vi.lane(0).is_finite();
        } else {
            nonfinite = nonfinite + ((xi - xi) + (vi - vi));
        }
        xmin = xmin.min(xi);
        xmax = xmax.max(xi);
        acc.state(StateAgent { k, i, x: xi, v: vi });
    }
    for l in 0..lanes {
        let bad = if !wide {
            !finite
        } else {
            nonfinite.lane(l) != 0.0
        };
        if bad && acc.nonfinite_at[l].is_none() {
            acc.nonfinite_at[l] = Some(k);
            *alive -= 1;
        }
    }
    if *alive == 0 {
        return false;
    }
    let d = xmax - xmin;
    let eps = T::splat(p.consensus_tol);
    acc.sample(StateSample { k, d, eps });
    for l in 0..T::WIDTH {
        acc.dis[l].sample(k, d.lane(l), marks);
    }
    true
}

/// Every agent's `u_i, e_i` (and `r_i` when `record_r`: traces only) from the columns the
/// law reads (`x, v`, the neighbour sums, the auxiliary state), with no reduction so that it
/// vectorises across agents; with `lyap_lanes` (the Lyapunov function tracked in lanes),
/// also `sum_i w_i ln cosh(k_i eta_i / m)`, sharing the reference's `exp`, returned (else 0).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
#[allow(clippy::type_complexity)]
fn control_pass<M: Math, T: Real, L: Law, S: Setting<T>>(
    law: &L,
    c: &S,
    n: usize,
    lyap_lanes: bool,
    record_r: bool,
    (x, v, s, a): (&[T], &[T], &[T], &[T]),
    ly_w: &[T],
    (u, e, r): (&mut [T], &mut [T], &mut [T]),
) -> T {
    let mut pending = T::splat(0.0);
    let (x, v, s, a) = (&x[..n], &v[..n], &s[..n], &a[..n]);
    let (u, e, r) = (&mut u[..n], &mut e[..n], &mut r[..n]);
    if lyap_lanes {
        let w = &ly_w[..n];
        for i in 0..n {
            let lc;
            (u[i], e[i], lc) = law.control_ln_cosh::<M, T>(c, i, s[i], x[i], v[i], a[i]);
            pending = pending + lc * w[i];
        }
    } else if record_r {
        for i in 0..n {
            (u[i], e[i], r[i]) = law.control::<M, T>(c, i, s[i], x[i], v[i], a[i]);
        }
    } else {
        // `r` is recorded only in traces: not stored.
        for i in 0..n {
            (u[i], e[i], _) = law.control::<M, T>(c, i, s[i], x[i], v[i], a[i]);
        }
    }
    pending
}

/// The Lyapunov sum at width one: `ln cosh(k_i eta_i)` into a buffer (vectorises across
/// agents), then the weighted sum in agent order.
#[inline(always)]
fn lyapunov_sum<M: Math, T: Real, S: Setting<T>>(
    c: &S,
    n: usize,
    lc: &mut [T],
    eta: &[T],
    ly_w: &[T],
) -> T {
    let (lc, s, g) = (&mut lc[..n], &eta[..n], c.gains());
    for i in 0..n {
        lc[i] = M::ln_cosh(g.kap(i) * s[i]);
    }
    ly_w[..n]
        .iter()
        .zip(lc.iter())
        .fold(T::splat(0.0), |acc, (&w, &l)| acc + w * l)
}

/// Control sample `k` at time `t`, in agent order: each agent's `control` accumulators, then
/// its input through the effect stage and its plant step (the new positions into `next_x`,
/// swapped in after the controller state has advanced: the controller read `x_k`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
#[allow(clippy::type_complexity)]
fn metrics_and_plant<P: Plant, T: Real, E: Stage<T>>(
    acc: &mut Acc<T>,
    fx: &mut E,
    plant: &P,
    p: &Problem,
    k: usize,
    t: f64,
    n: usize,
    (x, v, next_x): (&[T], &mut [T], &mut [T]),
    (u, e, b, tau, u_prev): (&[T], &[T], &[T], &[T], &mut [T]),
) {
    let (h, hh) = (p.h, 0.5 * p.h * p.h);
    let first = k == 0;
    let (band, u_max) = (T::splat(p.derived.sliding_band), T::splat(p.limits.u_max));
    let (xs, vs, us, es) = (&x[..n], &mut v[..n], &u[..n], &e[..n]);
    let (bs, taus, ups, nxs) = (&b[..n], &tau[..n], &mut u_prev[..n], &mut next_x[..n]);
    acc.begin_control();
    for i in 0..n {
        let (ui, ei) = (us[i], es[i]);
        let up = if first { ui } else { ups[i] };
        let (x, v) = (xs[i], vs[i]);
        acc.control(ControlAgent {
            k,
            i,
            x,
            v,
            u: ui,
            u_prev: up,
            e: ei,
            band,
            u_max,
        });
        ups[i] = ui;
        let applied = fx.actuate(i, ui);
        (nxs[i], vs[i]) = fx.plant_step(plant, i, t, x, v, applied, bs[i], taus[i], h, hh);
    }
    acc.end_control(k);
}

/// Whether [`Vector`] copies of the step loop can run here: AVX2 and FMA on x86-64 (the
/// loop forms no fused multiply-add; FMA is only enabled beside AVX2), always elsewhere.
pub fn vector_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        true
    }
}

/// The instruction set a copy of [`step_loop`] is compiled for. Each copy is compiled for
/// one: [`Baseline`] (no target features: the general copies, and every processor) or
/// [`Vector`] (AVX2, chosen by the caller only where [`vector_available`]; with the cargo
/// feature `avx512`, AVX-512 too, chosen at run time). No fused multiply-add is formed, so
/// every copy gives the same bits.
pub(crate) trait Isa {
    #[allow(clippy::too_many_arguments)]
    fn run<P, L, M, T, const W: usize, S, O, E>(
        wide: bool,
        ps: &[&Problem],
        c: &S,
        plant: P,
        law: L,
        bufs: &mut Buffers<T>,
        stop: &StopFlag,
        obs: &mut O,
        fx: &mut E,
    ) -> Acc<T>
    where
        P: Plant,
        L: Law,
        M: Math,
        T: Real,
        S: Setting<T>,
        O: Observer<T>,
        E: Stage<T>;
}

/// [`step_loop`] as the crate is compiled (SSE2 on x86-64).
pub(crate) struct Baseline;

/// [`step_loop`] compiled for AVX2 (and, with the cargo feature `avx512`, for AVX-512 when
/// `wide`: lanes, or a run of a few dozen agents or more, and the processor has it).
pub(crate) struct Vector;

impl Isa for Baseline {
    #[inline(always)]
    fn run<P, L, M, T, const W: usize, S, O, E>(
        _wide: bool,
        ps: &[&Problem],
        c: &S,
        plant: P,
        law: L,
        bufs: &mut Buffers<T>,
        stop: &StopFlag,
        obs: &mut O,
        fx: &mut E,
    ) -> Acc<T>
    where
        P: Plant,
        L: Law,
        M: Math,
        T: Real,
        S: Setting<T>,
        O: Observer<T>,
        E: Stage<T>,
    {
        loop_baseline::<P, L, M, T, W, S, O, E>(ps, c, plant, law, bufs, stop, obs, fx)
    }
}

/// [`step_loop`] for the baseline instruction set, as a function of its own: each compiled
/// copy of the loop is one symbol `loop_baseline`, `loop_avx2` or `loop_avx512` (what
/// `cli/tests/build_budget.rs` counts in the binary).
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn loop_baseline<P, L, M, T, const W: usize, S, O, E>(
    ps: &[&Problem],
    c: &S,
    plant: P,
    law: L,
    bufs: &mut Buffers<T>,
    stop: &StopFlag,
    obs: &mut O,
    fx: &mut E,
) -> Acc<T>
where
    P: Plant,
    L: Law,
    M: Math,
    T: Real,
    S: Setting<T>,
    O: Observer<T>,
    E: Stage<T>,
{
    step_loop::<P, L, M, T, W, S, O, E>(ps, c, plant, law, bufs, stop, obs, fx)
}

impl Isa for Vector {
    #[inline(always)]
    fn run<P, L, M, T, const W: usize, S, O, E>(
        wide: bool,
        ps: &[&Problem],
        c: &S,
        plant: P,
        law: L,
        bufs: &mut Buffers<T>,
        stop: &StopFlag,
        obs: &mut O,
        fx: &mut E,
    ) -> Acc<T>
    where
        P: Plant,
        L: Law,
        M: Math,
        T: Real,
        S: Setting<T>,
        O: Observer<T>,
        E: Stage<T>,
    {
        let _ = wide;
        #[cfg(target_arch = "x86_64")]
        {
            #[cfg(feature = "avx512")]
            if wide && std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the processor has the features the function is compiled for.
                return unsafe {
                    loop_avx512::<P, L, M, T, W, S, O, E>(ps, c, plant, law, bufs, stop, obs, fx)
                };
            }
            assert!(
                vector_available(),
                "a Vector copy of the step loop chosen without AVX2"
            );
            // SAFETY: the processor has the features the function is compiled for (asserted).
            unsafe { loop_avx2::<P, L, M, T, W, S, O, E>(ps, c, plant, law, bufs, stop, obs, fx) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        loop_baseline::<P, L, M, T, W, S, O, E>(ps, c, plant, law, bufs, stop, obs, fx)
    }
}

#[cfg(all(target_arch = "x86_64", feature = "avx512"))]
#[target_feature(enable = "avx512f,avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn loop_avx512<P, L, M, T, const W: usize, S, O, E>(
    ps: &[&Problem],
    c: &S,
    plant: P,
    law: L,
    bufs: &mut Buffers<T>,
    stop: &StopFlag,
    obs: &mut O,
    fx: &mut E,
) -> Acc<T>
where
    P: Plant,
    L: Law,
    M: Math,
    T: Real,
    S: Setting<T>,
    O: Observer<T>,
    E: Stage<T>,
{
    step_loop::<P, L, M, T, W, S, O, E>(ps, c, plant, law, bufs, stop, obs, fx)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn loop_avx2<P, L, M, T, const W: usize, S, O, E>(
    ps: &[&Problem],
    c: &S,
    plant: P,
    law: L,
    bufs: &mut Buffers<T>,
    stop: &StopFlag,
    obs: &mut O,
    fx: &mut E,
) -> Acc<T>
where
    P: Plant,
    L: Law,
    M: Math,
    T: Real,
    S: Setting<T>,
    O: Observer<T>,
    E: Stage<T>,
{
    step_loop::<P, L, M, T, W, S, O, E>(ps, c, plant, law, bufs, stop, obs, fx)
}
