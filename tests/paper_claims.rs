//! The paper's claims checked on reference scenarios, one data-driven suite over every variant
//! (reference velocity × switching term × plant), including the adversarial disturbance and
//! the reproduce study. Tolerances are the ones sampling allows (`docs/theory.md`): `|u| <= u_max`
//! exactly, velocities within `h a_max` of their bounds, and the sharper per-agent envelope
//! `min(v_i(0), v_r - m - h a_max) <= v_i(t_k) <= max(v_i(0), v_r + m + h a_max)`.

mod common;
use common::{load, run, run_traced, validate};
use consensus_mc::conditions;
use consensus_mc::problem::Problem;
use consensus_mc::scenario::{ParamSpec, PerAgent, ReferenceKind, SwitchingSpec};
use consensus_mc::sim::{Outcome, RunMetrics, Trace};
use consensus_mc::studies::reproduce;

/// Scenarios inside the conditions of a result (proven, or an extension marked unproven).
const INSIDE: [&str; 11] = [
    "thm1_symmetric",
    "thm2_asymmetric",
    "cor1_filtered",
    "filtered_asymmetric",
    "thm4_spanning_tree",
    "thm3_manipulator",
    "adversarial",
    "switching_uncertainty",
    "boundary_layer",
    "implicit",
    "peer_sym",
];

/// Proposition 1: `|u_i| <= u_max` exactly, at every control sample.
fn assert_input_bound(name: &str, p: &Problem, m: &RunMetrics, tr: &Trace) {
    assert!(
        m.peak_abs_u <= p.limits.u_max,
        "{name}: peak |u| = {} > u_max",
        m.peak_abs_u
    );
    assert_eq!(m.u_excess, 0.0, "{name}");
    let worst = tr.u.iter().fold(0.0f64, |a, u| a.max(u.abs()));
    assert!(worst <= p.limits.u_max, "{name}: traced |u| = {worst}");
}

/// Velocity bound up to the sampled-data allowance, and the sharper per-agent envelope of
/// `docs/theory.md`.
fn assert_velocity_bound(name: &str, p: &Problem, m: &RunMetrics, tr: &Trace) {
    let l = &p.limits;
    let allow = p.derived.allowance;
    assert!(
        m.v_within_allowance,
        "{name}: v_excess = {} beyond h a_max = {allow}",
        m.v_excess
    );
    assert!(
        m.v_hi <= l.v_max + allow && m.v_lo >= l.v_min - allow,
        "{name}: [{}, {}]",
        m.v_lo,
        m.v_hi
    );
    let (v_r, mm) = (p.gains.v_r, p.gains.m);
    for (k, &v) in tr.v.iter().enumerate() {
        let i = tr.agent[k] as usize;
        let hi = p.v0[i].max(v_r + mm + allow);
        let lo = p.v0[i].min(v_r - mm - allow);
        assert!(
            v <= hi && v >= lo,
            "{name}: agent {i} at t = {}: v = {v} outside [{lo}, {hi}]",
            tr.t[k]
        );
    }
}

#[test]
fn scenarios_inside_the_conditions_keep_every_promise() {
    for name in INSIDE {
        let (_, p) = load(name);
        let c = conditions::evaluate(&p);
        assert!(
            c.all_hold(),
            "{name} should satisfy its conditions:\n{}",
            conditions::render(&c)
        );
        let (m, tr) = run_traced(&p);
        assert_input_bound(name, &p, &m, &tr);
        assert_velocity_bound(name, &p, &m, &tr);
        if name == "peer_sym" {
            // 20 s is too short for consensus on the peers' graph (their README); only the
            // bounds and the fixed-time phase are checked there.
            assert_eq!(m.outcome, Outcome::NotConverged);
        } else {
            assert_eq!(
                m.outcome,
                Outcome::Converged,
                "{name}: D(T) = {}",
                m.final_disagreement
            );
        }
        // Fixed-time phase: every |e_i| enters its band before the paper's bound.
        let ft = conditions::fixed_time(&p);
        let (ts, tb) = (m.sliding_time.expect(name), ft.bound.expect(name));
        assert!(
            ts <= tb,
            "{name}: sliding at {ts} s after the fixed-time bound {tb} s"
        );
        assert!(tb <= ft.bound_worst.unwrap(), "{name}");
    }
}

#[test]
fn velocity_converges_to_the_centre_of_the_bounds() {
    // v_i - v_r = e_i + (r_i - v_r); once sliding |e_i| <= delta, and for the eta-based
    // references |r_i - v_r| <= k_i |eta_i| <= k_i d_i D. So |v_i(T) - v_r| <= delta + k d D(T).
    for name in [
        "thm1_symmetric",
        "thm2_asymmetric",
        "thm4_spanning_tree",
        "thm3_manipulator",
        "adversarial",
        "implicit",
    ] {
        let (_, p) = load(name);
        let m = run(&p);
        let kd = (0..p.n())
            .map(|i| p.gains.k[i] * p.graph.in_degree(i))
            .fold(0.0, f64::max);
        let allowed = m.sliding_band + kd * m.final_disagreement;
        assert!(
            m.final_speed_error <= allowed,
            "{name}: |v - v_r| = {} > {allowed}",
            m.final_speed_error
        );
    }
}

