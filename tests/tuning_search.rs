//! `tuning.method = "cmaes"`: every law gets the same number of evaluations, every candidate
//! lies in its ranges and its scores are its rows' (recomputed from the generation files), the
//! chosen candidate is the best of all under the ranking (the constraint, the objective, then
//! IAE and t100), the edges reported are the chosen values' edges, the search and its files are
//! the same whatever the thread count, the paper's law keeps the conditions at its chosen gains,
//! and bad ranges and settings are errors naming their key.

use std::cmp::Ordering;
use std::path::{Path, PathBuf};

use consensus_mc::error::InputError;
use consensus_mc::store::table::Table;
use consensus_mc::studies::tune::{self, Candidate, TuneOptions};

fn text(tuning: &str, variants: &str) -> String {
    format!(
        r#"name = "search_test"
seed = 5
runs = 4
step = 1e-3
horizon = 4.0

[tuning]
runs = 3
objective = ["max consensus_rate", "min rmst"]
method = "cmaes"
{tuning}

[[tuning.arms]]
name = "smooth"
uncertainty = {{ b = {{ kind = "sines" }}, tau = {{ kind = "sines" }} }}

[plant]
kind = "double_integrator"

[limits]
v_min = -1.0
v_max = 1.0
u_max = 2.0
b_min = 0.8
b_max = 1.2
tau_max = 0.3

[graph]
family = "strongly_connected"
n = 4
p = 0.5
weights = "uniform"
w_lo = 0.5
w_hi = 1.0

[uncertainty]
b = {{ kind = "constant" }}
tau = {{ kind = "constant" }}

[initial]
x_spread = 0.5
velocity = "uniform"

{variants}
"#
    )
}

const TUNING: &str = "evaluations = 8\npopulation = 4";

const VARIANTS: &str = r#"[[variants]]
label = "tanh_sign"
reference = "tanh"
design = { alpha = { tune = [0.1, 0.9] }, k = { tune = [0.05, 0.95] } }

[[variants]]
label = "saturated_pd"
law = { kind = "saturated_pd", k_p = { tune = [0.5, 50.0], scale = "log" }, k_d = 2.0 }

[[variants]]
label = "fixed_pd"
law = { kind = "saturated_pd", k_p = 1.0, k_d = 2.0 }
"#;

