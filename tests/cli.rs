//! The command line: exit codes, `--json`, `--trace`.

mod common;
use common::{bin, scenario_path};

#[test]
fn conditions_exit_codes() {
    let ok = bin()
        .args(["conditions"])
        .arg(scenario_path("thm1_symmetric"))
        .output()
        .unwrap();
    assert_eq!(
        ok.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&ok.stdout)
    );
    assert!(String::from_utf8_lossy(&ok.stdout).contains("every condition holds"));
    let fail = bin()
        .args(["conditions"])
        .arg(scenario_path("no_spanning_tree"))
        .output()
        .unwrap();
    assert_eq!(fail.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&fail.stdout).contains("has a spanning tree — FAILS"));
    let bad = bin()
        .args(["conditions", "/nonexistent/scenario.json"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("/nonexistent/scenario.json"));
}

#[test]
fn simulate_json_and_trace() {
    let dir = std::env::temp_dir().join(format!("cmc-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let trace = dir.join("trace.arrow");
    let out = bin()
        .args(["simulate", "--json", "--trace-samples", "100", "--trace"])
        .arg(&trace)
        .arg(scenario_path("thm2_asymmetric"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["outcome"], "converged");
    assert!(v["consensus_time"].as_f64().unwrap() > 0.0);

    let file = std::fs::File::open(&trace).unwrap();
    let reader = arrow_ipc::reader::FileReader::try_new(file, None).unwrap();
    let schema = reader.schema();
    let names: Vec<_> = schema.fields().iter().map(|f| f.name().clone()).collect();
    assert_eq!(names, ["t", "agent", "x", "v", "u", "e", "r"]);
    let rows: usize = reader.map(|b| b.unwrap().num_rows()).sum();
    assert_eq!(rows, 100 * 6, "100 time samples of 6 agents");
}
