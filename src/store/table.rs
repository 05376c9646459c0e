//! A results file read back into columns (for `summarize`, `compare`, `report`, `check`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use arrow_array::{Array, BooleanArray, Float64Array, StringArray, UInt32Array, UInt64Array};

use crate::store;

/// Errors reading a results table.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    #[error(transparent)]
    Output(#[from] crate::error::OutputError),
    #[error(transparent)]
    Input(#[from] crate::error::InputError),
    #[error("{path}: {source}")]
    Arrow {
        path: PathBuf,
        #[source]
        source: arrow_schema::ArrowError,
    },
    #[error("{path}: holds no rows")]
    Empty { path: PathBuf },
    #[error("{path}: no column `{column}` of type {ty}")]
    Column {
        path: PathBuf,
        column: String,
        ty: &'static str,
    },
    /// An argument that names a column but cannot be used with it.
    #[error("{path}: `{arg}`: {reason}")]
    Argument {
        path: PathBuf,
        arg: String,
        reason: String,
    },
}

/// One column, as plain vectors.
#[derive(Debug, Clone, PartialEq)]
pub enum Col {
    F64(Vec<Option<f64>>),
    U64(Vec<Option<u64>>),
    Bool(Vec<Option<bool>>),
    Str(Vec<Option<String>>),
}

/// A results table: columns by name, plus the file's metadata.
#[derive(Debug, Clone, Default)]
pub struct Table {
    pub path: PathBuf,
    pub rows: usize,
    pub columns: BTreeMap<String, Col>,
    pub metadata: BTreeMap<String, String>,
}

/// Appends the values of `a` to `col`; `None` when `a` is not of the column's type (a damaged
/// file whose batches disagree with its schema).
fn push(col: &mut Col, a: &dyn Array) -> Option<()> {
    let any = a.as_any();
    let n = a.len();
    match col {
        Col::F64(v) => {
            let x = any.downcast_ref::<Float64Array>()?;
            v.extend((0..n).map(|i| (!x.is_null(i)).then(|| x.value(i))));
        }
        Col::U64(v) => {
            if let Some(x) = any.downcast_ref::<UInt64Array>() {
                v.extend((0..n).map(|i| (!x.is_null(i)).then(|| x.value(i))));
            } else {
                let x = any.downcast_ref::<UInt32Array>()?;
                v.extend((0..n).map(|i| (!x.is_null(i)).then(|| x.value(i) as u64)));
            }
        }
        Col::Bool(v) => {
            let x = any.downcast_ref::<BooleanArray>()?;
            v.extend((0..n).map(|i| (!x.is_null(i)).then(|| x.value(i))));
        }
        Col::Str(v) => {
            let x = any.downcast_ref::<StringArray>()?;
            v.extend((0..n).map(|i| (!x.is_null(i)).then(|| x.value(i).to_string())));
        }
    }
    Some(())
}

impl Table {
    /// Reads every column of an Arrow IPC results file.
    pub fn read(path: &Path) -> Result<Table, TableError> {
        let reader = store::open_file(path)?;
        let schema = reader.schema();
        let mut t = Table {
            path: path.to_path_buf(),
            metadata: store::metadata(&schema),
            ..Default::default()
        };
        let mut cols: Vec<(String, Col)> = schema
            .fields()
            .iter()
            .filter_map(|f| {
                use arrow_schema::DataType::*;
                let c = match f.data_type() {
                    Float64 => Col::F64(vec![]),
                    UInt64 | UInt32 => Col::U64(vec![]),
                    Boolean => Col::Bool(vec![]),
                    Utf8 => Col::Str(vec![]),
                    _ => return None,
                };
                Some((f.name().clone(), c))
            })
            .collect();
        for b in reader {
            let b = b.map_err(|source| TableError::Arrow {
                path: path.to_path_buf(),
                source,
            })?;
            t.rows += b.num_rows();
            for (name, col) in cols.iter_mut() {
                b.column_by_name(name)
                    .and_then(|c| push(col, c.as_ref()))
                    .ok_or_else(|| TableError::Argument {
                        path: path.to_path_buf(),
                        arg: name.clone(),
                        reason:
                            "a batch's column disagrees with the file's schema: the file is damaged"
                                .into(),
                    })?;
            }
        }
        t.columns = cols.into_iter().collect();
        Ok(t)
    }

    fn missing(&self, column: &str, ty: &'static str) -> TableError {
        TableError::Column {
            path: self.path.clone(),
            column: column.into(),
            ty,
        }
    }
    pub fn f64(&self, c: &str) -> Result<&[Option<f64>], TableError> {
        match self.columns.get(c) {
            Some(Col::F64(v)) => Ok(v),
            _ => Err(self.missing(c, "Float64")),
        }
    }
    pub fn u64(&self, c: &str) -> Result<&[Option<u64>], TableError> {
        match self.columns.get(c) {
            Some(Col::U64(v)) => Ok(v),
            _ => Err(self.missing(c, "UInt64")),
        }
    }
    pub fn bool(&self, c: &str) -> Result<&[Option<bool>], TableError> {
        match self.columns.get(c) {
            Some(Col::Bool(v)) => Ok(v),
            _ => Err(self.missing(c, "Boolean")),
        }
    }
    pub fn str(&self, c: &str) -> Result<&[Option<String>], TableError> {
        match self.columns.get(c) {
            Some(Col::Str(v)) => Ok(v),
            _ => Err(self.missing(c, "Utf8")),
        }
    }
    /// A column's value at row `i` as text (for grouping by any column).
    pub fn text(&self, c: &str, i: usize) -> Result<String, TableError> {
        let v = match self.columns.get(c) {
            Some(Col::F64(v)) => v[i].map(|x| format!("{x}")),
            Some(Col::U64(v)) => v[i].map(|x| x.to_string()),
            Some(Col::Bool(v)) => v[i].map(|x| x.to_string()),
            Some(Col::Str(v)) => v[i].clone(),
            None => return Err(self.missing(c, "any")),
        };
        Ok(v.unwrap_or_else(|| "null".into()))
    }
}