fn plan(tuning: &str, variants: &str) -> Result<tune::TunePlan, InputError> {
    tune::plan_text(&text(tuning, variants), Path::new("search_test.toml"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("s18-search-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn opts(out: &Path, threads: usize) -> TuneOptions {
    TuneOptions {
        out: out.to_path_buf(),
        threads: Some(threads),
        force: false,
        resume: false,
        progress: false,
        stop: None,
        command: "test".into(),
    }
}

/// The ranking written out independently of the engine's: under `bound` the violation rate,
/// then max consensus rate, min rmst, min iae_mean, min t100_rmst (undefined last).
fn rank(a: &Candidate, b: &Candidate, bound: bool) -> Ordering {
    let key = |c: &Candidate| -> Vec<f64> {
        let g = |n: &str| c.stats[n].filter(|x| !x.is_nan());
        let mut k = Vec::new();
        if bound {
            k.push(g("violation_rate").unwrap_or(f64::INFINITY));
        }
        k.push(-g("consensus_rate").unwrap_or(f64::NEG_INFINITY));
        for n in ["rmst", "iae_mean", "t100_rmst"] {
            k.push(g(n).unwrap_or(f64::INFINITY));
        }
        k
    };
    let (x, y) = (key(a), key(b));
    x.iter()
        .zip(&y)
        .map(|(p, q)| p.total_cmp(q))
        .find(|o| *o != Ordering::Equal)
        .unwrap_or(Ordering::Equal)
}

#[test]
fn every_law_gets_the_same_budget_and_the_best_candidate_is_chosen() {
    let plan = plan(TUNING, VARIANTS).unwrap();
    let out = tmp("budget");
    let record = tune::tune(&plan, &opts(&out, 2)).unwrap();
    assert_eq!(record.method, "cmaes");
    assert_eq!(record.arms.len(), 2, "one record per constraint");
    // Two searched laws x 8 evaluations x 3 tuning runs, per constraint.
    assert_eq!(record.tuning_rows, 2 * 2 * 8 * 3);
    assert_eq!(record.evaluation_rows, 2 * 3 * 4);
    for a in &record.arms {
        let bound = a.constraint.as_deref() == Some("bound");
        assert_eq!(
            a.name,
            format!("smooth-{}", a.constraint.as_deref().unwrap())
        );
        // The generation files: every candidate's rows are its stats' rows.
        let files: Vec<&str> = a.tuning_file.split(", ").collect();
        assert_eq!(files.len(), 2, "two generations of four");
        let tables: Vec<Table> = files
            .iter()
            .map(|f| Table::read(&out.join(f)).unwrap())
            .collect();
        for l in &a.laws {
            if l.law == "fixed_pd" {
                assert!(l.candidates.is_empty() && l.chosen_point.is_empty());
                assert_eq!(l.note.as_deref(), Some("no range: evaluated as written"));
                continue;
            }
            assert_eq!(l.candidates.len(), 8, "{}: the same budget", l.law);
            for c in &l.candidates {
                for ((key, x), r) in c.point.iter().zip(&l.ranges) {
                    assert_eq!(key, &r.key);
                    assert!(r.lo <= *x && *x <= r.hi, "{}: {key} = {x} outside", c.label);
                }
                let mut n = 0;
                let mut converged = 0;
                let mut violated = 0;
                for t in &tables {
                    let labels = t.str("variant").unwrap();
                    let outcome = t.str("outcome").unwrap();
                    let excess = t.f64("v_excess").unwrap();
                    let allow = t.f64("allowance").unwrap();
                    for i in 0..t.rows {
                        if labels[i].as_deref() == Some(c.label.as_str()) {
                            n += 1;
                            converged += (outcome[i].as_deref() == Some("converged")) as usize;
                            violated += (excess[i].unwrap() > allow[i].unwrap()) as usize;
                        }
                    }
                }
                assert_eq!(n, 3, "{}: one row per tuning run", c.label);
                assert_eq!(c.stats["consensus_rate"], Some(converged as f64 / 3.0));
                assert_eq!(c.stats["violation_rate"], Some(violated as f64 / 3.0));
                assert_eq!(c.admissible, !bound || violated == 0, "{}", c.label);
            }
            let best = l.candidates.iter().find(|c| c.rank == 1).unwrap();
            assert_eq!(l.chosen, best.label);
            assert_eq!(l.chosen_point, best.point);
            for c in &l.candidates {
                assert_ne!(
                    rank(c, best, bound),
                    Ordering::Less,
                    "{} ranks above the chosen {}",
                    c.label,
                    best.label
                );
            }
            // The edges said are the chosen values within 1 % of an end.
            let edges: Vec<String> = l
                .ranges
                .iter()
                .zip(&l.chosen_point)
                .filter_map(|(r, (_, x))| {
                    let u = r.unit(*x);
                    (u <= 0.01)
                        .then(|| format!("{} lower", r.key))
                        .or_else(|| (u >= 0.99).then(|| format!("{} upper", r.key)))
                })
                .collect();
            assert_eq!(l.edges, edges);
        }
        // The evaluation runs every law at its chosen gains; the paper's law keeps every
        // condition there (its ranges are inside the proven region).
        let et = Table::read(&out.join(&a.evaluation_file)).unwrap();
        let labels = et.str("variant").unwrap();
        let hold = et.bool("conditions_hold").unwrap();
        for i in 0..et.rows {
            if labels[i].as_deref() == Some("tanh_sign") {
                assert_eq!(hold[i], Some(true), "row {i}");
            }
        }
    }
    let report = out.join("report");
    tune::write_report(&out, &report, "tanh_sign").unwrap();
    let page = std::fs::read_to_string(report.join("README.md")).unwrap();
    for needle in [
        "Search: CMA-ES",
        "### Ranges searched",
        "## What the velocity bound costs",
        "smooth-free",
        "smooth-bound",
    ] {
        assert!(page.contains(needle), "{needle} missing from the report");
    }

    // The same search and the same bytes with one thread.
    let out2 = tmp("budget-again");
    let again = tune::tune(&plan, &opts(&out2, 1)).unwrap();
    assert_eq!(again, record);
    for f in [
        "smooth-free.arrow",
        "smooth-bound.arrow",
        "tuning-smooth-bound-g02.arrow",
        "tuning.json",
    ] {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(out2.join(f)).unwrap(),
            "{f}"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&out2);
}

fn key_of(e: InputError) -> (String, String) {
    match e {
        InputError::Spec { key, reason, .. } => (key, reason),
        other => panic!("expected a key error, got {other}"),
    }
}

#[test]
fn a_range_of_a_law_that_claims_the_bound_stays_inside_the_proven_region() {
    // k at 1.0 of its bound: the strict k condition fails there.
    let v = VARIANTS.replace("k = { tune = [0.05, 0.95] }", "k = { tune = [0.05, 1.0] }");
    let (key, reason) = key_of(plan(TUNING, &v).unwrap_err());
    assert_eq!(key, "variants[0].design.k.tune");
    assert!(reason.contains("proven region"), "{reason}");
    // The ablation claims nothing: the same range is accepted.
    let v = VARIANTS
        .replace("k = { tune = [0.05, 0.95] }", "k = { tune = [0.05, 1.0] }")
        .replace("reference = \"tanh\"", "reference = \"linear\"");
    plan(TUNING, &v).unwrap();
}

#[test]
fn bad_ranges_and_settings_name_their_key() {
    let cases: [(&str, String, &str, &str); 8] = [
        (
            TUNING,
            VARIANTS.replace(
                "[0.5, 50.0], scale = \"log\"",
                "[0.0, 50.0], scale = \"log\"",
            ),
            "variants[1].law.k_p.tune",
            "lo > 0",
        ),
        (
            TUNING,
            VARIANTS.replace("[0.1, 0.9]", "[0.9, 0.1]"),
            "variants[0].design.alpha.tune",
            "lo < hi",
        ),
        (
            TUNING,
            VARIANTS.replace("scale = \"log\"", "scale = \"ln\""),
            "variants[1].law.k_p.scale",
            "\"log\"",
        ),
        (
            "evaluations = 10\npopulation = 4",
            VARIANTS.to_string(),
            "tuning.evaluations",
            "multiple",
        ),
        (
            "population = 2",
            VARIANTS.to_string(),
            "tuning.population",
            "at least 4",
        ),
        (
            "constraints = [\"free\", \"tight\"]",
            VARIANTS.to_string(),
            "tuning.constraints[1]",
            "\"bound\"",
        ),
        (
            "velocity_bound = true",
            VARIANTS.to_string(),
            "tuning.velocity_bound",
            "every law",
        ),
        (
            TUNING,
            VARIANTS.replace(
                "k_d = 2.0 }\n\n[[variants]]",
                "k_d = [1.0, 2.0] }\n\n[[variants]]",
            ),
            "variants",
            "a list is a grid",
        ),
    ];
    for (t, v, want_key, want) in cases {
        let (key, reason) = key_of(plan(t, &v).unwrap_err());
        assert_eq!(key, want_key, "{reason}");
        assert!(reason.contains(want), "{want_key}: {reason}");
    }
    // A range without the method that searches it.
    let grid = text("", VARIANTS).replace("method = \"cmaes\"\n", "");
    let (key, reason) = key_of(tune::plan_text(&grid, Path::new("g.toml")).unwrap_err());
    assert_eq!(key, "tuning.method");
    assert!(reason.contains("cmaes"), "{reason}");
}
