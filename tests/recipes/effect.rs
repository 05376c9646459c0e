//! The check of ARCHITECTURE.md's worked example of "A new implementation effect", the
//! actuator dead zone: in a copy of the workspace with the example's entry added last to
//! `for_each_effect!` (`core/src/spec.rs`) and its file written to
//! `core/src/effects/dead_zone.rs`, this file (copied to `tests/effect.rs` and run with
//! `cargo test --test effect`) shows that the one entry and the one file made the scenario
//! field, its check, its step in the loop, the sweep key and the results column.
//!
//! It is not compiled in the normal build: `tests/recipes/` is not a test target (cargo
//! discovers only the files directly under `tests/`), and without the example
//! `EffectsSpec::dead_zone` does not exist.

use std::path::Path;

use consensus_mc::effects::AgentEffects;
use consensus_mc::scenario::{self, EffectsSpec, Scenario};
use consensus_mc::sim::{self, RunMetrics, Workspace};
use consensus_mc::store::row::{EFFECT_COLUMNS, schema};
use consensus_mc::sweep::Sweep;

fn thm1() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/scenarios/thm1_symmetric.json");
    let (mut sc, _) = scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    sc.horizon = 5.0;
    sc
}

fn with_dead_zone(sc: &Scenario, w: Option<f64>) -> Scenario {
    let mut s = sc.clone();
    s.effects = Some(EffectsSpec {
        dead_zone: w,
        ..EffectsSpec::default()
    });
    s
}

fn run(sc: &Scenario) -> RunMetrics {
    let p = scenario::validate(sc).unwrap_or_else(|e| panic!("{e}"));
    sim::simulate(&p, &mut Workspace::new(), None)
}

#[test]
fn a_dead_zone_is_a_field_a_check_and_a_step() {
    let sc = thm1();
    let ideal = format!("{:?}", run(&sc));
    // Without a dead zone the effect stage is the ideal loop, bit for bit.
    assert_eq!(format!("{:?}", run(&with_dead_zone(&sc, None))), ideal);
    // Every |u| of this run is above 1.18 (the paper's law with sgn(e_i) switches between
    // two levels of about 1.19 and u_max = 2), so a dead zone of 0.5 never acts: the run is
    // the ideal one, bit for bit.
    assert_eq!(format!("{:?}", run(&with_dead_zone(&sc, Some(0.5)))), ideal);
    // Compiled into the problem.
    let w = 0.75 * sc.limits.u_max;
    let p = scenario::validate(&with_dead_zone(&sc, Some(w))).unwrap();
    let e = p.effects.as_ref().expect("effects");
    assert!(e.agent.dead_zone.is_some());
    assert!(e.describe().contains("dead zone"), "{}", e.describe());
    // A dead zone of three quarters of the input bound changes the run.
    let wide = format!("{:?}", run(&with_dead_zone(&sc, Some(w))));
    assert_ne!(wide, ideal);
    // The scenario field round-trips through JSON under its name.
    let json = serde_json::to_string(&with_dead_zone(&sc, Some(w)).effects).unwrap();
    assert!(json.contains("\"dead_zone\":1.5"), "{json}");
    // The check names the key and the reason.
    for bad in [0.0, -1.0, f64::NAN] {
        let err = scenario::validate(&with_dead_zone(&sc, Some(bad)))
            .err()
            .expect("a bad level is refused")
            .to_string();
        assert!(
            err.contains("effects.dead_zone") && err.contains("> 0"),
            "{err}"
        );
    }
}

/// The CI sweep's scenario (its graph, limits, uncertainty, design) with `[effects]` holding a
/// rate limit and the line `dead_zone`, and one variant.
fn sweep_text(dead_zone: &str) -> String {
    let ci = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/ci.toml"))
        .unwrap();
    let head = &ci[..ci.find("[[variants]]").unwrap()];
    format!(
        "{head}[effects]\nrate_limit = 50.0\n{dead_zone}\n\n\
         [[variants]]\nlabel = \"tanh_sign\"\nreference = \"tanh\"\n"
    )
    .replace("horizon = 45.0", "horizon = 1.0")
}

#[test]
fn a_dead_zone_is_a_sweep_key_and_a_column() {
    let path = Path::new("dead_zone.toml");
    let sweep = Sweep::parse(&sweep_text("dead_zone = [0.1, 0.5]"), path)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(sweep.grid_points(), 2);
    let sc = sweep.scenario_of(sweep.runs, None).unwrap();
    let e = sc.effects.as_ref().expect("effects");
    assert_eq!(e.dead_zone, Some(0.5));
    assert_eq!(e.rate_limit, Some(50.0));
    // Every value the key can take is checked, and the error names the key.
    for bad in ["dead_zone = 0.0", "dead_zone = { uniform = [-1.0, 1.0] }"] {
        let err = Sweep::parse(&sweep_text(bad), path)
            .err()
            .expect("a bad level is refused")
            .to_string();
        assert!(err.contains("effects.dead_zone"), "{err}");
    }
    // The results column, after the list's earlier effects and before `world`.
    let names: Vec<&str> = EFFECT_COLUMNS.iter().map(|c| c.0).collect();
    let at = names
        .iter()
        .position(|&n| n == "dead_zone")
        .expect("a column");
    let before = |n: &str| names.iter().position(|&m| m == n).expect("a column") < at;
    assert!(before("rate_limit") && before("actuator_lag") && before("quantisation_level"));
    assert_eq!(names[at + 1], "world");
    assert!(schema(true).field_with_name("dead_zone").is_ok());
    assert!(schema(false).field_with_name("dead_zone").is_err());
    assert_eq!(AgentEffects::NAMES.last(), Some(&"dead_zone"));
}
