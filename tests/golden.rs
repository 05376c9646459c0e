//! Golden tables: the rows this build writes for a fixed set of sweeps (cut by `--shard`) and
//! the metrics it prints for every scenario file are those of the files in
//! `results/reference/golden/`, written by the build before the last change to the step loop.
//! Equal means equal bits in every column (NaN included) and the same schema, field metadata
//! included; only the file metadata (commit, command, version) may differ.
//!
//! A change that is meant to change results rewrites the files with
//! `CONSENSUS_MC_BLESS=1 cargo test --release --test golden` and says so in its commit; a
//! refactor (one step loop, lanes for more runs, a faster tanh) must leave them alone.

mod common;
use common::{SCENARIOS, bin, scenario_path, tmpdir};

use std::path::{Path, PathBuf};

use arrow_array::{Array, RecordBatch};
use consensus_mc::store::open_file;

/// `(file name, sweep, extra arguments)`: every paper variant and baseline, the scalar loop
/// (n = 1000 alone) and lanes (n = 7, 100, the main job's mixed sizes), both math modes, and
/// every implementation effect (`docs/effects.md`).
const SWEEPS: &[(&str, &str, &[&str])] = &[
    ("ci", "sweeps/ci.toml", &[]),
    (
        "default_shard0of25",
        "sweeps/default.toml",
        &["--shard", "0/25"],
    ),
    (
        "theorems_shard0of4",
        "sweeps/theorems.toml",
        &["--shard", "0/4"],
    ),
    ("n7_variants", "sweeps/peers/n7_variants.toml", &[]),
    ("effects", "tests/data/effects_golden.toml", &[]),
    (
        "n100_shard0of8",
        "sweeps/peers/n100.toml",
        &["--shard", "0/8"],
    ),
    (
        "n1000_shard0of4",
        "sweeps/peers/n1000.toml",
        &["--shard", "0/4"],
    ),
];

fn golden(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("results/reference/golden")
        .join(name)
}

fn blessing() -> bool {
    std::env::var_os("CONSENSUS_MC_BLESS").is_some_and(|v| v == "1")
}

fn read(path: &Path) -> (arrow_schema::SchemaRef, Vec<RecordBatch>) {
    let f = open_file(path).unwrap_or_else(|e| panic!("{e}"));
    let schema = f.schema();
    let batches = f
        .batches()
        .collect::<Result<Vec<_>, _>>()
        .unwrap_or_else(|e| panic!("{e}"));
    (schema, batches)
}

/// The first difference between two tables, or `None` when the schemas (without the file
/// metadata) and every column's bits agree.
fn first_difference(got: &Path, want: &Path) -> Option<String> {
    let (gs, gb) = read(got);
    let (ws, wb) = read(want);
    if gs.fields() != ws.fields() {
        return Some(format!(
            "schemas differ:\n  got  {:?}\n  want {:?}",
            gs.fields(),
            ws.fields()
        ));
    }
    let g = arrow_select::concat::concat_batches(&gs, &gb).unwrap();
    let w = arrow_select::concat::concat_batches(&ws, &wb).unwrap();
    if g.num_rows() != w.num_rows() {
        return Some(format!("{} rows, want {}", g.num_rows(), w.num_rows()));
    }
    for (f, (a, b)) in gs.fields().iter().zip(g.columns().iter().zip(w.columns())) {
        if a.to_data() == b.to_data() {
            continue;
        }
        let row = (0..a.len())
            .find(|&i| a.slice(i, 1).to_data() != b.slice(i, 1).to_data())
            .unwrap_or(0);
        return Some(format!(
            "column {} differs first at row {row}: got {}, want {}",
            f.name(),
            show(a.as_ref(), row),
            show(b.as_ref(), row)
        ));
    }
    None
}

/// Row `i` of a column, for the message of a failing comparison (a float with its bits).
fn show(c: &dyn Array, i: usize) -> String {
    use arrow_array::cast::AsArray;
    if c.is_null(i) {
        return "null".into();
    }
    match c.data_type() {
        arrow_schema::DataType::Float64 => {
            let v = c.as_primitive::<arrow_array::types::Float64Type>().value(i);
            format!("{v:?} (bits {:#018x})", v.to_bits())
        }
        _ => format!("{:?}", c.slice(i, 1)),
    }
}

#[test]
fn sweeps_write_the_golden_tables() {
    let dir = tmpdir("golden");
    let mut failures = Vec::new();
    for &(name, sweep, extra) in SWEEPS {
        let out = dir.join(format!("{name}.arrow"));
        let status = bin()
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(["run", sweep, "--quiet", "--force", "--out"])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap();
        assert!(
            status.status.success(),
            "{sweep}: {}",
            String::from_utf8_lossy(&status.stderr)
        );
        let want = golden(&format!("{name}.arrow"));
        if blessing() {
            std::fs::create_dir_all(want.parent().unwrap()).unwrap();
            std::fs::copy(&out, &want).unwrap();
            continue;
        }
        assert!(
            want.exists(),
            "{} is missing (CONSENSUS_MC_BLESS=1 writes it)",
            want.display()
        );
        if let Some(d) = first_difference(&out, &want) {
            failures.push(format!("{sweep} {extra:?}: {d}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn scenarios_print_the_golden_metrics() {
    let mut failures = Vec::new();
    for name in SCENARIOS {
        let out = bin()
            .args(["simulate", "--json"])
            .arg(scenario_path(name))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let got = String::from_utf8(out.stdout).unwrap();
        let want = golden(&format!("{name}.json"));
        if blessing() {
            std::fs::create_dir_all(want.parent().unwrap()).unwrap();
            std::fs::write(&want, &got).unwrap();
            continue;
        }
        let want_text = std::fs::read_to_string(&want)
            .unwrap_or_else(|e| panic!("{}: {e} (CONSENSUS_MC_BLESS=1 writes it)", want.display()));
        // Rust prints an f64 with the fewest digits that read back to the same bits, and
        // reading is correctly rounded, so equal values are equal bits. The keys are compared
        // as a set (a JSON object has no order).
        let parse = |t: &str| -> serde_json::Map<String, serde_json::Value> {
            serde_json::from_str(t).unwrap_or_else(|e| panic!("{name}: {e}"))
        };
        let (g, w) = (parse(&got), parse(&want_text));
        let mut keys: Vec<&String> = g.keys().chain(w.keys()).collect();
        keys.sort();
        keys.dedup();
        for k in keys {
            if g.get(k) != w.get(k) {
                failures.push(format!(
                    "{name}: {k}: got {:?}, want {:?}",
                    g.get(k),
                    w.get(k)
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The traced path (the scalar loop with its trace hook): a decimated trace of the
/// manipulator and of the asymmetric case, every column's bits.
#[test]
fn traces_are_the_golden_traces() {
    let dir = tmpdir("golden-trace");
    let mut failures = Vec::new();
    for name in ["thm2_asymmetric", "thm3_manipulator"] {
        let out = dir.join(format!("{name}.arrow"));
        let status = bin()
            .args(["simulate", "--trace-samples", "40", "--trace"])
            .arg(&out)
            .arg(scenario_path(name))
            .output()
            .unwrap();
        assert!(
            status.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&status.stderr)
        );
        let want = golden(&format!("{name}.trace.arrow"));
        if blessing() {
            std::fs::create_dir_all(want.parent().unwrap()).unwrap();
            std::fs::copy(&out, &want).unwrap();
            continue;
        }
        if let Some(d) = first_difference(&out, &want) {
            failures.push(format!("{name}: {d}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
