//! The sampled-data closed loop: at `t_k = k h` the controller reads the state, computes `u_k`
//! (held until `t_{k+1}`) and advances its own state by forward Euler; the plant advances
//! under the held input with `b_i(t_k)`, `tau_i(t_k)` held over the step.
//!
//! [`simulate`] is a pure function of the [`Problem`]: the variant is turned into concrete
//! types once per run (`match` → [`run`]), and [`step::step_loop`], the one step loop for a
//! run alone and for eight runs in lanes ([`simulate_lanes`]), allocates nothing and reads
//! agent state as columns and in-neighbours as CSR.

mod acc;
pub mod effects;
pub mod external;
mod lane_effects;
mod lane_graph;
pub mod lanes;
pub mod lyapunov;
pub mod metrics;
pub mod signals;
pub mod step;
pub mod trace;

pub use acc::Measured;
pub use metrics::{Outcome, RunMetrics, render};
pub use trace::Trace;

use crate::controller::baseline::{self, WithLaw};
use crate::controller::law::{Law, PaperLaw};
use crate::controller::reference::{self, Reference, WithReference};
use crate::controller::switching::{self, Switching, WithSwitching};
use crate::fastmath::{Exact, Fast, FastGamma15, Math, MathMode};
use crate::plant::{AnyPlant, DoubleIntegrator, LaneArms, Manipulator, Plant};
use crate::problem::{PlantParams, Problem};
use crate::real::LANES;
use crate::spec::{ExternalLaw, ExternalPlant, World};
use acc::Acc;
pub(crate) use acc::disagreement_marks;
use step::Isa;

/// How often (in steps) the step loops look at the [`StopFlag`]: often enough that a run of
/// any size stops within a fraction of a second, rarely enough to cost nothing.
pub const STOP_EVERY: usize = 4096;

/// A flag that asks the step loops to stop, looked at every [`STOP_EVERY`] steps (Ctrl-C
/// during a sweep). A run that stopped has incomplete metrics: the engine writes no batch
/// that holds one, and `--resume` simulates it again.
#[derive(Debug, Clone, Default)]
pub struct StopFlag(Option<std::sync::Arc<std::sync::atomic::AtomicBool>>);

impl StopFlag {
    pub fn new(flag: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>) -> Self {
        Self(flag)
    }
    /// Whether a stop was asked for.
    #[inline]
    pub fn requested(&self) -> bool {
        self.0
            .as_ref()
            .is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed))
    }
}

/// Scratch buffers of one worker, reused across runs (no allocation per step).
#[derive(Debug, Default, Clone)]
pub struct Workspace {
    /// Stops the step loop early (the run's metrics are then incomplete).
    pub stop: StopFlag,
    bufs: step::Buffers<f64>,
    /// The effect stage's buffers (runs with effects).
    net: effects::Network,
}

impl Workspace {
    pub fn new() -> Self {
        Self::default()
    }
    /// Positions after the last simulated sample.
    pub fn x(&self) -> &[f64] {
        &self.bufs.x
    }
    /// Velocities after the last simulated sample.
    pub fn v(&self) -> &[f64] {
        &self.bufs.v
    }
}

/// Simulates `p` and returns its metrics; with `trace`, also records the decimated time series.
///
/// ```
/// use consensus_mc_core::{scenario, sim};
/// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../sweeps/scenarios/thm1_symmetric.json");
/// let text = std::fs::read_to_string(path).unwrap();
/// let sc = scenario::parse(&text, "thm1_symmetric.json".as_ref()).unwrap();
/// let p = scenario::validate(&sc).unwrap();
/// let m = sim::simulate(&p, &mut sim::Workspace::new(), None);
/// assert!(m.peak_abs_u <= p.limits.u_max);
/// ```
pub fn simulate(p: &Problem, ws: &mut Workspace, trace: Option<&mut Trace>) -> RunMetrics {
    dispatch(p, Scalar { ws, trace })
}

/// [`simulate`] in the general copy of the step loop, whether or not the problem
/// [`takes_fast_copy`]: the same bits as [`simulate`] (`tests/lanes.rs` compares the two on
/// every law), for tests and for timing the copies against each other.
pub fn simulate_general(p: &Problem, ws: &mut Workspace, trace: Option<&mut Trace>) -> RunMetrics {
    dispatch_in(p, Scalar { ws, trace }, false)
}

