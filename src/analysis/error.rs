//! The error of writing a report or one of its figures: below both [`super::report`] and
//! [`super::figures`], so that neither imports the other for it.

use std::path::PathBuf;

use crate::error::OutputError;
use crate::store::table::TableError;

/// Errors writing a report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(transparent)]
    Table(#[from] TableError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("{path}: no variant `{baseline}` to compare against; the variants are {variants}")]
    UnknownBaseline {
        path: PathBuf,
        baseline: String,
        variants: String,
    },
}
