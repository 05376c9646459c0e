//! `consensus-mc claims`: a claim's values are the ones `summarize --json` and `compare --json`
//! give for the same file, a true claim passes and a false one fails (exit 1), a quote that
//! does not match the recomputed text fails, `--resolve-only` does not fail on either, a path
//! that gives no number is an input error naming the claim (exit 2), a claim reads the
//! `regress --json` object, and the committed studies' claims hold on their committed results.

mod common;

use std::path::Path;

use common::{bin, tmpdir};

/// A small results file with two variants (tanh_sign, saturated_pd) run by the CLI.
fn results(dir: &Path) -> std::path::PathBuf {
    let sweep = dir.join("s.toml");
    std::fs::write(
        &sweep,
        r#"name = "claims_test"
seed = 3
runs = 8
step = 1e-3
horizon = 6.0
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
b = { kind = "sines" }
tau = { kind = "sines" }
[initial]
x_spread = 0.5
velocity = "uniform"
[[variants]]
label = "tanh_sign"
reference = "tanh"
[[variants]]
label = "saturated_pd"
law = { kind = "saturated_pd", k_p = 4.0, k_d = 2.0 }
"#,
    )
    .unwrap();
    let out = dir.join("data").join("r.arrow");
    let st = bin()
        .args(["run", sweep.to_str().unwrap(), "--quiet", "--out"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    out
}

fn json(args: &[&str]) -> serde_json::Value {
    let o = bin().args(args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn claims(dir: &Path, body: &str, extra: &[&str]) -> (i32, String, String) {
    let f = dir.join("claims.toml");
    std::fs::write(&f, format!("study = \"t\"\nresults = \"data\"\n{body}")).unwrap();
    let o = bin().arg("claims").arg(&f).args(extra).output().unwrap();
    (
        o.status.code().unwrap(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn claims_are_recomputed_from_the_data_and_can_fail() {
    let dir = tmpdir("claims");
    let r = results(&dir);
    let file = r.to_str().unwrap();
    let summary = json(&["summarize", file, "--json"]);
    let tanh = summary
        .as_array()
        .unwrap()
        .iter()
        .find(|g| g["group"] == "variant=tanh_sign")
        .unwrap();
    let rmst = tanh["consensus_time_km"]["rmst"]["estimate"]
        .as_f64()
        .unwrap();
    let cmp = json(&["compare", file, "--baseline", "tanh_sign", "--json"]);
    let pd = &cmp.as_array().unwrap()[0];
    let d = pd["rmst_diff"].as_f64().unwrap();
    let hi = pd["rmst_diff_ci"][1].as_f64().unwrap();

    // A claim that holds by construction (the value against itself rounded down/up).
    let holds = format!(
        r#"[[claims]]
id = "rmst"
statement = "tanh_sign RMST {{r:4}} s"
file = "r.arrow"
summary = {{ variant = "tanh_sign" }}
values = {{ r = "consensus_time_km.rmst.estimate" }}
holds = "r > {lo} and r < {up}"
quoted_in = ["quote.md"]

[[claims]]
id = "diff"
statement = "saturated_pd minus tanh_sign: {{d:3}} s, upper {{hi:3}}"
file = "r.arrow"
compare = {{ variant = "saturated_pd", baseline = "tanh_sign" }}
values = {{ d = "rmst_diff", hi = "rmst_diff_ci.1" }}
holds = "d <= hi"
"#,
        lo = rmst - 1e-9,
        up = rmst + 1e-9
    );
    let quote = format!("The report says: tanh_sign\nRMST {rmst:.4} s, as recomputed.");
    std::fs::write(dir.join("quote.md"), &quote).unwrap();
    let (code, out, err) = claims(&dir, &holds, &["--json"]);
    assert_eq!(code, 0, "{out}{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["claims"][0]["values"]["r"].as_f64(), Some(rmst));
    assert_eq!(v["claims"][1]["values"]["d"].as_f64(), Some(d));
    assert_eq!(v["claims"][1]["values"]["hi"].as_f64(), Some(hi));
    let rendered = v["claims"][1]["rendered"].as_str().unwrap();
    assert!(
        rendered.contains(&format!("{:.3}", d).replace('-', "−")),
        "{rendered}"
    );

    // The same claim with its condition reversed fails ...
    let fails = holds.replace("holds = \"d <= hi\"", "holds = \"d > hi\"");
    let (code, out, _) = claims(&dir, &fails, &[]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("**no**"), "{out}");
    // ... and passes the resolve-only check.
    assert_eq!(claims(&dir, &fails, &["--resolve-only"]).0, 0);

    // A quote with another number fails.
    std::fs::write(
        dir.join("quote.md"),
        format!("tanh_sign RMST {:.4} s", rmst + 0.01),
    )
    .unwrap();
    let (code, out, _) = claims(&dir, &holds, &[]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("**missing in** quote.md"), "{out}");

    // A path that gives no number names the claim and its key.
    let bad = holds.replace(
        "\"consensus_time_km.rmst.estimate\"",
        "\"consensus_time_km.nope\"",
    );
    let (code, _, err) = claims(&dir, &bad, &[]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("claims[0].values.r") && err.contains("`rmst`"),
        "{err}"
    );
    // An unknown variant too.
    let bad = holds.replace("variant = \"tanh_sign\" }", "variant = \"tanh\" }");
    let (code, _, err) = claims(&dir, &bad, &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no group `variant=tanh`"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A claim reads the object `regress --json` prints: the same numbers, a condition that fails
/// fails, and a term the file cannot give is an input error naming the claim.
#[test]
fn a_claim_reads_the_regression_object() {
    let dir = tmpdir("claims_regress");
    let sweep = dir.join("s.toml");
    std::fs::write(
        &sweep,
        r#"name = "claims_regress_test"
seed = 5
runs = 40
step = 1e-3
horizon = 30.0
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
n = 5
p = { uniform = [0.1, 0.9] }
weights = "uniform"
w_lo = 0.1
w_hi = 0.35
[uncertainty]
b = { kind = "sines" }
tau = { kind = "sines" }
[gains]
alpha = 1.8
m = 0.9
z = 0.05
k = 0.3
gamma = 1.5
[initial]
x_spread = 1.0
velocity = "uniform"
[[variants]]
label = "tanh_sign"
reference = "tanh"
"#,
    )
    .unwrap();
    let out = dir.join("data").join("r.arrow");
    let st = bin()
        .args(["run", sweep.to_str().unwrap(), "--quiet", "--out"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    let terms = "log(algebraic_connectivity),log(min_in_degree),log(mean_edge_weight)";
    let fit = json(&[
        "regress",
        out.to_str().unwrap(),
        "--covariates",
        terms,
        "--seed",
        "9",
        "--json",
    ]);
    let lam = &fit["cox"]["coefficients"]["log(algebraic_connectivity)"];
    let (b, hi) = (
        lam["estimate"].as_f64().unwrap(),
        lam["ci"][1].as_f64().unwrap(),
    );
    let partial = fit["association"]["partial"]["estimate"].as_f64().unwrap();
    let body = format!(
        r#"[[claims]]
id = "lambda_given_degree"
statement = "coefficient {{b:4}} (upper {{hi:4}}), partial Spearman {{r:4}} over {{n:0}} runs"
file = "r.arrow"
regress = {{ covariates = "{terms}", seed = 9 }}
values = {{ b = "cox.coefficients.log(algebraic_connectivity).estimate", hi = "cox.coefficients.log(algebraic_connectivity).ci.1", r = "association.partial.estimate", n = "fitted" }}
holds = "b < hi"
"#
    );
    let (code, out_, err) = claims(&dir, &body, &["--json"]);
    assert_eq!(code, 0, "{out_}{err}");
    let v: serde_json::Value = serde_json::from_str(&out_).unwrap();
    let got = &v["claims"][0]["values"];
    assert_eq!(got["b"].as_f64(), Some(b));
    assert_eq!(got["hi"].as_f64(), Some(hi));
    assert_eq!(got["r"].as_f64(), Some(partial));
    assert_eq!(got["n"].as_f64(), fit["fitted"].as_f64());
    // The same claim with its condition reversed fails.
    let (code, out_, _) = claims(&dir, &body.replace("b < hi", "b > hi"), &[]);
    assert_eq!(code, 1, "{out_}");
    // A term the file cannot give names the claim and the regression key.
    let bad = body.replace("log(mean_edge_weight)", "log(no_such_column)");
    let (code, _, err) = claims(&dir, &bad, &[]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("claims[0].regress")
            && err.contains("lambda_given_degree")
            && err.contains("no_such_column"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_committed_studies_claims_hold_on_the_committed_results() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for study in ["comparison", "theorems_edge", "connectivity", "robustness"] {
        let f = root.join(format!("results/studies/{study}/claims.toml"));
        let o = bin().arg("claims").arg(&f).output().unwrap();
        assert!(
            o.status.success(),
            "{study}: {}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
    }
}
