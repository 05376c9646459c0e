//! The check of ARCHITECTURE.md's "A new metric" recipe, `peak_abs_e` (the largest `|e_i|`
//! over agents and control samples). Not compiled here (cargo does not look into
//! `tests/recipes/`): in a copy of the workspace with the recipe's four blocks applied, copy
//! this file to `tests/recipe_metric.rs` and run `cargo test --release --test recipe_metric`.
//!
//! What it checks, independently of the accumulator: on `sweeps/scenarios/thm1_symmetric.json`
//! the metric is bit for bit the largest `|e|` of the run's trace kept at every control sample
//! (the trace's `e` column is every `e_{i,k}` the law computed), it is the same without a
//! trace, in the general copy of the step loop and in each lane of a lane group, it is at least
//! the band's `delta` where the run was ever outside the band, and the results file has its
//! column.

use std::path::Path;

use consensus_mc::{scenario, sim};

#[test]
fn peak_abs_e_is_the_largest_abs_e_of_the_trace() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/scenarios/thm1_symmetric.json");
    let (_, p) = scenario::load(&path).unwrap();

    // Every control sample kept (stride 1): the trace holds each agent's e at each of them.
    let mut trace = sim::Trace::new(usize::MAX);
    let traced = sim::simulate(&p, &mut sim::Workspace::new(), Some(&mut trace));
    assert_eq!(traced.steps, p.steps, "the run reaches its horizon");
    assert_eq!(
        trace.len(),
        p.n() * traced.steps,
        "every control sample is in the trace"
    );
    let peak = trace.e.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    assert!(peak.is_finite() && peak > 0.0);
    assert_eq!(
        traced.peak_abs_e.to_bits(),
        peak.to_bits(),
        "peak_abs_e {} against the trace's {peak}",
        traced.peak_abs_e
    );
    // A run that starts outside the band has |e_i| > delta at some sample.
    if traced.sliding_time.is_some_and(|t| t > 0.0) {
        assert!(traced.peak_abs_e > traced.sliding_band);
    }

    // The same bits without a trace, in the general copy, and in every lane of a group.
    let alone = sim::simulate(&p, &mut sim::Workspace::new(), None);
    assert_eq!(alone.peak_abs_e.to_bits(), peak.to_bits());
    let general = sim::simulate_general(&p, &mut sim::Workspace::new(), None);
    assert_eq!(general.peak_abs_e.to_bits(), peak.to_bits());
    let group = [&p, &p, &p];
    let lanes = sim::simulate_lanes(&group, &mut sim::lanes::LaneWorkspace::new())
        .expect("the scenario runs in lanes");
    for m in lanes {
        assert_eq!(
            m.expect("a finite lane").peak_abs_e.to_bits(),
            peak.to_bits()
        );
    }

    // The results file has the column.
    assert!(
        consensus_mc::store::row::COLUMNS
            .iter()
            .any(|&(name, ty, _, _)| name == "peak_abs_e" && ty == "Float64")
    );
}
