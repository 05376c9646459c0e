//! The README is the front door: every command of its ```sh blocks runs as written, in
//! order, on a fresh clone of the repository (issue 13.12), with the release binary under
//! test on `PATH` as `consensus-mc`. Then, in the same clone, every ```sh command of
//! `docs/commands.md` (the commands' reference, moved out of the README by issue 33; its
//! examples read `results/default.arrow`, which the README's set-up command writes). And the
//! minimal sweep at the top of `docs/sweep.md` runs as the page says.
//!
//! How commands are read from a ```sh block: a line ending in `\` continues on the next;
//! `# ...` to the end of a line is a comment; `[...]` marks optional arguments of a synopsis
//! (nested brackets included) and the command runs without them. `cargo run --release --`
//! runs as `consensus-mc` (the same binary, built already). Each command runs under
//! `bash -e -o pipefail -c` in the clone's root and must exit 0. Not run, with the reason
//! (the list is [`SKIP`]): `bash .ci/run` (the test suite itself), `cargo build` (the binary
//! is built), Slurm submission (`tests/slurm/run_slurm_test.sh` checks it on a real Slurm),
//! `cargo bench` and the peers' benchmark (benchmarks, not tests).
//!
//! Needs `git` and a repository to clone (CI's clean clone is one); skipped with a message
//! otherwise. Takes about three to four minutes on two cores (222 s on 2026-12-24, the machine
//! shared; the default sweep runs twice: whole, then in three shards).

mod common;

use std::path::Path;
use std::process::Command;

/// The pages whose ```sh commands run, in this order, in one clone.
pub const PAGES: &[&str] = &["README.md", "docs/commands.md"];

/// Commands not run here: a prefix of the command, and why.
pub const SKIP: &[(&str, &str)] = &[
    ("bash .ci/run", "the test suite itself"),
    (
        "cargo build",
        "the binary under test is built already and on PATH",
    ),
    (
        "sweeps/slurm/submit.sh",
        "needs a Slurm cluster; tests/slurm/run_slurm_test.sh runs it on a real one",
    ),
    ("sbatch", "needs a Slurm cluster"),
    ("cargo bench", "a benchmark, not a test"),
    (
        "bash sweeps/robustness/run.sh",
        "the whole robustness study (about 7 minutes); tests/effects.rs runs `robustness` on a small sweep",
    ),
    (
        "bash results/studies/rebuild.sh",
        "a whole study (minutes to an hour); tests/claims.rs checks the committed comparison's claims, and docs/commands.md runs its quick version",
    ),
    (
        "bash benches/",
        "benchmarks; the peers' needs numpy, numba and jax",
    ),
];

/// Removes `[...]` groups (balanced, nested) from a line.
fn strip_optional(line: &str) -> String {
    let mut out = String::new();
    let mut depth = 0usize;
    for c in line.chars() {
        match c {
            '[' => depth += 1,
            ']' if depth > 0 => depth -= 1,
            _ if depth == 0 => out.push(c),
            _ => {}
        }
    }
    out
}

/// Cuts a `#` comment (a `#` at the start or after a space, outside quotes).
fn strip_comment(line: &str) -> &str {
    let (mut single, mut double) = (false, false);
    let mut prev = ' ';
    for (i, c) in line.char_indices() {
        match c {
            '\'' if !double => single = !single,
            '"' if !single => double = !double,
            '#' if !single && !double && prev.is_whitespace() => return &line[..i],
            _ => {}
        }
        prev = c;
    }
    line
}

/// The commands of a Markdown page's ```sh blocks, in order, each with its line number.
pub fn commands(readme: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut in_sh = false;
    let mut pending: Option<(usize, String)> = None;
    for (i, raw) in readme.lines().enumerate() {
        let t = raw.trim_start();
        if t.starts_with("```") {
            in_sh = !in_sh && matches!(t.trim_end(), "```sh" | "```bash" | "```shell");
            continue;
        }
        if !in_sh {
            continue;
        }
        let line = strip_comment(raw).trim_end();
        let (line, continues) = match line.strip_suffix('\\') {
            Some(l) => (l, true),
            None => (line, false),
        };
        let line = line.trim().trim_start_matches("$ ");
        let entry = pending.get_or_insert_with(|| (i + 1, String::new()));
        if !line.is_empty() {
            if !entry.1.is_empty() {
                entry.1.push(' ');
            }
            entry.1.push_str(line);
        }
        if !continues {
            let (n, cmd) = pending.take().expect("set above");
            let cmd = strip_optional(&cmd)
                .split_whitespace()
                .collect::<Vec<_>>()
                .join(" ");
            if !cmd.is_empty() {
                out.push((n, cmd));
            }
        }
    }
    out
}

