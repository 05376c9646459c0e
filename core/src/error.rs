//! Typed errors of the library. Each variant says where the problem is: the file, the field
//! (as a dotted key path such as `controller.params.k[3]`), the agent when there is one, and why.

use std::path::{Path, PathBuf};

/// A scenario (or any input document) that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The file could not be read.
    #[error("{path}: cannot read: {source}")]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file is not a results file this build can read (not Arrow IPC, or damaged).
    #[error("{path}: not a readable results file: {reason}")]
    Results { path: PathBuf, reason: String },
    /// The file is not valid JSON / TOML or does not have the expected shape.
    #[error("{path}:{line}:{column}: {message}")]
    Parse {
        path: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },
    /// A key of a sweep file holds a value the engine cannot accept.
    #[error("{}{}: {}{reason}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default(), if key.is_empty() { String::new() } else { format!("{key}: ") })]
    Spec {
        path: PathBuf,
        key: String,
        line: Option<usize>,
        reason: String,
    },
    /// A field holds a value the simulator cannot accept.
    #[error("{}: {field}{}: {reason}", path.display(), agent.map(|a| format!(" (agent {a})")).unwrap_or_default())]
    Invalid {
        path: PathBuf,
        field: String,
        agent: Option<usize>,
        reason: String,
    },
}

/// A field-level problem found while validating; the caller attaches the file path.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    pub field: String,
    pub agent: Option<usize>,
    pub reason: String,
}

impl InputError {
    /// The text of the input file `path`, or [`InputError::Read`] naming it.
    pub fn read(path: &Path) -> Result<String, Self> {
        std::fs::read_to_string(path).map_err(|source| InputError::Read {
            path: path.to_path_buf(),
            source,
        })
    }
}

impl FieldError {
    pub fn new(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            agent: None,
            reason: reason.into(),
        }
    }
    pub fn agent(field: impl Into<String>, agent: usize, reason: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            agent: Some(agent),
            reason: reason.into(),
        }
    }
    /// Attach the file the field came from.
    pub fn in_file(self, path: impl Into<PathBuf>) -> InputError {
        InputError::Invalid {
            path: path.into(),
            field: self.field,
            agent: self.agent,
            reason: self.reason,
        }
    }
}

impl std::fmt::Display for FieldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.field)?;
        if let Some(a) = self.agent {
            write!(f, " (agent {a})")?;
        }
        write!(f, ": {}", self.reason)
    }
}

impl std::error::Error for FieldError {}

/// Errors writing results (traces, reports, figures).
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{path}: cannot write: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: Arrow error: {source}")]
    Arrow {
        path: PathBuf,
        #[source]
        source: arrow_schema::ArrowError,
    },
    /// A file about to be finished does not hold what it must (the row check before the
    /// final rename): nothing was written under the final name.
    #[error("{path}: {reason}")]
    Incomplete { path: PathBuf, reason: String },
    #[error("{path}: cannot draw figure: {message}")]
    Plot { path: PathBuf, message: String },
}
