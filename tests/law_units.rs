//! Unit checks of the law's pieces: eq. (sigma), eq. (u), eq. (varrho), the conditions and
//! the design helper, against hand-computed values.

mod common;
use common::{load, validate};
use consensus_mc::conditions;
use consensus_mc::controller::reference::rho;
use consensus_mc::controller::{law, sigma};
use consensus_mc::design::{self, Fractions};
use consensus_mc::scenario::{ParamSpec, PerAgent};

#[test]
fn sigma_matches_eq_sigma() {
    let (z, g) = (0.1f64, 1.5f64);
    let lam = z.powf(g);
    assert_eq!(sigma(0.0, z, g, lam), 0.0);
    assert_eq!(sigma(0.2, z, g, lam), lam);
    assert_eq!(sigma(-0.2, z, g, lam), -lam);
    assert_eq!(sigma(z, z, g, lam), lam);
    assert!((sigma(0.04, z, g, lam) - 0.008).abs() < 1e-15); // 0.04^1.5 = 0.008
    assert!((sigma(-0.04, z, g, lam) + 0.008).abs() < 1e-15);
    // Continuous at |e| = z.
    assert!((sigma(z * (1.0 - 1e-12), z, g, lam) - lam).abs() < 1e-12);
}

#[test]
fn law_is_proposition_1() {
    let (u_max, alpha, z, g) = (2.0f64, 0.4f64, 0.05f64, 1.5f64);
    let lam = z.powf(g);
    let (c1, c2) = (u_max - alpha, lam * alpha);
    for k in -2000..=2000 {
        let e = k as f64 * 1e-4;
        let sig = sigma(e, z, g, lam);
        let s = e.signum() * (e != 0.0) as i32 as f64;
        let u = law(c1, c2, lam, sig, s, u_max);
        assert!(u.abs() <= u_max, "e = {e}: u = {u}");
        if e > 0.0 {
            assert!((-u_max..=-alpha).contains(&u), "e = {e}: u = {u}");
        } else if e < 0.0 {
            assert!((alpha..=u_max).contains(&u), "e = {e}: u = {u}");
        } else {
            assert_eq!(u, 0.0);
        }
    }
    // docs/theory.md: unclamped, this case gives 2 + 4.4e-16 at saturation; the law clamps.
    let raw = -(c1 * (-lam) - c2) / lam;
    assert!(
        raw > u_max,
        "the unclamped expression overshoots by an ulp: {raw}"
    );
    assert_eq!(law(c1, c2, lam, -lam, -1.0, u_max), u_max);
}

#[test]
fn rho_is_c1_with_the_papers_bounds() {
    for (m, k) in [(0.9f64, 0.5f64), (0.4, 2.0), (1.0, 0.01)] {
        let knots = [2.0 * m / (3.0 * k), 4.0 * m / (3.0 * k)];
        for s0 in knots.iter().flat_map(|&s| [s, -s]) {
            let d = 1e-7 * s0.abs();
            // Value continuous at the knot.
            assert!(
                (rho(s0 - d, m, k) - rho(s0 + d, m, k)).abs() < 4.0 * k * d,
                "m={m} k={k} s={s0}"
            );
            // Slope continuous: one-sided difference quotients agree.
            let left = (rho(s0 - d, m, k) - rho(s0 - 2.0 * d, m, k)) / d;
            let right = (rho(s0 + 2.0 * d, m, k) - rho(s0 + d, m, k)) / d;
            assert!(
                (left - right).abs() < 1e-5 * k.max(1.0),
                "slope jump at {s0}: {left} vs {right}"
            );
        }
        // |rho| <= m, |rho'| <= k, odd, linear k s near 0, saturated at m.
        for i in -4000..=4000 {
            let s = i as f64 * 3.0 * m / (k * 1000.0);
            let r = rho(s, m, k);
            assert!(r.abs() <= m + 1e-15);
            assert_eq!(rho(-s, m, k), -r);
            let ds = 1e-6 * s.abs().max(m / k);
            let slope = (rho(s + ds, m, k) - r) / ds;
            assert!(
                slope <= k * (1.0 + 1e-6) && slope >= -1e-9,
                "s = {s}: slope {slope}"
            );
        }
        assert_eq!(rho(0.1 * m / k, m, k), 0.1 * m);
        assert_eq!(rho(5.0 * m / k, m, k), m);
    }
}

#[test]
fn conditions_of_the_papers_example_match_notes() {
    // docs/theory.md: symmetric [-1, 1], k < (1.8 - 0.5 - 0.8)/(2 d_i) = 0.25 / d_i.
    let case = consensus_mc::studies::reproduce::CASES[0];
    let p = validate(&case.scenario());
    let c = conditions::evaluate(&p);
    assert_eq!(c.result, "Theorem 3 (manipulators)");
    for q in c.inequalities.iter().filter(|q| q.name.starts_with("k_i")) {
        let d = p.graph.in_degree(q.agent.unwrap());
        assert!((q.rhs - 0.25 / d).abs() < 1e-12, "{q:?}");
        assert_eq!(q.holds, 0.5 < 0.25 / d);
        assert!((q.margin - (q.rhs - q.lhs)).abs() == 0.0);
    }
    // z = 0.1 sits exactly on its bound 1 - 0.9 (up to rounding): holds.
    assert!(
        c.inequalities
            .iter()
            .filter(|q| q.name.starts_with("z_i"))
            .all(|q| q.holds)
    );
    // Asymmetric [0.5, 1.5]: vbar = 1.5, k < (1.8 - 0.5 - 1.2)/(d_i * 1) = 0.1 / d_i.
    let p = validate(&consensus_mc::studies::reproduce::CASES[2].scenario());
    let c = conditions::evaluate(&p);
    for q in c.inequalities.iter().filter(|q| q.name.starts_with("k_i")) {
        let d = p.graph.in_degree(q.agent.unwrap());
        assert!((q.rhs - 0.1 / d).abs() < 1e-12, "{q:?}");
    }
}

