//! `[stopping]`: run until every variant meets its targets. The stop is the first checkpoint
//! (multiple of `every` runs, in run order) where every target is met, so the file is the same
//! for any thread count, its rows are the first rows of an unstopped sweep, the metadata says
//! why and what was achieved, a resumed partial file gives the same file, and bad tables are
//! clear errors.

mod common;

use std::path::{Path, PathBuf};

use common::{bin, s, tmpdir};
use consensus_mc::mc::engine::{self, Options};
use consensus_mc::stats::wilson;
use consensus_mc::store::table::Table;
use consensus_mc::store::{self, Partial, keys};
use consensus_mc::sweep::Sweep;

/// A small sweep without a grid: three variants, short horizon, batches of 4 runs.
const BASE: &str = r#"
name = "stop"
seed = 5
step = 1e-3
horizon = 3.0
batch_rows = 12

[plant]
kind = "double_integrator"

[limits]
v_min = { choice = [-1.0, 0.0] }
v_max = 1.0
u_max = 2.0
b_min = 0.8
b_max = 1.2
tau_max = 0.3

[graph]
family = "strongly_connected"
n = { choice = [4, 6] }
extra = 2
weights = "uniform"
w_lo = 0.2
w_hi = 0.6

[uncertainty]
b = { kind = "sines", amplitude = { uniform = [0.0, 1.0] } }
tau = { kind = { choice = ["constant", "adversarial", "switching"] } }

[design]
k = { uniform = [0.3, 0.9] }

[initial]
x_spread = { uniform = [0.05, 3.0] }
velocity = "uniform"

[[variants]]
label = "tanh"
reference = "tanh"

[[variants]]
label = "rho"
reference = "rho"

[[variants]]
label = "filtered"
reference = "filtered"
"#;

/// The consensus-rate half-width target of the tests.
const HALF_WIDTH: f64 = 0.15;

fn stopping_text(every: usize, max_runs: usize, target: f64) -> String {
    format!(
        "{BASE}\n[stopping]\nevery = {every}\nmax_runs = {max_runs}\nconsensus_rate = {{ half_width = {target} }}\nviolation_rate = {{ upper = 0.5 }}\n"
    )
}

