//! The baseline laws against hand-computed values of their formulas, and `|u| <= u_max` on
//! simulated runs (every baseline, symmetric and asymmetric bounds, adversarial disturbance).

mod common;
use common::{load, run_traced, validate};
use consensus_mc::controller::baseline::{
    Ren2008Bounded, Ren2008Relative, SaturatedPd, VelocityFreeBounded,
};
use consensus_mc::controller::law::Law;
use consensus_mc::fastmath::Exact;
use consensus_mc::scenario::{ControllerSpec, LawSpec, SwitchingSpec};

fn baseline(name: &str, law: LawSpec) -> consensus_mc::problem::Problem {
    let (mut sc, _) = load(name);
    sc.controller = ControllerSpec {
        law,
        reference: None,
        switching: SwitchingSpec::Sign,
        params: None,
    };
    validate(&sc)
}

#[test]
fn saturated_pd_by_hand() {
    let law = SaturatedPd { k_p: 1.5, k_d: 2.0 };
    let p = baseline(
        "thm2_asymmetric",
        LawSpec::SaturatedPd { k_p: 1.5, k_d: 2.0 },
    );
    // v_r = 1 for bounds [0.5, 1.5]; u = sat_2(-1.5 eta - 2 (v - 1)).
    let (u, e, r) = law.control::<Exact, f64>(&p, 0, 0.2, 0.0, 1.1, 0.0);
    assert!((u - (-1.5 * 0.2 - 2.0 * 0.1)).abs() < 1e-15, "{u}");
    assert!((e - 0.1).abs() < 1e-15 && r == 1.0);
    assert_eq!(
        law.control::<Exact, f64>(&p, 0, 5.0, 0.0, 1.0, 0.0).0,
        -2.0,
        "saturates at -u_max"
    );
    assert_eq!(law.control::<Exact, f64>(&p, 0, -5.0, 0.0, 1.0, 0.0).0, 2.0);
}

#[test]
fn ren_bounded_by_hand() {
    // Agent 1 of thm1_symmetric hears agents 0 and 4 (weight 0.3 each): d_1 = 0.6.
    let p = baseline(
        "thm1_symmetric",
        LawSpec::Ren2008Bounded { k_r: 1.0, k_v: 2.0 },
    );
    let law = Ren2008Bounded { k_r: 1.0, k_v: 2.0 };
    let n = p.n();
    let mut x = vec![0.0; n];
    x[0] = 0.5;
    x[1] = 1.0;
    x[4] = -0.25;
    let v = vec![0.3; n];
    let mut s = vec![0.0; n];
    law.neighbour_sums::<Exact, f64>(&p, &x, &v, &mut s);
    let want_s = 0.3 * (1.0f64 * (1.0 - 0.5)).tanh() + 0.3 * (1.0f64 * (1.0 + 0.25)).tanh();
    assert!((s[1] - want_s).abs() < 1e-15, "{} vs {want_s}", s[1]);
    let (u, _, _) = law.control::<Exact, f64>(&p, 1, s[1], x[1], v[1], 0.0);
    let c = 2.0 / (0.6 + 1.0);
    assert!(
        (u - (-c * (want_s + (2.0f64 * 0.3).tanh()))).abs() < 1e-15,
        "{u}"
    );
}

#[test]
fn ren_relative_by_hand() {
    let p = baseline(
        "thm1_symmetric",
        LawSpec::Ren2008Relative { k_r: 1.0, k_v: 2.0 },
    );
    let law = Ren2008Relative { k_r: 1.0, k_v: 2.0 };
    let n = p.n();
    let mut x = vec![0.0; n];
    let mut v = vec![0.0; n];
    x[1] = 1.0;
    v[1] = 0.5;
    v[0] = -0.5;
    let mut s = vec![0.0; n];
    law.neighbour_sums::<Exact, f64>(&p, &x, &v, &mut s);
    // Neighbours 0 (x 0, v -0.5) and 4 (x 0, v 0).
    let want = 0.3 * ((1.0f64).tanh() + (2.0f64 * 1.0).tanh())
        + 0.3 * ((1.0f64).tanh() + (2.0f64 * 0.5).tanh());
    assert!((s[1] - want).abs() < 1e-15);
    let (u, _, _) = law.control::<Exact, f64>(&p, 1, s[1], x[1], v[1], 0.0);
    assert!((u - (-2.0 / (2.0 * 0.6) * want)).abs() < 1e-15, "{u}");
    assert!(
        LawSpec::Ren2008Relative { k_r: 1.0, k_v: 1.0 }
            .information()
            .neighbour_velocities
    );
}

