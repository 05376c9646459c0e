//! The check of ARCHITECTURE.md's "A new metric" recipe, `peak_abs_e` (the largest `|e_i|`
//! over agents and control samples). Not compiled here (cargo does not look into
//! `tests/recipes/`): in a copy of the workspace with the recipe's block applied, copy
//! this file to `tests/recipe_metric.rs` and run `cargo test --release --test recipe_metric`.
//!
//! What it checks, independently of the accumulator: on `sweeps/scenarios/thm1_symmetric.json`
//! the metric is bit for bit the largest `|e|` of the run's trace kept at every control sample
//! (the trace's `e` column is every `e_{i,k}` the law computed), it is the same without a
//! trace, in the general copy of the step loop and in each lane of a lane group, it is at least
//! the band's `delta` where the run was ever outside the band, and the results file has its
//! column.

use std::path::Path;

use arrow_array::Array;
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
        traced.measured.peak_abs_e.to_bits(),
        peak.to_bits(),
        "peak_abs_e {} against the trace's {peak}",
        traced.measured.peak_abs_e
    );
    // A run that starts outside the band has |e_i| > delta at some sample.
    if traced.sliding_time.is_some_and(|t| t > 0.0) {
        assert!(traced.measured.peak_abs_e > traced.sliding_band);
    }

    // The same bits without a trace, in the general copy, and in every lane of a group.
    let alone = sim::simulate(&p, &mut sim::Workspace::new(), None);
    assert_eq!(alone.measured.peak_abs_e.to_bits(), peak.to_bits());
    let general = sim::simulate_general(&p, &mut sim::Workspace::new(), None);
    assert_eq!(general.measured.peak_abs_e.to_bits(), peak.to_bits());
    let group = [&p, &p, &p];
    let lanes = sim::simulate_lanes(&group, &mut sim::lanes::LaneWorkspace::new())
        .expect("the scenario runs in lanes");
    for m in lanes {
        assert_eq!(
            m.expect("a finite lane").measured.peak_abs_e.to_bits(),
            peak.to_bits()
        );
    }

    // A results row has the column, with the run's value, in the list's order.
    assert_eq!(sim::Measured::COLUMNS.last().map(|c| c.0), Some("peak_abs_e"));
    let schema = consensus_mc::store::row::schema(false);
    let field = schema.field_with_name("peak_abs_e").expect("the column");
    assert_eq!(field.data_type(), &arrow_schema::DataType::Float64);
    let ci = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/ci.toml"))
        .unwrap()
        .replace("horizon = 45.0", "horizon = 1.0");
    let s = consensus_mc::sweep::Sweep::parse(&ci, "ci.toml".as_ref()).unwrap();
    let rows = consensus_mc::mc::run::rows_of_run(&s, 0, &mut sim::Workspace::new());
    let batch = consensus_mc::store::row::batch(&rows, std::sync::Arc::new(schema.clone())).unwrap();
    let col = batch
        .column_by_name("peak_abs_e")
        .unwrap()
        .as_any()
        .downcast_ref::<arrow_array::Float64Array>()
        .unwrap();
    for (i, r) in rows.iter().enumerate() {
        let want = r.metrics.as_ref().map(|m| m.measured.peak_abs_e);
        assert_eq!(col.is_valid(i).then(|| col.value(i)), want, "row {i}");
    }
}