#[test]
fn reproduce_study_keeps_bounds_and_reaches_consensus() {
    for case in &reproduce::CASES {
        let sc = case.scenario();
        let p = validate(&sc);
        let c = conditions::evaluate(&p);
        // Unit weights are outside the paper's own k condition (docs/theory.md); small ones inside.
        assert_eq!(
            c.all_hold(),
            case.weights == "small",
            "{}:\n{}",
            case.name(),
            conditions::render(&c)
        );
        let (m, tr) = run_traced(&p);
        assert_input_bound(&case.name(), &p, &m, &tr);
        assert_velocity_bound(&case.name(), &p, &m, &tr);
        assert_eq!(m.outcome, Outcome::Converged, "{}", case.name());
        if let Some(tb) = c.fixed_time.bound {
            assert!(m.sliding_time.unwrap() <= tb, "{}", case.name());
        } else {
            // With unit weights mu_i < 0: the paper gives no bound, the run still slides.
            assert!(
                case.weights == "unit" && m.sliding_time.is_some(),
                "{}",
                case.name()
            );
        }
    }
}

#[test]
fn no_spanning_tree_means_no_consensus() {
    let (_, p) = load("no_spanning_tree");
    let c = conditions::evaluate(&p);
    assert!(!c.graph_holds && !c.all_hold());
    let m = run(&p);
    assert_eq!(m.outcome, Outcome::NotConverged);
    // The two source components each agree internally but stay apart.
    assert!(
        m.final_disagreement > 1.0,
        "D(T) = {}",
        m.final_disagreement
    );
    // Proposition 1 and the velocity bound do not depend on the graph.
    assert!(m.peak_abs_u <= p.limits.u_max && m.v_within_allowance);
}

#[test]
fn rho_reaches_consensus_on_a_spanning_tree_that_is_not_strongly_connected() {
    let (_, p) = load("thm4_spanning_tree");
    let c = conditions::evaluate(&p);
    assert!(c.graph_holds && c.all_hold());
    let conn = consensus_mc::graph::structure::connectivity(&p.graph);
    assert!(conn.has_spanning_tree && !conn.strongly_connected);
    assert_eq!(run(&p).outcome, Outcome::Converged);
}

/// `m` above its bound `m < (v_max - v_min)/2` breaks the velocity bound: the reference itself
/// leaves the admissible range (|r - v_r| can reach m > Delta) and the velocity tracks it.
#[test]
fn m_above_its_bound_breaks_the_velocity_bound() {
    let (mut sc, _) = load("thm1_symmetric");
    sc.controller.params = Some(ParamSpec::Explicit {
        m: 1.3,
        alpha: PerAgent::All(1.0),
        z: PerAgent::All(0.1),
        k: PerAgent::All(0.3),
        gamma: PerAgent::All(1.5),
    });
    // A spread large enough that tanh saturates and |r_i| approaches m = 1.3 > v_max = 1.
    sc.initial.x = vec![-20.0, 15.0, -5.0, 25.0, 8.0, -12.0];
    let p = validate(&sc);
    let c = conditions::evaluate(&p);
    let failed: Vec<_> = c
        .inequalities
        .iter()
        .filter(|q| !q.holds)
        .map(|q| q.name)
        .collect();
    assert!(failed.contains(&"m < (v_max - v_min)/2"), "{failed:?}");
    let m = run(&p);
    assert!(
        !m.v_within_allowance,
        "v_excess = {} should exceed h a_max = {}",
        m.v_excess, m.allowance
    );
    assert!(m.v_excess > 0.1, "v_excess = {}", m.v_excess);
    // |u| <= u_max holds regardless of the parameters (Proposition 1).
    assert!(m.peak_abs_u <= p.limits.u_max);
}

/// Counterexample search result, recorded: `z` three times above its bound `Delta - m` does
/// NOT break the velocity bound here. With `e_i > 0` the law still gives `u_i <= -alpha_i`
/// and `b alpha_i > tau_max`, so the velocity cannot rise past `v_r + m`; the z condition
/// only makes `u_i = -u_max` at the bound, which the proof uses but the bound does not need.
#[test]
fn z_above_its_bound_does_not_break_the_velocity_bound() {
    let (mut sc, _) = load("adversarial");
    sc.controller.params = Some(ParamSpec::Explicit {
        m: 0.9,
        alpha: PerAgent::All(1.0),
        z: PerAgent::All(0.3),
        k: PerAgent::All(0.2),
        gamma: PerAgent::All(1.5),
    });
    sc.horizon = 120.0;
    let p = validate(&sc);
    let c = conditions::evaluate(&p);
    assert!(
        c.inequalities
            .iter()
            .any(|q| q.name.starts_with("z_i") && !q.holds)
    );
    let (m, tr) = run_traced(&p);
    assert_velocity_bound("z above bound", &p, &m, &tr);
    assert_eq!(m.outcome, Outcome::Converged);
}

