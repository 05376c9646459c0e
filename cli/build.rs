//! The build's identity for the binary: the git commit, whether tracked files had
//! uncommitted changes, and the compiler. Rerun whenever git's HEAD, refs, packed refs or
//! index change, or any tracked source of the repository changes, so the values are never
//! stale (after `git gc` the ref lives in `packed-refs`, watched too).
use std::path::Path;
use std::process::Command;

fn git(root: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .arg("-C")
        .arg(root)
        .args(args)
        .output()
        .ok()
        .filter(|o| o.status.success())?;
    Some(String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("cli/ sits in the repository");
    let commit = git(root, &["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".into());
    // Tracked files only: untracked results or scratch files do not make a build dirty.
    let dirty = match git(root, &["status", "--porcelain", "--untracked-files=no"]) {
        Some(s) if s.is_empty() => "false",
        Some(_) => "true",
        None => "unknown",
    };
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let rustc = Command::new(rustc)
        .arg("--version")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=CONSENSUS_MC_COMMIT={commit}");
    println!("cargo:rustc-env=CONSENSUS_MC_DIRTY={dirty}");
    println!("cargo:rustc-env=CONSENSUS_MC_RUSTC={rustc}");
    if let Some(git_dir) = git(root, &["rev-parse", "--absolute-git-dir"]) {
        let git_dir = Path::new(&git_dir);
        for f in ["HEAD", "packed-refs", "index", "refs/heads"] {
            println!("cargo:rerun-if-changed={}", git_dir.join(f).display());
        }
        // A worktree's refs live in the common folder.
        if let Some(common) = git(root, &["rev-parse", "--git-common-dir"]) {
            let common = root.join(common);
            for f in ["packed-refs", "refs/heads"] {
                println!("cargo:rerun-if-changed={}", common.join(f).display());
            }
        }
    }
    // Edits to tracked files change the dirty flag before they reach the index: every
    // top-level entry git tracks is watched (folders recursively; `target/` is not tracked).
    let tracked = git(root, &["ls-files"]).unwrap_or_default();
    let mut tops: Vec<&str> = tracked
        .lines()
        .filter_map(|f| f.split('/').next())
        .collect();
    tops.dedup();
    for top in tops {
        println!("cargo:rerun-if-changed={}", root.join(top).display());
    }
}
