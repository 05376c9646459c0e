//! `consensus-mc tune`: the tuning set and the evaluation set are disjoint by construction
//! (replicates and streams), the arms share graphs and initial states, the chosen candidate is
//! the objective's best, the tuning record is in the evaluation file's metadata, and bad
//! `[tuning]` input is an error naming its key.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use consensus_mc::analysis::summary::summarize;
use consensus_mc::error::InputError;
use consensus_mc::store::table::Table;
use consensus_mc::studies::tune::{self, TuneOptions};

/// A small tuned sweep; `{tuning}` is the `[tuning]` section's body, `{variants}` the entries.
fn text(tuning: &str, variants: &str) -> String {
    format!(
        r#"name = "tune_test"
seed = 11
runs = 6
step = 1e-3
horizon = 3.0

[tuning]
{tuning}

[[tuning.arms]]
name = "nominal"
limits = {{ b_min = 1.0, b_max = 1.0, tau_max = 0.0 }}
uncertainty = {{ b = {{ kind = "constant" }}, tau = {{ kind = "constant", level = 0.0 }} }}

[[tuning.arms]]
name = "adversarial"
uncertainty = {{ b = {{ kind = "adversarial" }}, tau = {{ kind = "adversarial" }} }}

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
n = {{ choice = [4, 5] }}
p = 0.4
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

const TUNING: &str = r#"runs = 5
objective = ["max consensus_rate", "min rmst"]"#;

const VARIANTS: &str = r#"[[variants]]
label = "tanh_sign"
reference = "tanh"
design = { k = [0.4, 1.0] }

[[variants]]
label = "saturated_pd"
law = { kind = "saturated_pd", k_p = [1.0, 4.0], k_d = 2.0 }
"#;

fn plan(tuning: &str, variants: &str) -> Result<tune::TunePlan, InputError> {
    tune::plan_text(&text(tuning, variants), Path::new("tune_test.toml"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("s15-tuning-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn u64s(t: &Table, c: &str) -> Vec<u64> {
    t.u64(c).unwrap().iter().map(|x| x.unwrap()).collect()
}

#[test]
fn tuning_and_evaluation_are_disjoint_and_the_arms_share_their_scenarios() {
    let plan = plan(TUNING, VARIANTS).unwrap();
    // By construction: the tuning set starts at replicate_offset >= the evaluation's runs.
    assert!(plan.replicate_offset >= plan.runs as u64);
    for arm in &plan.arms {
        assert_eq!(arm.tuning.replicate_offset, plan.replicate_offset);
        assert_eq!(arm.tuning.runs, 5);
        assert_eq!(arm.tuning.seed, plan.seed);
    }
    let out = tmp("disjoint");
    let opts = TuneOptions {
        out: out.clone(),
        threads: Some(2),
        force: false,
        resume: false,
        progress: false,
        stop: None,
        command: "test".into(),
    };
    let record = tune::tune(&plan, &opts).unwrap();
    assert_eq!(record.arms.len(), 2);
    // Six evaluation runs x two laws, five tuning runs x four candidates, per arm.
    assert_eq!(record.evaluation_rows, 2 * 6 * 2);
    assert_eq!(record.tuning_rows, 2 * 5 * 4);

    let mut eval_graphs: Vec<BTreeMap<u64, (u64, f64, f64)>> = Vec::new();
    for arm in &record.arms {
        let tt = Table::read(&out.join(&arm.tuning_file)).unwrap();
        let et = Table::read(&out.join(&arm.evaluation_file)).unwrap();
        // Same master seed on both sides ...
        assert!(
            u64s(&tt, "seed")
                .iter()
                .chain(&u64s(&et, "seed"))
                .all(|&s| s == plan.seed)
        );
        // ... and no replicate, so no random stream (stream_base + 0..64), in common.
        let t_rep: BTreeSet<u64> = u64s(&tt, "replicate").into_iter().collect();
        let e_rep: BTreeSet<u64> = u64s(&et, "replicate").into_iter().collect();
        assert_eq!(e_rep, (0..6).collect());
        assert_eq!(
            t_rep,
            (plan.replicate_offset..plan.replicate_offset + 5).collect()
        );
        let streams = |t: &Table| -> BTreeSet<u64> {
            u64s(t, "stream_base")
                .into_iter()
                .flat_map(|b| b..b + 64)
                .collect()
        };
        assert!(streams(&tt).is_disjoint(&streams(&et)), "arm {}", arm.name);
        // The tuning scenarios are other scenarios: their initial disagreements differ.
        let d0 = |t: &Table| -> BTreeSet<u64> {
            t.f64("initial_disagreement")
                .unwrap()
                .iter()
                .map(|x| x.unwrap().to_bits())
                .collect()
        };
        assert!(d0(&tt).is_disjoint(&d0(&et)));

        // The evaluation runs each law once, under its entry's label, at the chosen gains.
        let labels: BTreeSet<String> = et
            .str("variant")
            .unwrap()
            .iter()
            .map(|x| x.clone().unwrap())
            .collect();
        assert_eq!(
            labels,
            ["saturated_pd", "tanh_sign"]
                .iter()
                .map(|s| s.to_string())
                .collect()
        );
        // The tuning record is in the file's metadata and names the chosen candidates.
        let md: serde_json::Value = serde_json::from_str(&et.metadata[tune::TUNING_KEY]).unwrap();
        assert_eq!(md["arm"]["name"], arm.name.as_str());
        assert_eq!(md["objective"][0], "max consensus_rate");
        for law in &arm.laws {
            assert_eq!(law.candidates.len(), 2);
            let chosen = law.candidates.iter().find(|c| c.rank == 1).unwrap();
            assert_eq!(chosen.label, law.chosen);
            // Rank 1 is the objective's best: no candidate has a higher consensus rate, nor
            // the same rate and a lower RMST (among the admissible ones first).
            for c in &law.candidates {
                if c.admissible == chosen.admissible {
                    let (rc, rb) = (
                        c.stats["consensus_rate"].unwrap(),
                        chosen.stats["consensus_rate"].unwrap(),
                    );
                    assert!(rc <= rb, "{c:?} beats {chosen:?}");
                    if rc == rb {
                        assert!(c.stats["rmst"].unwrap() >= chosen.stats["rmst"].unwrap());
                    }
                } else {
                    assert!(chosen.admissible);
                }
            }
            let recorded = md["arm"]["laws"]
                .as_array()
                .unwrap()
                .iter()
                .find(|l| l["law"] == law.law.as_str())
                .unwrap();
            assert_eq!(recorded["chosen"], law.chosen.as_str());
        }
        // The chosen gains are the ones evaluated (tanh_sign's k fraction).
        let tanh = arm.laws.iter().find(|l| l.law == "tanh_sign").unwrap();
        let k = tanh.chosen_point[0].1;
        let variant = et.str("variant").unwrap();
        let frac_k = et.f64("frac_k").unwrap();
        for i in 0..et.rows {
            if variant[i].as_deref() == Some("tanh_sign") {
                assert_eq!(frac_k[i], Some(k));
            }
        }
        // Graph and initial state per run, to compare across arms.
        let run = u64s(&et, "run");
        let n = u64s(&et, "n");
        let lam = et.f64("algebraic_connectivity").unwrap();
        let x0 = et.f64("initial_disagreement").unwrap();
        eval_graphs.push(
            (0..et.rows)
                .map(|i| (run[i], (n[i], lam[i].unwrap(), x0[i].unwrap())))
                .collect(),
        );

        // Every summary carries t10 and t100 as censored times and IAE with its SE.
        for g in summarize(&et, &["variant".into()]).unwrap() {
            let t10 = g.t10_km.unwrap();
            assert_eq!(t10.n + t10.excluded, g.runs);
            assert!(t10.rmst.is_some());
            assert!(g.t100_km.is_some());
            let iae = g.iae.unwrap();
            assert_eq!(iae.n, g.runs);
            assert!(iae.se.unwrap() >= 0.0);
        }
    }
    // The arms share graphs and initial states run by run.
    assert_eq!(eval_graphs[0], eval_graphs[1]);

    // tuning.json, tuning.md and the report.
    let again = tune::read_record(&out).unwrap();
    assert_eq!(again, record);
    let report = out.join("report");
    let arms = tune::write_report(&out, &report, "tanh_sign").unwrap();
    assert_eq!(arms.len(), 2);
    let page = std::fs::read_to_string(report.join("README.md")).unwrap();
    for needle in [
        "## Arm `nominal`",
        "## Arm `adversarial`",
        "### Chosen gains",
        "t10 KM median",
        "IAE mean ± SE",
        "Paired against `tanh_sign`",
    ] {
        assert!(page.contains(needle), "{needle} missing from the report");
    }
    assert!(report.join("nominal").join("README.md").exists());

    // Same plan, same bytes.
    let out2 = tmp("disjoint-again");
    tune::tune(
        &plan,
        &TuneOptions {
            out: out2.clone(),
            threads: Some(1),
            ..opts
        },
    )
    .unwrap();
    for f in ["nominal.arrow", "tuning-adversarial.arrow", "tuning.json"] {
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
fn an_empty_candidate_set_names_its_key() {
    let variants = VARIANTS.replace("k_p = [1.0, 4.0]", "k_p = []");
    let (key, reason) = key_of(plan(TUNING, &variants).unwrap_err());
    assert_eq!(key, "variants[1].law.k_p");
    assert!(reason.contains("empty list"), "{reason}");
}

#[test]
fn an_objective_on_an_unknown_statistic_names_its_key() {
    let t = TUNING.replace("\"min rmst\"", "\"min speed\"");
    let (key, reason) = key_of(plan(&t, VARIANTS).unwrap_err());
    assert_eq!(key, "tuning.objective[1]");
    assert!(reason.contains("unknown statistic `speed`"), "{reason}");
    assert!(reason.contains("consensus_rate"), "{reason}");
    // A direction other than max / min, and an empty objective.
    let t = TUNING.replace("\"max consensus_rate\"", "\"most consensus_rate\"");
    assert_eq!(
        key_of(plan(&t, VARIANTS).unwrap_err()).0,
        "tuning.objective[0]"
    );
    let t = TUNING.replace("[\"max consensus_rate\", \"min rmst\"]", "[]");
    assert_eq!(
        key_of(plan(&t, VARIANTS).unwrap_err()).0,
        "tuning.objective"
    );
}

#[test]
fn a_tuning_budget_of_zero_runs_names_its_key() {
    let t = TUNING.replace("runs = 5", "runs = 0");
    let (key, reason) = key_of(plan(&t, VARIANTS).unwrap_err());
    assert_eq!(key, "tuning.runs");
    assert!(reason.contains("zero runs"), "{reason}");
}

#[test]
fn overlapping_or_missing_tuning_input_is_an_error() {
    // A tuning set starting inside the evaluation's replicates.
    let t = format!("{TUNING}\nreplicate_offset = 3");
    assert_eq!(
        key_of(plan(&t, VARIANTS).unwrap_err()).0,
        "tuning.replicate_offset"
    );
    // No [tuning] section at all.
    let no = text(TUNING, VARIANTS).replace("[tuning]\n", "[unused]\n");
    assert!(tune::plan_text(&no, Path::new("x.toml")).is_err());
    let bare = text(TUNING, VARIANTS);
    let bare = bare.split("[tuning]").next().unwrap().to_string()
        + bare
            .split("[plant]")
            .nth(1)
            .map(|r| format!("[plant]{r}"))
            .unwrap()
            .as_str();
    assert_eq!(
        key_of(tune::plan_text(&bare, Path::new("x.toml")).unwrap_err()).0,
        "tuning"
    );
    // A template label, and a bad arm value named by the arm's key.
    let v = VARIANTS.replace("label = \"saturated_pd\"", "label = \"pd_{k_p}\"");
    assert_eq!(key_of(plan(TUNING, &v).unwrap_err()).0, "variants[1].label");
    let arm =
        text(TUNING, VARIANTS).replace("kind = \"adversarial\" }, tau", "kind = \"wobbly\" }, tau");
    let (key, reason) = key_of(tune::plan_text(&arm, Path::new("x.toml")).unwrap_err());
    assert_eq!(key, "tuning.arms[1].uncertainty.b.kind");
    assert!(reason.contains("arm `adversarial`"), "{reason}");
    // An unknown key inside [tuning].
    let t = format!("{TUNING}\nbudget = 3");
    assert!(plan(&t, VARIANTS).is_err());
}

mod common;

/// Issue 29.7: `tune` had no interrupt handling and no resume (SIGTERM gave 143 and left the
/// partial file and lock; a rerun exited 2 until `--force` redid everything). Now SIGTERM
/// stops it with exit 130 and the partial file of the complete batches, a plain rerun is
/// refused, and `--resume` finishes it with the same records as an uninterrupted `tune`.
#[test]
fn an_interrupted_tune_resumes() {
    use std::process::Stdio;
    let d = tmp("resume");
    std::fs::create_dir_all(&d).unwrap();
    let sweep = d.join("tune_test.toml");
    let body = text(TUNING, VARIANTS)
        .replace("runs = 6", "runs = 60")
        .replace("horizon = 3.0", "horizon = 60.0")
        .replace("runs = 5\n", "runs = 400\n")
        .replace("seed = 11\n", "seed = 11\nbatch_rows = 64\n");
    std::fs::write(&sweep, body).unwrap();
    let out = d.join("out");
    let tune = |extra: &[&str]| {
        let mut c = common::bin();
        c.args([
            "tune",
            sweep.to_str().unwrap(),
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ])
        .args(extra);
        c
    };
    let mut child = tune(&[]).stderr(Stdio::piped()).spawn().unwrap();
    let partial = out.join("tuning-nominal.arrow.partial");
    // The partial file starts with its header (the schema and the sweep text); wait until a
    // batch follows it.
    let start = std::time::Instant::now();
    let size = || std::fs::metadata(&partial).map_or(0, |m| m.len());
    let mut header = 0;
    while header == 0 || size() <= header {
        assert!(
            start.elapsed().as_secs() < 120,
            "no batch in the partial file"
        );
        assert!(child.try_wait().unwrap().is_none(), "tune ended early");
        if header == 0 {
            header = size();
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    let o = child.wait_with_output().unwrap();
    assert_eq!(
        o.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        partial.exists(),
        "the partial file keeps the complete batches"
    );
    let again = tune(&[]).output().unwrap();
    assert_eq!(
        again.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    let resumed = tune(&["--resume"]).output().unwrap();
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    let whole = d.join("whole");
    let fresh = common::bin()
        .args([
            "tune",
            sweep.to_str().unwrap(),
            "--quiet",
            "--out",
            whole.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(fresh.status.success());
    for f in ["tuning.json", "tuning.md"] {
        assert_eq!(
            std::fs::read_to_string(out.join(f)).unwrap(),
            std::fs::read_to_string(whole.join(f)).unwrap(),
            "{f}"
        );
    }
}