#[test]
fn every_reference_and_switching_keeps_the_input_bound_exactly() {
    let (base, _) = load("adversarial");
    // Every reference a theorem covers (the linear ablation promises no bound).
    for &reference in ReferenceKind::ALL
        .iter()
        .filter(|r| consensus_mc::controller::reference::facts(**r).theorem())
    {
        for &switching in SwitchingSpec::EXAMPLES {
            let mut sc = base.clone();
            sc.controller.reference = Some(reference);
            sc.controller.switching = switching;
            sc.horizon = 10.0;
            let p = validate(&sc);
            let (m, tr) = run_traced(&p);
            let name = format!("{reference:?}/{switching:?}");
            assert_input_bound(&name, &p, &m, &tr);
            assert_velocity_bound(&name, &p, &m, &tr);
        }
    }
}

#[test]
fn chattering_remedies_remove_chattering_and_keep_consensus() {
    let sign = run(&load("thm1_symmetric").1);
    for name in ["boundary_layer", "implicit"] {
        let m = run(&load(name).1);
        assert_eq!(m.outcome, Outcome::Converged, "{name}");
        assert!(
            m.chattering < sign.chattering / 100.0,
            "{name}: {} vs sign {}",
            m.chattering,
            sign.chattering
        );
    }
    // The paper's sgn chatters at the sampling rate: roughly 2 alpha per switch.
    assert!(
        sign.switch_rate > 0.5 / load("thm1_symmetric").1.h,
        "{}",
        sign.switch_rate
    );
}

#[test]
fn non_finite_state_is_an_outcome_not_a_crash() {
    // An (admissible but absurd) input gain of 1e308 overflows the acceleration b u to inf.
    let (mut sc, _) = load("thm1_symmetric");
    sc.limits.b_max = 1e308;
    sc.uncertainty.b =
        consensus_mc::scenario::OneOrEach::All(consensus_mc::scenario::Realisation::Constant {
            value: 1e308,
        });
    let p = validate(&sc);
    let m = run(&p);
    assert_eq!(m.outcome, Outcome::NonFinite);
    assert!(m.nonfinite_time.is_some() && m.consensus_time.is_none());
}

/// Graphs drawn from the families (not hand-made): `no_spanning_tree` never reaches consensus,
/// `spanning_tree` does under the rho reference (Theorem 4), over several seeds.
#[test]
fn family_graphs_decide_consensus() {
    use consensus_mc::graph::families::{self, Extra, Weights};
    use rand::SeedableRng;
    let (base, _) = load("thm4_spanning_tree");
    for seed in 0..6u64 {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let weights = Weights::Uniform { lo: 0.2, hi: 0.5 };
        for (graph, should_converge) in [
            (
                families::spanning_tree(6, 2, Extra::Count(2), &weights, &mut rng).unwrap(),
                true,
            ),
            (
                families::no_spanning_tree(6, 2, Extra::Count(2), &weights, &mut rng).unwrap(),
                false,
            ),
        ] {
            let mut sc = base.clone();
            sc.graph.edges = graph.edges();
            sc.horizon = 120.0;
            let p = validate(&sc);
            let m = run(&p);
            assert_eq!(
                m.outcome == Outcome::Converged,
                should_converge,
                "seed {seed}: D(T) = {}",
                m.final_disagreement
            );
            assert!(m.v_within_allowance && m.peak_abs_u <= p.limits.u_max);
        }
    }
}

/// The Lyapunov function of Theorem 1's proof along sampled runs. The theory says V does not
/// rise once every agent slides; sampling gives a small rise, which is recorded (not hidden
/// behind a tolerance): the assertions are only that V is tracked, falls overall after the
/// sliding time, and that the rise is positive (sampling) but far below V at sliding.
#[test]
fn lyapunov_after_sliding_what_sampling_gives() {
    for name in [
        "thm1_symmetric",
        "thm2_asymmetric",
        "adversarial",
        "implicit",
    ] {
        let (_, mut p) = load(name);
        assert!(
            consensus_mc::sim::lyapunov::attach(&mut p, 500),
            "{name}: tanh on a strongly connected graph"
        );
        let m = run(&p);
        let (v0, v1, rise) = (
            m.lyapunov_at_sliding.unwrap(),
            m.lyapunov_final.unwrap(),
            m.lyapunov_max_rise.unwrap(),
        );
        assert!(v1 < v0, "{name}: V fell from {v0} to {v1}");
        assert!(
            rise >= 0.0 && rise < 1e-3 * v0,
            "{name}: max rise {rise} vs V at sliding {v0}"
        );
        eprintln!(
            "{name}: V at sliding {v0:.4e}, final {v1:.4e}, largest rise after sliding {rise:.3e}"
        );
    }
    // Not defined for rho or on a graph that is not strongly connected.
    let (_, mut p) = load("thm4_spanning_tree");
    assert!(!consensus_mc::sim::lyapunov::attach(&mut p, 500));
}
