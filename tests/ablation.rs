//! The ablation of the paper's law (`docs/laws.md`): eq. (u) with the unsaturated reference
//! `r_i = v_r - k_i eta_i` in place of `v_r - m tanh(k_i eta_i / m)`.
//!
//! - Where `tanh` is linear it is the paper's law, to the precision the Taylor remainder
//!   allows: with `y = k_i eta_i / m`, `r_tanh - r_lin = m (y - tanh y)`, and for `0 < y <= 0.1`
//!   `m (y^3/3 - 2 y^5/15) <= m (y - tanh y) <= m y^3/3` (the series of `tanh` alternates
//!   with decreasing terms there; the upper bound holds for every `y >= 0` because
//!   `d/dy (y - tanh y) = tanh^2 y <= y^2`). Both sides are asserted, so the test fails if
//!   either reference is not what it claims to be.
//! - On a large disagreement it breaks the velocity bound that the tanh reference keeps
//!   (the counterexample is recorded here and in `docs/paper_claims.md`).

mod common;
use common::{load, run, run_traced, validate};
use consensus_mc::conditions;
use consensus_mc::controller::law::{Law, PaperLaw};
use consensus_mc::controller::reference::{Linear, Reference, Tanh};
use consensus_mc::controller::switching::Sign;
use consensus_mc::fastmath::{Exact, Fast, Math};
use consensus_mc::problem::Problem;
use consensus_mc::scenario::ReferenceKind;

/// Rounding allowance of `r_tanh - r_lin` at `y = k eta / m`, derived from the operations
/// (`eps` = `f64::EPSILON`, one ulp relative; unit roundoff `eps/2`):
/// - `kap = k/m` and `eta * kap` are rounded once each: `|y_c - y| <= 1.01 eps |y|`, and
///   `|tanh(y_c) - tanh(y)| <= |y_c - y|` (`tanh' <= 1`);
/// - `tanh` is within 4 ulp of the exact value (the fast one is within 2 ulp of glibc's,
///   which is within 2 ulp; `tests/fastmath.rs`): `4 eps |tanh y| <= 4 eps |y|`;
/// - `m * tanh` adds half an ulp, `eta * k` another (`0.5 eps m |y|` each);
/// - each final subtraction from `v_r` half an ulp of its result, `|r| <= |v_r| + m |y|`.
///
/// Together: `eps (7.01 m |y| + |v_r|)`.
fn rounding(m: f64, y: f64, v_r: f64) -> f64 {
    f64::EPSILON * (7.01 * m * y.abs() + v_r.abs())
}

fn references_agree_to_the_taylor_remainder<M: Math>(p: &Problem) -> usize {
    let g = &p.gains;
    let mut sharp = 0;
    for i in 0..p.n() {
        for y in [1e-6, 1e-4, 1e-3, 3e-3, 1e-2, 3e-2, 0.05, 0.1] {
            for sign in [1.0, -1.0] {
                let y = sign * y;
                let eta = y * g.m / g.k[i];
                let rt = Tanh.r::<M, f64>(g, i, eta, 0.0, 0.0);
                let rl = Linear.r::<M, f64>(g, i, eta, 0.0, 0.0);
                let d = (rt - rl) * sign; // m (|y| - tanh|y|) >= 0
                let a = y.abs();
                let fp = rounding(g.m, y, g.v_r);
                let hi = g.m * a.powi(3) / 3.0 + fp;
                let lo = g.m * (a.powi(3) / 3.0 - 2.0 * a.powi(5) / 15.0) - fp;
                assert!(
                    lo <= d && d <= hi,
                    "agent {i}, y = {y}: r_tanh - r_lin = {d:e} outside [{lo:e}, {hi:e}]"
                );
                // The remainder is resolved (above the rounding) from y = 1e-4 on.
                sharp += (lo > 0.0) as usize;
            }
        }
    }
    sharp
}

#[test]
fn linear_reference_is_the_tanh_reference_where_tanh_is_linear() {
    for name in ["thm1_symmetric", "thm2_asymmetric"] {
        let (_, p) = load(name);
        let n = p.n();
        // Every |y| from 1e-4 on resolves the remainder above the rounding (1e-6 does too
        // when v_r = 0), so the lower bound is a real check, not slack.
        assert!(references_agree_to_the_taylor_remainder::<Exact>(&p) >= 14 * n);
        assert!(references_agree_to_the_taylor_remainder::<Fast>(&p) >= 14 * n);
    }
}