/// Simulates a group of problems that can share lanes ([`lanes::compatible`]: same size and
/// law; graphs, gains and uncertainties may differ) in lockstep, bit-for-bit as [`simulate`] would one by one. `None` if the group does not
/// qualify for lanes; a `None` entry where a lane went non-finite (simulate that one alone).
pub fn simulate_lanes(
    ps: &[&Problem],
    ws: &mut lanes::LaneWorkspace,
) -> Option<Vec<Option<RunMetrics>>> {
    let first = ps.first()?;
    if !lanes::eligible(first) {
        return None;
    }
    if let PlantParams::Manipulator { .. } = &first.plant
        && ps.iter().any(|q| q.plant != first.plant)
    {
        // Arms that differ from lane to lane: each agent's `phi_i`, `g_i` per lane (a lane
        // past the group's runs repeats the last one, as the step loop's lanes do).
        let mut phi = Vec::with_capacity(first.n() * LANES);
        let mut g = Vec::with_capacity(first.n() * LANES);
        for i in 0..first.n() {
            for l in 0..LANES {
                let PlantParams::Manipulator { phi: pl, g: gl } = &step::lane_problem(ps, l).plant
                else {
                    return None;
                };
                phi.push(*pl.get(i)?);
                g.push(*gl.get(i)?);
            }
        }
        let arms = AnyPlant::Arms(LaneArms {
            phi: &phi,
            g: &g,
            width: LANES,
        });
        return dispatch(
            first,
            Lanes {
                ps,
                ws,
                arms: Some(arms),
            },
        );
    }
    dispatch(first, Lanes { ps, ws, arms: None })
}

/// Which copy of the step loop a run takes. The loop is compiled per law; beyond the law,
/// only two copies of each:
/// - the **fast** copy, for the common run: the double integrator, fast math with every
///   `gamma_i = 1.5`, no implementation effects, on a processor with AVX2
///   ([`step::vector_available`]); every type static ([`DoubleIntegrator`], [`FastGamma15`],
///   [`effects::Ideal`]) and compiled for AVX2 ([`step::Vector`]);
/// - the **general** copies, for every other run: the plant chosen at run time
///   ([`AnyPlant`]), the paper's switching term too ([`switching::AnySwitching`]), one copy
///   per math mode and effect stage; alone compiled for the baseline instruction set
///   ([`step::Baseline`]), in lanes for AVX2 (without AVX2, lanes are not used:
///   [`lanes::eligible`]).
///
/// Each copy performs the same operations on a run, so the same bits (`tests/golden.rs`).
pub fn takes_fast_copy(p: &Problem) -> bool {
    p.plant == PlantParams::DoubleIntegrator
        && p.math == MathMode::Fast
        && p.gains.gamma.iter().all(|&g| g == 1.5)
        && p.effects.is_none()
        && step::vector_available()
}

/// A step loop over a concrete law, in its fast or its general copies (see
/// [`takes_fast_copy`]): what [`dispatch`] calls once the problem's law has been turned into
/// a type.
pub(crate) trait Kernel {
    type Out;
    /// The fast copy: the double integrator, [`FastGamma15`], no effects, [`step::Vector`].
    fn fast<L: Law>(self, p: &Problem, law: L) -> Self::Out;
    /// The general copies.
    fn general<L: Law>(self, p: &Problem, law: L) -> Self::Out;
    /// A registered law: its copies, compiled in the program that registered it
    /// ([`external`]).
    fn external(self, p: &Problem, law: &ExternalLaw, fast: bool) -> Self::Out;
    /// A registered plant (alone only: [`lanes::eligible`]), with any built-in law: its
    /// copies, compiled in the program that registered it ([`external`]).
    fn external_plant(self, p: &Problem, plant: &ExternalPlant) -> Self::Out;
}

/// The fast copy if `fast`, else the general copies.
#[inline(always)]
pub(crate) fn either<K: Kernel, L: Law>(k: K, p: &Problem, law: L, fast: bool) -> K::Out {
    if fast {
        k.fast(p, law)
    } else {
        k.general(p, law)
    }
}

