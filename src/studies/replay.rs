//! Single runs out of a results file: the concrete scenario of `(run, variant)` from the
//! sweep embedded in the file, re-simulated and compared column by column with its row.

use std::path::Path;

use arrow_array::{
    Array, BooleanArray, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array,
};

use crate::mc::engine::EngineError;
use crate::mc::run::rows_of_run;
use crate::sim::Workspace;
use crate::store::row;
use crate::store::trace::TraceInfo;
use crate::store::{self, keys};
use crate::sweep::Sweep;

/// One column of one row that differs between the file and the re-simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct Mismatch {
    pub variant: String,
    pub column: String,
    pub file: String,
    pub now: String,
}

/// Whether two cells are identical (floats bit for bit, so NaN equals NaN).
fn cell(a: &dyn Array, i: usize) -> String {
    if a.is_null(i) {
        return "null".into();
    }
    let any = a.as_any();
    if let Some(x) = any.downcast_ref::<Float64Array>() {
        let v = x.value(i);
        format!("{v:?} (bits {:016x})", v.to_bits())
    } else if let Some(x) = any.downcast_ref::<UInt64Array>() {
        x.value(i).to_string()
    } else if let Some(x) = any.downcast_ref::<UInt32Array>() {
        x.value(i).to_string()
    } else if let Some(x) = any.downcast_ref::<BooleanArray>() {
        x.value(i).to_string()
    } else if let Some(x) = any.downcast_ref::<StringArray>() {
        format!("{:?}", x.value(i))
    } else {
        format!("{:?}", a.to_data())
    }
}

/// The sweep embedded in a results file.
pub(crate) fn embedded_sweep(file: &Path) -> Result<Sweep, EngineError> {
    let reader = store::open_file(file)?;
    let md = store::metadata(&reader.schema());
    let text = md.get(keys::SWEEP_TEXT).ok_or_else(|| {
        EngineError::Replay(format!(
            "{}: no embedded sweep ({} metadata)",
            file.display(),
            keys::SWEEP_TEXT
        ))
    })?;
    Ok(Sweep::parse(text, file)?)
}

/// The build (`version commit`) that wrote a results file.
pub(crate) fn file_build(file: &Path) -> Result<String, EngineError> {
    let reader = store::open_file(file)?;
    let md = store::metadata(&reader.schema());
    Ok(format!(
        "{} {}",
        md.get(keys::VERSION).map_or("?", |s| s.as_str()),
        md.get(keys::COMMIT).map_or("?", |s| s.as_str())
    ))
}

/// Re-simulates run `run` (all variants, or only `variant`) of the results file and
/// returns the cells that differ (empty = the metrics match exactly).
pub fn replay(
    file: &Path,
    run: usize,
    variant: Option<&str>,
) -> Result<Vec<Mismatch>, EngineError> {
    let sweep = embedded_sweep(file)?;
    if run >= sweep.total_runs() {
        return Err(EngineError::Replay(format!(
            "run {run} is outside 0..{}",
            sweep.total_runs()
        )));
    }
    if let Some(v) = variant
        && !sweep.variants.iter().any(|x| x.label == v)
    {
        return Err(EngineError::Replay(format!(
            "no variant `{v}` in the sweep"
        )));
    }
    let rows = rows_of_run(&sweep, run, &mut Workspace::new());
    let schema = std::sync::Arc::new(row::schema(sweep.effects.is_some()));
    let now = row::batch(&rows, schema).map_err(|source| {
        EngineError::Output(crate::error::OutputError::Arrow {
            path: file.into(),
            source,
        })
    })?;

    let mut found: Vec<(RecordBatch, usize)> = Vec::new();
    for b in store::open_file(file)? {
        let b = b.map_err(|source| {
            EngineError::Output(crate::error::OutputError::Arrow {
                path: file.into(),
                source,
            })
        })?;
        let runs = b
            .column_by_name("run")
            .and_then(|c| c.as_any().downcast_ref::<UInt64Array>().cloned());
        if let Some(runs) = runs {
            for (i, r) in runs.values().iter().enumerate() {
                if *r as usize == run {
                    found.push((b.clone(), i));
                }
            }
        }
    }
    if found.len() != rows.len() {
        return Err(EngineError::Replay(format!(
            "{}: holds {} rows for run {run}, expected {}",
            file.display(),
            found.len(),
            rows.len()
        )));
    }
    let mut mismatches = Vec::new();
    for (k, (b, i)) in found.iter().enumerate() {
        let label = rows[k].variant.clone();
        if variant.is_some_and(|v| v != label) {
            continue;
        }
        for (c, field) in now.schema().fields().iter().enumerate() {
            let Some(col) = b.column_by_name(field.name()) else {
                mismatches.push(Mismatch {
                    variant: label.clone(),
                    column: field.name().clone(),
                    file: "missing".into(),
                    now: cell(now.column(c).as_ref(), k),
                });
                continue;
            };
            let (a, n) = (cell(col.as_ref(), *i), cell(now.column(c).as_ref(), k));
            if a != n {
                mismatches.push(Mismatch {
                    variant: label.clone(),
                    column: field.name().clone(),
                    file: a,
                    now: n,
                });
            }
        }
    }
    Ok(mismatches)
}