#[test]
fn velocity_free_by_hand() {
    let p = baseline(
        "thm1_symmetric",
        LawSpec::VelocityFreeBounded {
            k_r: 1.0,
            a: 2.0,
            b: 3.0,
        },
    );
    let law = VelocityFreeBounded {
        k_r: 1.0,
        a: 2.0,
        b: 3.0,
    };
    let mut psi = vec![0.0; p.n()];
    law.init_aux(&p, &mut psi);
    assert!((psi[2] + 3.0 * p.x0[2]).abs() < 1e-15, "theta(0) = 0");
    // theta = psi + b x; u = -c (s + tanh(theta)).
    let (u, _, _) = law.control::<Exact, f64>(&p, 1, 0.2, 0.5, 0.0, -1.0);
    let c = 2.0 / 1.6;
    assert!((u - (-c * (0.2 + (-1.0f64 + 1.5).tanh()))).abs() < 1e-15);
    // One forward-Euler step of dpsi/dt = -a (psi + b x) - b v_r (v_r = 0 here).
    let x = p.x0.clone();
    let mut q = vec![1.0; p.n()];
    law.advance::<Exact, f64>(&p, &x, &mut q);
    assert!((q[0] - (1.0 + p.h * (-2.0 * (1.0 + 3.0 * x[0])))).abs() < 1e-15);
    let info = LawSpec::VelocityFreeBounded {
        k_r: 1.0,
        a: 1.0,
        b: 1.0,
    }
    .information();
    assert!(!info.own_velocity && !info.neighbour_velocities);
}

#[test]
fn every_baseline_keeps_the_input_bound_in_simulation() {
    for scen in ["thm1_symmetric", "thm2_asymmetric", "adversarial"] {
        for law in [
            LawSpec::SaturatedPd { k_p: 1.0, k_d: 2.0 },
            LawSpec::SaturatedPd {
                k_p: 20.0,
                k_d: 0.1,
            },
            LawSpec::Ren2008Bounded { k_r: 1.0, k_v: 2.0 },
            LawSpec::Ren2008Relative { k_r: 1.0, k_v: 2.0 },
            LawSpec::VelocityFreeBounded {
                k_r: 1.0,
                a: 2.0,
                b: 2.0,
            },
        ] {
            let p = baseline(scen, law);
            let (m, tr) = run_traced(&p);
            let worst = tr.u.iter().fold(0.0f64, |a, u| a.max(u.abs()));
            assert!(
                worst <= p.limits.u_max && m.u_excess == 0.0,
                "{scen} {law:?}: |u| = {worst}"
            );
            assert!(
                consensus_mc::conditions::fixed_time(&p).bound.is_none(),
                "no fixed-time bound for a baseline"
            );
        }
    }
}

#[test]
fn aggressive_saturated_pd_breaks_the_velocity_bound() {
    // What the paper's law prevents: a stiff PD on positions drives the velocity beyond its
    // bound (recorded, not promised by any baseline).
    let (mut sc, _) = load("thm1_symmetric");
    sc.initial.x = vec![-4.0, 4.0, -3.0, 3.0, 2.0, -2.0];
    sc.controller = ControllerSpec {
        law: LawSpec::SaturatedPd { k_p: 5.0, k_d: 0.2 },
        reference: None,
        switching: SwitchingSpec::Sign,
        params: None,
    };
    let p = validate(&sc);
    let (m, _) = run_traced(&p);
    assert!(
        !m.v_within_allowance && m.v_excess > 0.1,
        "v_excess = {}",
        m.v_excess
    );
}

#[test]
fn baseline_scenarios_reject_paper_settings() {
    let (mut sc, _) = load("thm1_symmetric");
    sc.controller.law = LawSpec::SaturatedPd { k_p: 1.0, k_d: 1.0 };
    let err = consensus_mc::scenario::validate(&sc)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("controller.reference") && err.contains("saturated_pd"),
        "{err}"
    );
}