pub(crate) struct Scalar<'a, 'b> {
    pub(crate) ws: &'a mut Workspace,
    pub(crate) trace: Option<&'b mut Trace>,
}

impl Kernel for Scalar<'_, '_> {
    type Out = RunMetrics;
    fn fast<L: Law>(self, p: &Problem, law: L) -> RunMetrics {
        alone_ideal::<_, L, FastGamma15, step::Vector>(
            p,
            DoubleIntegrator,
            law,
            self.ws,
            self.trace,
        )
    }
    fn general<L: Law>(self, p: &Problem, law: L) -> RunMetrics {
        let plant = any_plant(p);
        match p.math {
            MathMode::Fast => run::<_, L, Fast>(p, plant, law, self.ws, self.trace),
            MathMode::Exact => run::<_, L, Exact>(p, plant, law, self.ws, self.trace),
        }
    }
    fn external(self, p: &Problem, law: &ExternalLaw, fast: bool) -> RunMetrics {
        external::runner(law).alone(p, law.values(), self.ws, self.trace, fast)
    }
    fn external_plant(self, p: &Problem, plant: &ExternalPlant) -> RunMetrics {
        external::plant_runner(plant).alone(p, plant.values(), self.ws, self.trace)
    }
}

pub(crate) struct Lanes<'a, 'b, 'c> {
    pub(crate) ps: &'a [&'b Problem],
    pub(crate) ws: &'a mut lanes::LaneWorkspace,
    /// The arms of a group whose arms differ from lane to lane.
    pub(crate) arms: Option<AnyPlant<'c>>,
}

impl Kernel for Lanes<'_, '_, '_> {
    type Out = Option<Vec<Option<RunMetrics>>>;
    fn fast<L: Law>(self, _: &Problem, law: L) -> Self::Out {
        lanes::run_lanes_ideal::<_, L, FastGamma15>(self.ps, DoubleIntegrator, law, self.ws)
    }
    fn general<L: Law>(self, p: &Problem, law: L) -> Self::Out {
        let plant = self.arms.unwrap_or_else(|| any_plant(p));
        // `lanes::eligible`: fast math.
        lanes::run_lanes::<_, L, Fast>(self.ps, plant, law, self.ws)
    }
    fn external(self, _: &Problem, law: &ExternalLaw, fast: bool) -> Self::Out {
        external::runner(law).lanes(self.ps, law.values(), self.ws, self.arms, fast)
    }
    /// Not eligible for lanes ([`lanes::eligible`]): the group does not qualify.
    fn external_plant(self, _: &Problem, _: &ExternalPlant) -> Self::Out {
        None
    }
}

/// The run's plant as the general copies take it.
fn any_plant(p: &Problem) -> AnyPlant<'_> {
    match &p.plant {
        PlantParams::DoubleIntegrator => AnyPlant::DoubleIntegrator,
        PlantParams::Manipulator { phi, g } => AnyPlant::Manipulator(Manipulator { phi, g }),
        PlantParams::External(_) => {
            unreachable!("a registered plant runs through its own runner (dispatch_in)")
        }
    }
}

fn dispatch<K: Kernel>(p: &Problem, k: K) -> K::Out {
    dispatch_in(p, k, takes_fast_copy(p))
}

fn dispatch_in<K: Kernel>(p: &Problem, k: K, fast: bool) -> K::Out {
    if let PlantParams::External(plant) = &p.plant {
        return k.external_plant(p, plant);
    }
    baseline::with(&p.law, &p.limits, OfLaw { p, k, fast })
}

/// The law chosen: the paper's on to its reference, a baseline on to its copy.
struct OfLaw<'a, K> {
    p: &'a Problem,
    k: K,
    fast: bool,
}

impl<K: Kernel> WithLaw for OfLaw<'_, K> {
    type Out = K::Out;
    fn paper(self) -> K::Out {
        let OfLaw { p, k, fast } = self;
        reference::with(p.reference, OfReference { p, k, fast })
    }
    fn baseline<L: Law>(self, law: L) -> K::Out {
        either(self.k, self.p, law, self.fast)
    }
    fn external(self, law: ExternalLaw) -> K::Out {
        self.k.external(self.p, &law, self.fast)
    }
}