#[test]
fn fixed_time_bound_matches_hand_computation() {
    // peer_sym: b_min = 0.8, u_max = 2, alpha = 1, z = 0.1, gamma = 1.5, k = 0.5, d_i = 0.2,
    // tau_max = 0.3, Delta = 1, m = 0.9.
    let (_, p) = load("peer_sym");
    let ft = conditions::fixed_time(&p);
    let a: f64 = 0.8 * (2.0 - 1.0);
    let mu = 0.8 * 1.0 - 0.3 - 2.0 * 0.5 * 0.2 * 1.0;
    let lam = 0.1f64.powf(1.5);
    let t2 = lam / (2f64.powf(0.25) * a * 0.5) + 2f64.sqrt() / mu;
    let t1w = (1.0 + 0.9 - 0.1) / a;
    for i in 0..7 {
        assert!((ft.mu[i] - mu).abs() < 1e-12);
        assert!((ft.t2[i] - t2).abs() < 1e-12);
        assert!((ft.t1_worst[i] - t1w).abs() < 1e-12);
    }
    assert!((ft.bound_worst.unwrap() - (t1w + t2)).abs() < 1e-12);
    let e0 = conditions::initial_errors(&p);
    let inst = (0..7)
        .map(|i| (e0[i].abs() - 0.1).max(0.0) / a + t2)
        .fold(0.0, f64::max);
    assert!((ft.bound.unwrap() - inst).abs() < 1e-12);
}

#[test]
fn design_fractions_place_parameters_inside_and_outside() {
    let d = [0.5, 1.0, 0.0];
    let f = Fractions {
        alpha: 0.5,
        m: 0.9,
        z: 1.0,
        k: 0.8,
        gamma: 1.5,
    };
    let p = design::place(&f, &d, 1.0, 2.0, 0.8, 0.3, true);
    let alpha_lo = 0.3 / 0.8;
    assert!((p.alpha[0] - (alpha_lo + 0.5 * (2.0 - alpha_lo))).abs() < 1e-15);
    assert!((p.m - 0.9).abs() < 1e-15);
    assert!((p.z[0] - (1.0 - 0.9)).abs() < 1e-15);
    let kb = |c: f64| (0.8 * p.alpha[0] - 0.3) / (c * 2.0);
    assert!((p.k[0] - 0.8 * kb(0.5)).abs() < 1e-15);
    assert!((p.k[1] - 0.8 * kb(1.0)).abs() < 1e-15);
    assert!(
        (p.k[2] - 0.8 * kb(1.0)).abs() < 1e-15,
        "an agent with d_i = 0 gets the graph-free bound"
    );
    // Through a scenario: k at 80 % holds, k at 120 % fails, and the margins say by how much.
    for (frac, holds) in [(0.8, true), (1.2, false)] {
        let (mut sc, _) = load("thm2_asymmetric");
        sc.controller.params = Some(ParamSpec::Design(Fractions {
            k: frac,
            ..Fractions::default()
        }));
        let p = validate(&sc);
        let c = conditions::evaluate(&p);
        for q in c.inequalities.iter().filter(|q| q.name.starts_with("k_i")) {
            assert_eq!(q.holds, holds, "{q:?}");
            assert!((q.lhs / q.rhs - frac).abs() < 1e-12);
        }
    }
    let _ = PerAgent::All(0.0);
}

// Moved from the library's unit tests (the library has none: `cargo test` then compiles it
// once, not a second time in test mode).
mod lists {
    use consensus_mc::controller::baseline::defaults;
    use consensus_mc::scenario::{LawSpec, SwitchingSpec};

    /// Each baseline's `kind` in scenarios is its file's name, and its defaults pass its checks.
    #[test]
    fn every_baseline_is_named_by_its_file() {
        assert!(LawSpec::BASELINES.len() >= 5);
        for (law, name) in defaults().into_iter().zip(LawSpec::BASELINES) {
            assert_eq!(law.name(), *name);
            assert!(!law.is_paper());
            law.check_gains().unwrap();
        }
    }

    /// Each term's `kind` in scenarios is its file's name, and the default is the paper's.
    #[test]
    fn every_switching_term_is_named_by_its_file() {
        assert_eq!(SwitchingSpec::default().name(), SwitchingSpec::ALL[0]);
        assert!(SwitchingSpec::default().is_paper() && SwitchingSpec::default().theorems());
        for name in SwitchingSpec::ALL {
            let spec: Result<SwitchingSpec, _> = toml::from_str(&format!("kind = \"{name}\""));
            match spec {
                Ok(spec) => {
                    assert_eq!(spec.name(), *name);
                    spec.check().unwrap();
                }
                // A term with parameters has no defaults: it is named, and asks for them.
                Err(e) => assert!(e.to_string().contains("missing field"), "{name}: {e}"),
            }
        }
    }
}
