//! The build's budget (results/perf/build.md): the step loop is compiled once per law and
//! copy (ARCHITECTURE.md, "The compiled axes"), each copy a symbol of its own
//! (`loop_baseline`, `loop_avx2`, `loop_avx512`). This counts them in the binary under test and
//! fails above the budget, so that a new law, plant, effect or setting cannot silently
//! multiply the build again.

use std::process::Command;

/// Copies of the step loop the binary may hold: 88 today (17 laws x 2 fast copies, 9 laws x
/// 6 general ones), with room for a few more laws. A change that needs more says why in
/// ARCHITECTURE.md and raises it here.
const LOOP_COPIES: usize = 100;

/// The release binary's size: 50 MB at most (line tables for the crate only).
const RELEASE_BYTES: u64 = 50_000_000;

#[test]
fn the_step_loop_is_compiled_within_its_budget() {
    let bin = env!("CARGO_BIN_EXE_consensus-mc");
    let out = Command::new("nm")
        .args(["--defined-only", bin])
        .output()
        .expect("`nm` (binutils) counts the copies: install it");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let symbols = String::from_utf8_lossy(&out.stdout);
    let copies = symbols
        .lines()
        .filter(|l| {
            ["loop_baseline", "loop_avx2", "loop_avx512"]
                .iter()
                .any(|n| l.contains(n))
        })
        .count();
    assert!(
        copies > 0,
        "no copy of the step loop found: a stripped binary or renamed copies"
    );
    assert!(
        copies <= LOOP_COPIES,
        "{copies} copies of the step loop, the budget is {LOOP_COPIES} (ARCHITECTURE.md, \"The compiled axes\")"
    );
    if !cfg!(debug_assertions) {
        let bytes = std::fs::metadata(bin).unwrap().len();
        assert!(
            bytes <= RELEASE_BYTES,
            "the release binary is {bytes} bytes, the budget {RELEASE_BYTES}"
        );
    }
}
