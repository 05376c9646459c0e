//! `consensus-mc convert`: a results file from one container into the other (Arrow IPC
//! file ⇄ Parquet), with the same rows, columns and file metadata. The batches are re-cut
//! to the engine's own ([`crate::mc::engine::pieces`] of the embedded sweep), so converting a
//! run's Arrow file gives the bytes that `run --format parquet` writes; Parquet to Arrow
//! gives the same table, metadata and batches (not the same bytes: the arrays a Parquet
//! reader returns compress differently).

use std::path::{Path, PathBuf};

use crate::mc::engine::{self, EngineError, Shard};
use crate::store::lock::OutputLock;
use crate::store::{self, Format, keys};
use crate::sweep::Sweep;

/// What a conversion did.
#[derive(Debug, Clone)]
pub struct Converted {
    pub from: Format,
    pub to: Format,
    pub out: PathBuf,
    pub rows: usize,
}

/// The default output of converting `input` to `to`: the same name with the extension of
/// `to` (`.arrow` or `.parquet`).
pub(crate) fn default_out(input: &Path, to: Format) -> PathBuf {
    input.with_extension(match to {
        Format::Arrow => "arrow",
        Format::Parquet => "parquet",
    })
}

/// Converts the results file `input` into `to` at `out` (refused if `out` exists unless
/// `force`, and if it is `input` itself). Written atomically: on error nothing is left
/// under `out`.
///
/// ```no_run
/// use consensus_mc::{store::Format, studies::convert};
/// let c = convert::convert("results/ci.arrow".as_ref(), "results/ci.parquet".as_ref(), Format::Parquet, false)?;
/// assert_eq!(c.from, Format::Arrow);
/// # Ok::<(), consensus_mc::mc::engine::EngineError>(())
/// ```
pub fn convert(
    input: &Path,
    out: &Path,
    to: Format,
    force: bool,
) -> Result<Converted, EngineError> {
    let same = match (input.canonicalize(), out.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        return Err(EngineError::Convert(format!(
            "{}: --out is the input file; give another name",
            out.display()
        )));
    }
    engine::check_out(out, force)?;
    let r = store::open_file(input)?;
    let from = r.format;
    let schema = r.schema();
    let md = r.metadata();
    let _lock = OutputLock::acquire(out)?;
    engine::check_out(out, force)?;
    let rows = std::cell::Cell::new(0usize);
    let count = |b: Result<arrow_array::RecordBatch, crate::error::OutputError>| {
        if let Ok(b) = &b {
            rows.set(rows.get() + b.num_rows());
        }
        b
    };
    // A file the engine wrote holds its sweep: its batches are the sweep's pieces.
    let sizes = match md.get(keys::SWEEP_TEXT) {
        Some(text) => {
            let sweep = Sweep::parse(text, input)?;
            let shard: Option<Shard> = md
                .get(keys::SHARD)
                .map(|s| s.parse())
                .transpose()
                .map_err(|e| EngineError::Convert(format!("{}: {e}", input.display())))?;
            let runs = engine::shard_runs(&sweep, shard)?;
            let v = sweep.variants.len();
            Some(
                engine::pieces(&sweep, runs)
                    .iter()
                    .map(|p| p.len() * v)
                    .collect(),
            )
        }
        None => None,
    };
    let result = match sizes {
        Some(sizes) => store::write_final(
            out,
            &schema,
            store::rechunk(schema.clone(), r.batches(), sizes, out).map(count),
            to,
        ),
        None => store::write_final(out, &schema, r.batches().map(count), to),
    };
    result.map_err(|e| match e {
        crate::error::OutputError::Incomplete { reason, .. } => EngineError::Convert(format!(
            "{}: {reason}: not the complete file of its sweep",
            input.display()
        )),
        e => EngineError::Output(e),
    })?;
    Ok(Converted {
        from,
        to,
        out: out.to_path_buf(),
        rows: rows.get(),
    })
}