/// The line `replay` prints first: which build wrote the file, and which replays it.
pub(crate) fn build_line(file: &Path) -> Result<String, EngineError> {
    let (theirs, ours) = (file_build(file)?, crate::mc::engine::this_build());
    Ok(if theirs == ours {
        format!("file and replay: build {ours}")
    } else {
        format!("file written by build {theirs}; replayed by build {ours} (a different build)")
    })
}

/// The verdict of [`replay`] on run `run`, one line per differing cell.
pub fn render(run: usize, mismatches: &[Mismatch]) -> String {
    if mismatches.is_empty() {
        return format!("run {run}: every column matches the file\n");
    }
    mismatches
        .iter()
        .map(|m| {
            format!(
                "run {run} variant {}: {} differs: file {} vs now {}\n",
                m.variant, m.column, m.file, m.now
            )
        })
        .collect()
}

/// Writes the trace (2,000 samples) of run `run` of a results file to `path`: one variant
/// with `variant`, else every variant of the run, told apart by the trace's `variant`
/// column. Returns the line that says what was written.
pub(crate) fn write_trace(
    file: &Path,
    run: usize,
    variant: Option<&str>,
    path: &Path,
) -> Result<String, EngineError> {
    let s = embedded_sweep(file)?;
    let which: Vec<usize> = match variant {
        Some(l) => vec![s.variant_index(l).map_err(EngineError::Replay)?],
        None => (0..s.variants.len()).collect(),
    };
    let drawn = crate::sweep::sample::draw(&s, run)
        .map_err(|m| EngineError::Replay(format!("run {run} cannot be drawn: {m}")))?;
    let mut traces = Vec::new();
    for v in which {
        let (sc, _) = crate::sweep::sample::variant_scenario(&s, &drawn, v);
        let p = crate::scenario::validate(&sc)
            .map_err(|e| EngineError::Replay(format!("run {run}: {e}")))?;
        let mut tr = crate::sim::Trace::new(2000);
        crate::sim::simulate(&p, &mut Workspace::new(), Some(&mut tr));
        let info = TraceInfo {
            scenario_json: crate::json::to_string_pretty(&sc)
                .map_err(|e| EngineError::Replay(format!("run {run}: to JSON: {e}")))?,
            source: format!("{} run {run}", file.display()),
        };
        traces.push((s.variants[v].label.clone(), tr, info));
    }
    let refs: Vec<(&str, &crate::sim::Trace, TraceInfo)> = traces
        .iter()
        .map(|(l, t, i)| (l.as_str(), t, i.clone()))
        .collect();
    crate::store::trace::write_traces(path, &refs)?;
    let labels: Vec<&str> = refs.iter().map(|r| r.0).collect();
    Ok(format!(
        "{}: trace of run {run}, {} (column `variant`)",
        path.display(),
        if labels.len() == 1 {
            format!("variant {}", labels[0])
        } else {
            format!("{} variants: {}", labels.len(), labels.join(", "))
        }
    ))
}
