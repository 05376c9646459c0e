//! The example program `custom-law` (a crate built on consensus-mc with laws of its own) runs
//! its law through the whole command line: a scenario whose answer is known by hand, a sweep
//! beside the paper's law, a tuning and a report; and the built-in `saturated_pd` written
//! again outside the crate gives the built-in's rows bit for bit.

use consensus_mc::store::table::Table;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_custom-law");

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scratch(name: &str) -> PathBuf {
    let d = repo().join("target/tmp/custom-law").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn cli(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .current_dir(repo())
        .output()
        .expect("runs the custom-law binary")
}

fn ok(args: &[&str]) -> String {
    let o = cli(args);
    assert!(
        o.status.success(),
        "custom-law {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

/// Two agents hearing each other with weight 1, `b = 1`, `tau = 0`, `u_max = 10` (never
/// reached: `|u| <= 1` along the run), `x(0) = (0, 1)`, `v(0) = 0`, `k_p = 1`, `k_d = 2`.
const KNOWN: &str = r#"{
  "name": "two agents, Ren & Atkins 2007, no disturbance",
  "graph": { "n": 2, "edges": [[1, 0, 1.0], [0, 1, 1.0]] },
  "plant": { "kind": "double_integrator" },
  "limits": { "v_min": -1.0, "v_max": 1.0, "u_max": 10.0, "b_min": 1.0, "b_max": 1.0, "tau_max": 0.0 },
  "uncertainty": { "b": { "kind": "constant", "value": 1.0 }, "tau": { "kind": "constant", "value": 0.0 } },
  "controller": { "law": { "kind": "ren_atkins_2007", "k_p": 1.0, "k_d": 2.0 } },
  "initial": { "x": [0.0, 1.0], "v": [0.0, 0.0] },
  "step": 0.001,
  "horizon": 20.0,
  "tolerances": { "consensus": 0.01 }
}"#;

fn json_number(text: &str, key: &str) -> f64 {
    let v: serde_json::Value = serde_json::from_str(text).unwrap();
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is a number in {text}"))
}

/// The sampled loop of [`KNOWN`] by hand: each agent's exact zero-order-hold step
/// `x += h v + h^2/2 u`, `v += h u` with `u_i = -(k_p (x_i - x_j) + k_d (v_i - v_j))`;
/// the consensus time is the sample after the last one with `|x_0 - x_1| > eps`.
fn by_hand(h: f64, steps: usize, eps: f64) -> f64 {
    let (mut x, mut v) = ([0.0f64, 1.0], [0.0f64, 0.0]);
    let mut last_bad = None;
    for k in 0..=steps {
        if (x[0] - x[1]).abs() > eps {
            last_bad = Some(k);
        }
        if k == steps {
            break;
        }
        let u0 = -((x[0] - x[1]) + 2.0 * (v[0] - v[1]));
        let u1 = -((x[1] - x[0]) + 2.0 * (v[1] - v[0]));
        for (i, u) in [u0, u1].into_iter().enumerate() {
            assert!(u.abs() <= 10.0, "the saturation stays inactive");
            x[i] += v[i] * h + u * (h * h / 2.0);
            v[i] += u * h;
        }
    }
    (last_bad.unwrap() + 1) as f64 * h
}

/// The continuous-time answer: `delta = x_0 - x_1` obeys `delta'' + 4 delta' + 2 delta = 0`,
/// `delta(0) = -1`, `delta'(0) = 0`, so `delta(t) = A e^{r1 t} + B e^{r2 t}` with
/// `r = -2 ± sqrt 2`, `A = r2 / (r1 - r2)`, `B = -1 - A`; `|delta|` falls monotonically, and
/// the time it reaches `eps` is found by bisection.
fn continuous(eps: f64) -> f64 {
    let (r1, r2) = (-2.0 + 2f64.sqrt(), -2.0 - 2f64.sqrt());
    let a = r2 / (r1 - r2);
    let b = -1.0 - a;
    let delta = |t: f64| a * (r1 * t).exp() + b * (r2 * t).exp();
    let (mut lo, mut hi) = (0.0, 100.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if delta(mid).abs() > eps {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

#[test]
fn the_registered_law_gives_the_known_answer() {
    let d = scratch("known");
    let path = d.join("known.json");
    std::fs::write(&path, KNOWN).unwrap();
    let out = ok(&["simulate", path.to_str().unwrap(), "--json"]);
    let t = json_number(&out, "consensus_time");
    let hand = by_hand(1e-3, 20_000, 0.01);
    // The same sampled loop computed apart: the same sample.
    assert!((t - hand).abs() < 1e-9, "engine {t} s, by hand {hand} s");
    // Against continuous time (8.18284 s): the sampled crossing lands on the sample grid (up
    // to h later) and the zero-order hold delays the loop by about h/2, so within 2 h.
    let c = continuous(0.01);
    assert!((t - c).abs() <= 2e-3, "engine {t} s, continuous time {c} s");
    // |u| stayed at most 1 (at t = 0, |k_p (x_i - x_j)| = 1), so no input excess.
    assert!(json_number(&out, "peak_abs_u") <= 1.0 + 1e-12);
    assert_eq!(json_number(&out, "u_excess"), 0.0);
    // No theorem covers a registered law: the conditions say so, with no fixed-time bound.
    let cond = cli(&["conditions", path.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&cond.stdout);
    assert!(text.contains("a registered law"), "{text}");
}

#[test]
fn unknown_laws_are_refused_with_the_registered_ones_listed() {
    let d = scratch("unknown");
    let path = d.join("bad.json");
    std::fs::write(&path, KNOWN.replace("ren_atkins_2007", "ren_atkins_2008")).unwrap();
    let o = cli(&["simulate", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    for name in [
        "`ren_atkins_2008`",
        "`paper`",
        "`saturated_pd`",
        "`ren_atkins_2007`",
        "`saturated_pd_copy`",
    ] {
        assert!(err.contains(name), "{name} in: {err}");
    }
    assert!(err.contains("bad.json"), "the file is named: {err}");
    // A gain the law does not have, and one its own check refuses.
    std::fs::write(&path, KNOWN.replace("\"k_d\"", "\"k_x\"")).unwrap();
    let err = String::from_utf8(cli(&["simulate", path.to_str().unwrap()]).stderr).unwrap();
    assert!(err.contains("k_x"), "{err}");
    std::fs::write(&path, KNOWN.replace("\"k_d\": 2.0", "\"k_d\": -2.0")).unwrap();
    let o = cli(&["simulate", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(
        err.contains("controller.law.k_d") && err.contains("must be > 0"),
        "{err}"
    );
    // `laws` lists the registered laws with their defaults and measurements.
    let laws = ok(&["laws"]);
    let line = laws
        .lines()
        .find(|l| l.starts_with("ren_atkins_2007"))
        .expect("listed");
    assert!(
        line.contains("registered")
            && line.contains("k_d = 2")
            && line.contains("neighbour velocities"),
        "{line}"
    );
}

/// Every numeric column that a law's rows are measured in, where two laws that compute the
/// same inputs must agree bit for bit.
fn numeric_columns(t: &Table) -> Vec<String> {
    t.columns
        .keys()
        .filter(|c| t.f64(c).is_ok() || t.u64(c).is_ok() || t.bool(c).is_ok())
        .cloned()
        .collect()
}

#[test]
fn a_sweep_runs_the_law_beside_the_papers_and_the_copy_is_the_builtin_bit_for_bit() {
    let d = scratch("sweep");
    let out = d.join("custom.arrow");
    ok(&[
        "run",
        "examples/custom-law/sweeps/custom.toml",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let t = Table::read(&out).unwrap();
    let variant = t.str("variant").unwrap();
    let law = t.str("law").unwrap();
    let info = t.str("information").unwrap();
    let rows = |v: &str| -> Vec<usize> {
        (0..t.rows)
            .filter(|&i| variant[i].as_deref() == Some(v))
            .collect()
    };
    let (ra, pd, copy, paper) = (
        rows("ren_atkins_2007"),
        rows("saturated_pd"),
        rows("saturated_pd_copy"),
        rows("tanh_sign"),
    );
    assert_eq!(
        (ra.len(), pd.len(), copy.len(), paper.len()),
        (40, 40, 40, 40)
    );
    for &i in &ra {
        assert_eq!(law[i].as_deref(), Some("ren_atkins_2007"));
        assert!(info[i].as_deref().unwrap().contains("neighbour velocities"));
    }
    // The copy and the built-in, run by run: every measured column the same bits.
    let run = t.u64("run").unwrap();
    let mut compared = 0;
    for c in numeric_columns(&t) {
        if let Ok(x) = t.f64(&c) {
            for (&a, &b) in pd.iter().zip(&copy) {
                assert_eq!(run[a], run[b]);
                assert_eq!(
                    x[a].map(f64::to_bits),
                    x[b].map(f64::to_bits),
                    "column {c}, run {:?}",
                    run[a]
                );
            }
            compared += 1;
        }
    }
    assert!(compared > 20, "{compared} float columns compared");
    // Same scenarios for every variant: the initial disagreement of run i is the same.
    let d0 = t.f64("initial_disagreement").unwrap();
    for (&a, &b) in ra.iter().zip(&paper) {
        assert_eq!(d0[a], d0[b]);
    }
    // The statistics see the law like any other: summarize and compare name it.
    let s = ok(&["summarize", out.to_str().unwrap()]);
    assert!(s.contains("variant=ren_atkins_2007"), "{s}");
    let c = ok(&["compare", out.to_str().unwrap(), "--baseline", "tanh_sign"]);
    assert!(c.contains("ren_atkins_2007 vs tanh_sign"), "{c}");
    // Its rows re-simulate alone to the same metrics (the sweep ran them in lanes).
    let r = cli(&[
        "replay",
        out.to_str().unwrap(),
        "--run",
        "3",
        "--variant",
        "ren_atkins_2007",
    ]);
    assert!(
        r.status.success(),
        "replay: {}{}",
        String::from_utf8_lossy(&r.stdout),
        String::from_utf8_lossy(&r.stderr)
    );
    // And the report draws it.
    let rep = d.join("report");
    ok(&[
        "report",
        out.to_str().unwrap(),
        "--out",
        rep.to_str().unwrap(),
    ]);
    let md = std::fs::read_to_string(rep.join("README.md")).unwrap();
    assert!(md.contains("ren_atkins_2007"), "the report names the law");
}

#[test]
fn the_law_is_tuned_and_reported_beside_the_papers() {
    let d = scratch("tune");
    let out = d.join("results");
    let rep = d.join("report");
    ok(&[
        "tune",
        "examples/custom-law/sweeps/tune.toml",
        "--out",
        out.to_str().unwrap(),
        "--report",
        rep.to_str().unwrap(),
        "--quiet",
    ]);
    let tuning = std::fs::read_to_string(out.join("tuning.md")).unwrap();
    // Both laws were tuned over their four candidates.
    for label in ["ren_atkins_2007", "tanh_sign"] {
        assert!(tuning.contains(label), "{label} in tuning.md");
    }
    let md = std::fs::read_to_string(rep.join("README.md")).unwrap();
    assert!(
        md.contains("ren_atkins_2007"),
        "the comparison report names the law"
    );
    let t = Table::read(&out.join("smooth.arrow")).unwrap();
    let law = t.str("law").unwrap();
    assert!(law.iter().any(|l| l.as_deref() == Some("ren_atkins_2007")));
    assert!(law.iter().any(|l| l.as_deref() == Some("paper")));
}

#[test]
fn every_builtin_law_runs_on_the_registered_plant() {
    let d = scratch("plant");
    let sweep = d.join("drag.toml");
    let text = std::fs::read_to_string(repo().join("examples/custom-law/sweeps/custom.toml"))
        .unwrap()
        .replace(
            "kind = \"double_integrator\"",
            "kind = \"quadratic_drag\"\nc_d = 0.3",
        )
        .replace("runs = 40", "runs = 12")
        .replace(
            "law = { kind = \"ren_atkins_2007\", k_p = 1.0, k_d = 2.0 }",
            "law = { kind = \"ren2008_relative\" }",
        )
        .replace(
            "label = \"ren_atkins_2007\"",
            "label = \"ren2008_relative\"",
        )
        .replace(
            "law = { kind = \"saturated_pd_copy\", k_p = 1.0, k_d = 2.0 }",
            "law = { kind = \"liu2016_fixed_time\" }",
        )
        .replace(
            "label = \"saturated_pd_copy\"",
            "label = \"liu2016_fixed_time\"",
        );
    std::fs::write(&sweep, &text).unwrap();
    let out = d.join("drag.arrow");
    ok(&[
        "run",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let t = Table::read(&out).unwrap();
    assert_eq!(t.rows, 48);
    let outcome = t.str("outcome").unwrap();
    assert!(
        outcome
            .iter()
            .all(|o| o.as_deref() != Some("invalid_scenario")),
        "{outcome:?}"
    );
    let result = t.str("result").unwrap();
    let variant = t.str("variant").unwrap();
    for i in 0..t.rows {
        if variant[i].as_deref() == Some("tanh_sign") {
            assert_eq!(
                result[i].as_deref(),
                Some("a registered plant (no theorem of the paper covers it)")
            );
        }
    }
    // The allowance includes the drag's bound c_d vbar^2 = 0.3: h (b_max u_max + tau_max + 0.3).
    let allowance = t.f64("allowance").unwrap();
    assert!(
        allowance
            .iter()
            .all(|a| (a.unwrap() - 1e-3 * (1.2 * 2.0 + 0.3 + 0.3)).abs() < 1e-15)
    );
    // A plant parameter the plant does not have, a key a built-in plant does not have, an
    // unknown plant, a registered law on it, and the continuous world are refused.
    for (from, to, expect) in [
        ("c_d = 0.3", "c_x = 0.3", "c_x"),
        (
            "kind = \"quadratic_drag\"\nc_d = 0.3",
            "kind = \"double_integrator\"\nc_d = 0.3",
            "plant.c_d",
        ),
        (
            "kind = \"quadratic_drag\"",
            "kind = \"linear_drag\"",
            "`quadratic_drag`",
        ),
        ("c_d = 0.3", "c_d = -0.3", "must be >= 0"),
    ] {
        let bad = d.join("bad.toml");
        std::fs::write(&bad, text.replace(from, to)).unwrap();
        let o = cli(&["validate", bad.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{to}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(expect), "{to}: {err}");
    }
    let path = d.join("both.json");
    std::fs::write(
        &path,
        KNOWN.replace(
            r#""plant": { "kind": "double_integrator" }"#,
            r#""plant": { "kind": "quadratic_drag" }"#,
        ),
    )
    .unwrap();
    let o = cli(&["simulate", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("cannot run on the registered plant"), "{err}");
}
