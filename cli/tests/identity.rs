//! The build's identity: `--version` and every results file carry the commit the binary was
//! built from and whether its tree was dirty, read by `cli/build.rs` and handed to the library
//! at run time (`consensus_mc::build_info`).

use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_consensus-mc"))
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap()
}

/// `git` in the repository, `None` outside a checkout (a source archive).
fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .arg("-C")
        .arg(root())
        .args(args)
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// What the build script should have seen: the commit and the dirty flag now.
fn expected() -> (String, &'static str) {
    match git(&["rev-parse", "HEAD"]) {
        Some(commit) => {
            let clean = git(&["status", "--porcelain", "--untracked-files=no"]).unwrap();
            (commit, if clean.is_empty() { "false" } else { "true" })
        }
        None => ("unknown".into(), "unknown"),
    }
}

#[test]
fn version_names_the_commit_and_the_dirty_tree() {
    let out = bin().arg("--version").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let (commit, dirty) = expected();
    let suffix = if dirty == "true" { "-dirty" } else { "" };
    assert_eq!(
        text.trim(),
        format!(
            "consensus-mc {} {commit}{suffix}",
            env!("CARGO_PKG_VERSION")
        )
    );
}

#[test]
fn a_results_file_carries_the_commit_the_dirty_flag_and_the_compiler() {
    let dir = std::env::temp_dir().join(format!("cmc-identity-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("tiny.arrow");
    let status = bin()
        .arg("run")
        .arg(root().join("tests/data/tiny.toml"))
        .args(["--quiet", "--force", "--out"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let md = consensus_mc::store::table::Table::read(&out)
        .unwrap()
        .metadata;
    let (commit, dirty) = expected();
    assert_eq!(md["consensus_mc.commit"], commit);
    assert_eq!(md["consensus_mc.dirty"], dirty);
    assert!(
        md["consensus_mc.rustc"].starts_with("rustc "),
        "{}",
        md["consensus_mc.rustc"]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
