//! Bad scenario files get a clear error naming the field (and agent) and the reason.

mod common;
use common::scenario_path;
use consensus_mc::scenario;

/// Applies `edit` to the JSON of `base` and returns the load error text.
fn error_of(base: &str, edit: impl Fn(&mut serde_json::Value)) -> String {
    let text = std::fs::read_to_string(scenario_path(base)).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    edit(&mut v);
    let dir = std::env::temp_dir().join(format!("cmc-input-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.json");
    std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    match scenario::load(&path) {
        Ok(_) => panic!("{base}: the edit was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn malformed_scenarios_are_rejected_with_the_field_and_reason() {
    use serde_json::json;
    type Edit = Box<dyn Fn(&mut serde_json::Value)>;
    let cases: Vec<(&str, Edit, &[&str])> = vec![
        (
            "thm1_symmetric",
            Box::new(|v| v["controller"]["gain"] = json!(1.0)),
            &["unknown field `gain`", "controller"],
        ),
        (
            "thm1_symmetric",
            Box::new(|v| v["step"] = json!("fast")),
            &["step", "invalid type"],
        ),
        (
            "thm1_symmetric",
            Box::new(|v| v["step"] = json!(-1e-3)),
            &["step", "must be > 0"],
        ),
        (
            "thm1_symmetric",
            Box::new(|v| v["initial"]["v"][2] = json!(1.2)),
            &["initial.v", "agent 2", "outside the velocity bounds"],
        ),
        (
            "thm1_symmetric",
            Box::new(|v| v["initial"]["x"] = json!([0.0, 1.0])),
            &["initial.x", "has 2 values", "6 agents"],
        ),
        (
            "thm1_symmetric",
            Box::new(|v| v["uncertainty"]["b"][4]["terms"][0]["amplitude"] = json!(0.5)),
            &["uncertainty.b[4]", "agent 4", "[0.5, 1.5]", "b_min, b_max"],
        ),
        (
            "thm1_symmetric",
            Box::new(|v| v["limits"]["tau_max"] = json!(2.0)),
            &["Assumption 1", "tau_max"],
        ),
        (
            "thm1_symmetric",
            Box::new(|v| v["graph"]["edges"][0] = json!([0, 0, 0.3])),
            &["graph.edges[0]", "self loop"],
        ),
        (
            "thm1_symmetric",
            Box::new(|v| v["graph"]["edges"][1] = json!([9, 1, 0.3])),
            &["graph.edges[1]", "outside 0..6"],
        ),
        (
            "thm1_symmetric",
            Box::new(|v| v["graph"]["edges"][1] = json!([0, 1, -0.3])),
            &["graph.edges[1]", "must be finite and > 0"],
        ),
        (
            "thm1_symmetric",
            Box::new(|v| v["horizon"] = json!(10.0005)),
            &["horizon", "multiple of step"],
        ),
        (
            "thm1_symmetric",
            Box::new(|v| v["controller"]["params"]["design"]["m"] = json!(1.0)),
            &["z", "must be finite and > 0"],
        ),
        (
            "thm1_symmetric",
            Box::new(|v| {
                v["controller"]["switching"] = json!({"kind": "boundary_layer", "phi": 0.0})
            }),
            &["controller.switching.phi", "> 0"],
        ),
        (
            "thm1_symmetric",
            Box::new(|v| v["controller"]["reference"] = json!("sliding")),
            &["controller.reference", "unknown variant"],
        ),
        (
            "thm1_symmetric",
            Box::new(|v| v["initial"]["xhat"] = json!([0, 0, 0, 0, 0, 0])),
            &["initial.xhat", "only the filtered"],
        ),
        (
            "thm1_symmetric",
            Box::new(|v| v["limits"]["phi_max"] = json!(0.5)),
            &["limits.phi_max", "only a manipulator"],
        ),
        (
            "thm3_manipulator",
            Box::new(|v| v["plant"]["phi"] = json!(0.9)),
            &["plant.phi", "agent 0", "phi_max"],
        ),
        (
            "thm3_manipulator",
            Box::new(|v| v["limits"]["g_max"] = json!(1.5)),
            &["Assumption 3"],
        ),
        (
            "switching_uncertainty",
            Box::new(|v| v["uncertainty"]["tau"]["levels"] = json!([0.3, -0.3])),
            &["uncertainty.tau", "one more level than switch times"],
        ),
    ];
    for (base, edit, needles) in cases {
        let msg = error_of(base, edit);
        assert!(
            msg.contains("bad.json"),
            "the message names the file: {msg}"
        );
        for needle in needles {
            assert!(msg.contains(needle), "expected `{needle}` in: {msg}");
        }
    }
}

#[test]
fn parse_errors_give_line_and_column() {
    let dir = std::env::temp_dir().join(format!("cmc-parse-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("broken.json");
    std::fs::write(&path, "{\n  \"step\": 0.001,\n  \"horizon\": ,\n}").unwrap();
    let msg = scenario::load(&path).unwrap_err().to_string();
    assert!(msg.contains("broken.json:3:"), "{msg}");
}

#[test]
fn every_shipped_scenario_loads() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/scenarios");
    let mut count = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "json") {
            scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
            count += 1;
        }
    }
    assert!(count >= 13, "{count}");
}

#[test]
fn the_documented_example_is_a_valid_scenario() {
    let doc = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/scenario.md"),
    )
    .unwrap();
    let start = doc
        .find("```json\n")
        .expect("docs/scenario.md has a JSON example")
        + 8;
    let end = start + doc[start..].find("```").unwrap();
    let sc = scenario::parse(&doc[start..end], "docs/scenario.md".as_ref())
        .unwrap_or_else(|e| panic!("{e}"));
    scenario::validate(&sc).unwrap_or_else(|e| panic!("docs/scenario.md: {e}"));
}
