//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use consensus_mc::problem::Problem;
use consensus_mc::scenario::{self, Scenario};
use consensus_mc::sim::{self, RunMetrics, Trace, Workspace};

/// Every scenario file of `sweeps/scenarios/` (without `.json`).
pub const SCENARIOS: &[&str] = &[
    "ablation_linear",
    "adversarial",
    "boundary_layer",
    "cor1_filtered",
    "filtered_asymmetric",
    "implicit",
    "no_spanning_tree",
    "peer_asym",
    "peer_sym",
    "switching_uncertainty",
    "thm1_symmetric",
    "thm2_asymmetric",
    "thm3_manipulator",
    "thm4_spanning_tree",
];

pub fn scenario_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("sweeps/scenarios")
        .join(format!("{name}.json"))
}

/// Loads and validates `sweeps/scenarios/<name>.json`.
pub fn load(name: &str) -> (Scenario, Problem) {
    scenario::load(&scenario_path(name)).unwrap_or_else(|e| panic!("{e}"))
}

pub fn validate(sc: &Scenario) -> Problem {
    scenario::validate(sc).unwrap_or_else(|e| panic!("{e}"))
}

pub fn run(p: &Problem) -> RunMetrics {
    sim::simulate(p, &mut Workspace::new(), None)
}

/// Simulates with every control sample recorded.
pub fn run_traced(p: &Problem) -> (RunMetrics, Trace) {
    let mut tr = Trace::new(usize::MAX);
    let m = sim::simulate(p, &mut Workspace::new(), Some(&mut tr));
    (m, tr)
}

/// Relative difference `|a - b| / max(|a|, |b|, tiny)`.
pub fn rel(a: f64, b: f64) -> f64 {
    let s = a.abs().max(b.abs());
    if s == 0.0 { 0.0 } else { (a - b).abs() / s }
}

/// The binary under test: this build's (`target/<profile>/consensus-mc`, which `cargo test`
/// builds beside the tests: the binary's package `cli/` has tests of its own), or
/// `CONSENSUS_MC_TEST_BIN` (to run a test against an older binary and see it fail before a
/// fix).
pub fn bin() -> std::process::Command {
    std::process::Command::new(bin_path())
}

/// The path of the binary under test (see [`bin`]).
pub fn bin_path() -> PathBuf {
    std::env::var_os("CONSENSUS_MC_TEST_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            // This test's executable is `target/<profile>/deps/<test>-<hash>`.
            let exe = std::env::current_exe().expect("the test's own path");
            let bin = exe
                .parent()
                .and_then(Path::parent)
                .expect("target/<profile>/deps")
                .join(format!("consensus-mc{}", std::env::consts::EXE_SUFFIX));
            assert!(
                bin.exists(),
                "{} is missing: run the tests with `cargo test` from the repository's root \
                 (it builds the binary too), or set CONSENSUS_MC_TEST_BIN",
                bin.display()
            );
            // `cargo test --test NAME` builds no binary: one older than the library it links
            // would be tested in its place.
            let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
            let lib = bin.with_file_name("libconsensus_mc.rlib");
            if let (Some(b), Some(l)) = (modified(&bin), modified(&lib)) {
                assert!(
                    b >= l,
                    "{} is older than the library: `cargo build --release` (or `cargo test` \
                     without --test) first",
                    bin.display()
                );
            }
            bin
        })
}

/// `tests/data/<name>`.
pub fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// A fresh temporary folder for one test.
pub fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cmc-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs the binary and asserts success.
pub fn run_cli(args: &[&str]) -> std::process::Output {
    let out = bin().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A path as `&str`.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}