fn sweep(text: &str, dir: &Path) -> Sweep {
    let path = dir.join("stop.toml");
    std::fs::write(&path, text).unwrap();
    Sweep::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn run(s: &Sweep, out: &Path, threads: usize) -> engine::Summary {
    let opts = Options {
        threads: Some(threads),
        ..Options::new(out.to_path_buf(), "test")
    };
    engine::run(s, &opts).unwrap_or_else(|e| panic!("{e}"))
}

fn record(t: &Table) -> serde_json::Value {
    serde_json::from_str(&t.metadata["consensus_mc.stopping"]).unwrap()
}

/// The Wilson half-width of each variant's consensus rate over the runs `0..runs`, from the
/// file's rows (independently of the engine's tallies).
fn half_widths(t: &Table, runs: u64) -> Vec<(String, f64)> {
    let run = t.u64("run").unwrap();
    let variant = t.str("variant").unwrap();
    let outcome = t.str("outcome").unwrap();
    let mut labels: Vec<String> = Vec::new();
    for v in variant.iter().flatten() {
        if !labels.contains(v) {
            labels.push(v.clone());
        }
    }
    labels
        .into_iter()
        .map(|l| {
            let rows: Vec<usize> = (0..t.rows)
                .filter(|&i| run[i].unwrap() < runs && variant[i].as_deref() == Some(&l))
                .collect();
            let conv = rows
                .iter()
                .filter(|&&i| outcome[i].as_deref() == Some("converged"))
                .count();
            let r = wilson(conv, rows.len()).unwrap();
            (l, (r.hi - r.lo) / 2.0)
        })
        .collect()
}

#[test]
fn stops_at_the_first_checkpoint_meeting_every_target_whatever_the_threads() {
    let d = tmpdir("stop-threads");
    let s = sweep(&stopping_text(6, 600, HALF_WIDTH), &d);
    let (one, two) = (d.join("one.arrow"), d.join("two.arrow"));
    let sum = run(&s, &one, 1);
    run(&s, &two, 2);
    assert_eq!(
        std::fs::read(&one).unwrap(),
        std::fs::read(&two).unwrap(),
        "1 and 2 threads wrote different files"
    );
    let stop = sum.stop.expect("a stop record");
    assert_eq!(stop.reason, "targets_met");
    assert!(
        stop.runs < 600 && stop.runs.is_multiple_of(6),
        "{}",
        stop.runs
    );
    assert_eq!(sum.runs, stop.runs);

    let t = Table::read(&one).unwrap();
    assert_eq!(
        t.rows,
        stop.runs * 3,
        "the file holds exactly the runs up to the stop"
    );
    assert_eq!(t.metadata[keys::RUNS_TOTAL], stop.runs.to_string());
    assert_eq!(t.metadata["consensus_mc.stop_reason"], "targets_met");
    let rec = record(&t);
    assert_eq!(rec["runs"], stop.runs);
    assert_eq!(rec["every"], 6);
    assert_eq!(rec["max_runs"], 600);
    // The achieved half-widths, as recomputed from the rows: all met at the stop...
    let at_stop = half_widths(&t, stop.runs as u64);
    for (v, (label, w)) in rec["variants"].as_array().unwrap().iter().zip(&at_stop) {
        assert_eq!(v["variant"], label.as_str());
        let a = &v["targets"][0];
        assert_eq!(a["statistic"], "consensus_rate");
        assert!(
            (a["half_width"].as_f64().unwrap() - w).abs() < 1e-12,
            "{a} vs {w}"
        );
        assert!(*w <= HALF_WIDTH && a["met"] == true);
        assert_eq!(v["targets"][1]["statistic"], "violation_rate");
        assert!(v["targets"][1]["hi"].as_f64().unwrap() < 0.5);
    }
    // ... and not all met at the checkpoint before (the upper violation bound at 0/6 is
    // 0.39 < 0.5, so the consensus half-width is what kept it running).
    if stop.runs > 6 {
        let before = half_widths(&t, stop.runs as u64 - 6);
        assert!(
            before.iter().any(|(_, w)| *w > HALF_WIDTH),
            "every target was met at run {} already: {before:?}",
            stop.runs - 6
        );
    }
}

#[test]
fn the_rows_are_the_first_rows_of_an_unstopped_sweep() {
    let d = tmpdir("stop-prefix");
    let s = sweep(&stopping_text(6, 600, HALF_WIDTH), &d);
    let stopped = d.join("stopped.arrow");
    let n = run(&s, &stopped, 2).runs;
    let plain = d.join("plain.toml");
    std::fs::write(&plain, format!("runs = {n}\n{BASE}")).unwrap();
    let p = Sweep::load(&plain).unwrap();
    assert!(p.stopping.is_none());
    let full = d.join("full.arrow");
    run(&p, &full, 2);
    let (a, b) = (Table::read(&stopped).unwrap(), Table::read(&full).unwrap());
    assert_eq!(a.rows, b.rows);
    // Debug formatting compares NaN cells too.
    assert_eq!(format!("{:?}", a.columns), format!("{:?}", b.columns));
}

#[test]
fn the_cap_ends_a_sweep_whose_targets_are_out_of_reach() {
    let d = tmpdir("stop-cap");
    let s = sweep(&stopping_text(5, 12, 1e-4), &d);
    let out = d.join("cap.arrow");
    let sum = run(&s, &out, 2);
    let stop = sum.stop.unwrap();
    assert_eq!((stop.reason, stop.runs), ("max_runs", 12));
    let t = Table::read(&out).unwrap();
    assert_eq!(t.rows, 12 * 3);
    assert_eq!(t.metadata["consensus_mc.stop_reason"], "max_runs");
    let rec = record(&t);
    for v in rec["variants"].as_array().unwrap() {
        assert_eq!(v["rows"], 12);
        assert_eq!(v["targets"][0]["met"], false);
    }
}

/// Writes a partial file holding the first `k` batches of `file`, as a run killed after its
/// `k`-th batch leaves it (the schema without the stop record).
fn partial_from(s: &Sweep, file: &Path, out: &Path, k: usize) -> PathBuf {
    let reader = store::open_file(file).unwrap();
    let schema = engine::schema_for(s, None, "test");
    let partial = engine::partial_path(out);
    let mut w = Partial::create(&partial, &schema).unwrap();
    let schema = std::sync::Arc::new(schema);
    for b in reader.take(k) {
        let b = b.unwrap();
        let b = arrow_array::RecordBatch::try_new(schema.clone(), b.columns().to_vec()).unwrap();
        w.write(&b).unwrap();
    }
    drop(w); // no end-of-stream marker: as a killed writer leaves it
    partial
}

#[test]
fn resuming_an_interrupted_stopping_sweep_gives_the_same_file() {
    let d = tmpdir("stop-resume");
    let s = sweep(&stopping_text(6, 600, HALF_WIDTH), &d);
    let want_path = d.join("want.arrow");
    let stop = run(&s, &want_path, 2).stop.unwrap();
    let want = std::fs::read(&want_path).unwrap();
    let batches = store::open_file(&want_path).unwrap().count();
    assert!(batches >= 2, "the test needs a stop after the first batch");
    // Killed after the first batch, in the middle, and after the last batch (before the
    // final file was written: the stop is found again from the partial's rows).
    for k in [1, batches / 2, batches] {
        let out = d.join(format!("cut{k}.arrow"));
        let partial = partial_from(&s, &want_path, &out, k);
        let opts = Options {
            threads: Some(1),
            resume: true,
            ..Options::new(out.clone(), "test")
        };
        let sum = engine::run(&s, &opts).unwrap_or_else(|e| panic!("{e}"));
        assert!(sum.resumed_runs > 0);
        assert_eq!(sum.stop.as_ref().unwrap().runs, stop.runs);
        assert!(!partial.exists());
        assert_eq!(
            want,
            std::fs::read(&out).unwrap(),
            "resumed after {k} of {batches} batches: a different file"
        );
    }
}

#[test]
fn bad_stopping_tables_are_clear_errors() {
    let d = tmpdir("stop-bad");
    let tail = |t: &str| format!("{BASE}\n[stopping]\n{t}\n");
    let good = "every = 10\nmax_runs = 100\n";
    let cases: Vec<(String, &str, &str)> = vec![
        (
            tail(&format!("{good}chattering = {{ half_width = 0.1 }}")),
            "stopping.chattering",
            "unknown statistic `chattering`",
        ),
        (
            tail("every = 0\nmax_runs = 100\nrmst = { half_width = 0.1 }"),
            "stopping.every",
            "must be an integer >= 1, got 0",
        ),
        (
            tail("every = -5\nmax_runs = 100\nrmst = { half_width = 0.1 }"),
            "stopping.every",
            "must be an integer >= 1, got -5",
        ),
        (
            tail("every = 2.5\nmax_runs = 100\nrmst = { half_width = 0.1 }"),
            "stopping.every",
            "must be an integer >= 1",
        ),
        (
            tail("every = 10\nmax_runs = 0\nrmst = { half_width = 0.1 }"),
            "stopping.max_runs",
            "must be an integer >= 1, got 0",
        ),
        (
            tail("every = 10\nrmst = { half_width = 0.1 }"),
            "stopping.max_runs",
            "missing",
        ),
        (
            tail("every = 200\nmax_runs = 100\nrmst = { half_width = 0.1 }"),
            "stopping.every",
            "above max_runs",
        ),
        (tail(good), "stopping", "no target"),
        (
            tail(&format!("{good}violation_rate = {{ lower = 0.1 }}")),
            "stopping.violation_rate.lower",
            "unknown target `lower`",
        ),
        (
            tail(&format!("{good}violation_rate = 0.1")),
            "stopping.violation_rate",
            "expected a table with one key",
        ),
        (
            tail(&format!(
                "{good}violation_rate = {{ upper = 0.1, half_width = 0.1 }}"
            )),
            "stopping.violation_rate",
            "expected a table with one key",
        ),
        (
            tail(&format!("{good}consensus_rate = {{ half_width = 0 }}")),
            "stopping.consensus_rate.half_width",
            "in (0, 1]",
        ),
        (
            tail(&format!("{good}consensus_rate = {{ half_width = 1.5 }}")),
            "stopping.consensus_rate.half_width",
            "in (0, 1]",
        ),
        (
            tail(&format!("{good}rmst = {{ upper = -1.0 }}")),
            "stopping.rmst.upper",
            "in (0, inf]",
        ),
        (
            tail(&format!("{good}rmst = {{ half_width = \"wide\" }}")),
            "stopping.rmst.half_width",
            "must be a number",
        ),
        (
            format!(
                "runs = 10\n{}",
                tail(&format!("{good}rmst = {{ half_width = 0.1 }}"))
            ),
            "runs",
            "capped by stopping.max_runs",
        ),
        (
            tail(&format!("{good}rmst = {{ half_width = 0.1 }}"))
                .replace("n = { choice = [4, 6] }", "n = [4, 6]"),
            "stopping",
            "2 grid points",
        ),
        (BASE.to_string(), "runs", "missing"),
    ];
    for (i, (text, key, reason)) in cases.iter().enumerate() {
        let path = d.join(format!("bad{i}.toml"));
        std::fs::write(&path, text).unwrap();
        let e = Sweep::load(&path).expect_err(&format!("case {i} ({key}) was accepted"));
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("{}", path.display())) && msg.contains(&format!("{key}: ")),
            "case {i}: the error does not name the file and `{key}`: {msg}"
        );
        assert!(msg.contains(reason), "case {i}: `{reason}` not in: {msg}");
        // The command line: exit code 2, no output file.
        let out = d.join(format!("bad{i}.arrow"));
        let o = bin()
            .args(["run", s(&path), "--quiet", "--out", s(&out)])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "case {i}");
        assert!(String::from_utf8_lossy(&o.stderr).contains(key));
        assert!(!out.exists() && !engine::partial_path(&out).exists());
    }
}

#[test]
fn a_stopping_sweep_refuses_to_be_sharded() {
    let d = tmpdir("stop-shard");
    let path = d.join("stop.toml");
    std::fs::write(&path, stopping_text(6, 60, HALF_WIDTH)).unwrap();
    let out = d.join("shard.arrow");
    let o = bin()
        .args([
            "run",
            s(&path),
            "--quiet",
            "--shard",
            "0/2",
            "--out",
            s(&out),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("stopping") && err.contains("cannot be sharded"),
        "{err}"
    );
    assert!(!out.exists() && !engine::partial_path(&out).exists());
}
