//! Results files. While a sweep runs, rows go to `<out>.partial`, an Arrow IPC *stream*
//! (zstd) readable up to its last complete batch; when the sweep is complete the stream is
//! copied, batch by batch, into the final Arrow IPC *file* (or Parquet) under a temporary
//! name that is then renamed into place, and the partial file is removed.
//!
//! `store` is the only code that reads or writes a results file: the container (this
//! module: the partial stream, the final file, [`open_file`], [`rechunk`], the digest and the
//! metadata [`keys`]), the columns of a row ([`row`]), the output's lock ([`lock`]) and a file
//! read back as columns ([`table`]), a run's trace file ([`trace`]). The build's identity enters as a run-time value
//! (`build_info::get`), never baked in.

pub mod lock;
pub mod row;
pub mod table;
pub mod trace;

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::RecordBatch;
use arrow_ipc::CompressionType;
use arrow_ipc::reader::{FileReader, StreamReader};
use arrow_ipc::writer::{FileWriter, IpcWriteOptions, StreamWriter};
use arrow_schema::{ArrowError, Schema};

use crate::error::{InputError, OutputError};

/// Output container of the final file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Arrow IPC file (zstd-compressed buffers).
    Arrow,
    /// Parquet (zstd), for DuckDB and other Parquet readers.
    Parquet,
}

impl Format {
    /// `arrow` or `parquet`.
    pub fn name(self) -> &'static str {
        match self {
            Format::Arrow => "arrow",
            Format::Parquet => "parquet",
        }
    }
}

/// Metadata keys written into every results file.
pub mod keys {
    pub(crate) const SWEEP_TEXT: &str = "consensus_mc.sweep_text";
    pub(crate) const SWEEP_NAME: &str = "consensus_mc.sweep_name";
    pub(crate) const SEED: &str = "consensus_mc.seed";
    pub const RUNS_TOTAL: &str = "consensus_mc.runs_total";
    pub(crate) const VERSION: &str = "consensus_mc.version";
    pub const COMMIT: &str = "consensus_mc.commit";
    /// Whether the build's work tree had uncommitted changes: `true`, `false` or `unknown`.
    pub(crate) const DIRTY: &str = "consensus_mc.dirty";
    /// The compiler of the build (`rustc --version`).
    pub const RUSTC: &str = "consensus_mc.rustc";
    /// The digest of the data ([`super::Digest`]), in the footer of the file (the Arrow IPC
    /// file's custom metadata, Parquet's key-value metadata), written as the batches are.
    pub const DIGEST: &str = "consensus_mc.digest";
    pub(crate) const COMMAND: &str = "consensus_mc.command";
    /// `K/N` on a shard's file only.
    pub(crate) const SHARD: &str = "consensus_mc.shard";
    /// `version commit` of the build that wrote the first rows, on a file resumed with
    /// `--allow-other-build` from another build's partial file only.
    pub const RESUMED_FROM: &str = "consensus_mc.resumed_from_build";
    /// `targets_met` or `max_runs`, on a file written by a sweep with `[stopping]`.
    pub(crate) const STOP_REASON: &str = "consensus_mc.stop_reason";
    /// JSON: the checkpoint, the cap, and per variant each target with the achieved interval
    /// (a `mc::stopping::StopRecord`), on a file written by a sweep with `[stopping]`.
    pub(crate) const STOPPING: &str = "consensus_mc.stopping";
}

fn incomplete(path: &Path) -> impl Fn(String) -> OutputError + '_ {
    move |reason| OutputError::Incomplete {
        path: path.to_path_buf(),
        reason,
    }
}

