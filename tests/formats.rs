//! Both results containers through every command that reads a results file: the engine's own
//! Parquet output is read by `summarize`, `compare`, `report`, `check`, `replay` and `merge`
//! exactly as its Arrow IPC file, the container is recognised by content (not by name),
//! `convert` round-trips, and the file metadata is plain Parquet key-value metadata.

mod common;
use common::{bin, data, run_cli, s, tmpdir};

use std::path::{Path, PathBuf};

/// The tiny sweep in both containers (and a Parquet copy named `.arrow`).
fn both(tag: &str) -> (PathBuf, PathBuf, PathBuf) {
    let d = tmpdir(tag);
    let sweep = data("tiny.toml");
    let (arrow, parquet) = (d.join("tiny.arrow"), d.join("tiny.parquet"));
    run_cli(&["run", s(&sweep), "--quiet", "--out", s(&arrow)]);
    run_cli(&[
        "run",
        s(&sweep),
        "--quiet",
        "--format",
        "parquet",
        "--out",
        s(&parquet),
    ]);
    (d, arrow, parquet)
}

fn stdout(args: &[&str]) -> String {
    String::from_utf8(run_cli(args).stdout).unwrap()
}

#[test]
fn every_reading_command_reads_parquet_as_arrow() {
    let (d, arrow, parquet) = both("fmt-read");
    assert_eq!(&std::fs::read(&parquet).unwrap()[..4], b"PAR1");
    // A Parquet file under an `.arrow` name: chosen by content.
    let misnamed = d.join("parquet-named.arrow");
    std::fs::copy(&parquet, &misnamed).unwrap();
    for cmd in [
        vec!["summarize"],
        vec!["summarize", "--json"],
        vec!["summarize", "--csv", "--by", "variant,graph_family"],
        vec!["compare", "--baseline", "tanh"],
        vec!["compare", "--baseline", "tanh", "--json"],
    ] {
        let a = stdout(&[cmd.clone(), vec![s(&arrow)]].concat());
        assert!(!a.trim().is_empty(), "{cmd:?} printed nothing");
        for other in [&parquet, &misnamed] {
            let b = stdout(&[cmd.clone(), vec![s(other)]].concat());
            assert_eq!(
                a,
                b,
                "{cmd:?}: {} differs from the Arrow file",
                other.display()
            );
        }
    }

    // check: a reference written from the Parquet file passes on the Arrow file and back.
    let (ra, rp) = (d.join("ref-arrow.json"), d.join("ref-parquet.json"));
    run_cli(&[
        "check",
        s(&arrow),
        "--reference",
        s(&ra),
        "--write-reference",
    ]);
    run_cli(&[
        "check",
        s(&parquet),
        "--reference",
        s(&rp),
        "--write-reference",
    ]);
    assert_eq!(
        std::fs::read_to_string(&ra).unwrap(),
        std::fs::read_to_string(&rp).unwrap(),
        "the references of the two containers differ"
    );
    let c = stdout(&["check", s(&parquet), "--reference", s(&ra)]);
    assert!(c.contains("pass") || c.contains("PASS"), "{c}");

    // replay: every column of a run matches, from the Parquet file.
    let r = stdout(&["replay", s(&parquet), "--run", "3"]);
    assert!(r.contains("every column matches"), "{r}");

    // report: the same README from both containers (the file name aside).
    let (oa, op) = (d.join("report-arrow"), d.join("report-parquet"));
    run_cli(&["report", s(&arrow), "--out", s(&oa)]);
    run_cli(&["report", s(&parquet), "--out", s(&op)]);
    let ra = std::fs::read_to_string(oa.join("README.md")).unwrap();
    let rp = std::fs::read_to_string(op.join("README.md")).unwrap();
    assert_eq!(
        ra.replace(s(&arrow), "FILE"),
        rp.replace(s(&parquet), "FILE"),
        "the reports differ"
    );
    for f in std::fs::read_dir(&oa).unwrap() {
        let f = f.unwrap().path();
        if f.extension().is_some_and(|e| e == "svg") {
            assert_eq!(
                std::fs::read(&f).unwrap(),
                std::fs::read(op.join(f.file_name().unwrap())).unwrap(),
                "{} differs",
                f.display()
            );
        }
    }
}

#[test]
fn merge_of_parquet_shards_is_the_unsharded_parquet_file() {
    let (d, _, parquet) = both("fmt-merge");
    let sweep = data("tiny.toml");
    let mut shards = Vec::new();
    for k in 0..3 {
        let p = d.join(format!("shard{k}.parquet"));
        run_cli(&[
            "run",
            s(&sweep),
            "--quiet",
            "--format",
            "parquet",
            "--shard",
            &format!("{k}/3"),
            "--out",
            s(&p),
        ]);
        shards.push(p);
    }
    let merged = d.join("merged.parquet");
    run_cli(&[
        "merge",
        s(&shards[1]),
        s(&shards[0]),
        s(&shards[2]),
        "--out",
        s(&merged),
    ]);
    assert_eq!(
        std::fs::read(&parquet).unwrap(),
        std::fs::read(&merged).unwrap(),
        "3 Parquet shards merged differ from the unsharded Parquet run"
    );
    // A shard missing: refused, nothing written.
    let bad = d.join("bad.parquet");
    let o = bin()
        .arg("merge")
        .args([&shards[0], &shards[1]])
        .arg("--out")
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(!bad.exists());
}

