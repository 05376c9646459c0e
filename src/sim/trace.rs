//! Decimated time series of one run (t, agent, x, v, u, e, r), written as an Arrow IPC file.

use std::path::Path;
use std::sync::Arc;

use arrow_array::{ArrayRef, Float64Array, RecordBatch, UInt32Array};
use arrow_schema::{DataType, Field, Schema};

use crate::error::OutputError;

/// Time series at every `stride`-th control sample, long format (one row per agent and time).
#[derive(Debug, Clone, Default)]
pub struct Trace {
    /// Upper bound on the number of recorded time samples.
    pub max_samples: usize,
    pub t: Vec<f64>,
    pub agent: Vec<u32>,
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    pub u: Vec<f64>,
    pub e: Vec<f64>,
    pub r: Vec<f64>,
}

impl Trace {
    /// A trace that keeps at most `max_samples` time samples (at least 1).
    pub fn new(max_samples: usize) -> Self {
        Self {
            max_samples: max_samples.max(1),
            ..Default::default()
        }
    }

    /// Decimation stride for a run of `steps` control samples.
    pub fn stride_for(&self, steps: usize) -> usize {
        steps.div_ceil(self.max_samples).max(1)
    }

    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn push(&mut self, t: f64, agent: usize, x: f64, v: f64, u: f64, e: f64, r: f64) {
        self.t.push(t);
        self.agent.push(agent as u32);
        self.x.push(x);
        self.v.push(v);
        self.u.push(u);
        self.e.push(e);
        self.r.push(r);
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The series of one column for one agent, as `(t, value)` pairs.
    pub fn series<'a>(
        &'a self,
        agent: usize,
        col: &'a [f64],
    ) -> impl Iterator<Item = (f64, f64)> + 'a {
        self.agent
            .iter()
            .zip(self.t.iter().zip(col))
            .filter(move |(a, _)| **a as usize == agent)
            .map(|(_, (t, y))| (*t, *y))
    }

    /// The Arrow schema of a trace file.
    pub fn schema() -> Schema {
        let f = |name: &str| Field::new(name, DataType::Float64, false);
        Schema::new(vec![
            f("t"),
            Field::new("agent", DataType::UInt32, false),
            f("x"),
            f("v"),
            f("u"),
            f("e"),
            f("r"),
        ])
    }

    /// Writes the trace as an Arrow IPC file (written to a temporary name, then renamed).
    pub fn write_arrow(&self, path: &Path) -> Result<(), OutputError> {
        let schema = Arc::new(Self::schema());
        let cols: Vec<ArrayRef> = vec![
            Arc::new(Float64Array::from(self.t.clone())),
            Arc::new(UInt32Array::from(self.agent.clone())),
            Arc::new(Float64Array::from(self.x.clone())),
            Arc::new(Float64Array::from(self.v.clone())),
            Arc::new(Float64Array::from(self.u.clone())),
            Arc::new(Float64Array::from(self.e.clone())),
            Arc::new(Float64Array::from(self.r.clone())),
        ];
        let arrow = |source| OutputError::Arrow {
            path: path.to_path_buf(),
            source,
        };
        let batch = RecordBatch::try_new(schema.clone(), cols).map_err(arrow)?;
        crate::io::write_atomically(path, |file| {
            let mut w = arrow_ipc::writer::FileWriter::try_new(file, &schema).map_err(arrow)?;
            w.write(&batch).map_err(arrow)?;
            w.finish().map_err(arrow)?;
            Ok(())
        })
    }
}
