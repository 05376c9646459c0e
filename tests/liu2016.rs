//! The robust baseline of J. Liu, Q. Wang, Y. Yu, "Fixed-time consensus algorithm for
//! second-order multi-agent systems with bounded disturbances", YAC 2016
//! (doi:10.1109/YAC.2016.7804883), `docs/laws.md`:
//! - its formulas by hand (eqs. (2), (3), (5));
//! - its stated property on its own example (Sec. IV): five agents on the undirected graph
//!   of its Fig. 1, `x(0) = (-8, -2, 2, 6, 9)`, `v(0) = (2, 1, 3, 2, 1)`, `f_i = 2 sin t`,
//!   `c1 = c2 = 2`, `alpha = 0.5`, `beta = 1.5`, `c3 = 0.25`, `c4 = 1`, `p = 0.5`, `q = 1.5`,
//!   `F = 2`: consensus in about three seconds (its Fig. 4), within the fixed-time bound of
//!   Theorem 1, eq. (6);
//! - that its `F sgn(e)` term is what rejects the disturbance: with different disturbances
//!   per agent, consensus with `F` at the bound, none with `F` near 0.

mod common;
use common::{run, run_traced, validate};
use consensus_mc::controller::baseline::Liu2016Law;
use consensus_mc::controller::law::Law;
use consensus_mc::fastmath::Exact;
use consensus_mc::scenario::{
    ControllerSpec, GraphSpec, InitialState, LawSpec, Limits, OneOrEach, PlantSpec, Realisation,
    Scenario, SineTerm, SwitchingSpec, Tolerances, UncertaintySpec,
};

const LAW: LawSpec = LawSpec::Liu2016FixedTime {
    c1: 2.0,
    c2: 2.0,
    c3: 0.25,
    c4: 1.0,
    gamma1: 2.0,
    gamma2: 2.0,
    f: None,
};

/// The source's example: Fig. 1's undirected graph (its Laplacian in Sec. IV), unit weights;
/// no velocity or input bound in the source, so bounds far away (`|u|` is asserted never to
/// reach `u_max`: the saturation this crate adds stays inactive).
fn source_example(step: f64, tau: Vec<Realisation>, law: LawSpec) -> Scenario {
    let pairs = [(0, 1), (0, 2), (1, 2), (1, 4), (2, 3), (3, 4)];
    let edges = pairs
        .iter()
        .flat_map(|&(a, b)| [(a, b, 1.0), (b, a, 1.0)])
        .collect();
    Scenario {
        name: Some("Liu, Wang & Yu (YAC 2016), Sec. IV".into()),
        graph: GraphSpec { n: 5, edges },
        plant: PlantSpec::DoubleIntegrator,
        limits: Limits {
            v_min: -1e3,
            v_max: 1e3,
            u_max: 1e6,
            b_min: 1.0,
            b_max: 1.0,
            tau_max: 2.0,
            phi_max: None,
            g_max: None,
        },
        uncertainty: UncertaintySpec {
            b: OneOrEach::All(Realisation::Constant { value: 1.0 }),
            tau: OneOrEach::Each(tau),
        },
        controller: ControllerSpec {
            law,
            reference: None,
            switching: SwitchingSpec::Sign,
            params: None,
        },
        initial: InitialState {
            x: vec![-8.0, -2.0, 2.0, 6.0, 9.0],
            v: vec![2.0, 1.0, 3.0, 2.0, 1.0],
            xhat: None,
        },
        step,
        horizon: 10.0,
        tolerances: Tolerances::default(),
        math: Default::default(),
        effects: None,
    }
}

fn sine(amplitude: f64, phase: f64) -> Realisation {
    Realisation::Sines {
        offset: 0.0,
        terms: vec![SineTerm {
            amplitude,
            frequency: 1.0,
            phase,
        }],
    }
}