#[test]
fn convert_round_trips_to_the_bytes_run_writes() {
    let (d, arrow, parquet) = both("fmt-convert");
    let to_parquet = d.join("converted.parquet");
    run_cli(&[
        "convert",
        s(&arrow),
        "--to",
        "parquet",
        "--out",
        s(&to_parquet),
    ]);
    assert_eq!(
        std::fs::read(&parquet).unwrap(),
        std::fs::read(&to_parquet).unwrap(),
        "arrow -> parquet differs from run --format parquet"
    );
    let back = d.join("back.arrow");
    run_cli(&[
        "convert",
        s(&to_parquet),
        "--to",
        "arrow",
        "--out",
        s(&back),
    ]);
    // Back to Arrow: the same table and metadata (not the same bytes: the Parquet reader's
    // arrays compress differently), in the engine's batches.
    let ta = consensus_mc::store::table::Table::read(&arrow).unwrap();
    assert_eq!(ta.rows, 60);
    for other in [&to_parquet, &back] {
        let t = consensus_mc::store::table::Table::read(other).unwrap();
        // Compared as text: NaN cells are equal to themselves there.
        assert_eq!(format!("{:?}", ta.columns), format!("{:?}", t.columns));
        assert_eq!(ta.metadata, t.metadata);
    }
    let sizes = |p: &Path| -> Vec<usize> {
        consensus_mc::store::open_file(p)
            .unwrap()
            .map(|b| b.unwrap().num_rows())
            .collect()
    };
    assert_eq!(sizes(&arrow), sizes(&back), "the batches are the run's");

    // The default name, and no overwrite without --force.
    let plain = d.join("plain.arrow");
    std::fs::copy(&arrow, &plain).unwrap();
    run_cli(&["convert", s(&plain), "--to", "parquet"]);
    assert!(d.join("plain.parquet").exists());
    let again = bin()
        .args(["convert", s(&plain), "--to", "parquet"])
        .output()
        .unwrap();
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    run_cli(&["convert", s(&plain), "--to", "parquet", "--force"]);
    // Converting onto the input itself is refused.
    let same = bin()
        .args(["convert", s(&plain), "--to", "arrow", "--force"])
        .output()
        .unwrap();
    assert_eq!(same.status.code(), Some(2));
    assert_eq!(
        std::fs::read(&plain).unwrap(),
        std::fs::read(&arrow).unwrap()
    );
}

/// The Parquet footer's plain key-value metadata (what DuckDB's `parquet_kv_metadata` shows).
fn kv(path: &Path) -> std::collections::BTreeMap<String, String> {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let r = SerializedFileReader::new(std::fs::File::open(path).unwrap()).unwrap();
    r.metadata()
        .file_metadata()
        .key_value_metadata()
        .unwrap()
        .iter()
        .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
        .collect()
}

#[test]
fn parquet_carries_plain_key_value_metadata() {
    let (_, arrow, parquet) = both("fmt-kv");
    let kv = kv(&parquet);
    let sweep = std::fs::read_to_string(data("tiny.toml")).unwrap();
    assert_eq!(kv["consensus_mc.sweep_text"], sweep);
    assert_eq!(kv["consensus_mc.seed"], "11");
    assert_eq!(kv["consensus_mc.sweep_name"], "tiny");
    assert_eq!(kv["consensus_mc.version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(
        kv["consensus_mc.commit"].len(),
        40,
        "{}",
        kv["consensus_mc.commit"]
    );
    assert!(kv["consensus_mc.command"].starts_with("consensus-mc run "));
    assert!(kv.contains_key("ARROW:schema"));
    // The same metadata as the Arrow file's schema.
    let md = consensus_mc::store::open_file(&arrow).unwrap().metadata();
    for (k, v) in &md {
        assert_eq!(kv.get(k), Some(v), "{k}");
    }
}

#[test]
fn a_file_of_neither_container_is_a_clear_error_said_once() {
    let d = tmpdir("fmt-bad");
    let bad = d.join("bad.parquet");
    std::fs::write(&bad, "name = \"not a results file\"\n").unwrap();
    let o = bin().args(["summarize", s(&bad)]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains(s(&bad)) && e.contains("PAR1") && e.contains("ARROW1"),
        "{e}"
    );
    // A damaged Parquet file (footer cut): named, its reason said once.
    let (_, _, parquet) = both("fmt-bad2");
    let bytes = std::fs::read(&parquet).unwrap();
    let cut = d.join("cut.parquet");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    for cmd in ["summarize", "report", "replay", "check"] {
        let mut c = bin();
        c.args([cmd, s(&cut)]);
        match cmd {
            "report" => c.args(["--out", s(&d.join("r"))]),
            "replay" => c.args(["--run", "0"]),
            "check" => c.args(["--reference", s(&d.join("x.json"))]),
            _ => &mut c,
        };
        let o = c.output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{cmd}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            e.contains(s(&cut)) && e.contains("damaged Parquet"),
            "{cmd}: {e}"
        );
        let lines: Vec<&str> = e.lines().collect();
        assert_eq!(lines.len(), 1, "{cmd}: {e}");
        assert_eq!(
            e.matches("damaged Parquet").count(),
            1,
            "{cmd}: said twice: {e}"
        );
    }
}