fn arrow_err(path: &Path) -> impl Fn(ArrowError) -> OutputError + '_ {
    move |source| OutputError::Arrow {
        path: path.to_path_buf(),
        source,
    }
}
fn io_err(path: &Path) -> impl Fn(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn options() -> IpcWriteOptions {
    IpcWriteOptions::default()
        .try_with_compression(Some(CompressionType::ZSTD))
        .expect("zstd is enabled for arrow-ipc")
}

/// The partial stream being appended to.
pub struct Partial {
    path: PathBuf,
    writer: StreamWriter<BufWriter<File>>,
}

impl Partial {
    /// Starts a new partial stream at `path` (replacing any file there). The stream header
    /// is written at once, so a process killed before its first batch leaves a header-only
    /// stream, which a later run treats as no partial at all.
    pub fn create(path: &Path, schema: &Schema) -> Result<Self, OutputError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        }
        let file = crate::io::create_no_follow(path).map_err(io_err(path))?;
        let mut writer =
            StreamWriter::try_new_with_options(BufWriter::new(file), schema, options())
                .map_err(arrow_err(path))?;
        writer.flush().map_err(arrow_err(path))?;
        Ok(Self {
            path: path.to_path_buf(),
            writer,
        })
    }

    /// Restarts the partial stream at `path` from `batches`, the complete batches it holds
    /// (read by [`inspect`]), so that writing can go on after an interruption (even a
    /// `kill -9` mid-batch). They are copied to `path.tmp`, which then replaces `path`; the
    /// open writer continues. On error the temporary file is removed.
    pub fn resume(
        path: &Path,
        schema: &Schema,
        batches: &[RecordBatch],
    ) -> Result<Self, OutputError> {
        let tmp = PathBuf::from(format!("{}.tmp", path.display()));
        let copy = || -> Result<Self, OutputError> {
            let mut out = Self::create(&tmp, schema)?;
            for batch in batches {
                out.write(batch)?;
            }
            std::fs::rename(&tmp, path).map_err(io_err(path))?;
            crate::io::sync_dir(path);
            out.path = path.to_path_buf();
            Ok(out)
        };
        copy().inspect_err(|_| {
            let _ = std::fs::remove_file(&tmp);
        })
    }

    /// Appends one batch and flushes it to the OS and to the disk, so that a reader (or a
    /// resume after a crash of the machine) sees every complete batch.
    pub fn write(&mut self, batch: &RecordBatch) -> Result<(), OutputError> {
        self.writer.write(batch).map_err(arrow_err(&self.path))?;
        self.writer.flush().map_err(arrow_err(&self.path))?;
        self.writer
            .get_ref()
            .get_ref()
            .sync_data()
            .map_err(io_err(&self.path))
    }

    /// Writes the end-of-stream marker and syncs the file.
    pub fn finish(mut self) -> Result<PathBuf, OutputError> {
        self.writer.finish().map_err(arrow_err(&self.path))?;
        self.writer
            .get_ref()
            .get_ref()
            .sync_all()
            .map_err(io_err(&self.path))?;
        Ok(self.path)
    }

    /// The stream's path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// What a partial stream holds: `None` when it has no complete stream header (empty, or cut
/// inside the header: a process killed before it wrote anything), else its schema and every
/// complete batch (a batch cut by a kill is dropped).
pub type Prefix = Option<(Arc<Schema>, Vec<RecordBatch>)>;

/// Reads a (possibly truncated) partial stream; see [`Prefix`].
pub fn inspect(path: &Path) -> Result<Prefix, OutputError> {
    let file = File::open(path).map_err(io_err(path))?;
    let Ok(reader) = StreamReader::try_new(BufReader::new(file), None) else {
        return Ok(None);
    };
    let schema = reader.schema();
    let batches = reader.map_while(Result::ok).collect();
    Ok(Some((schema, batches)))
}

/// The magic bytes of each container: an Arrow IPC file starts with `ARROW1`, a Parquet
/// file with `PAR1` (both also end with them).
const ARROW_MAGIC: &[u8] = b"ARROW1";
const PARQUET_MAGIC: &[u8] = b"PAR1";

/// Rows per batch when reading Parquet (the batches are re-cut to the engine's own where
/// that matters: `merge`, `convert`).
const PARQUET_READ_BATCH: usize = 8192;

/// The container of a results file, from its first bytes (never from its name).
pub fn detect(path: &Path) -> Result<Format, InputError> {
    use std::io::Read;
    let mut head = [0u8; 8];
    let n = File::open(path)
        .and_then(|mut f| {
            let mut n = 0;
            while n < head.len() {
                match f.read(&mut head[n..])? {
                    0 => break,
                    k => n += k,
                }
            }
            Ok(n)
        })
        .map_err(|source| InputError::Read {
            path: path.to_path_buf(),
            source,
        })?;
    let head = &head[..n];
    if head.starts_with(ARROW_MAGIC) {
        Ok(Format::Arrow)
    } else if head.starts_with(PARQUET_MAGIC) {
        Ok(Format::Parquet)
    } else {
        let reason = if n == 0 {
            "the file is empty".to_string()
        } else if head.starts_with(&[0xff, 0xff, 0xff, 0xff]) {
            "an Arrow IPC stream, not a file: the partial file of a run that has not finished (`run --resume` completes it)".to_string()
        } else {
            "neither an Arrow IPC file (starts with ARROW1) nor Parquet (starts with PAR1)"
                .to_string()
        };
        Err(InputError::Results {
            path: path.to_path_buf(),
            reason,
        })
    }
}

