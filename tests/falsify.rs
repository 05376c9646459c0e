//! `consensus-mc falsify`: the search finds a velocity violation where one exists (the margin
//! `m` free beyond its bound `Delta`, with the hypotheses not required), finds none inside
//! the hypotheses with the same budget, ranks and reports as documented, its worst candidate
//! replays with `simulate` to the same metrics, the same seed gives the same record whatever
//! the thread count, and bad input names its key.

mod common;

use std::path::Path;

use common::{bin, tmpdir};
use consensus_mc::studies::falsify::{self, Falsified};

/// `thm1_symmetric` with explicit gains (so that `m` can pass `Delta`) and a spread wide
/// enough for `tanh` to saturate, `T = 10 s`.
fn scenario(dir: &Path) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("sweeps/scenarios/thm1_symmetric.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["controller"]["params"] = serde_json::json!({
        "explicit": { "m": 0.9, "alpha": 1.0, "z": 0.05, "k": 0.3, "gamma": 1.5 }
    });
    v["initial"]["x"] = serde_json::json!([-20.0, 15.0, -5.0, 25.0, 8.0, -12.0]);
    v["horizon"] = serde_json::json!(10.0);
    std::fs::write(
        dir.join("s.json"),
        serde_json::to_string_pretty(&v).unwrap(),
    )
    .unwrap();
}

fn spec(
    dir: &Path,
    name: &str,
    m_hi: f64,
    require: bool,
    evaluations: usize,
) -> std::path::PathBuf {
    let f = dir.join(name);
    std::fs::write(
        &f,
        format!(
            r#"scenario = "s.json"
objective = "v_excess"
seed = 4
evaluations = {evaluations}
population = 8
require_conditions = {require}

[free]
"controller.params.explicit.m" = [0.5, {m_hi}]
"initial.v.0" = [-1.0, 1.0]
"initial.v.3" = [-1.0, 1.0]
"#
        ),
    )
    .unwrap();
    f
}

#[test]
fn the_search_finds_a_violation_outside_the_hypotheses_and_none_inside() {
    let dir = tmpdir("falsify");
    scenario(&dir);
    // m up to 1.5 Delta, hypotheses not required: m > Delta lets the reference leave the bounds.
    let outside = falsify::falsify(
        &spec(&dir, "out.toml", 1.5, false, 64),
        &dir.join("o"),
        Some(2),
    )
    .unwrap();
    let w = &outside.evaluations[outside.worst];
    assert!(w.objective.unwrap() > 0.05, "{:?}", w);
    assert!(!w.inside, "the violation is outside the hypotheses");
    assert!(w.point[0] > 1.0, "m = {} beyond Delta = 1", w.point[0]);
    assert!(
        !outside.counterexample,
        "outside the hypotheses it is no counterexample"
    );

    // The same search with m below Delta and the hypotheses required: none.
    let inside = falsify::falsify(
        &spec(&dir, "in.toml", 0.999, true, 64),
        &dir.join("i"),
        Some(2),
    )
    .unwrap();
    assert!(!inside.counterexample);
    let w = &inside.evaluations[inside.worst];
    assert!(w.inside && w.objective.unwrap() <= 0.0, "{w:?}");
    // The worst candidate is the first in the documented ranking: inside first, then the
    // largest objective.
    for e in inside.evaluations.iter().filter(|e| e.inside) {
        assert!(e.objective.unwrap() <= w.objective.unwrap());
    }
    assert_eq!(inside.evaluations.len(), 64);
    for e in &inside.evaluations {
        assert!((0.5..=0.999).contains(&e.point[0]));
    }

    // worst.json replays with `simulate` to the recorded v_excess.
    let o = bin()
        .args(["simulate", "--json"])
        .arg(dir.join("i/worst.json"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(m["v_excess"].as_f64(), w.v_excess);

    // The same seed, the same record, with one thread; the CLI exits 0 (no counterexample).
    let again = falsify::falsify(
        &spec(&dir, "in.toml", 0.999, true, 64),
        &dir.join("i1"),
        Some(1),
    )
    .unwrap();
    assert_eq!(again, inside);
    let st = bin()
        .arg("falsify")
        .arg(dir.join("in.toml"))
        .arg("--out")
        .arg(dir.join("cli"))
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(0));
    let rec: Falsified =
        serde_json::from_str(&std::fs::read_to_string(dir.join("cli/falsify.json")).unwrap())
            .unwrap();
    assert_eq!(rec, inside);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_falsification_files_name_their_key() {
    let dir = tmpdir("falsify-bad");
    scenario(&dir);
    let good = std::fs::read_to_string(spec(&dir, "g.toml", 0.999, true, 64)).unwrap();
    for (edit, key) in [
        (good.replace("\"v_excess\"", "\"speed\""), "objective"),
        (
            good.replace("evaluations = 64", "evaluations = 60"),
            "evaluations",
        ),
        (
            good.replace("population = 8", "population = 2"),
            "population",
        ),
        (
            good.replace("\"initial.v.3\"", "\"initial.w.3\""),
            "free.\"initial.w.3\"",
        ),
        (
            good.replace("[0.5, 0.999]", "[0.999, 0.5]"),
            "free.\"controller.params.explicit.m\"",
        ),
    ] {
        let f = dir.join("b.toml");
        std::fs::write(&f, &edit).unwrap();
        let o = bin()
            .arg("falsify")
            .arg(&f)
            .arg("--out")
            .arg(dir.join("b"))
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{key}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(key), "{key}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
