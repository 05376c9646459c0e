//! Trace files: the envelope kept by decimation is the true min/max of every control sample
//! in between; `replay --trace` writes every variant (a `variant` column) unless `--variant`
//! picks one; the file names its scenario, units and commit; both commands say where it went.

mod common;
use common::{bin, data, load, run_cli, run_traced, s, tmpdir};

use arrow_array::{Array, Float64Array, StringArray, UInt32Array};
use consensus_mc::sim::{self, Trace, Workspace};

#[test]
fn decimated_envelope_is_the_min_max_of_the_full_resolution_trace() {
    // A chattering law: u switches between samples, which decimation alone would hide.
    let (_, p) = load("thm1_symmetric");
    let (_, full) = run_traced(&p);
    let mut dec = Trace::new(50);
    sim::simulate(&p, &mut Workspace::new(), Some(&mut dec));
    let n = p.n();
    assert!(
        dec.len() <= 51 * n && dec.len() >= 40 * n,
        "{} rows",
        dec.len()
    );
    let cols = [&full.x, &full.v, &full.u, &full.e, &full.r];
    let mut prev_t = vec![f64::NEG_INFINITY; n];
    let mut wider = 0;
    for k in 0..dec.len() {
        let (a, t) = (dec.agent[k] as usize, dec.t[k]);
        for (q, col) in cols.iter().enumerate() {
            let window: Vec<f64> = (0..full.len())
                .filter(|&j| full.agent[j] as usize == a && full.t[j] > prev_t[a] && full.t[j] <= t)
                .map(|j| col[j])
                .collect();
            assert!(!window.is_empty());
            let lo = window.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = window.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            assert_eq!(
                (dec.lo[k][q], dec.hi[k][q]),
                (lo, hi),
                "row {k} quantity {q}"
            );
            if hi > lo {
                wider += 1;
            }
        }
        // The kept sample is the full trace's sample at that time.
        let j = (0..full.len())
            .find(|&j| full.agent[j] as usize == a && full.t[j] == t)
            .unwrap();
        assert_eq!(dec.u[k], full.u[j]);
        prev_t[a] = t;
    }
    assert!(
        wider > dec.len(),
        "the envelope should be wider than the samples"
    );
}

fn read(path: &std::path::Path) -> (arrow_schema::SchemaRef, Vec<arrow_array::RecordBatch>) {
    let r =
        arrow_ipc::reader::FileReader::try_new(std::fs::File::open(path).unwrap(), None).unwrap();
    let schema = r.schema();
    (schema, r.map(|b| b.unwrap()).collect())
}

fn strings(b: &arrow_array::RecordBatch, c: &str) -> Vec<String> {
    let a = b
        .column_by_name(c)
        .unwrap()
        .as_any()
        .downcast_ref::<StringArray>()
        .unwrap();
    (0..a.len()).map(|i| a.value(i).to_string()).collect()
}

#[test]
fn replay_traces_every_variant_or_the_one_asked_for() {
    let d = tmpdir("trace-replay");
    let arrow = d.join("tiny.arrow");
    run_cli(&["run", s(&data("tiny.toml")), "--quiet", "--out", s(&arrow)]);
    let all = d.join("all.arrow");
    let o = run_cli(&["replay", s(&arrow), "--run", "4", "--trace", s(&all)]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains(s(&all)) && e.contains("3 variants"), "{e}");
    let (schema, batches) = read(&all);
    let mut labels: Vec<String> = batches.iter().flat_map(|b| strings(b, "variant")).collect();
    labels.dedup();
    assert_eq!(labels, ["tanh", "rho_layer", "filtered_k_random"]);
    let md = schema.metadata();
    assert_eq!(
        md["consensus_mc.variants"],
        "tanh,rho_layer,filtered_k_random"
    );
    // The binary's commit (`--version`: `consensus-mc <version> <commit>[-dirty]`).
    let version = String::from_utf8(run_cli(&["--version"]).stdout).unwrap();
    let commit = version.split_whitespace().nth(2).unwrap();
    assert_eq!(md["consensus_mc.commit"], commit.trim_end_matches("-dirty"));
    assert!(md["consensus_mc.source"].ends_with("run 4"));
    // Each variant's scenario is the one `scenario` prints for that run.
    for v in ["tanh", "rho_layer"] {
        let want: serde_json::Value = serde_json::from_slice(
            &run_cli(&[
                "scenario",
                s(&data("tiny.toml")),
                "--run",
                "4",
                "--variant",
                v,
            ])
            .stdout,
        )
        .unwrap();
        let got: serde_json::Value =
            serde_json::from_str(&md[&format!("consensus_mc.scenario.{v}")]).unwrap();
        assert_eq!(got, want, "{v}");
    }
    // Units in the field metadata.
    let unit = |c: &str| {
        schema
            .field_with_name(c)
            .unwrap()
            .metadata()
            .get("unit")
            .cloned()
    };
    assert_eq!(unit("t").as_deref(), Some("s"));
    assert!(unit("v").unwrap().contains("/ s"));
    assert!(unit("u_max").is_some());

    // One variant with --variant.
    let one = d.join("one.arrow");
    let o = run_cli(&[
        "replay",
        s(&arrow),
        "--run",
        "4",
        "--variant",
        "rho_layer",
        "--trace",
        s(&one),
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("variant rho_layer"));
    let (schema, batches) = read(&one);
    let labels: Vec<String> = batches.iter().flat_map(|b| strings(b, "variant")).collect();
    assert!(!labels.is_empty() && labels.iter().all(|l| l == "rho_layer"));
    assert!(schema.metadata().contains_key("consensus_mc.scenario"));
    // The rho_layer rows of the full file are the same trace.
    let (_, all_batches) = read(&all);
    let t_of = |bs: &[arrow_array::RecordBatch], v: &str| -> Vec<(f64, u32)> {
        bs.iter()
            .flat_map(|b| {
                let lab = strings(b, "variant");
                let t = b
                    .column_by_name("t")
                    .unwrap()
                    .as_any()
                    .downcast_ref::<Float64Array>()
                    .unwrap()
                    .clone();
                let a = b
                    .column_by_name("agent")
                    .unwrap()
                    .as_any()
                    .downcast_ref::<UInt32Array>()
                    .unwrap()
                    .clone();
                (0..b.num_rows())
                    .filter(move |&i| lab[i] == v)
                    .map(move |i| (t.value(i), a.value(i)))
                    .collect::<Vec<_>>()
            })
            .collect()
    };
    assert_eq!(t_of(&all_batches, "rho_layer"), t_of(&batches, "rho_layer"));

    // A variant the file does not have is bad input.
    let o = bin()
        .args([
            "replay",
            s(&arrow),
            "--run",
            "4",
            "--variant",
            "nope",
            "--trace",
            s(&d.join("x.arrow")),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}