/// The paper's law with the reference chosen, on to the switching term: static in the fast
/// copy, chosen at run time in the general ones.
struct OfReference<'a, K> {
    p: &'a Problem,
    k: K,
    fast: bool,
}

impl<K: Kernel> WithReference for OfReference<'_, K> {
    type Out = K::Out;
    fn call<R: Reference>(self, reference: R) -> K::Out {
        let OfReference { p, k, fast } = self;
        if fast {
            switching::with(
                &p.switching,
                p.h,
                p.limits.b_min,
                OfSwitching { p, reference, k },
            )
        } else {
            let switching = switching::any(&p.switching, p.h, p.limits.b_min);
            k.general(
                p,
                PaperLaw {
                    reference,
                    switching,
                },
            )
        }
    }
}

/// The paper's law with the reference and switching term chosen, in its fast copy.
struct OfSwitching<'a, R, K> {
    p: &'a Problem,
    reference: R,
    k: K,
}

impl<R: Reference, K: Kernel> WithSwitching for OfSwitching<'_, R, K> {
    type Out = K::Out;
    fn call<S: Switching>(self, switching: S) -> K::Out {
        let OfSwitching { p, reference, k } = self;
        k.fast(
            p,
            PaperLaw {
                reference,
                switching,
            },
        )
    }
}

/// One run of a law on a plant and math mode, with or without implementation effects: the
/// step loop ([`step::step_loop`]) at width one, compiled for the baseline instruction set
/// ([`step::Baseline`]), with the run's trace if asked for. The general copy of a law ([`simulate`]
/// takes it for every run that [`takes_fast_copy`] does not), and the entry point for a law
/// of one's own.
pub fn run<P: Plant, L: Law, M: Math>(
    p: &Problem,
    plant: P,
    law: L,
    ws: &mut Workspace,
    trace: Option<&mut Trace>,
) -> RunMetrics {
    match &p.effects {
        None => alone_ideal::<P, L, M, step::Baseline>(p, plant, law, ws, trace),
        Some(e) => {
            ws.bufs.load(&[p], &law);
            let mut obs = observer(p, trace);
            ws.net.load(p);
            let received = std::mem::take(&mut ws.net.received);
            let c = effects::Networked::new(p, &received);
            let mut stage = effects::Running {
                net: &mut ws.net,
                e,
                g: &p.graph,
                received: &received,
                b: &p.b,
                tau: &p.tau,
                continuous: e.spec.world == World::Continuous,
            };
            let acc = step::Baseline::run::<P, L, M, f64, 1, _, _, _>(
                p.n() >= 64,
                &[p],
                &c,
                plant,
                law,
                &mut ws.bufs,
                &ws.stop,
                &mut obs,
                &mut stage,
            );
            ws.net.received = received;
            finish(p, &acc, &ws.bufs.v)
        }
    }
}

/// The run's trace observer, if a trace is asked for.
fn observer<'a>(p: &Problem, trace: Option<&'a mut Trace>) -> Option<step::Traced<'a>> {
    trace.map(|trace| step::Traced {
        stride: trace.stride_for(p.steps),
        trace,
    })
}

/// One run without implementation effects, in the copy of the step loop compiled for `I`.
fn alone_ideal<P: Plant, L: Law, M: Math, I: step::Isa>(
    p: &Problem,
    plant: P,
    law: L,
    ws: &mut Workspace,
    trace: Option<&mut Trace>,
) -> RunMetrics {
    debug_assert!(p.effects.is_none());
    ws.bufs.load(&[p], &law);
    let mut obs = observer(p, trace);
    let acc = I::run::<P, L, M, f64, 1, _, _, _>(
        p.n() >= 64,
        &[p],
        p,
        plant,
        law,
        &mut ws.bufs,
        &ws.stop,
        &mut obs,
        &mut effects::Ideal,
    );
    finish(p, &acc, &ws.bufs.v)
}

