//! The Monte-Carlo engine end to end, through the real binary: the same bytes for any thread
//! count and any sharding, nothing lost to `kill -9` or Ctrl-C, bad sweep files rejected with
//! a clear error and no output file, and `scenario` + `simulate` reproducing a row.

mod common;
use common::{bin, data, run_cli, s, tmpdir};

use arrow_array::Array;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Lane groups are filled across record batches (a partial group of one batch's runs waits
/// for the next batch's, `mc::engine::Carry`): the rows are those of the same sweep in one
/// batch, where no group waits, column by column.
#[test]
fn lane_groups_filled_across_batches_give_the_rows_of_one_batch() {
    use arrow_array::RecordBatch;
    let d = tmpdir("carry");
    let text = std::fs::read_to_string(data("tiny.toml")).unwrap();
    assert!(text.contains("batch_rows = 12"));
    let mut tables = Vec::new();
    for rows in [3, 12, 100_000] {
        let sweep = d.join(format!("b{rows}.toml"));
        std::fs::write(
            &sweep,
            text.replace("batch_rows = 12", &format!("batch_rows = {rows}")),
        )
        .unwrap();
        let out = d.join(format!("b{rows}.arrow"));
        run_cli(&[
            "run",
            s(&sweep),
            "--quiet",
            "--threads",
            "2",
            "--out",
            s(&out),
        ]);
        let f = consensus_mc::store::open_file(&out).unwrap();
        let schema = f.schema();
        let batches: Vec<RecordBatch> = f.map(|b| b.unwrap()).collect();
        assert_eq!(batches.len(), if rows == 100_000 { 1 } else { 60 / rows });
        tables.push(arrow_select::concat::concat_batches(&schema, &batches).unwrap());
    }
    assert_eq!(tables[0].num_rows(), 60);
    for t in &tables[1..] {
        assert_eq!(t.columns(), tables[0].columns());
    }
}

#[test]
fn same_bytes_for_any_thread_count_and_sharding() {
    let d = tmpdir("bytes");
    let sweep = data("tiny.toml");
    let (one, two) = (d.join("one.arrow"), d.join("two.arrow"));
    run_cli(&[
        "run",
        s(&sweep),
        "--quiet",
        "--threads",
        "1",
        "--out",
        s(&one),
    ]);
    run_cli(&[
        "run",
        s(&sweep),
        "--quiet",
        "--threads",
        "2",
        "--out",
        s(&two),
    ]);
    let a = std::fs::read(&one).unwrap();
    assert!(a.len() > 1000);
    assert_eq!(a, std::fs::read(&two).unwrap(), "1 and 2 threads differ");

    let mut shards = Vec::new();
    for k in 0..3 {
        let p = d.join(format!("shard{k}.arrow"));
        run_cli(&[
            "run",
            s(&sweep),
            "--quiet",
            "--shard",
            &format!("{k}/3"),
            "--out",
            s(&p),
        ]);
        shards.push(p);
    }
    let merged = d.join("merged.arrow");
    let mut args = vec!["merge".to_string()];
    // Out of order on purpose: merge sorts by shard index.
    for p in [&shards[2], &shards[0], &shards[1]] {
        args.push(s(p).to_string());
    }
    args.extend(["--out".into(), s(&merged).into()]);
    run_cli(&args.iter().map(|x| x.as_str()).collect::<Vec<_>>());
    assert_eq!(
        a,
        std::fs::read(&merged).unwrap(),
        "3 shards merged differ from the unsharded run"
    );

    // Merging with a shard missing or repeated fails and writes nothing.
    let bad = d.join("bad.arrow");
    for set in [
        vec![&shards[0], &shards[1]],
        vec![&shards[0], &shards[1], &shards[1]],
    ] {
        let mut c = bin();
        c.arg("merge");
        for p in set {
            c.arg(p);
        }
        let o = c.args(["--out", s(&bad)]).output().unwrap();
        assert_eq!(
            o.status.code(),
            Some(2),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(!bad.exists());
    }
    // Refuses to overwrite without --force.
    let o = bin()
        .args(["run", s(&sweep), "--quiet", "--out", s(&one)])
        .output()
        .unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("--force"));
}

fn wait_for_batches(partial: &Path, min_bytes: u64, child: &mut std::process::Child) {
    let t0 = Instant::now();
    loop {
        if let Ok(m) = std::fs::metadata(partial)
            && m.len() >= min_bytes
        {
            return;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "the sweep finished before it could be interrupted"
        );
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "no partial output after 60 s"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn kill_9_then_resume_gives_the_uninterrupted_file() {
    let d = tmpdir("kill");
    let sweep = data("slow.toml");
    let full = d.join("full.arrow");
    run_cli(&["run", s(&sweep), "--quiet", "--out", s(&full)]);
    let want = std::fs::read(&full).unwrap();

    for signal in ["-KILL", "-INT"] {
        let out = d.join(format!("cut{signal}.arrow"));
        let partial = PathBuf::from(format!("{}.partial", out.display()));
        let mut child = bin()
            .args([
                "run",
                s(&sweep),
                "--quiet",
                "--threads",
                "1",
                "--out",
                s(&out),
            ])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        wait_for_batches(&partial, 20_000, &mut child);
        let st = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(st.success());
        let status = child.wait().unwrap();
        assert!(!status.success(), "{signal}: the run was not interrupted");
        if signal == "-INT" {
            assert_eq!(status.code(), Some(130), "Ctrl-C exits 130");
        }
        assert!(
            partial.exists() && !out.exists(),
            "{signal}: the partial file is kept, no final file"
        );
        // Without --resume the partial file is not silently discarded.
        let o = bin()
            .args(["run", s(&sweep), "--quiet", "--out", s(&out)])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
        let o = run_cli(&["run", s(&sweep), "--quiet", "--resume", "--out", s(&out)]);
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("taken from the partial file"),
            "{signal}: nothing was resumed"
        );
        assert!(!partial.exists());
        assert_eq!(
            want,
            std::fs::read(&out).unwrap(),
            "{signal}: resumed file differs from the uninterrupted one"
        );
    }
}

#[test]
fn bad_sweep_files_give_clear_errors_and_no_output() {
    let d = tmpdir("badsweep");
    let base = std::fs::read_to_string(data("tiny.toml")).unwrap();
    let cases: [(&str, &str, &[&str]); 10] = [
        (
            "step = 1e-3",
            "step = \"fast\"",
            &["step", "invalid type", ":5"],
        ),
        (
            "step = 1e-3",
            "step = -1e-3",
            &["step", "must be finite and > 0"],
        ),
        (
            "[plant]",
            "colour = \"red\"\n[plant]",
            &["unknown field `colour`"],
        ),
        (
            "n = { choice = [4, 6] }",
            "n = []",
            &["graph.n", "empty list", ":22"],
        ),
        (
            "tau_max = 0.3",
            "tau_max = 2.0",
            &["limits.tau_max", "Assumption 1", ":18"],
        ),
        (
            "amplitude = { uniform = [0.0, 1.0] }",
            "amplitude = { uniform = [0.5, 1.5] }",
            &["uncertainty.b.amplitude", "[0, 1]"],
        ),
        ("extra = 2", "extra = 2.5", &["graph.extra", "integer"]),
        (
            "k = { uniform = [0.5, 1.5] }",
            "k = { gaussian = [0.5, 1.5] }",
            &["design.k", "unknown distribution `gaussian`"],
        ),
        (
            "label = \"rho_layer\"",
            "label = \"tanh\"",
            &["variants[1].label", "unique"],
        ),
        (
            "family = { choice = [\"strongly_connected\", \"spanning_tree\"] }",
            "family = \"tree\"",
            &["graph.family", "unknown value `tree`"],
        ),
    ];
    for (from, to, needles) in cases {
        assert!(base.contains(from), "{from}");
        let path = d.join("bad.toml");
        std::fs::write(&path, base.replacen(from, to, 1)).unwrap();
        let out_file = d.join("out.arrow");
        let o = bin()
            .args(["run", s(&path), "--quiet", "--out", s(&out_file)])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{to}: {err}");
        assert!(err.contains("bad.toml"), "names the file: {err}");
        for n in needles {
            assert!(err.contains(n), "{to}: expected `{n}` in: {err}");
        }
        assert!(
            !out_file.exists()
                && !PathBuf::from(format!("{}.partial", out_file.display())).exists()
        );
    }
}

#[test]
fn scenario_of_a_run_simulates_to_its_row() {
    let d = tmpdir("scenario");
    let sweep = data("tiny.toml");
    let file = d.join("tiny.arrow");
    run_cli(&["run", s(&sweep), "--quiet", "--out", s(&file)]);
    for (i, variant) in [(0, "tanh"), (13, "rho_layer"), (19, "filtered_k_random")] {
        let sc = run_cli(&[
            "scenario",
            s(&sweep),
            "--run",
            &i.to_string(),
            "--variant",
            variant,
        ])
        .stdout;
        let scen = d.join(format!("run{i}.json"));
        std::fs::write(&scen, &sc).unwrap();
        let m: serde_json::Value =
            serde_json::from_slice(&run_cli(&["simulate", "--json", s(&scen)]).stdout).unwrap();
        // The row, via replay's exact comparison of every column, and via the file itself.
        let o = run_cli(&[
            "replay",
            s(&file),
            "--run",
            &i.to_string(),
            "--variant",
            variant,
        ]);
        assert!(String::from_utf8_lossy(&o.stdout).contains("every column matches"));
        let reader =
            arrow_ipc::reader::FileReader::try_new(std::fs::File::open(&file).unwrap(), None)
                .unwrap();
        let mut seen = false;
        for b in reader {
            let b = b.unwrap();
            let runs = b
                .column_by_name("run")
                .unwrap()
                .as_any()
                .downcast_ref::<arrow_array::UInt64Array>()
                .unwrap()
                .clone();
            let vars = b
                .column_by_name("variant")
                .unwrap()
                .as_any()
                .downcast_ref::<arrow_array::StringArray>()
                .unwrap()
                .clone();
            for r in 0..b.num_rows() {
                if runs.value(r) as usize != i || vars.value(r) != variant {
                    continue;
                }
                seen = true;
                for col in [
                    "chattering",
                    "final_disagreement",
                    "v_lo",
                    "v_hi",
                    "control_energy",
                    "sliding_time",
                    "consensus_time",
                ] {
                    let a = b
                        .column_by_name(col)
                        .unwrap()
                        .as_any()
                        .downcast_ref::<arrow_array::Float64Array>()
                        .unwrap()
                        .clone();
                    let file_v = if a.is_null(r) { None } else { Some(a.value(r)) };
                    assert_eq!(file_v, m[col].as_f64(), "run {i} {variant}: {col}");
                }
                assert_eq!(
                    m["outcome"].as_str().unwrap(),
                    b.column_by_name("outcome")
                        .unwrap()
                        .as_any()
                        .downcast_ref::<arrow_array::StringArray>()
                        .unwrap()
                        .value(r)
                );
            }
        }
        assert!(seen, "row of run {i} {variant} not found");
    }
}

#[test]
fn schema_doc_is_current() {
    let doc = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/schema.md"))
        .unwrap();
    assert_eq!(
        doc,
        consensus_mc::store::row::schema_markdown(),
        "docs/schema.md is stale: regenerate it with `consensus-mc schema > docs/schema.md`"
    );
}

/// Rows of an Arrow IPC results file.
fn file_rows(path: &Path) -> usize {
    consensus_mc::store::open_file(path)
        .unwrap()
        .map(|b| b.unwrap().num_rows())
        .sum()
}

/// Runs `sweep` unsharded and in `n` shards; asserts that the shards split the runs within
/// one run of equal (`runs` in all, one row per variant of the sweep each) and merge into the
/// same bytes.
fn shards_merge_to_unsharded(d: &Path, sweep: &Path, n: usize, runs: usize) {
    let variants = consensus_mc::sweep::Sweep::load(sweep)
        .unwrap()
        .variants
        .len();
    let tag = format!("{}-{n}", sweep.file_stem().unwrap().to_string_lossy());
    let whole = d.join(format!("{tag}-whole.arrow"));
    run_cli(&["run", s(sweep), "--quiet", "--out", s(&whole)]);
    let mut shards = Vec::new();
    for k in 0..n {
        let p = d.join(format!("{tag}-shard-{k}.arrow"));
        run_cli(&[
            "run",
            s(sweep),
            "--quiet",
            "--shard",
            &format!("{k}/{n}"),
            "--out",
            s(&p),
        ]);
        let r = file_rows(&p);
        assert_eq!(r % variants, 0);
        let (lo, hi) = (runs / n, runs.div_ceil(n));
        assert!(
            (lo..=hi).contains(&(r / variants)),
            "{tag}: shard {k} has {} runs, expected {lo} or {hi}",
            r / variants
        );
        shards.push(p);
    }
    let merged = d.join(format!("{tag}-merged.arrow"));
    let mut args = vec!["merge".to_string()];
    args.extend(shards.iter().rev().map(|p| s(p).to_string()));
    args.extend(["--out".into(), s(&merged).into()]);
    run_cli(&args.iter().map(|x| x.as_str()).collect::<Vec<_>>());
    assert!(
        std::fs::read(&whole).unwrap() == std::fs::read(&merged).unwrap(),
        "{tag}: the merged shards differ from the unsharded run"
    );
}

/// Issue 13.8: shards are ranges of runs (within one run of equal), not whole batches, and
/// merge back into the unsharded file byte for byte: `tests/data/tiny.toml` in 3 and 7,
/// `sweeps/ci.toml` in 2 (one batch of 40 runs cut in two), the default sweep's shape (750
/// runs, every variant, one batch per 1024 rows; a short horizon) in 8; more shards than runs is refused.
#[test]
fn shards_split_by_runs_and_merge_to_the_unsharded_bytes() {
    let d = tmpdir("shards");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    shards_merge_to_unsharded(&d, &data("tiny.toml"), 3, 20);
    shards_merge_to_unsharded(&d, &data("tiny.toml"), 7, 20);
    shards_merge_to_unsharded(&d, &root.join("sweeps/ci.toml"), 2, 40);
    let text = std::fs::read_to_string(root.join("sweeps/default.toml")).unwrap();
    assert!(text.contains("horizon = 60.0"));
    let shape = d.join("default_shape.toml");
    std::fs::write(&shape, text.replacen("horizon = 60.0", "horizon = 0.05", 1)).unwrap();
    shards_merge_to_unsharded(&d, &shape, 8, 750);

    let o = bin()
        .args(["run", s(&data("tiny.toml")), "--quiet", "--shard", "0/21"])
        .args(["--out", s(&d.join("never.arrow"))])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("at most 20 shards"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!d.join("never.arrow").exists());
}

/// Issue 13.7: a value fixed in the sweep that no draw can make valid is a load error with
/// its key path (and line), not a sweep of `invalid_scenario` rows.
#[test]
fn r13_7_values_no_draw_can_make_valid_are_load_errors() {
    let d = tmpdir("infeasible");
    let base = std::fs::read_to_string(data("tiny.toml")).unwrap();
    let fam = "family = { choice = [\"strongly_connected\", \"spanning_tree\"] }";
    let n = "n = { choice = [4, 6] }";
    let k = "k = { uniform = [0.5, 1.5] }";
    // (edits of tiny.toml, the key the error names, whether it gives a line)
    type Case<'a> = (&'a [(&'a str, &'a str)], &'a str, bool);
    let cases: &[Case] = &[
        (&[("w_lo = 0.2", "w_lo = 0.9")], "graph.w_lo", true),
        (&[(k, "k = 0.8\nalpha = -1.0")], "design.alpha", true),
        (&[(k, "k = 0.8\nalpha = 2.0")], "design.alpha", true),
        (&[(k, "k = -1.0")], "design.k", true),
        (&[(k, "k = 0.8\nz = 0.0")], "design.z", true),
        (
            &[(
                "design = { k = { uniform = [0.2, 0.9] } }",
                "design = { k = -1.0 }",
            )],
            "variants[2].design.k",
            true,
        ),
        (
            &[(fam, "family = \"spanning_tree\""), (n, "n = 1")],
            "graph.n",
            true,
        ),
        (&[("extra = 2", "extra = 1000")], "graph.extra", true),
        (
            &[
                (fam, "family = \"spanning_tree\""),
                ("extra = 2", "extra = 2\nroot_size = 0"),
            ],
            "graph.root_size",
            true,
        ),
        (
            &[
                (fam, "family = \"spanning_tree\""),
                ("extra = 2", "extra = 2\nroot_size = 1.5"),
            ],
            "graph.root_size",
            true,
        ),
        (
            &[
                (fam, "family = \"no_spanning_tree\""),
                ("extra = 2", "extra = 2\nsources = 0"),
            ],
            "graph.sources",
            true,
        ),
        (
            &[(fam, "family = \"in_star\""), (n, "n = 1")],
            "graph.n",
            true,
        ),
        (
            &[(fam, "family = \"paper7\""), (n, "n = 5")],
            "graph.n",
            true,
        ),
        (
            &[(fam, "family = \"circulant\"\noffsets = [0]")],
            "graph.offsets",
            false,
        ),
        (
            &[(fam, "family = \"circulant\"\noffsets = [4]"), (n, "n = 4")],
            "graph.offsets",
            false,
        ),
        (
            &[(fam, "family = \"complete\"\noffsets = [1]")],
            "graph.offsets",
            false,
        ),
    ];
    for (edits, key, has_line) in cases {
        let mut t = base.clone();
        for (from, to) in edits.iter() {
            assert!(t.contains(from), "{from}");
            t = t.replacen(from, to, 1);
        }
        let path = d.join("bad.toml");
        std::fs::write(&path, &t).unwrap();
        let out = d.join("out.arrow");
        let o = bin()
            .args(["run", s(&path), "--quiet", "--out", s(&out)])
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{edits:?}: {e}");
        assert!(
            e.contains("bad.toml") && e.contains(key),
            "{edits:?}: expected {key}: {e}"
        );
        if *has_line {
            assert!(e.contains("bad.toml:"), "{edits:?}: a line: {e}");
        }
        assert!(!out.exists() && !PathBuf::from(format!("{}.partial", out.display())).exists());
    }
}