/// The record batches of a results file.
pub type Batches = Box<dyn Iterator<Item = Result<RecordBatch, ArrowError>> + Send>;

/// A results file open for reading: Arrow IPC file or Parquet, chosen by content
/// ([`detect`]). Iterates over its record batches; the schema carries the file metadata
/// ([`keys`]) in both formats.
pub struct Results {
    pub path: PathBuf,
    pub format: Format,
    schema: Arc<Schema>,
    batches: Batches,
}

impl Results {
    /// The schema, with the file's metadata.
    pub fn schema(&self) -> Arc<Schema> {
        self.schema.clone()
    }

    /// The file's metadata as an ordered map.
    pub fn metadata(&self) -> BTreeMap<String, String> {
        metadata(&self.schema)
    }

    /// Every batch, with a read error naming the file.
    pub fn batches(self) -> impl Iterator<Item = Result<RecordBatch, OutputError>> {
        let path = self.path;
        self.batches.map(move |b| {
            b.map_err(|source| OutputError::Arrow {
                path: path.clone(),
                source,
            })
        })
    }
}

impl Iterator for Results {
    type Item = Result<RecordBatch, ArrowError>;
    fn next(&mut self) -> Option<Self::Item> {
        self.batches.next()
    }
}

/// The batches with a panic of the container's reader (on a damaged file) turned into an
/// error that ends them: a damaged file is an error, never a crash.
fn unwound(mut batches: Batches) -> Batches {
    let mut done = false;
    Box::new(std::iter::from_fn(move || {
        if done {
            return None;
        }
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| batches.next())) {
            Ok(b) => b,
            Err(_) => {
                done = true;
                Some(Err(ArrowError::ComputeError(
                    "damaged file: its reader failed on a batch".into(),
                )))
            }
        }
    }))
}

/// The batches, each fed to a [`Digest`]; after the last, an error if the digest differs
/// from the one recorded in the file (a read stopped before the end checks nothing).
fn verified(batches: Batches, recorded: String, schema: Arc<Schema>) -> Batches {
    let mut digest = Digest::default();
    let mut batches = batches;
    let mut done = false;
    Box::new(std::iter::from_fn(move || {
        if done {
            return None;
        }
        match batches.next() {
            Some(Ok(b)) => Some(match digest.feed(&b) {
                Ok(()) => Ok(b),
                Err(e) => {
                    done = true;
                    Err(ArrowError::ComputeError(e))
                }
            }),
            Some(Err(e)) => {
                done = true;
                Some(Err(e))
            }
            None => {
                done = true;
                digest
                    .check(&recorded, &schema)
                    .err()
                    .map(|e| Err(ArrowError::ComputeError(e)))
            }
        }
    }))
}

