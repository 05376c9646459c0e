//! Nothing lost, nothing hangs (issue 13): each test is named after the break it reproduces
//! and runs through the real binary (`CONSENSUS_MC_TEST_BIN` runs it against another one).
//! The promises and the counts exercised are listed in `docs/reliability.md`.

mod common;
use common::{bin, data, run_cli, s, tmpdir};

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use consensus_mc::mc::engine;
use consensus_mc::store;
use consensus_mc::sweep::Sweep;

fn partial(out: &Path) -> PathBuf {
    PathBuf::from(format!("{}.partial", out.display()))
}

fn side(out: &Path, ext: &str) -> PathBuf {
    PathBuf::from(format!("{}.{ext}", out.display()))
}

fn err(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Rows of an Arrow IPC results file.
fn rows(path: &Path) -> usize {
    store::open_file(path)
        .unwrap()
        .map(|b| b.unwrap().num_rows())
        .sum()
}

fn spawn_run(sweep: &Path, out: &Path, extra: &[&str]) -> Child {
    bin()
        .args([
            "run",
            s(sweep),
            "--quiet",
            "--threads",
            "1",
            "--out",
            s(out),
        ])
        .args(extra)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits until `path` holds at least `bytes` bytes while `child` runs.
fn wait_for(path: &Path, bytes: u64, child: &mut Child) {
    let t0 = Instant::now();
    loop {
        if std::fs::metadata(path).is_ok_and(|m| m.len() >= bytes) {
            return;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before {} reached {bytes} bytes",
            path.display()
        );
        assert!(t0.elapsed() < Duration::from_secs(60), "nothing after 60 s");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn kill(child: &Child, signal: &str) {
    assert!(
        Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap()
            .success()
    );
}

fn wait_output(child: Child) -> Output {
    child.wait_with_output().unwrap()
}

/// Runs `cmd`; `None` (after killing it) if it is still running after `secs` seconds.
fn output_within(cmd: &mut Command, secs: u64) -> Option<Output> {
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > Duration::from_secs(secs) {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Some(child.wait_with_output().unwrap())
}

/// Issue 13.1: a second `run` on an output that is being written is refused (exit 2, the
/// holder's PID), and the first one's file holds every row.
#[test]
fn r13_1_second_writer_is_refused_and_no_row_is_lost() {
    let d = tmpdir("rel-lock");
    let sweep = data("slow.toml");
    let out = d.join("slow.arrow");
    let mut first = spawn_run(&sweep, &out, &[]);
    wait_for(&partial(&out), 20_000, &mut first);
    for flag in ["--resume", "--force"] {
        let o = bin()
            .args(["run", s(&sweep), "--quiet", flag, "--out", s(&out)])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{flag}: {}", err(&o));
        assert!(
            err(&o).contains("another process is writing")
                && err(&o).contains(&format!("PID {}", first.id())),
            "{flag}: names the holder: {}",
            err(&o)
        );
    }
    let o = wait_output(first);
    assert!(o.status.success(), "{}", err(&o));
    // 150 runs at each of 2 grid points, 3 variants.
    assert_eq!(rows(&out), 300 * 3, "every row of the first run");
    assert!(!side(&out, "lock").exists(), "the lock file is removed");
}

/// Issue 13.1, independently of the lock: a partial file replaced under a running sweep (as a
/// second writer on a file system without locks would) is caught by the row check before the
/// final rename: exit 3, no final file.
#[test]
fn r13_1_row_check_catches_a_replaced_partial() {
    let d = tmpdir("rel-rowcheck");
    let sweep = data("slow.toml");
    // A short partial of the same sweep: a run killed early.
    let cut = d.join("cut.arrow");
    let mut c = spawn_run(&sweep, &cut, &[]);
    wait_for(&partial(&cut), 20_000, &mut c);
    kill(&c, "-KILL");
    wait_output(c);
    let out = d.join("victim.arrow");
    let mut victim = spawn_run(&sweep, &out, &[]);
    wait_for(&partial(&out), 20_000, &mut victim);
    std::fs::rename(partial(&cut), partial(&out)).unwrap();
    let o = wait_output(victim);
    assert_eq!(o.status.code(), Some(3), "{}", err(&o));
    assert!(err(&o).contains("rows"), "{}", err(&o));
    assert!(!out.exists() && !side(&out, "tmp").exists());
}

/// Issue 13.2: an empty or header-only partial (killed before the first batch) resumes as a
/// fresh start, with or without `--resume`.
#[test]
fn r13_2_empty_or_header_only_partial_starts_fresh() {
    let d = tmpdir("rel-empty");
    let sweep = data("tiny.toml");
    let full = d.join("full.arrow");
    run_cli(&["run", s(&sweep), "--quiet", "--out", s(&full)]);
    let want = std::fs::read(&full).unwrap();
    let sw = Sweep::load(&sweep).unwrap();
    let schema = engine::schema_for(&sw, None, &format!("consensus-mc run {}", sweep.display()));
    for (case, flags) in [
        ("empty", vec!["--resume"]),
        ("header", vec!["--resume"]),
        ("cut", vec!["--resume"]),
        ("header", vec![]),
    ] {
        let out = d.join(format!("{case}{}.arrow", flags.len()));
        match case {
            "empty" => std::fs::write(partial(&out), b"").unwrap(),
            "header" => drop(store::Partial::create(&partial(&out), &schema).unwrap()),
            _ => {
                drop(store::Partial::create(&partial(&out), &schema).unwrap());
                let bytes = std::fs::read(partial(&out)).unwrap();
                std::fs::write(partial(&out), &bytes[..bytes.len() / 2]).unwrap();
            }
        }
        let mut args = vec!["run", s(&sweep), "--quiet", "--out", s(&out)];
        args.extend(flags.iter().copied());
        let o = bin().args(&args).output().unwrap();
        assert!(o.status.success(), "{case} {flags:?}: {}", err(&o));
        assert_eq!(
            want,
            std::fs::read(&out).unwrap(),
            "{case}: not a fresh run"
        );
        assert!(!partial(&out).exists());
    }
}

fn edited(base: &Path, dir: &Path, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut t = std::fs::read_to_string(base).unwrap();
    for (from, to) in edits {
        assert!(t.contains(from), "{from}");
        t = t.replacen(from, to, 1);
    }
    let p = dir.join(name);
    std::fs::write(&p, t).unwrap();
    p
}

/// Issue 13.3: sweeps and scenarios too big to finish or to fit are refused before any work
/// (exit 2, the limit and the flag named); the limits can be raised.
#[test]
fn r13_3_resource_limits_refuse_before_starting() {
    let d = tmpdir("rel-limits");
    let tiny = data("tiny.toml");
    let cases = [
        (
            "huge_n.toml",
            vec![("n = { choice = [4, 6] }", "n = 10000000")],
            "memory",
            "--max-memory",
        ),
        (
            "endless.toml",
            vec![
                ("step = 1e-3", "step = 1e-12"),
                ("horizon = 4.0", "horizon = 1000.0"),
            ],
            "agent-steps",
            "--max-agent-steps",
        ),
    ];
    for (name, edits, what, flag) in cases {
        let sweep = edited(&tiny, &d, name, &edits);
        let out = d.join("x.arrow");
        let o = output_within(
            bin().args(["run", s(&sweep), "--quiet", "--out", s(&out)]),
            10,
        )
        .unwrap_or_else(|| panic!("{name}: not refused within 10 s"));
        assert_eq!(o.status.code(), Some(2), "{name}: {}", err(&o));
        assert!(
            err(&o).contains(what) && err(&o).contains(flag),
            "{}",
            err(&o)
        );
        assert!(!out.exists() && !partial(&out).exists() && !side(&out, "lock").exists());
    }
    // Raised limits let the estimate through (checked with --dry-run: nothing runs).
    let sweep = d.join("endless.toml");
    let o = bin()
        .args([
            "run",
            s(&sweep),
            "--dry-run",
            "--max-agent-steps",
            "1e30",
            "--out",
            s(&d.join("y.arrow")),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", err(&o));
    assert!(err(&o).contains("agent-steps"), "prints the estimate");
    // A scenario with 10^15 steps, and one with n = 10^12 agents.
    let text = std::fs::read_to_string(common::scenario_path("thm1_symmetric")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["step"] = serde_json::json!(1e-12);
    v["horizon"] = serde_json::json!(1000.0);
    let endless = d.join("endless.json");
    std::fs::write(&endless, v.to_string()).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["graph"]["n"] = serde_json::json!(1_000_000_000_000u64);
    let huge = d.join("huge.json");
    std::fs::write(&huge, v.to_string()).unwrap();
    for (f, needle) in [(&endless, "agent-steps"), (&huge, "initial.x")] {
        let o = output_within(bin().args(["simulate", s(f)]), 10)
            .unwrap_or_else(|| panic!("{}: not refused within 10 s", f.display()));
        assert_eq!(o.status.code(), Some(2), "{}: {}", f.display(), err(&o));
        assert!(err(&o).contains(needle), "{}", err(&o));
    }
}

/// Issue 13.3: a long run stops within a few thousand steps of Ctrl-C (not at its end), is
/// not written, and a second Ctrl-C exits at once.
#[test]
fn r13_3_a_long_run_can_be_stopped() {
    let d = tmpdir("rel-stop");
    // One run of 20,000 agents for 10^4 s: hours to finish, 4096 steps take a few seconds.
    let sweep = edited(
        &data("tiny.toml"),
        &d,
        "long.toml",
        &[
            ("runs = 10", "runs = 1\nlyapunov = false"),
            ("horizon = 4.0", "horizon = 10000.0"),
            ("v_min = [-1.0, 0.0]", "v_min = -1.0"),
            ("n = { choice = [4, 6] }", "n = 20000"),
            (
                "family = { choice = [\"strongly_connected\", \"spanning_tree\"] }",
                "family = \"strongly_connected\"",
            ),
        ],
    );
    // The second Ctrl-C races the first one's orderly stop: a run that has just finished
    // setting up sees the flag at once and may exit before the second signal arrives. That
    // attempt says nothing about the second interrupt, so it is made again (at most 5 times).
    for (attempt, twice) in std::iter::once((0, false)).chain((0..5).map(|a| (a, true))) {
        let out = d.join(format!("long{twice}{attempt}.arrow"));
        let mut child = spawn_run(&sweep, &out, &[]);
        wait_for(&side(&out, "lock"), 1, &mut child);
        std::thread::sleep(Duration::from_millis(1500));
        kill(&child, "-INT");
        let t0 = Instant::now();
        let mut raced = false;
        if twice {
            std::thread::sleep(Duration::from_millis(20));
            raced = child.try_wait().unwrap().is_some();
            if !raced {
                kill(&child, "-INT");
            }
        }
        let limit = if twice { 3 } else { 60 };
        while child.try_wait().unwrap().is_none() {
            if t0.elapsed() > Duration::from_secs(limit) {
                kill(&child, "-KILL");
                panic!("twice = {twice}: still running {limit} s after Ctrl-C");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let o = wait_output(child);
        assert_eq!(o.status.code(), Some(130), "{}", err(&o));
        assert!(!out.exists());
        if twice && (raced || !err(&o).contains("second interrupt")) {
            // The first stop won the race; only its own message may be there.
            assert!(err(&o).contains("nothing was kept"), "{}", err(&o));
            assert!(
                attempt < 4,
                "the first Ctrl-C won the race 5 times: {}",
                err(&o)
            );
            continue;
        }
        if twice {
            assert!(err(&o).contains("second interrupt"), "{}", err(&o));
            break;
        } else {
            assert!(
                err(&o).contains("nothing was kept") && !partial(&out).exists(),
                "a stopped run is not written: {}",
                err(&o)
            );
        }
    }
}

/// Issue 13.4: `runs x grid points` that wraps around is a load error.
#[test]
fn r13_4_run_count_overflow_is_refused() {
    let d = tmpdir("rel-overflow");
    // tiny.toml has a 2-point grid (v_min); make it 4 points.
    for runs in ["4611686018427387904", "4611686018427387905"] {
        let sweep = edited(
            &data("tiny.toml"),
            &d,
            "big.toml",
            &[
                ("runs = 10", &format!("runs = {runs}")),
                ("v_min = [-1.0, 0.0]", "v_min = [-1.0, -0.5, 0.0, 0.5]"),
            ],
        );
        let out = d.join("x.arrow");
        let o = bin()
            .args(["run", s(&sweep), "--quiet", "--out", s(&out)])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "runs = {runs}: {}", err(&o));
        assert!(
            err(&o).contains("runs") && err(&o).contains("2^32"),
            "{}",
            err(&o)
        );
        assert!(!out.exists());
    }
}

/// Issue 13.5: `check` refuses a reference without variants, a results file of an edited
/// sweep, a reference that does not track a statistic, and writing a reference from an empty
/// table; and reads non-finite values back.
#[test]
fn r13_5_check_refuses_what_it_should_not_pass() {
    let d = tmpdir("rel-check");
    let tiny = data("tiny.toml");
    let file = d.join("tiny.arrow");
    run_cli(&["run", s(&tiny), "--quiet", "--out", s(&file)]);
    let reference = d.join("ref.json");
    run_cli(&[
        "check",
        s(&file),
        "--reference",
        s(&reference),
        "--write-reference",
    ]);
    run_cli(&["check", s(&file), "--reference", s(&reference)]);
    let text = std::fs::read_to_string(&reference).unwrap();
    let mut r: serde_json::Value = serde_json::from_str(&text).unwrap();
    let check = |r: &serde_json::Value, file: &Path, needle: &str| {
        let p = d.join("edited_ref.json");
        std::fs::write(&p, serde_json::to_string_pretty(r).unwrap()).unwrap();
        let o = bin()
            .args(["check", s(file), "--reference", s(&p)])
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
        assert_eq!(o.status.code(), Some(1), "{needle}: {stdout}");
        assert!(stdout.contains(needle), "expected `{needle}` in {stdout}");
    };
    // No variants.
    let mut empty = r.clone();
    empty["variants"] = serde_json::json!([]);
    check(&empty, &file, "not in the reference");
    // A tracked statistic missing.
    let mut missing = r.clone();
    missing["variants"][0]["stats"]
        .as_object_mut()
        .unwrap()
        .remove("consensus_rate");
    check(&missing, &file, "does not track `consensus_rate`");
    // The same sweep name and seed, eps changed.
    let edited_sweep = edited(
        &tiny,
        &d,
        "tiny_eps.toml",
        &[("[plant]", "[tolerances]\nconsensus = 0.05\n\n[plant]")],
    );
    let other = d.join("tiny_eps.arrow");
    run_cli(&["run", s(&edited_sweep), "--quiet", "--out", s(&other)]);
    check(&r, &other, "sweep text differs");
    // Non-finite values are written as strings and read back as the same values.
    r["variants"][0]["stats"]["max_u_excess"]["value"] = serde_json::json!("inf");
    let p = d.join("inf_ref.json");
    std::fs::write(&p, serde_json::to_string_pretty(&r).unwrap()).unwrap();
    let o = bin()
        .args(["check", s(&file), "--reference", s(&p)])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("inf") && o.status.code() == Some(0),
        "an infinite reference value is read back (and lower is better): {stdout} {}",
        err(&o)
    );
    // A reference from an empty table.
    let sw = Sweep::load(&tiny).unwrap();
    let schema = engine::schema_for(&sw, None, "consensus-mc run tiny.toml");
    let empty_file = d.join("empty.arrow");
    store::write_final(
        &empty_file,
        &schema,
        std::iter::empty(),
        store::Format::Arrow,
    )
    .unwrap();
    let o = bin()
        .args([
            "check",
            s(&empty_file),
            "--reference",
            s(&d.join("never.json")),
            "--write-reference",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("no rows") && !d.join("never.json").exists());
}

/// Rewrites a partial stream with one metadata value changed.
fn with_metadata(path: &Path, key: &str, value: &str) {
    let (schema, batches) = store::inspect(path).unwrap().expect("a stream");
    let mut md = schema.metadata().clone();
    md.insert(key.to_string(), value.to_string());
    let schema = schema.as_ref().clone().with_metadata(md);
    let tmp = side(path, "rewrite");
    let mut w = store::Partial::create(&tmp, &schema).unwrap();
    for b in &batches {
        w.write(b).unwrap();
    }
    drop(w);
    std::fs::rename(&tmp, path).unwrap();
}

/// Issue 13.6: a partial file of another build is refused unless `--allow-other-build`, and
/// `replay` states both builds.
#[test]
fn r13_6_partial_from_another_build_is_refused() {
    let d = tmpdir("rel-build");
    let sweep = data("slow.toml");
    let out = d.join("slow.arrow");
    let mut c = spawn_run(&sweep, &out, &[]);
    wait_for(&partial(&out), 20_000, &mut c);
    kill(&c, "-KILL");
    wait_output(c);
    with_metadata(&partial(&out), store::keys::COMMIT, "0123456789abcdef");
    let o = bin()
        .args(["run", s(&sweep), "--quiet", "--resume", "--out", s(&out)])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(
        err(&o).contains("0123456789abcdef") && err(&o).contains("--allow-other-build"),
        "{}",
        err(&o)
    );
    let o = run_cli(&[
        "run",
        s(&sweep),
        "--quiet",
        "--resume",
        "--allow-other-build",
        "--out",
        s(&out),
    ]);
    assert!(err(&o).contains("0123456789abcdef"), "{}", err(&o));
    let md = store::metadata(&store::open_file(&out).unwrap().schema());
    assert!(
        md[store::keys::RESUMED_FROM].contains("0123456789abcdef"),
        "the file records the other build"
    );
    let o = run_cli(&["replay", s(&out), "--run", "3"]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("build"), "{stdout}");
}

/// Issue 13.9: the output path is checked before any simulation, and no temporary is left on
/// any error path (a folder as --out, a read-only file system, a full disk).
#[test]
fn r13_9_output_checked_first_and_no_leftovers() {
    let d = tmpdir("rel-out");
    let sweep = data("tiny.toml");
    let folder = d.join("folder");
    std::fs::create_dir_all(&folder).unwrap();
    let o = bin()
        .args(["run", s(&sweep), "--quiet", "--force", "--out", s(&folder)])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("is a folder"), "{}", err(&o));
    let left: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(
        left,
        vec![std::ffi::OsString::from("folder")],
        "nothing written"
    );
    assert_eq!(std::fs::read_dir(&folder).unwrap().count(), 0);
}

fn mount_tmpfs(dir: &Path, opts: &str) -> bool {
    std::fs::create_dir_all(dir).unwrap();
    Command::new("mount")
        .args(["-t", "tmpfs", "-o", opts, "tmpfs", s(dir)])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|st| st.success())
}

fn umount(dir: &Path) {
    let _ = Command::new("umount").arg(dir).status();
}

/// Issue 13.9 and 13.10 on real file systems: a read-only output exits 3 before any work, a
/// full disk exits 3 with no temporary left (`.tmp` of the final file, `.partial.tmp` of a
/// resume), the partial kept; after space is freed `--resume` gives the uninterrupted file.
/// Needs root (a small tmpfs); skipped otherwise.
#[test]
fn r13_9_read_only_and_full_disk() {
    let d = tmpdir("rel-disk");
    let ro = d.join("ro");
    if !mount_tmpfs(&ro, "size=1m,ro") {
        eprintln!("skipped: cannot mount a tmpfs (not root?)");
        return;
    }
    let sweep = data("slow.toml");
    let out = ro.join("x.arrow");
    let t0 = Instant::now();
    let o = bin()
        .args(["run", s(&sweep), "--quiet", "--out", s(&out)])
        .output()
        .unwrap();
    umount(&ro);
    assert_eq!(o.status.code(), Some(3), "{}", err(&o));
    assert!(
        t0.elapsed() < Duration::from_secs(2),
        "refused before simulating"
    );
    assert_eq!(err(&o).matches("os error").count(), 1, "once: {}", err(&o));

    // Full disk. The final file is about as large as the partial stream: a disk that holds
    // the partial but not both fails at the final write.
    let full = d.join("full.arrow");
    run_cli(&["run", s(&sweep), "--quiet", "--out", s(&full)]);
    let size = std::fs::metadata(&full).unwrap().len();
    let small = d.join("small");
    assert!(mount_tmpfs(
        &small,
        &format!("size={}k", size * 3 / 2 / 1024)
    ));
    let out = small.join("x.arrow");
    let o = bin()
        .args(["run", s(&sweep), "--quiet", "--out", s(&out)])
        .output()
        .unwrap();
    let names = |dir: &Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    let listing = names(&small);
    let o2 = bin()
        .args(["run", s(&sweep), "--quiet", "--resume", "--out", s(&out)])
        .output()
        .unwrap();
    let listing2 = names(&small);
    let remounted = Command::new("mount")
        .args(["-o", "remount,size=64m", s(&small)])
        .status()
        .unwrap()
        .success();
    let o3 = bin()
        .args(["run", s(&sweep), "--quiet", "--resume", "--out", s(&out)])
        .output()
        .unwrap();
    let same = std::fs::read(&out).ok() == Some(std::fs::read(&full).unwrap());
    umount(&small);
    assert_eq!(o.status.code(), Some(3), "disk full: {}", err(&o));
    assert!(err(&o).contains("No space left"), "{}", err(&o));
    assert_eq!(listing, vec!["x.arrow.partial"], "only the partial is left");
    assert_eq!(
        o2.status.code(),
        Some(3),
        "resume on a full disk: {}",
        err(&o2)
    );
    assert_eq!(listing2, vec!["x.arrow.partial"], "no .partial.tmp left");
    assert!(remounted);
    assert!(o3.status.success(), "{}", err(&o3));
    assert!(same, "resumed after freeing space: the uninterrupted file");
}

/// Issue 13.10: one exit-code table; a missing input is bad input reported as "cannot read"
/// with the OS error once; a closed stdout exits quietly; `--threads 0` is refused.
#[test]
fn r13_10_exit_codes_and_messages() {
    let d = tmpdir("rel-exit");
    for args in [
        vec!["replay", "/nonexistent/x.arrow", "--run", "0"],
        vec!["summarize", "/nonexistent/x.arrow"],
        vec![
            "check",
            "/nonexistent/x.arrow",
            "--reference",
            "/nonexistent/r.json",
        ],
        vec!["simulate", "/nonexistent/s.json"],
        vec![
            "merge",
            "/nonexistent/a.arrow",
            "--out",
            "/tmp/never-written.arrow",
        ],
    ] {
        let o = bin().args(&args).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", err(&o));
        assert!(err(&o).contains("cannot read"), "{args:?}: {}", err(&o));
        assert_eq!(
            err(&o).matches("os error").count(),
            1,
            "{args:?}: {}",
            err(&o)
        );
    }
    let o = bin()
        .args(["run", s(&data("tiny.toml")), "--threads", "0"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(err(&o).contains("1..=1024"), "{}", err(&o));

    let file = d.join("tiny.arrow");
    run_cli(&["run", s(&data("tiny.toml")), "--quiet", "--out", s(&file)]);
    for args in [
        vec!["compare", s(&file), "--baseline", "tanh"],
        vec!["summarize", s(&file), "--by", "variant,graph_family,b_kind"],
        vec!["schema"],
    ] {
        let child = bin()
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Close the read end before the command writes: its first write meets a broken pipe.
        let mut child = child;
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", err(&o));
        assert!(o.stderr.is_empty(), "{args:?}: quiet: {}", err(&o));
    }
}

/// Issue 13.11: Ctrl-C says what actually happened: the runs kept and how to continue, and
/// never that a partial file is kept when the sweep then completes.
#[test]
fn r13_11_ctrl_c_says_what_happened() {
    let d = tmpdir("rel-ctrlc");
    let sweep = data("slow.toml");
    let out = d.join("slow.arrow");
    let mut c = spawn_run(&sweep, &out, &[]);
    wait_for(&partial(&out), 20_000, &mut c);
    kill(&c, "-INT");
    let o = wait_output(c);
    assert_eq!(o.status.code(), Some(130), "{}", err(&o));
    let e = err(&o);
    assert!(
        !e.contains("the partial file is kept"),
        "the handler does not promise what it cannot know: {e}"
    );
    assert!(
        e.contains("runs are complete and kept in") && e.contains("--resume"),
        "{e}"
    );
    let o = run_cli(&["run", s(&sweep), "--quiet", "--resume", "--out", s(&out)]);
    assert!(err(&o).contains("taken from the partial file"));
}

/// Issue 13.13: non-finite numbers in JSON are strings, `null` only means "no value".
#[test]
fn r13_13_json_writes_non_finite_numbers_unambiguously() {
    let d = tmpdir("rel-json");
    // Agent 0 hears nobody: its k bound (c_i = d_i = 0) is infinite.
    let text = std::fs::read_to_string(common::scenario_path("thm1_symmetric")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let edges: Vec<serde_json::Value> = v["graph"]["edges"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e[1] != 0)
        .cloned()
        .collect();
    v["graph"]["edges"] = serde_json::Value::Array(edges);
    let sc = d.join("deaf0.json");
    std::fs::write(&sc, v.to_string()).unwrap();
    let o = bin()
        .args(["conditions", "--json", s(&sc)])
        .output()
        .unwrap();
    assert!(o.status.code().is_some_and(|c| c <= 1), "{}", err(&o));
    let c: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let k0 = c["inequalities"]
        .as_array()
        .unwrap()
        .iter()
        .find(|q| q["agent"] == 0 && q["name"].as_str().unwrap().starts_with("k_i"))
        .expect("k inequality of agent 0");
    assert_eq!(k0["rhs"], "inf", "{k0}");
}

/// The tiny test sweep with `[limits]` replaced by `limits` (a TOML table body).
fn tiny_with_limits(dir: &Path, name: &str, limits: &str) -> PathBuf {
    let text = std::fs::read_to_string(data("tiny.toml")).unwrap();
    let a = text.find("[limits]").unwrap();
    let b = text.find("[graph]").unwrap();
    let sweep = dir.join(name);
    std::fs::write(
        &sweep,
        format!("{}[limits]\n{limits}\n\n{}", &text[..a], &text[b..]),
    )
    .unwrap();
    sweep
}

/// Issue 29.1: a sweep with ordinary bounds on `b` (`b_min = 1.0, b_max = 1.2`, sines) ran
/// every row as `invalid_scenario` (the realisation `mid ± half` one ulp outside) and exited
/// 0. Now every row is simulated.
#[test]
fn a29_1_ordinary_b_bounds_give_simulated_rows() {
    let d = tmpdir("a29-bounds");
    let sweep = tiny_with_limits(
        &d,
        "b12.toml",
        "v_min = -1.0\nv_max = 1.0\nu_max = 2.0\nb_min = 1.0\nb_max = 1.2\ntau_max = 0.3",
    );
    let out = d.join("b12.arrow");
    let o = bin()
        .args(["run", s(&sweep), "--quiet", "--out", s(&out)])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", err(&o));
    assert!(!err(&o).contains("no simulated result"), "{}", err(&o));
    let t = consensus_mc::store::table::Table::read(&out).unwrap();
    let outcomes = t.str("outcome").unwrap();
    assert!(
        outcomes
            .iter()
            .all(|o| matches!(o.as_deref(), Some("converged" | "not_converged"))),
        "{outcomes:?}"
    );
}

/// Issue 29.1: a sweep whose every row has no simulated result says so on stderr and `run`
/// exits 4 (the file is complete); one where only some rows failed says how many of each and
/// exits 0. The load-time checks (`sweep/feasible.rs`) now keep every valid sweep from
/// drawing invalid scenarios, and the loop cannot overflow under `|u| <= u_max`, so no
/// shipped input reaches this; the count is checked here on the rows of a real results file
/// with their outcomes rewritten.
#[test]
fn a29_1_a_sweep_of_failed_rows_does_not_end_in_silence() {
    use arrow_array::{ArrayRef, RecordBatch, StringArray};
    use engine::{Failed, Summary};
    use std::sync::Arc;
    let d = tmpdir("a29-failed");
    let out = d.join("tiny.arrow");
    run_cli(&["run", s(&data("tiny.toml")), "--quiet", "--out", s(&out)]);
    let batches: Vec<RecordBatch> = store::open_file(&out)
        .unwrap()
        .map(|b| b.unwrap())
        .collect();
    let rows: usize = batches.iter().map(|b| b.num_rows()).sum();
    let with_outcomes = |pick: &dyn Fn(usize) -> &'static str| {
        let mut failed = Failed::default();
        let mut i = 0;
        for b in &batches {
            let o: Vec<&str> = (0..b.num_rows())
                .map(|_| {
                    i += 1;
                    pick(i - 1)
                })
                .collect();
            let at = b.schema().index_of("outcome").unwrap();
            let mut cols = b.columns().to_vec();
            cols[at] = Arc::new(StringArray::from(o)) as ArrayRef;
            failed
                .count(&RecordBatch::try_new(b.schema(), cols).unwrap())
                .unwrap();
        }
        failed
    };
    let summary = |failed: Failed| Summary {
        out: out.clone(),
        runs: rows / 3,
        rows,
        failed,
        resumed_runs: 0,
        seconds: 1.0,
        estimate: String::new(),
        interrupt_ignored: false,
        other_build: None,
        stop: None,
    };
    let sweep = Sweep::load(&data("tiny.toml")).unwrap();
    let opts = engine::Options::new(out.clone(), "test");
    // As written: every row simulated, nothing said.
    let none = summary(with_outcomes(&|_| "converged"));
    assert!(!none.all_failed());
    assert!(
        !none
            .messages(&sweep, &opts)
            .iter()
            .any(|m| m.contains("no simulated result"))
    );
    // Every row failed: an error line naming each outcome's count.
    let all = summary(with_outcomes(&|i| {
        if i % 3 == 0 {
            "panicked"
        } else {
            "invalid_scenario"
        }
    }));
    assert!(all.all_failed());
    let (p, v) = (rows.div_ceil(3), rows - rows.div_ceil(3));
    let want = format!(
        "error: {rows} of {rows} rows have no simulated result ({v} invalid_scenario, {p} panicked)"
    );
    assert!(
        all.messages(&sweep, &opts)
            .iter()
            .any(|m| m.starts_with(&want)),
        "{want}"
    );
    // Some rows failed: a warning, and `run` exits 0.
    let some = summary(with_outcomes(&|i| {
        if i < 5 { "non_finite" } else { "not_converged" }
    }));
    assert!(!some.all_failed());
    assert!(some.messages(&sweep, &opts).iter().any(
        |m| m == &format!("warning: 5 of {rows} rows have no simulated result (5 non_finite)")
    ));
}

/// A pipe whose reading end is already closed: every write to it fails with EPIPE, as when
/// `| head -1` has exited.
fn closed_pipe() -> std::io::PipeWriter {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    writer
}

/// Issue 29.3: closing stdout early ended the output and turned a failed check into exit 0.
/// Now the verdict is the same as with stdout open: `conditions` of a scenario whose
/// conditions fail exits 1, `check` of a regression exits 1.
#[test]
fn a29_3_a_closed_stdout_never_changes_the_verdict() {
    let d = tmpdir("a29-stdout");
    let sc = common::scenario_path("no_spanning_tree");
    let alone = bin().args(["conditions", s(&sc)]).output().unwrap();
    assert_eq!(alone.status.code(), Some(1), "{}", err(&alone));
    let piped = bin()
        .args(["conditions", s(&sc)])
        .stdout(closed_pipe())
        .output()
        .unwrap();
    assert_eq!(piped.status.code(), Some(1), "{}", err(&piped));
    // `check` against a reference the file does not meet.
    let out = d.join("tiny.arrow");
    run_cli(&["run", s(&data("tiny.toml")), "--quiet", "--out", s(&out)]);
    let reference = d.join("ref.json");
    let o = bin()
        .args([
            "check",
            s(&out),
            "--reference",
            s(&reference),
            "--write-reference",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", err(&o));
    let mut r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&reference).unwrap()).unwrap();
    bump_converged_rates(&mut r);
    std::fs::write(&reference, r.to_string()).unwrap();
    let alone = bin()
        .args(["check", s(&out), "--reference", s(&reference)])
        .output()
        .unwrap();
    assert_eq!(alone.status.code(), Some(1), "{}", err(&alone));
    let piped = bin()
        .args(["check", s(&out), "--reference", s(&reference)])
        .stdout(closed_pipe())
        .output()
        .unwrap();
    assert_eq!(piped.status.code(), Some(1), "{}", err(&piped));
}

/// Issue 29.4: a closed stderr (`2>&1 | head -1`) made `run` panic (exit 101) although the
/// file was complete. Now it exits 0 with the file written; `convert` the same.
#[test]
fn a29_4_a_closed_stderr_does_not_panic() {
    let d = tmpdir("a29-stderr");
    let out = d.join("tiny.arrow");
    let o = bin()
        .args(["run", s(&data("tiny.toml")), "--out", s(&out)])
        .stderr(closed_pipe())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    // 10 runs at each of 2 grid points, 3 variants.
    assert_eq!(rows(&out), 60);
    let pq = d.join("tiny.parquet");
    let o = bin()
        .args(["convert", s(&out), "--to", "parquet", "--out", s(&pq)])
        .stderr(closed_pipe())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    assert!(pq.exists());
}

/// Raises every `consensus_rate` of a reference above what any file can reach (a
/// regression for `check`).
fn bump_converged_rates(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m.iter_mut() {
                if k == "consensus_rate" {
                    x["value"] = serde_json::json!(2.0);
                } else {
                    bump_converged_rates(x);
                }
            }
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(bump_converged_rates),
        _ => {}
    }
}

/// Issue 29.6: a symbolic link at `OUT.partial`, `OUT.tmp` or `OUT.lock` was followed and
/// its target overwritten. Now `run` refuses it (exit 2) and the target is untouched.
#[cfg(unix)]
#[test]
fn a29_6_a_symlink_beside_the_output_is_refused() {
    let d = tmpdir("a29-symlink");
    let out = d.join("a.arrow");
    for ext in ["partial", "tmp", "lock"] {
        let victim = d.join(format!("victim-{ext}"));
        std::fs::write(&victim, "precious").unwrap();
        let link = side(&out, ext);
        std::os::unix::fs::symlink(&victim, &link).unwrap();
        let o = bin()
            .args([
                "run",
                s(&data("tiny.toml")),
                "--quiet",
                "--force",
                "--out",
                s(&out),
            ])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{ext}: {}", err(&o));
        assert!(err(&o).contains("symbolic link"), "{ext}: {}", err(&o));
        assert_eq!(
            std::fs::read_to_string(&victim).unwrap(),
            "precious",
            "{ext}"
        );
        assert!(!out.exists());
        std::fs::remove_file(&link).unwrap();
    }
}

/// Issue 29.5: `summarize --by COL:Q` took any `Q` (18446744073709551615 panicked,
/// 4294967296 aborted on a 34 GB allocation). Now `Q` is 2 to 100, refused otherwise (exit 2).
#[test]
fn a29_5_quantile_bins_are_bounded() {
    let d = tmpdir("a29-bins");
    let out = d.join("tiny.arrow");
    run_cli(&["run", s(&data("tiny.toml")), "--quiet", "--out", s(&out)]);
    for q in [
        "18446744073709551615",
        "4294967296",
        "1000000000",
        "101",
        "1",
    ] {
        let o = bin()
            .args([
                "summarize",
                s(&out),
                "--by",
                &format!("initial_disagreement:{q}"),
            ])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{q}: {}", err(&o));
        assert!(err(&o).contains("from 2 to 100"), "{q}: {}", err(&o));
    }
    let o = bin()
        .args(["summarize", s(&out), "--by", "initial_disagreement:100"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", err(&o));
}

/// Issue 29.2: huge finite values were accepted (`x_spread = 1e308` panicked in `validate`
/// and `scenario`; `v_max = 1.7e308`, `b_max = 9.2e18` made every row fail; `n = 1e308` gave
/// a garbled message). Now every numeric key has a physical range, checked at load with its
/// key path (exit 2); subnormal values are refused too.
#[test]
fn a29_2_extreme_values_are_refused_at_load_with_their_key() {
    let d = tmpdir("a29-extreme");
    let text = std::fs::read_to_string(data("tiny.toml")).unwrap();
    for (from, to, key) in [
        ("x_spread = 1.0", "x_spread = 1e308", "initial.x_spread"),
        ("v_max = 1.0", "v_max = 1.7e308", "limits.v_max"),
        ("v_min = [-1.0, 0.0]", "v_min = -1e308", "limits.v_min"),
        ("b_max = 1.2", "b_max = 9.2e18", "limits.b_max"),
        (
            "n = { choice = [4, 6] }",
            "n = { choice = [4, 1e308] }",
            "graph.n",
        ),
        ("w_hi = 0.6", "w_hi = 5e-324", "graph.w_hi"),
        ("horizon = 4.0", "horizon = 1e300", "horizon"),
    ] {
        assert!(text.contains(from), "{from}");
        let sweep = d.join("extreme.toml");
        std::fs::write(&sweep, text.replace(from, to)).unwrap();
        for cmd in [
            vec!["validate", s(&sweep)],
            vec!["scenario", s(&sweep), "--run", "0"],
            vec![
                "run",
                s(&sweep),
                "--quiet",
                "--force",
                "--out",
                s(&d.join("x.arrow")),
            ],
        ] {
            let o = bin().args(&cmd).output().unwrap();
            assert_eq!(o.status.code(), Some(2), "{to} {cmd:?}: {}", err(&o));
            assert!(
                err(&o).contains(key) && err(&o).contains("extreme.toml"),
                "{to} {cmd:?}: {}",
                err(&o)
            );
        }
        assert!(!d.join("x.arrow").exists());
    }
}

/// Issue 29.11: `delay = 2.5` samples silently became 3, and a delay of 10,000 samples ran
/// on a 4,000-step horizon (every row not converged). Both are refused at load (exit 2).
#[test]
fn a29_11_a_fractional_or_endless_delay_is_refused() {
    let d = tmpdir("a29-delay");
    let text = std::fs::read_to_string(data("tiny.toml")).unwrap();
    for (delay, says) in [
        ("2.5", "not a whole number"),
        ("[1, 2.5]", "not a whole number"),
        ("4000", "no message would arrive"),
    ] {
        let sweep = d.join("delay.toml");
        std::fs::write(&sweep, format!("{text}\n[effects]\ndelay = {delay}\n")).unwrap();
        let o = bin().args(["validate", s(&sweep)]).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{delay}: {}", err(&o));
        assert!(
            err(&o).contains("effects.delay") && err(&o).contains(says),
            "{delay}: {}",
            err(&o)
        );
    }
    let sweep = d.join("delay.toml");
    std::fs::write(&sweep, format!("{text}\n[effects]\ndelay = 3999\n")).unwrap();
    let o = bin().args(["validate", s(&sweep)]).output().unwrap();
    assert!(o.status.success(), "{}", err(&o));
}

/// Issue 29.9: `merge t0 t1 --out t0 --force` overwrote an input shard, and Arrow shards mixed
/// with a Parquet one gave other bytes than the unsharded run. Both are refused (exit 2), the
/// shards untouched.
#[test]
fn a29_9_merge_never_overwrites_a_shard_nor_mixes_containers() {
    let d = tmpdir("a29-merge");
    let shard = |k: usize| d.join(format!("t{k}.arrow"));
    for k in 0..2 {
        run_cli(&[
            "run",
            s(&data("tiny.toml")),
            "--quiet",
            "--shard",
            &format!("{k}/2"),
            "--out",
            s(&shard(k)),
        ]);
    }
    let before = std::fs::read(shard(0)).unwrap();
    let o = bin()
        .args([
            "merge",
            s(&shard(0)),
            s(&shard(1)),
            "--out",
            s(&shard(0)),
            "--force",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("is one of the shards"), "{}", err(&o));
    assert_eq!(std::fs::read(shard(0)).unwrap(), before);
    let pq = d.join("t1.parquet");
    run_cli(&["convert", s(&shard(1)), "--to", "parquet", "--out", s(&pq)]);
    let o = bin()
        .args([
            "merge",
            s(&shard(0)),
            s(&pq),
            "--out",
            s(&d.join("m.arrow")),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(
        err(&o).contains("shards of one container only"),
        "{}",
        err(&o)
    );
    assert!(!d.join("m.arrow").exists());
    // Shards of one container merge as before.
    run_cli(&[
        "merge",
        s(&shard(0)),
        s(&shard(1)),
        "--out",
        s(&d.join("m.arrow")),
    ]);
}

/// Issue 29.10: one flipped byte changed `t100` from 19.167 to -1.76e107 and every command
/// read the file without complaint. Now each byte of a small results file is flipped in turn
/// (Arrow IPC and Parquet): every read either fails with an error or returns the original
/// values, never other values (the digest of the data in the file's footer,
/// `store::Digest`), and never panics.
#[test]
fn a29_10_a_flipped_byte_is_an_error_or_harmless() {
    use consensus_mc::store::table::Table;
    let d = tmpdir("a29-flip");
    let text = std::fs::read_to_string(data("tiny.toml"))
        .unwrap()
        .replace("runs = 10", "runs = 2");
    let sweep = d.join("flip.toml");
    std::fs::write(&sweep, text).unwrap();
    for format in ["arrow", "parquet"] {
        let out = d.join(format!("flip.{format}"));
        run_cli(&[
            "run",
            s(&sweep),
            "--quiet",
            "--format",
            format,
            "--out",
            s(&out),
        ]);
        let original = std::fs::read(&out).unwrap();
        let values = |t: &Table| format!("{:?}", t.columns);
        let want = values(&Table::read(&out).unwrap());
        // The bytes split among the cores, each flipping its share in a file of its own.
        let workers = std::thread::available_parallelism().map_or(2, |n| n.get());
        let (errors, same) = std::thread::scope(|scope| {
            let handles: Vec<_> = (0..workers)
                .map(|w| {
                    let (original, want, d) = (&original, &want, &d);
                    scope.spawn(move || {
                        let flipped = d.join(format!("flipped-{w}.{format}"));
                        let (mut errors, mut same) = (0usize, 0usize);
                        for i in (w..original.len()).step_by(workers) {
                            let mut bytes = original.clone();
                            bytes[i] ^= 0x10;
                            std::fs::write(&flipped, &bytes).unwrap();
                            match std::panic::catch_unwind(|| Table::read(&flipped)) {
                                Err(_) => {
                                    panic!("{format}: reading with byte {i} flipped panicked")
                                }
                                Ok(Err(_)) => errors += 1,
                                Ok(Ok(t)) => {
                                    assert_eq!(
                                        &values(&t),
                                        want,
                                        "{format}: byte {i} flipped changed the values"
                                    );
                                    same += 1;
                                }
                            }
                        }
                        (errors, same)
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap())
                .fold((0, 0), |(e, s), (e1, s1)| (e + e1, s + s1))
        });
        assert!(
            errors > 0 && errors + same == original.len(),
            "{format}: {errors} {same}"
        );
    }
}

/// Issue 29.12, the minor items: too many runs is said of `runs` (not `replicate_offset`); a
/// label holding a line break or an escape code is refused; a sweep that is not UTF-8 names
/// the line and byte; a resumed sweep that differs prints the differing lines, not both
/// texts; an `effects` object that switches nothing on leaves the conditions as proven as
/// without it.
#[test]
fn a29_12_minor_input_messages() {
    let d = tmpdir("a29-minor");
    let text = std::fs::read_to_string(data("tiny.toml")).unwrap();
    let refused = |name: &str, body: &[u8], says: &[&str]| {
        let sweep = d.join(name);
        std::fs::write(&sweep, body).unwrap();
        let o = bin().args(["validate", s(&sweep)]).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{name}: {}", err(&o));
        for w in says {
            assert!(err(&o).contains(w), "{name}: {w}: {}", err(&o));
        }
    };
    refused(
        "runs.toml",
        text.replace("runs = 10", "runs = 5000000000").as_bytes(),
        &["runs: runs = 5000000000"],
    );
    refused(
        "label.toml",
        text.replace("label = \"tanh\"", "label = \"ta\\nnh\"")
            .as_bytes(),
        &["variants[0].label", "control character"],
    );
    refused(
        "escape.toml",
        text.replace("label = \"tanh\"", "label = \"\\u001b[31mred\"")
            .as_bytes(),
        &["variants[0].label", "control character"],
    );
    let mut bytes = text.clone().into_bytes();
    let at = text.find("seed").unwrap();
    bytes[at] = 0xff;
    refused(
        "latin.toml",
        &bytes,
        &["not UTF-8", &format!("byte {at}"), "latin.toml:3:"],
    );

    // Resume with another sweep: the differing line, not the whole texts.
    let slow = std::fs::read_to_string(data("slow.toml")).unwrap();
    let seed_line = slow.lines().position(|l| l.starts_with("seed = ")).unwrap() + 1;
    let seed = slow.lines().nth(seed_line - 1).unwrap().to_string();
    let sweep = d.join("a.toml");
    std::fs::write(&sweep, &slow).unwrap();
    let out = d.join("a.arrow");
    let mut child = spawn_run(&sweep, &out, &[]);
    wait_for(&partial(&out), 20_000, &mut child);
    kill(&child, "-KILL");
    let _ = child.wait();
    std::fs::write(&sweep, slow.replace(&seed, "seed = 12345")).unwrap();
    let o = bin()
        .args(["run", s(&sweep), "--quiet", "--resume", "--out", s(&out)])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(
        err(&o).contains(&format!("line {seed_line}: - {seed}"))
            && err(&o).contains(&format!("line {seed_line}: + seed = 12345")),
        "{}",
        err(&o)
    );
    assert!(err(&o).lines().count() < 10, "{}", err(&o));
}

/// Issue 29.12: an `effects` object that switches nothing on (`{"world": "held"}`, or every
/// level zero) made `conditions` say "implementation effects are on" with `proven` false,
/// although the run is bit for bit the ideal loop. Now its conditions are those of the run
/// without `effects`.
#[test]
fn a29_12_effects_that_switch_nothing_on_keep_the_theorem() {
    let d = tmpdir("a29-noeffects");
    let text = std::fs::read_to_string(common::scenario_path("thm1_symmetric")).unwrap();
    let conditions = |extra: Option<serde_json::Value>| {
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        if let Some(e) = extra {
            v["effects"] = e;
        }
        let sc = d.join("sc.json");
        std::fs::write(&sc, v.to_string()).unwrap();
        let o = bin()
            .args(["conditions", "--json", s(&sc)])
            .output()
            .unwrap();
        let c: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        (o.status.code(), c["proven"].clone(), c["notes"].to_string())
    };
    let ideal = conditions(None);
    assert_eq!(ideal.1, serde_json::json!(true), "{ideal:?}");
    for e in [
        serde_json::json!({"world": "held"}),
        serde_json::json!({"p_loss": 0.0, "noise": {"kind": "gaussian", "position": 0.0, "velocity": 0.0, "received": 0.0}}),
    ] {
        let got = conditions(Some(e.clone()));
        assert_eq!(got, ideal, "{e}");
        assert!(!got.2.contains("implementation effects are on"), "{e}");
    }
    let on = conditions(Some(serde_json::json!({"p_loss": 0.1})));
    assert_eq!(on.1, serde_json::json!(false));
}

/// Issue 29.11: with `--max-memory 20000T` a sweep larger than the machine aborted on its
/// allocation (exit 134) and left its partial file and lock. The estimate is now held against
/// the machine's memory too, whatever the limit: refused before any work (exit 2), nothing
/// left behind.
#[cfg(target_os = "linux")]
#[test]
fn a29_11_a_sweep_larger_than_the_machine_is_refused_whatever_the_limit() {
    let d = tmpdir("a29-memory");
    let text = std::fs::read_to_string(data("tiny.toml"))
        .unwrap()
        .replace("n = { choice = [4, 6] }", "n = 10000000")
        .replace("extra = 2", "extra = 1000000000");
    let sweep = d.join("huge.toml");
    std::fs::write(&sweep, text).unwrap();
    let out = d.join("huge.arrow");
    let o = bin()
        .args([
            "run",
            s(&sweep),
            "--quiet",
            "--max-memory",
            "20000T",
            "--max-agent-steps",
            "1e30",
        ])
        .args(["--out", s(&out)])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("this machine's memory"), "{}", err(&o));
    for p in [out.clone(), partial(&out), side(&out, "lock")] {
        assert!(!p.exists(), "{}", p.display());
    }
}