/// The whole law: `u = -((u_max - alpha) sigma(e) + lambda alpha sgn(e)) / lambda`. `sigma` is
/// Lipschitz with constant `gamma z^(gamma-1)` (its slope inside `(-z, z)`, continuous at
/// `+-z`, flat outside), and `sgn(e)` is the same for both laws when `|e| > |r_tanh - r_lin|`.
/// So `|u_tanh - u_lin| <= (u_max - alpha) gamma z^(gamma-1) / lambda * |r_tanh - r_lin|` plus
/// the rounding of `u` itself (a few ulp of `u_max`, counted as `16 eps u_max` for both).
#[test]
fn ablation_control_is_the_paper_control_where_tanh_is_linear() {
    let (_, p) = load("thm2_asymmetric");
    let g = &p.gains;
    let tanh = PaperLaw {
        reference: Tanh,
        switching: Sign {},
    };
    let lin = PaperLaw {
        reference: Linear,
        switching: Sign {},
    };
    let mut checked = 0;
    for i in 0..p.n() {
        let lip = g.c1[i] * g.gamma[i] * g.z[i].powf(g.gamma[i] - 1.0) / g.lambda[i];
        for y in [1e-3, 1e-2, 5e-2] {
            let eta = y * g.m / g.k[i];
            let dr = g.m * y.powi(3) / 3.0 + rounding(g.m, y, g.v_r);
            // Errors e across sigma's curved part and outside it, both signs, away from 0.
            for e in [-0.2, -0.03, -0.004, 0.004, 0.03, 0.2] {
                let v = g.v_r - g.m * y + e;
                let (ut, et, _) = tanh.control::<Exact, f64>(&p, i, eta, 0.0, v, 0.0);
                let (ul, el, rl) = lin.control::<Exact, f64>(&p, i, eta, 0.0, v, 0.0);
                assert_eq!(rl, g.v_r - g.k[i] * eta);
                assert!((et - el).abs() <= dr, "{et} vs {el}");
                let bound = lip * dr + 16.0 * f64::EPSILON * p.limits.u_max;
                assert!(
                    (ut - ul).abs() <= bound,
                    "agent {i}, y = {y}, e = {e}: |u_tanh - u_lin| = {:e} > {bound:e}",
                    (ut - ul).abs()
                );
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 18 * p.n());
}

/// Through the simulator: the `linear` reference is dispatched to `v_r - k_i eta_i` (the
/// traced `r` is that value bit for bit), and Proposition 1's `|u| <= u_max` still holds.
#[test]
fn linear_scenario_simulates_the_linear_reference() {
    let (mut sc, _) = load("ablation_linear");
    sc.horizon = 2.0;
    sc.math = consensus_mc::fastmath::MathMode::Exact;
    let p = validate(&sc);
    assert_eq!(p.reference, ReferenceKind::Linear);
    let mut tr = consensus_mc::sim::Trace::new(usize::MAX);
    let m =
        consensus_mc::sim::simulate(&p, &mut consensus_mc::sim::Workspace::new(), Some(&mut tr));
    let n = p.n();
    assert_eq!(tr.r.len(), n * p.steps);
    let mut eta = vec![0.0; n];
    for k in [0, 1, 17, p.steps - 1] {
        let x: Vec<f64> = tr.x[k * n..(k + 1) * n].to_vec();
        p.graph.laplacian_apply(&x, &mut eta);
        for (i, e) in eta.iter().enumerate() {
            assert_eq!(
                tr.r[k * n + i],
                p.gains.v_r - p.gains.k[i] * e,
                "k {k}, agent {i}"
            );
        }
    }
    assert!(m.peak_abs_u <= p.limits.u_max);
}

/// The counterexample: on thm1_symmetric with a spread of 45 (the paper's gains, every
/// condition of Theorem 1 holds), the tanh reference keeps the velocity inside `[-1, 1]` up to
/// the sampled-data allowance, and the linear reference drives it far outside, because
/// `k_i |eta_i|` reaches several times `m` and the switching law tracks the reference.
#[test]
fn linear_reference_breaks_the_velocity_bound_on_large_disagreements() {
    let (mut sc, _) = load("thm1_symmetric");
    sc.initial.x = vec![-20.0, 15.0, -5.0, 25.0, 8.0, -12.0];
    sc.horizon = 30.0;
    let tanh = validate(&sc);
    assert!(conditions::evaluate(&tanh).all_hold());
    let mt = run(&tanh);
    assert!(mt.v_within_allowance, "tanh: v_excess = {}", mt.v_excess);

    sc.controller.reference = Some(ReferenceKind::Linear);
    let lin = validate(&sc);
    let c = conditions::evaluate(&lin);
    assert!(!c.theorem && !c.proven, "no theorem covers the ablation");
    assert!(
        c.fixed_time.bound.is_none(),
        "no fixed-time bound without a theorem"
    );
    let at_start: Vec<_> = c
        .inequalities
        .iter()
        .filter(|q| q.name.starts_with("k_i |eta_i(0)|"))
        .collect();
    assert_eq!(at_start.len(), lin.n());
    assert!(
        at_start.iter().any(|q| !q.holds),
        "k |eta(0)| > m somewhere"
    );
    let (ml, tr) = run_traced(&lin);
    eprintln!(
        "large disagreement: tanh v in [{:.4}, {:.4}], linear v in [{:.4}, {:.4}] (v_excess {:.4}, allowance {:.4})",
        mt.v_lo, mt.v_hi, ml.v_lo, ml.v_hi, ml.v_excess, ml.allowance
    );
    assert!(
        !ml.v_within_allowance && ml.v_excess > 1.0,
        "linear: v_excess = {}",
        ml.v_excess
    );
    // |u| <= u_max does not depend on the reference (Proposition 1's first half).
    let worst = tr.u.iter().fold(0.0f64, |a, u| a.max(u.abs()));
    assert!(worst <= lin.limits.u_max);
}

/// On a small disagreement (the positions of `ablation_linear` scaled by 0.2, so that
/// `k_i |eta_i(0)| <= m`; at full scale `k_i |eta_i(0)|` reaches 1.95 against `m = 0.45`)
/// the ablation behaves like the paper's law: velocity inside its bounds up to the
/// allowance, and consensus.
#[test]
fn linear_reference_on_a_small_disagreement_stays_inside() {
    let (mut sc, _) = load("ablation_linear");
    for x in sc.initial.x.iter_mut() {
        *x *= 0.2;
    }
    let p = validate(&sc);
    let c = conditions::evaluate(&p);
    assert!(!c.theorem);
    assert!(
        c.inequalities
            .iter()
            .filter(|q| q.name.starts_with("k_i |eta_i(0)|"))
            .all(|q| q.holds),
        "{}",
        conditions::render(&c)
    );
    let m = run(&p);
    assert!(m.v_within_allowance, "v_excess = {}", m.v_excess);
    assert_eq!(m.outcome, consensus_mc::sim::Outcome::Converged);
}

/// In a results row the ablation is the paper's law with the linear reference, and since no
/// theorem covers it `conditions_hold` is null (as for a baseline), and there is no
/// fixed-time bound; the paper's own variants keep a verdict.
#[test]
fn sweep_rows_of_the_ablation_have_no_verdict() {
    use consensus_mc::mc::run::rows_of_run;
    use consensus_mc::sweep::Sweep;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut s = Sweep::load(&root.join("sweeps/ci.toml")).unwrap();
    s.horizon = 1.0;
    let rows = rows_of_run(&s, 0, &mut consensus_mc::sim::Workspace::new());
    let lin = rows.iter().find(|r| r.variant == "linear_sign").unwrap();
    assert_eq!(
        (lin.law.as_str(), lin.reference.as_str()),
        ("paper", "linear")
    );
    let c = lin.conditions.as_ref().unwrap();
    assert!(c.all_hold.is_none() && !c.proven, "{c:?}");
    assert!(c.fixed_time_bound.is_none() && c.fixed_time_bound_worst.is_none());
    let tanh = rows.iter().find(|r| r.variant == "tanh_sign").unwrap();
    assert!(tanh.conditions.as_ref().unwrap().all_hold.is_some());
    let liu = rows
        .iter()
        .find(|r| r.variant == "liu2016_fixed_time")
        .unwrap();
    assert_eq!(liu.law, "liu2016_fixed_time");
    assert!(liu.information.contains("neighbour velocities"));
    assert!(liu.conditions.as_ref().unwrap().all_hold.is_none());
}
