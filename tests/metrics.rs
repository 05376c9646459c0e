//! The disagreement metrics of every run (`t10`, `t100`, `iae`, `D` at `T/4, T/2, 3T/4`,
//! `docs/schema.md`) on a run whose `D_k` is known in closed form.
//!
//! Two agents that do not hear each other (no edges), the saturated PD baseline with
//! `k_p` irrelevant (`eta = 0`) and `k_d = 1`, `b = 1`, `tau = 0`, `h = 0.01`: agent 0 rests
//! at 0; agent 1 starts at `X` with velocity `-V`. The input `u_k = -k_d v_k` is held over
//! the step and the plant is integrated exactly, so `v_{k+1} = q v_k` with `q = 1 - h k_d`
//! and `x_{k+1} = x_k + h (1 - h k_d / 2) v_k`. With `X = V (1 - h k_d / 2) / k_d` the
//! position goes to 0 and `D_k = X q^k` exactly (in exact arithmetic). So:
//! - `t10`: the first `k` with `q^k <= 1/10` is 230 (`q^229 = 0.1001`, `q^230 = 0.0991`: 1 %
//!   from the threshold, far above rounding), `t10 = 2.30 s`; `t100`: `k = 459`
//!   (`q^458 = 0.01002`, `q^459 = 0.00992`), `4.59 s`;
//! - `iae = h (sum_{k=0..K} D_k - (D_0 + D_K)/2)`, `sum = X (1 - q^(K+1)) / (1 - q)`;
//! - `D` at the samples 250, 500, 750 of `K = 1000`.
//!
//! Rounding: the simulated `x_1` differs from `X q^k` by at most about `K eps X = 2.2e-13`
//! (one rounding per step, no amplification since `|q| < 1`); the comparisons use `1e-12`
//! absolute.

mod common;
use common::{run, validate};
use consensus_mc::scenario::{
    ControllerSpec, GraphSpec, InitialState, LawSpec, Limits, OneOrEach, PlantSpec, Realisation,
    Scenario, SwitchingSpec, Tolerances, UncertaintySpec,
};

const H: f64 = 0.01;
const V: f64 = 1.0;

fn x0() -> f64 {
    V * (1.0 - H / 2.0)
}

fn decaying(x1: f64, horizon: f64) -> Scenario {
    Scenario {
        name: Some("geometric decay of D".into()),
        graph: GraphSpec {
            n: 2,
            edges: vec![],
        },
        plant: PlantSpec::DoubleIntegrator,
        limits: Limits {
            v_min: -1.5,
            v_max: 1.5,
            u_max: 2.0,
            b_min: 1.0,
            b_max: 1.0,
            tau_max: 0.0,
            phi_max: None,
            g_max: None,
        },
        uncertainty: UncertaintySpec {
            b: OneOrEach::All(Realisation::Constant { value: 1.0 }),
            tau: OneOrEach::All(Realisation::Constant { value: 0.0 }),
        },
        controller: ControllerSpec {
            law: LawSpec::SaturatedPd { k_p: 1.0, k_d: 1.0 },
            reference: None,
            switching: SwitchingSpec::Sign,
            params: None,
        },
        initial: InitialState {
            x: vec![0.0, x1],
            v: vec![0.0, -V],
            xhat: None,
        },
        step: H,
        horizon,
        tolerances: Tolerances::default(),
        math: Default::default(),
        effects: None,
    }
}

fn close(a: f64, b: f64, what: &str) {
    assert!((a - b).abs() <= 1e-12, "{what}: {a} vs {b}");
}

#[test]
fn geometric_decay_gives_the_hand_computed_metrics() {
    let p = validate(&decaying(x0(), 10.0));
    assert_eq!(p.steps, 1000);
    let m = run(&p);
    let q: f64 = 1.0 - H;
    let x = x0();
    assert_eq!(m.initial_disagreement, Some(x));
    close(m.final_disagreement, x * q.powi(1000), "D(T)");
    // The thresholds are crossed at samples 230 and 459 (see the module doc).
    assert!(q.powi(229) > 0.1 && q.powi(230) < 0.1);
    assert!(q.powi(458) > 0.01 && q.powi(459) < 0.01);
    assert_eq!(m.t10, Some(230.0 * H));
    assert_eq!(m.t100, Some(459.0 * H));
    let sum = x * (1.0 - q.powi(1001)) / (1.0 - q);
    let iae = H * (sum - 0.5 * (x + x * q.powi(1000)));
    close(m.iae.unwrap(), iae, "iae");
    // The trapezoid value, not the left rectangle rule (they differ by h (D_0 - D_K) / 2).
    assert!((m.iae.unwrap() - H * (sum - x * q.powi(1000))).abs() > 1e-3);
    close(m.d_quarter.unwrap(), x * q.powi(250), "D(T/4)");
    close(m.d_half.unwrap(), x * q.powi(500), "D(T/2)");
    close(m.d_three_quarters.unwrap(), x * q.powi(750), "D(3T/4)");
    // The existing metric agrees: eps = 1e-2 is D_0 / 99.5, crossed at sample 458
    // (q^457 X = 0.01006, q^458 X = 0.00997).
    assert_eq!(m.consensus_time, Some(458.0 * H));
}

/// Right-censoring at the horizon: `t100` is not reached in 3 s (`t100 = 4.59 s`), `t10` is;
/// `D` at the quarter marks of `K = 300`.
#[test]
fn reduction_times_are_censored_at_the_horizon() {
    let m = run(&validate(&decaying(x0(), 3.0)));
    let q: f64 = 1.0 - H;
    assert_eq!(m.t10, Some(230.0 * H));
    assert_eq!(m.t100, None);
    close(m.d_quarter.unwrap(), x0() * q.powi(75), "D at sample 75");
    close(
        m.d_three_quarters.unwrap(),
        x0() * q.powi(225),
        "D at sample 225",
    );
}

/// "Stays below", not first passage: agent 1 starts at half of `X`, so `D_k = |X/2 - X (1 -
/// q^k)|` falls to 0 near `q^k = 1/2` and then rises to `X/2`. It passes below `D_0 / 10`
/// but does not stay there: `t10` is censored.
#[test]
fn a_disagreement_that_comes_back_is_not_reduced() {
    let (m, tr) = common::run_traced(&validate(&decaying(x0() / 2.0, 10.0)));
    let d0 = m.initial_disagreement.unwrap();
    // D at every control sample from the trace (agents 0 and 1 interleaved).
    let lowest =
        tr.x.chunks(2)
            .map(|x| (x[1] - x[0]).abs())
            .fold(f64::INFINITY, f64::min);
    assert!(
        lowest < 0.01 * d0,
        "D passes through 0 near k = 69: {lowest}"
    );
    assert!(m.final_disagreement > 0.9 * d0);
    assert_eq!((m.t10, m.t100), (None, None));
    assert!(m.iae.unwrap() > 0.0);
}

#[test]
fn a_non_finite_run_has_no_reduction_times_and_no_iae() {
    let (mut sc, _) = common::load("thm1_symmetric");
    sc.limits.b_max = 1e308;
    sc.uncertainty.b = OneOrEach::All(Realisation::Constant { value: 1e308 });
    let m = run(&validate(&sc));
    assert_eq!(m.outcome, consensus_mc::sim::Outcome::NonFinite);
    assert_eq!((m.t10, m.t100, m.iae), (None, None, None));
    assert!(
        m.initial_disagreement.is_some(),
        "the first sample was finite"
    );
}