/// The metrics of a run from its accumulators and its final velocities.
pub(crate) fn finish(p: &Problem, a: &Acc<f64>, v_final: &[f64]) -> RunMetrics {
    let steps_done = a.steps_done;
    let (nonfinite_at, last_bad, last_out) =
        (a.nonfinite_at[0], a.last_bad.get(), a.last_out.get());
    let (v_lo, v_hi, u_peak, tv, energy, switches) =
        (a.v_lo, a.v_hi, a.u_peak, a.tv, a.energy, a.switches);
    let (dis, ly) = (&a.dis[0], &a.ly[0]);
    let (d_last, d0, last_above, d_sum, d_marks, d_tail_sum) = (
        dis.d_last,
        dis.d0,
        dis.last_above,
        dis.d_sum,
        dis.d_marks,
        dis.d_tail_sum,
    );
    let (h, l, g) = (p.h, &p.limits, &p.gains);
    let (band, u_max, lyap) = (p.derived.sliding_band, l.u_max, p.lyapunov.as_deref());
    let elapsed = steps_done as f64 * h;
    let nt = p.n() as f64 * elapsed.max(h);
    let (v_min, v_max) = (l.v_min, l.v_max);
    let v_excess = 0.0f64.max(v_hi - v_max).max(v_min - v_lo);
    let final_speed_error = v_final
        .iter()
        .map(|v| (v - g.v_r).abs())
        .fold(0.0, f64::max);
    let consensus_time = match (nonfinite_at, last_bad) {
        (Some(_), _) => None,
        (None, None) => Some(0.0),
        (None, Some(kb)) if kb >= p.steps => None,
        (None, Some(kb)) => Some((kb + 1) as f64 * h),
    };
    let sliding_time = match (nonfinite_at, last_out) {
        (Some(_), _) => None,
        (None, None) => Some(0.0),
        (None, Some(ko)) if ko + 1 >= p.steps => None,
        (None, Some(ko)) => Some((ko + 1) as f64 * h),
    };
    // Like the consensus time: the first sample after the last one above the threshold,
    // right-censored (None) when the last state sample is still above it.
    let reduction_time = |last: Option<usize>| match (nonfinite_at, last) {
        (Some(_), _) => None,
        (None, None) => Some(0.0),
        (None, Some(kb)) if kb >= p.steps => None,
        (None, Some(kb)) => Some((kb + 1) as f64 * h),
    };
    let finite = nonfinite_at.is_none();
    let outcome = match (nonfinite_at, consensus_time) {
        (Some(_), _) => Outcome::NonFinite,
        (None, Some(_)) => Outcome::Converged,
        (None, None) => Outcome::NotConverged,
    };
    RunMetrics {
        outcome,
        nonfinite_time: nonfinite_at.map(|k| k as f64 * h),
        consensus_time,
        final_disagreement: if nonfinite_at.is_some() {
            f64::NAN
        } else {
            d_last
        },
        initial_disagreement: (nonfinite_at != Some(0)).then_some(d0),
        t10: reduction_time(last_above[0]),
        t100: reduction_time(last_above[1]),
        // Trapezoid rule over the state samples 0..=K: h (sum_k D_k - (D_0 + D_K) / 2).
        iae: finite.then_some(h * (d_sum - 0.5 * (d0 + d_last))),
        d_quarter: d_marks[0],
        d_half: d_marks[1],
        d_three_quarters: d_marks[2],
        // Only for a run that reached the horizon: a stopped run has no whole tail.
        disagreement_tail: (finite && steps_done == p.steps).then(|| {
            let tail = p.steps - disagreement_marks(p.steps).tail_from + 1;
            d_tail_sum / tail as f64
        }),
        v_lo,
        v_hi,
        peak_abs_v: v_hi.abs().max(v_lo.abs()),
        v_excess,
        v_within_allowance: v_excess <= p.derived.allowance,
        peak_abs_u: u_peak,
        u_excess: (u_peak - u_max).max(0.0),
        chattering: tv / nt,
        switch_rate: switches / nt,
        sliding_time,
        sliding_band: band,
        allowance: p.derived.allowance,
        final_speed_error,
        control_energy: h * energy,
        lyapunov_at_sliding: lyap.and(sliding_time).and(ly.at_start),
        lyapunov_final: lyap.and(ly.last),
        lyapunov_max_rise: lyap.and(sliding_time).map(|_| ly.max_rise),
        steps: steps_done,
        measured: a.measured(),
    }
}
