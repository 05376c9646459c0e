//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use consensus_mc::problem::Problem;
use consensus_mc::scenario::{self, Scenario};
use consensus_mc::sim::{self, RunMetrics, Trace, Workspace};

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