/// Theorem 1, eq. (6): `T <= pi gamma1 / (2 sqrt(c3 c4 M^((1-q)/2)))
/// + pi gamma2 / (2 lambda_2 sqrt(c1 c2 M^((1-beta)/2)))`, here with `M = 5`,
/// `lambda_2 = (5 - sqrt 5)/2 = 1.382` (the source rounds it to 1.38), `q = beta = 1.5`.
fn theorem1_bound() -> f64 {
    let pi = std::f64::consts::PI;
    let m5 = 5f64.powf(-0.25);
    let lambda2 = (5.0 - 5f64.sqrt()) / 2.0;
    pi * 2.0 / (2.0 * (0.25 * 1.0 * m5).sqrt()) + pi * 2.0 / (2.0 * lambda2 * (4.0 * m5).sqrt())
}

#[test]
fn formulas_by_hand() {
    let mut sc = source_example(1e-3, vec![sine(2.0, 0.0); 5], LAW);
    let p = validate(&sc);
    sc.limits.u_max = 50.0;
    let p50 = validate(&sc);
    let law = Liu2016Law::new([2.0, 2.0, 0.25, 1.0], 2.0, 2.0, 2.0);
    assert_eq!((law.alpha, law.beta, law.p, law.q), (0.5, 1.5, 0.5, 1.5));
    // Agent 1 hears 0, 2, 4: s = 3 x1 - x0 - x2 - x4, zeta likewise from velocities.
    let (x, v) = ([1.0, 3.0, 0.5, 0.0, 2.0], [0.2, -0.4, 0.1, 0.0, 0.3]);
    let (mut s, mut zeta) = ([0.0; 5], [0.0; 5]);
    law.neighbour_sums::<Exact, f64>(&p, &x, &v, &mut s);
    law.gather_aux::<Exact, f64>(&p, &x, &v, &mut zeta);
    assert_eq!(s[1], 3.0 * 3.0 - 1.0 - 0.5 - 2.0);
    assert!((zeta[1] - (3.0 * -0.4 - 0.2 - 0.1 - 0.3)).abs() < 1e-15);
    let (si, zi, vi) = (s[1], zeta[1], v[1]);
    let v_star = -2.0 * si.sqrt() - 2.0 * si.powf(1.5); // s > 0
    let e: f64 = vi - v_star;
    let want = -0.25 * e.abs().sqrt() * e.signum()
        - e.abs().powf(1.5) * e.signum()
        - (2.0 * 0.5 * si.powf(-0.5) + 2.0 * 1.5 * si.sqrt()) * zi
        - 2.0 * e.signum();
    let (u, e_rep, r) = law.control::<Exact, f64>(&p, 1, si, x[1], vi, zi);
    assert!((u - want).abs() < 1e-12, "{u} vs {want}");
    assert_eq!((e_rep, r), (vi - 0.0, 0.0), "reported as v - v_r, v_r");
    // Saturation (this crate's addition) at u_max = 50; the singular term is 0 at s = 0.
    assert!(want.abs() > 50.0);
    assert_eq!(
        law.control::<Exact, f64>(&p50, 1, si, x[1], vi, zi).0,
        -50.0
    );
    let (u, _, _) = law.control::<Exact, f64>(&p50, 1, 0.0, 0.0, 0.5, 3.0);
    let e = 0.5f64;
    assert!(
        (u - (-0.25 * e.sqrt() - e.powf(1.5) - 2.0)).abs() < 1e-15,
        "{u}"
    );
    assert!(LAW.information().neighbour_velocities && LAW.information().own_velocity);
}