fn skipped(cmd: &str) -> Option<&'static str> {
    SKIP.iter()
        .find(|(prefix, _)| cmd.starts_with(prefix))
        .map(|(_, why)| *why)
}

#[test]
fn extraction_reads_synopses_continuations_and_comments() {
    let md = "text\n```sh\nconsensus-mc run a.toml [--out FILE] [--format arrow|parquet] \\\n    [--quiet]   # a comment\n\n# only a comment\necho '# not a comment' # but this is\n```\n```python\nignored()\n```\n";
    let c = commands(md);
    assert_eq!(
        c,
        vec![
            (3, "consensus-mc run a.toml".to_string()),
            (7, "echo '# not a comment'".to_string())
        ]
    );
}

#[test]
fn every_readme_command_runs_on_a_fresh_clone() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let d = common::tmpdir("readme");
    let clone = d.join("repo");
    let git = Command::new("git")
        .args(["clone", "--quiet"])
        .arg(root)
        .arg(&clone)
        .status();
    if !git.is_ok_and(|s| s.success()) {
        eprintln!(
            "skipped: cannot git clone {} (no git, or not a repository)",
            root.display()
        );
        return;
    }
    let bin_dir = d.join("bin");
    std::fs::create_dir_all(&bin_dir).unwrap();
    std::os::unix::fs::symlink(common::bin_path(), bin_dir.join("consensus-mc")).unwrap();
    let path = format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    // The README's commands first: its set-up command writes results/default.arrow, which
    // the examples of docs/commands.md read.
    let mut cmds = Vec::new();
    for page in PAGES {
        let text = std::fs::read_to_string(clone.join(page)).unwrap();
        let found = commands(&text);
        assert!(!found.is_empty(), "{page} has no ```sh command");
        cmds.extend(found.into_iter().map(|(line, cmd)| (*page, line, cmd)));
    }
    assert!(cmds.len() >= 10, "found only {} commands", cmds.len());
    let mut ran = 0;
    for (page, line, cmd) in &cmds {
        if let Some(why) = skipped(cmd) {
            eprintln!("{page}:{line}: skipped `{cmd}`: {why}");
            continue;
        }
        let run = cmd.replace("cargo run --release --", "consensus-mc");
        let t0 = std::time::Instant::now();
        let o = Command::new("bash")
            .args(["-e", "-o", "pipefail", "-c", &run])
            .current_dir(&clone)
            .env("PATH", &path)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{page}:{line}: `{cmd}` exited {:?}:\n{}{}",
            o.status.code(),
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        eprintln!(
            "{page}:{line}: ok in {:.1} s: `{cmd}`",
            t0.elapsed().as_secs_f64()
        );
        ran += 1;
    }
    assert!(ran >= 10, "ran only {ran} commands");
    let _ = std::fs::remove_dir_all(&d);
}

/// The first ```toml block of a Markdown page.
fn first_toml_block(md: &str) -> Option<String> {
    let start = md.find("\n```toml\n")? + "\n```toml\n".len();
    let len = md[start..].find("\n```")?;
    Some(md[start..start + len + 1].to_string())
}

#[test]
fn the_minimal_sweep_of_docs_sweep_md_runs_as_the_page_says() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let page = std::fs::read_to_string(root.join("docs/sweep.md")).unwrap();
    let toml = first_toml_block(&page).expect("docs/sweep.md has a ```toml block");
    let head = &page[..page.find("```toml").unwrap()];
    assert!(
        !head.contains("\n## "),
        "the minimal sweep is not at the top of docs/sweep.md"
    );
    let d = common::tmpdir("docs-sweep");
    std::fs::write(d.join("minimal.toml"), &toml).unwrap();
    // As the page says: `consensus-mc run minimal.toml` writes results/minimal.arrow, 40 rows.
    let o = common::bin()
        .args(["run", "minimal.toml"])
        .current_dir(&d)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "docs/sweep.md's minimal sweep: {err}");
    assert!(d.join("results/minimal.arrow").is_file(), "{err}");
    assert!(err.contains("= 40 rows"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}
