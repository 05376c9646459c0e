//! A run's trace ([`crate::sim::Trace`]) written as an Arrow IPC file: one row per agent and
//! kept sample (`variant`, `t`, `agent`, x, v, u, e, r and each quantity's window envelope),
//! units and meanings in the field metadata, the scenario and the build in the file's.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray, UInt32Array};
use arrow_schema::{DataType, Field, Schema};

use crate::error::OutputError;
use crate::sim::Trace;
use crate::sim::trace::QUANTITIES;

/// Each column's unit and meaning (Arrow field metadata `unit` and `description`).
const UNITS: [(&str, &str, &str); 7] = [
    ("t", "s", "time of the control sample"),
    ("agent", "", "agent index (0-based)"),
    (
        "x",
        "position unit (rad for the manipulator)",
        "position x_i",
    ),
    ("v", "position unit / s", "velocity v_i"),
    (
        "u",
        "input unit",
        "control input u_i held over the sample, eq. (u)",
    ),
    ("e", "position unit / s", "velocity error e_i = v_i - r_i"),
    ("r", "position unit / s", "reference velocity r_i"),
];

/// What a trace file says about where it came from (file metadata).
#[derive(Debug, Clone, Default)]
pub(crate) struct TraceInfo {
    /// The scenario simulated, as JSON (one per variant in a file of several).
    pub scenario_json: String,
    /// Where the scenario came from: the scenario file, or `FILE run N`.
    pub source: String,
}

/// The Arrow schema of a trace file: `variant`, `t`, `agent`, the five quantities, then
/// each quantity's `_min` and `_max` over its window; units in the field metadata.
pub fn schema() -> Schema {
    let field = |name: String, ty: DataType, unit: &str, doc: String| {
        let mut md = HashMap::new();
        if !unit.is_empty() {
            md.insert("unit".to_string(), unit.to_string());
        }
        md.insert("description".to_string(), doc);
        Field::new(name, ty, false).with_metadata(md)
    };
    let mut fields =
        vec![
            Field::new("variant", DataType::Utf8, false).with_metadata(HashMap::from([(
                "description".to_string(),
                "variant label of the run (the scenario's name for `simulate`)".to_string(),
            )])),
        ];
    for (name, unit, doc) in UNITS {
        let ty = if name == "agent" {
            DataType::UInt32
        } else {
            DataType::Float64
        };
        fields.push(field(name.into(), ty, unit, doc.into()));
    }
    for (q, (name, unit, doc)) in UNITS[2..].iter().enumerate() {
        debug_assert_eq!(*name, QUANTITIES[q]);
        for (end, word) in [("min", "minimum"), ("max", "maximum")] {
            fields.push(field(
                format!("{name}_{end}"),
                DataType::Float64,
                unit,
                format!("{word} of {doc} over the control samples since the previous row of this agent (exclusive) up to this one"),
            ));
        }
    }
    Schema::new(fields)
}

fn batch(
    tr: &Trace,
    variant: &str,
    schema: &Arc<Schema>,
) -> Result<RecordBatch, arrow_schema::ArrowError> {
    let f = |v: &[f64]| -> ArrayRef { Arc::new(Float64Array::from(v.to_vec())) };
    let mut cols: Vec<ArrayRef> = vec![
        Arc::new(StringArray::from(vec![variant; tr.len()])),
        f(&tr.t),
        Arc::new(UInt32Array::from(tr.agent.clone())),
        f(&tr.x),
        f(&tr.v),
        f(&tr.u),
        f(&tr.e),
        f(&tr.r),
    ];
    for q in 0..QUANTITIES.len() {
        cols.push(Arc::new(Float64Array::from_iter_values(
            tr.lo.iter().map(|w| w[q]),
        )));
        cols.push(Arc::new(Float64Array::from_iter_values(
            tr.hi.iter().map(|w| w[q]),
        )));
    }
    RecordBatch::try_new(schema.clone(), cols)
}

/// Writes the trace as an Arrow IPC file (written to a temporary name, then renamed),
/// under the variant label `variant`.
pub fn write_arrow(tr: &Trace, path: &Path) -> Result<(), OutputError> {
    write_traces(path, &[("", tr, TraceInfo::default())])
}

/// Writes the traces of one or more variants into one Arrow IPC file (one batch per
/// variant, told apart by the `variant` column), with the file metadata
/// `consensus_mc.variants` (the labels, comma-separated), `consensus_mc.scenario` (the
/// scenario JSON; `consensus_mc.scenario.<label>` for each variant of a file of several),
/// `consensus_mc.source`, `consensus_mc.version`, `consensus_mc.commit` and
/// `consensus_mc.decimation`.
pub(crate) fn write_traces(
    path: &Path,
    traces: &[(&str, &Trace, TraceInfo)],
) -> Result<(), OutputError> {
    let mut md = HashMap::new();
    let labels: Vec<&str> = traces.iter().map(|(l, _, _)| *l).collect();
    md.insert("consensus_mc.variants".to_string(), labels.join(","));
    for (label, _, info) in traces {
        if !info.scenario_json.is_empty() {
            let key = if traces.len() == 1 {
                "consensus_mc.scenario".to_string()
            } else {
                format!("consensus_mc.scenario.{label}")
            };
            md.insert(key, info.scenario_json.clone());
        }
    }
    if let Some((_, tr, info)) = traces.first() {
        md.insert("consensus_mc.source".to_string(), info.source.clone());
        md.insert(
            "consensus_mc.decimation".to_string(),
            format!(
                "at most {} time samples, evenly strided; <q>_min and <q>_max: envelope of the control samples in between",
                tr.max_samples
            ),
        );
    }
    md.insert(
        "consensus_mc.version".to_string(),
        env!("CARGO_PKG_VERSION").to_string(),
    );
    md.insert(
        "consensus_mc.commit".to_string(),
        crate::build_info::get().commit.clone(),
    );
    let schema = Arc::new(schema().with_metadata(md));
    let arrow = |source| OutputError::Arrow {
        path: path.to_path_buf(),
        source,
    };
    let batches = traces
        .iter()
        .map(|(label, tr, _)| batch(tr, label, &schema))
        .collect::<Result<Vec<_>, _>>()
        .map_err(arrow)?;
    crate::io::write_atomically(path, |file| {
        let mut w = arrow_ipc::writer::FileWriter::try_new(file, &schema).map_err(arrow)?;
        for b in &batches {
            w.write(b).map_err(arrow)?;
        }
        w.finish().map_err(arrow)?;
        Ok(())
    })
}

/// Writes the trace `tr` of the scenario `sc` (read from `scenario_file`, an `n`-agent
/// run) to `path`, labelled with the scenario's name (else the file's stem). Returns the line
/// that says what was written.
pub(crate) fn write_scenario_trace(
    path: &Path,
    scenario_file: &Path,
    sc: &crate::scenario::Scenario,
    tr: &Trace,
    n: usize,
) -> Result<String, OutputError> {
    let label = sc.name.clone().unwrap_or_else(|| {
        scenario_file
            .file_stem()
            .map_or_else(String::new, |x| x.to_string_lossy().to_string())
    });
    let info = TraceInfo {
        scenario_json: crate::json::to_string_pretty(sc).map_err(|e| OutputError::Incomplete {
            path: path.to_path_buf(),
            reason: format!("the scenario as JSON: {e}"),
        })?,
        source: scenario_file.display().to_string(),
    };
    write_traces(path, &[(label.as_str(), tr, info)])?;
    Ok(format!(
        "{}: trace of {} rows ({n} agents; t, x, v, u, e, r and their envelopes)",
        path.display(),
        tr.len()
    ))
}