/// The source's stated property on its own example: consensus in about three seconds (its
/// Fig. 4) and within Theorem 1's bound, with the disturbance rejected. At `h = 1e-4`
/// (finer than the engine's usual 1e-3, so that sampling does not dominate) the positions
/// agree to `eps = 1e-2` from 2.3 s on.
#[test]
fn source_example_reaches_consensus_in_about_three_seconds() {
    let bound = theorem1_bound();
    // Recomputed from eq. (6): 7.68 s + 1.39 s. The source prints T1max = 9.37, T2max = 3.40,
    // T <= 12.77, which its own formula does not give; the smaller value is asserted.
    assert!((bound - 9.0733).abs() < 1e-3, "{bound}");
    let p = validate(&source_example(1e-4, vec![sine(2.0, 0.0); 5], LAW));
    let (m, tr) = run_traced(&p);
    let tc = m.consensus_time.expect("consensus");
    eprintln!(
        "source example, h = 1e-4: consensus (eps 1e-2) at {tc:.3} s, D(T) = {:.3e}, peak |u| {:.1} (bound {bound:.2} s)",
        m.final_disagreement, m.peak_abs_u
    );
    assert!(tc <= 3.0, "consensus at {tc} s, the source shows about 3 s");
    assert!(tc <= bound);
    assert!(m.final_disagreement < 1e-4, "{}", m.final_disagreement);
    assert!(m.peak_abs_u < p.limits.u_max, "the saturation never acts");
    // The velocities agree too (second-order consensus): spread at the end.
    let n = p.n();
    let last = &tr.v[tr.v.len() - n..];
    let spread = last.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - last.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(spread < 1e-2, "velocity spread {spread}");
}

/// At the engine's usual step `h = 1e-3` the same example reaches consensus as fast (2.32 s),
/// with a residual disagreement 45 times larger at the end (1.2e-4 against 2.7e-6 at
/// `h = 1e-4`): sampling, not the law, sets the final precision here.
#[test]
fn source_example_at_the_usual_step() {
    let fine = run(&validate(&source_example(
        1e-4,
        vec![sine(2.0, 0.0); 5],
        LAW,
    )));
    let m = run(&validate(&source_example(
        1e-3,
        vec![sine(2.0, 0.0); 5],
        LAW,
    )));
    let tc = m.consensus_time.expect("consensus");
    eprintln!(
        "source example, h = 1e-3: consensus (eps 1e-2) at {tc:.3} s, D(T) = {:.3e} (h = 1e-4: {:.3e})",
        m.final_disagreement, fine.final_disagreement
    );
    assert!(tc <= 3.0 && tc <= theorem1_bound(), "{tc}");
    assert!(m.final_disagreement > 10.0 * fine.final_disagreement);
}

/// The `F sgn(e_i)` term rejects disturbances: with a different disturbance on each agent
/// (the source's example has the same `2 sin t` on all five, which does not disturb their
/// relative motion), consensus with `F = 2 >= |f_i|` (Assumption 1), and none with `F`
/// near 0.
#[test]
fn the_sign_term_rejects_different_disturbances() {
    let taus: Vec<Realisation> = (0..5).map(|i| sine(2.0, 1.3 * i as f64)).collect();
    let with = run(&validate(&source_example(1e-4, taus.clone(), LAW)));
    let mut weak = LAW;
    if let LawSpec::Liu2016FixedTime { f, .. } = &mut weak {
        *f = Some(1e-9);
    }
    let without = run(&validate(&source_example(1e-4, taus, weak)));
    eprintln!(
        "different disturbances: F = 2: consensus at {:?}, D(T) = {:.3e}; F = 1e-9: D(T) = {:.3e}",
        with.consensus_time, with.final_disagreement, without.final_disagreement
    );
    assert!(with.consensus_time.is_some_and(|t| t <= theorem1_bound()));
    assert!(without.consensus_time.is_none() && without.final_disagreement > 0.05);
}

#[test]
fn exponents_must_exceed_one() {
    let mut bad = LAW;
    if let LawSpec::Liu2016FixedTime { gamma1, .. } = &mut bad {
        *gamma1 = 1.0;
    }
    let sc = source_example(1e-3, vec![sine(2.0, 0.0); 5], bad);
    let err = consensus_mc::scenario::validate(&sc)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("controller.law.gamma1") && err.contains("> 1"),
        "{err}"
    );
}
