//! The smooth sign of ARCHITECTURE.md ("A new switching term"), in a copy of the workspace
//! with its entry and file applied: a scenario and a sweep name it with its parameter, the
//! parameter is checked, the conditions report says no theorem covers it as stated, and the
//! step loop runs it, in its fast copy and in its general one with the same bits.

use consensus_mc::scenario::{self, SwitchingSpec};
use consensus_mc::{conditions, sim};

#[test]
fn the_smooth_sign_is_a_switching_term_of_every_list() {
    assert!(SwitchingSpec::ALL.contains(&"smooth_sign"));
    assert!(SwitchingSpec::EXAMPLES.contains(&SwitchingSpec::SmoothSign { eps: 0.05 }));
    let spec: SwitchingSpec =
        serde_json::from_str(r#"{"kind": "smooth_sign", "eps": 0.02}"#).unwrap();
    assert_eq!(spec, SwitchingSpec::SmoothSign { eps: 0.02 });
    assert_eq!(spec.parameters(), vec![("eps", 0.02)]);
    assert!(!spec.theorems());
    assert_eq!(spec.given_width(), Some(0.02));
    let bad = SwitchingSpec::SmoothSign { eps: -1.0 }.check().unwrap_err();
    assert_eq!(bad.0, "eps");

    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("sweeps/scenarios/thm1_symmetric.json");
    let (mut sc, _) = scenario::load(&path).unwrap();
    sc.controller.switching = spec;
    let p = scenario::validate(&sc).unwrap();
    assert!(!conditions::evaluate(&p).proven);
    let m = sim::simulate(&p, &mut sim::Workspace::new(), None);
    let general = sim::simulate_general(&p, &mut sim::Workspace::new(), None);
    assert_eq!(m, general, "the fast and the general copy give the same bits");
    assert!(m.peak_abs_u <= p.limits.u_max && m.peak_abs_u > 0.0);
    // Smooth: far less chattering than the paper's sgn on the same scenario.
    let (_, sign) = scenario::load(&path).unwrap();
    let sign = sim::simulate(&sign, &mut sim::Workspace::new(), None);
    assert!(m.chattering < sign.chattering / 10.0, "{} vs {}", m.chattering, sign.chattering);
}

#[test]
fn a_sweep_grids_the_smooth_signs_parameter() {
    // The CI sweep's scenario (its graph, limits, uncertainty, design), with one variant.
    let ci = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/ci.toml"))
        .unwrap();
    let head = &ci[..ci.find("[[variants]]").unwrap()];
    let toml = format!(
        "{head}[[variants]]\nlabel = \"smooth\"\nreference = \"tanh\"\n\
         switching = {{ kind = \"smooth_sign\", eps = [0.01, 0.1] }}\n"
    )
    .replace("horizon = 45.0", "horizon = 1.0");
    let s = consensus_mc::sweep::Sweep::parse(&toml, "smooth_sign.toml".as_ref())
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.variants.len(), 2, "one variant per value of eps");
    let rows = consensus_mc::mc::run::rows_of_run(&s, 0, &mut consensus_mc::sim::Workspace::new());
    assert_eq!(rows.len(), 2);
    for r in &rows {
        assert_eq!(r.switching, "smooth_sign");
        assert!(r.metrics.is_some(), "{:?}", r.message);
    }
    assert_eq!(rows[0].switching_phi, Some(0.01));
}
