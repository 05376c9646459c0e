//! The smooth saturated PD law of ARCHITECTURE.md ("A new baseline law"), in a copy of the
//! workspace with its entry and file applied: a scenario names it with its default gains, the
//! gains are checked, the conditions report says no theorem covers it, and the step loop runs
//! it within the input bound, in its fast copy and in its general one with the same bits.

use consensus_mc::controller::baseline::defaults;
use consensus_mc::scenario::{self, ControllerSpec, LawSpec, SwitchingSpec};
use consensus_mc::{conditions, sim};

#[test]
fn the_tanh_pd_law_is_a_baseline_of_every_list() {
    assert!(LawSpec::BASELINES.contains(&"tanh_pd"));
    let law: LawSpec = serde_json::from_str(r#"{"kind": "tanh_pd"}"#).unwrap();
    assert_eq!(law, LawSpec::TanhPd { k_p: 1.0, k_d: 2.0 });
    assert!(defaults().contains(&law));
    assert_eq!(law.gains(), vec![("k_p", 1.0), ("k_d", 2.0)]);
    assert!(LawSpec::TanhPd { k_p: -1.0, k_d: 2.0 }.check_gains().is_err());

    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("sweeps/scenarios/thm1_symmetric.json");
    let (mut sc, _) = scenario::load(&path).unwrap();
    sc.controller = ControllerSpec {
        law,
        reference: None,
        switching: SwitchingSpec::default(),
        params: None,
    };
    let p = scenario::validate(&sc).unwrap();
    let c = conditions::evaluate(&p);
    assert!(!c.theorem && c.fixed_time.bound.is_none());
    let mut tr = sim::Trace::new(usize::MAX);
    let m = sim::simulate(&p, &mut sim::Workspace::new(), Some(&mut tr));
    let general = sim::simulate_general(&p, &mut sim::Workspace::new(), None);
    assert_eq!(m, general, "the fast and the general copy give the same bits");
    assert!(m.peak_abs_u <= p.limits.u_max && m.peak_abs_u > 0.0);
    // The law at the first sample: u_i = u_max tanh(-k_p eta_i - k_d (v_i - v_r)).
    let mut eta = vec![0.0; p.n()];
    p.graph.laplacian_apply(&p.x0, &mut eta);
    for i in 0..p.n() {
        let want = p.limits.u_max * (-eta[i] - 2.0 * (p.v0[i] - p.gains.v_r)).tanh();
        assert!((tr.u[i] - want).abs() <= 1e-12, "agent {i}: u = {}, want {want}", tr.u[i]);
    }
}