/// Opens a final results file for reading, Arrow IPC or Parquet by its magic bytes (a
/// missing or unreadable file is bad input, not a write error). Every command that reads a
/// results file reads it through this function.
pub fn open_file(path: &Path) -> Result<Results, InputError> {
    let format = detect(path)?;
    let bad = |reason: String| InputError::Results {
        path: path.to_path_buf(),
        reason,
    };
    let file = File::open(path).map_err(|source| InputError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let (schema, batches, digest): (Arc<Schema>, Batches, Option<String>) = match format {
        Format::Arrow => {
            let r = std::panic::catch_unwind(|| FileReader::try_new(BufReader::new(file), None))
                .unwrap_or_else(|_| Err(ArrowError::ComputeError("its reader failed".into())))
                .map_err(|e| bad(format!("damaged Arrow IPC file: {e}")))?;
            let digest = r.custom_metadata().get(keys::DIGEST).cloned();
            (r.schema(), Box::new(r), digest)
        }
        Format::Parquet => {
            let b = std::panic::catch_unwind(|| {
                parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
                    .map_err(|e| e.to_string())
            })
            .unwrap_or_else(|_| Err("its reader failed".into()))
            .map_err(|e| bad(format!("damaged Parquet file: {e}")))?;
            // The key-value pairs come back as schema metadata too: the digest stays out of
            // it (it belongs to the data, which a conversion rewrites with its own).
            let mut schema = b.schema().as_ref().clone();
            schema.metadata.remove(keys::DIGEST);
            let schema = Arc::new(schema);
            let digest = b
                .metadata()
                .file_metadata()
                .key_value_metadata()
                .and_then(|kv| kv.iter().find(|k| k.key == keys::DIGEST))
                .and_then(|k| k.value.clone());
            let r = b
                .with_batch_size(PARQUET_READ_BATCH)
                .build()
                .map_err(|e| bad(format!("damaged Parquet file: {e}")))?;
            (schema, Box::new(r), digest)
        }
    };
    let batches = unwound(batches);
    let batches = match digest {
        Some(recorded) => verified(batches, recorded, schema.clone()),
        // Files written before the digest (and other programs' files) are read as they are.
        None => batches,
    };
    Ok(Results {
        path: path.to_path_buf(),
        format,
        schema,
        batches,
    })
}

/// Re-cuts a stream of batches into batches of exactly `sizes` rows each (the engine's
/// batches: [`crate::mc::engine::pieces`]), whatever the boundaries they were read with
/// (Parquet's row groups and read batches, a shard's cut batch). Fewer or more rows than
/// `sizes` add up to is an [`OutputError::Incomplete`] on `out`.
pub(crate) fn rechunk<I>(
    schema: Arc<Schema>,
    batches: I,
    sizes: Vec<usize>,
    out: &Path,
) -> impl Iterator<Item = Result<RecordBatch, OutputError>>
where
    I: Iterator<Item = Result<RecordBatch, OutputError>>,
{
    let out = out.to_path_buf();
    let mut source = batches;
    let mut sizes = sizes.into_iter();
    let mut pending: Vec<RecordBatch> = Vec::new();
    let mut done = false;
    let arrow = move |out: &PathBuf| {
        let out = out.clone();
        move |source| OutputError::Arrow { path: out, source }
    };
    std::iter::from_fn(move || {
        if done {
            return None;
        }
        let Some(want) = sizes.next() else {
            done = true;
            // Anything left over (pending rows or further batches) is too much.
            let extra = pending.iter().map(|b| b.num_rows()).sum::<usize>()
                + source
                    .by_ref()
                    .map(|b| b.map(|b| b.num_rows()).unwrap_or(0))
                    .sum::<usize>();
            return (extra > 0).then(|| {
                Err(OutputError::Incomplete {
                    path: out.clone(),
                    reason: format!("{extra} rows more than the sweep's runs hold"),
                })
            });
        };
        loop {
            let have: usize = pending.iter().map(|b| b.num_rows()).sum();
            if have >= want {
                if have == want && pending.len() == 1 && pending[0].num_rows() == want {
                    let b = pending.pop().expect("one batch");
                    return Some(
                        RecordBatch::try_new(schema.clone(), b.columns().to_vec())
                            .map_err(arrow(&out)),
                    );
                }
                let mut cut = || -> Result<RecordBatch, ArrowError> {
                    let all = arrow_select::concat::concat_batches(&schema, &pending)?;
                    let take = |a: usize, b: usize| {
                        let idx = arrow_array::UInt32Array::from_iter_values(a as u32..b as u32);
                        arrow_select::take::take_record_batch(&all, &idx)
                    };
                    let head = take(0, want)?;
                    pending = if have > want {
                        vec![take(want, have)?]
                    } else {
                        vec![]
                    };
                    Ok(head)
                };
                return Some(cut().map_err(arrow(&out)));
            }
            match source.next() {
                Some(Ok(b)) => pending.push(b),
                Some(Err(e)) => {
                    done = true;
                    return Some(Err(e));
                }
                None => {
                    done = true;
                    return Some(Err(OutputError::Incomplete {
                        path: out.clone(),
                        reason: format!(
                            "ends {} rows short of the sweep's runs",
                            want - have + sizes.by_ref().sum::<usize>()
                        ),
                    }));
                }
            }
        }
    })
}

/// Copies batches into the final file at `out` in `format`, atomically.
/// A digest of a table's values: one CRC-32 per column over its rows in order (each row its
/// validity byte, then its value: `f64` and integers as little-endian bytes, booleans as one
/// byte, strings as their length in four bytes then their UTF-8 bytes), written as
/// `crc32:` and the columns' CRCs in hex, comma-separated. It depends on the values only, not
/// on how the rows are cut into batches or laid out in memory, so a file read back in other
/// batches (Parquet) gives the same digest, and so do the unsharded run and its merged
/// shards. Every final results file carries it ([`keys::DIGEST`]); every read of the whole
/// file checks it ([`Results`]), so a flipped byte that the containers' own checks let
/// through is an error naming the column, never a silently changed number.
#[derive(Debug, Clone, Default)]
pub struct Digest {
    /// The columns' names, types and nullability, in order (a flipped byte in a name is a
    /// damaged file too).
    fields: Option<crc32fast::Hasher>,
    columns: Vec<crc32fast::Hasher>,
}

impl Digest {
    /// Feeds a batch's rows (batches in row order).
    pub(crate) fn feed(&mut self, b: &RecordBatch) -> Result<(), String> {
        use arrow_array::Array;
        use arrow_array::cast::AsArray;
        use arrow_array::types::{Float64Type, UInt32Type, UInt64Type};
        use arrow_schema::DataType;
        if self.fields.is_none() {
            let mut h = crc32fast::Hasher::new();
            for f in b.schema().fields() {
                h.update(format!("{}:{}:{};", f.name(), f.data_type(), f.is_nullable()).as_bytes());
            }
            self.fields = Some(h);
            self.columns = vec![crc32fast::Hasher::new(); b.num_columns()];
        }
        if self.columns.len() != b.num_columns() {
            return Err("batches with different numbers of columns".into());
        }
        // Each column's rows as one byte string per batch (one CRC update per column).
        let mut buf: Vec<u8> = Vec::new();
        for (h, (c, f)) in self
            .columns
            .iter_mut()
            .zip(b.columns().iter().zip(b.schema().fields()))
        {
            buf.clear();
            let rows = 0..c.len();
            macro_rules! each {
                ($values:expr, |$buf:ident, $v:ident| $push:expr) => {{
                    let values = $values;
                    for i in rows {
                        let valid = c.is_valid(i);
                        buf.push(valid as u8);
                        if valid {
                            let ($buf, $v) = (&mut buf, values.value(i));
                            $push;
                        }
                    }
                }};
            }
            match c.data_type() {
                DataType::Float64 => each!(c.as_primitive::<Float64Type>(), |b, v| b
                    .extend_from_slice(&v.to_le_bytes())),
                DataType::UInt64 => each!(c.as_primitive::<UInt64Type>(), |b, v| b
                    .extend_from_slice(&v.to_le_bytes())),
                DataType::UInt32 => each!(c.as_primitive::<UInt32Type>(), |b, v| b
                    .extend_from_slice(&v.to_le_bytes())),
                DataType::Boolean => each!(c.as_boolean(), |b, v| b.push(v as u8)),
                DataType::Utf8 => each!(c.as_string::<i32>(), |b, v| {
                    b.extend_from_slice(&(v.len() as u32).to_le_bytes());
                    b.extend_from_slice(v.as_bytes())
                }),
                other => {
                    return Err(format!("column `{}` of type {other}: no digest", f.name()));
                }
            }
            h.update(&buf);
        }
        Ok(())
    }

    /// `crc32:` and the CRCs of the fields, then of each column.
    pub fn finish(&self) -> String {
        let crcs: Vec<String> = self
            .fields
            .iter()
            .chain(&self.columns)
            .map(|h| format!("{:08x}", h.clone().finalize()))
            .collect();
        format!("crc32:{}", crcs.join(","))
    }

    /// Compares with a recorded digest: `Err` names the first column that differs.
    pub fn check(&self, recorded: &str, schema: &Schema) -> Result<(), String> {
        let got = self.finish();
        if got == recorded {
            return Ok(());
        }
        let want: Vec<&str> = recorded.trim_start_matches("crc32:").split(',').collect();
        let have: Vec<&str> = got.trim_start_matches("crc32:").split(',').collect();
        let at = (0..have.len().max(want.len())).find(|&i| have.get(i) != want.get(i));
        let what = match at {
            Some(0) => "in the columns' names or types".to_string(),
            Some(i) => schema
                .fields()
                .get(i - 1)
                .map_or("in a column".into(), |f| {
                    format!("first in column `{}`", f.name())
                }),
            None => "in its length".into(),
        };
        Err(format!(
            "the data does not match the digest written with it ({what}): the file is damaged"
        ))
    }
}

pub fn write_final<I>(
    out: &Path,
    schema: &Schema,
    batches: I,
    format: Format,
) -> Result<(), OutputError>
where
    I: IntoIterator<Item = Result<RecordBatch, OutputError>>,
{
    crate::io::write_atomically(out, |w| match format {
        Format::Arrow => {
            let mut fw =
                FileWriter::try_new_with_options(w, schema, options()).map_err(arrow_err(out))?;
            let mut digest = Digest::default();
            for b in batches {
                let b = b?;
                digest.feed(&b).map_err(incomplete(out))?;
                fw.write(&b).map_err(arrow_err(out))?;
            }
            fw.write_metadata(keys::DIGEST, digest.finish());
            fw.finish().map_err(arrow_err(out))
        }
        Format::Parquet => {
            use parquet::arrow::ArrowWriter;
            use parquet::basic::{Compression, ZstdLevel};
            use parquet::file::properties::WriterProperties;
            let props = WriterProperties::builder()
                .set_compression(Compression::ZSTD(ZstdLevel::default()))
                .set_created_by(format!("consensus-mc {}", env!("CARGO_PKG_VERSION")))
                // The file metadata also as plain Parquet key-value pairs (in key order), so
                // that DuckDB's `parquet_kv_metadata` and other non-Arrow readers see the
                // sweep, seed, version, commit and command, not only the `ARROW:schema` blob.
                .set_key_value_metadata(Some(
                    metadata(schema)
                        .into_iter()
                        .map(|(k, v)| parquet::file::metadata::KeyValue::new(k, v))
                        .collect(),
                ))
                .build();
            let schema = Arc::new(schema.clone());
            let perr = |e: parquet::errors::ParquetError| OutputError::Arrow {
                path: out.to_path_buf(),
                source: ArrowError::ExternalError(Box::new(e)),
            };
            let mut pw = ArrowWriter::try_new(w, schema, Some(props)).map_err(perr)?;
            let mut digest = Digest::default();
            for b in batches {
                let b = b?;
                digest.feed(&b).map_err(incomplete(out))?;
                pw.write(&b).map_err(perr)?;
            }
            pw.append_key_value_metadata(parquet::file::metadata::KeyValue::new(
                keys::DIGEST.to_string(),
                digest.finish(),
            ));
            pw.close().map_err(perr)?;
            Ok(())
        }
    })
}

/// Turns a complete partial stream into the final file and removes the stream. `check` sees
/// every batch before it is written and `check_end` runs after the last (the engine's row
/// check); an error there writes nothing and keeps the partial file. `extra` is added to (or
/// replaces keys of) the partial's metadata in the final file (a stopped sweep's record).
pub fn finalize(
    partial: &Path,
    out: &Path,
    format: Format,
    extra: &BTreeMap<String, String>,
    mut check: impl FnMut(&RecordBatch) -> Result<(), String>,
    mut check_end: impl FnMut() -> Result<(), String>,
) -> Result<(), OutputError> {
    let file = File::open(partial).map_err(io_err(partial))?;
    let reader = StreamReader::try_new(BufReader::new(file), None).map_err(arrow_err(partial))?;
    let schema = if extra.is_empty() {
        reader.schema()
    } else {
        let mut md = reader.schema().metadata().clone();
        md.extend(extra.iter().map(|(k, v)| (k.clone(), v.clone())));
        Arc::new(reader.schema().as_ref().clone().with_metadata(md))
    };
    let incomplete = |reason| OutputError::Incomplete {
        path: partial.to_path_buf(),
        reason,
    };
    let mut ended = false;
    let batches = reader
        .map(|b| {
            let b = b.map_err(arrow_err(partial))?;
            check(&b).map_err(incomplete)?;
            if extra.is_empty() {
                Ok(b)
            } else {
                RecordBatch::try_new(schema.clone(), b.columns().to_vec()).map_err(arrow_err(out))
            }
        })
        .chain(std::iter::from_fn(|| {
            if ended {
                return None;
            }
            ended = true;
            check_end().err().map(|r| Err(incomplete(r)))
        }));
    write_final(out, &schema, batches, format)?;
    std::fs::remove_file(partial).map_err(io_err(partial))?;
    crate::io::sync_dir(partial);
    Ok(())
}

/// The schema metadata as an ordered map.
pub fn metadata(schema: &Schema) -> BTreeMap<String, String> {
    schema
        .metadata()
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect()
}
