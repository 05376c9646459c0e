//! The softsign reference of ARCHITECTURE.md ("A new reference velocity"), in a copy of the
//! workspace with its entry and file applied: it is a reference of every list, a scenario
//! names it, the conditions report says no theorem covers it, and the step loop runs its law.

use consensus_mc::controller::reference::facts;
use consensus_mc::scenario::{self, ReferenceKind};
use consensus_mc::{conditions, sim};

#[test]
fn the_softsign_reference_is_a_reference_of_every_list() {
    assert!(ReferenceKind::ALL.contains(&ReferenceKind::Softsign));
    assert_eq!(ReferenceKind::Softsign.name(), "softsign");
    assert!(!facts(ReferenceKind::Softsign).theorem());
    assert!(
        consensus_mc::controller::every_law()
            .iter()
            .any(|&(_, r, _)| r == ReferenceKind::Softsign)
    );
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("sweeps/scenarios/thm1_symmetric.json");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replacen("\"reference\": \"tanh\"", "\"reference\": \"softsign\"", 1);
    let sc = scenario::parse(&text, &path).unwrap();
    assert_eq!(sc.controller.reference, Some(ReferenceKind::Softsign));
    let p = scenario::validate(&sc).unwrap();
    let c = conditions::evaluate(&p);
    assert!(!c.theorem && !c.proven && c.fixed_time.bound.is_none());

    let mut tr = sim::Trace::new(usize::MAX);
    let m = sim::simulate(&p, &mut sim::Workspace::new(), Some(&mut tr));
    assert!(m.peak_abs_u <= p.limits.u_max && m.peak_abs_u > 0.0);
    // The law at the first sample: r_i = v_r - m y / (1 + |y|), y = k_i eta_i / m.
    let mut eta = vec![0.0; p.n()];
    p.graph.laplacian_apply(&p.x0, &mut eta);
    let g = &p.gains;
    for i in 0..p.n() {
        let y = eta[i] * (g.k[i] / g.m);
        let want = g.v_r - y / (y.abs() + 1.0) * g.m;
        assert!((tr.r[i] - want).abs() <= 1e-12 * g.m, "agent {i}: r = {}, want {want}", tr.r[i]);
        assert!((tr.r[i] - g.v_r).abs() < g.m);
    }
}
