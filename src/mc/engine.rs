//! Execution of a sweep: a rayon pool of `threads` workers, runs processed in fixed chunks of
//! [`runs_per_batch`] runs (one record batch each, rows in run order), each batch appended to
//! the partial stream as soon as it is complete. Memory is one chunk of rows, whatever the
//! number of runs. The chunking depends only on the sweep, so every thread count, every
//! sharding and every resume point writes the same batches: the same bytes.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, TryLockError};

use arrow_schema::Schema;
use rayon::prelude::*;

use super::row::{self, Row};
use super::run::{Workspaces, rows_of_group};
use super::store::{self, Format, Partial, keys};
use crate::error::{InputError, OutputError};
use crate::sim::lanes::LANES;
use crate::sweep::Sweep;

/// Shard `k` of `n` (0-based, `0 <= k < n`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("`{s}`: expected K/N, e.g. 0/4"))?;
        let k: usize = k
            .trim()
            .parse()
            .map_err(|_| format!("`{s}`: K is not a number"))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("`{s}`: N is not a number"))?;
        if n == 0 || k >= n {
            return Err(format!(
                "`{s}`: need 0 <= K < N (shards are numbered from 0)"
            ));
        }
        Ok(Shard { k, n })
    }
}

/// How to run a sweep.
#[derive(Debug, Clone)]
pub struct Options {
    /// Worker threads; `None` = all cores.
    pub threads: Option<usize>,
    pub shard: Option<Shard>,
    pub out: PathBuf,
    pub format: Format,
    pub force: bool,
    pub resume: bool,
    pub progress: bool,
    /// The command recorded in the file (without execution-only flags).
    pub command: String,
    /// Set to stop after the chunk in flight (Ctrl-C).
    pub stop: Option<Arc<AtomicBool>>,
}

/// Errors of `run` and `merge`.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("{path}: exists; pass --force to overwrite")]
    Exists { path: PathBuf },
    #[error(
        "{path}: a partial results file exists; pass --resume to continue it or --force to start again"
    )]
    PartialExists { path: PathBuf },
    #[error("{path}: cannot resume: {reason}")]
    ResumeMismatch { path: PathBuf, reason: String },
    #[error(
        "interrupted after {done} of {total} runs; the complete batches are kept in {partial} (continue with --resume)"
    )]
    Interrupted {
        partial: PathBuf,
        done: usize,
        total: usize,
    },
    #[error("cannot merge: {0}")]
    Merge(String),
    #[error("cannot replay: {0}")]
    Replay(String),
    #[error("cannot start {threads} worker threads: {message}")]
    Pool { threads: usize, message: String },
}

/// What a finished `run` did.
#[derive(Debug, Clone)]
pub struct Summary {
    pub out: PathBuf,
    pub runs: usize,
    pub rows: usize,
    pub resumed_runs: usize,
    pub seconds: f64,
}

/// Runs per record batch: `batch_rows` (default 1,024) rows, in whole runs.
pub fn runs_per_batch(s: &Sweep) -> usize {
    (s.batch_rows / s.variants.len()).max(1)
}

/// Chunk `c` covers runs `[c B, min((c + 1) B, R))`; shard `k` of `n` takes chunks
/// `[k C / n, (k + 1) C / n)`, so shards concatenate into the unsharded batches.
pub fn chunk_range(s: &Sweep, shard: Option<Shard>) -> std::ops::Range<usize> {
    let chunks = s.total_runs().div_ceil(runs_per_batch(s));
    match shard {
        None => 0..chunks,
        Some(Shard { k, n }) => (k * chunks / n)..((k + 1) * chunks / n),
    }
}

fn runs_of_chunk(s: &Sweep, c: usize) -> std::ops::Range<usize> {
    let b = runs_per_batch(s);
    (c * b)..((c + 1) * b).min(s.total_runs())
}

/// The schema with the file metadata of this sweep.
pub fn schema_for(s: &Sweep, shard: Option<Shard>, command: &str) -> Schema {
    let mut md = BTreeMap::new();
    md.insert(keys::SWEEP_TEXT.to_string(), s.text.clone());
    md.insert(keys::SWEEP_NAME.to_string(), s.name.clone());
    md.insert(keys::SEED.to_string(), s.seed.to_string());
    md.insert(keys::RUNS_TOTAL.to_string(), s.total_runs().to_string());
    md.insert(
        keys::VERSION.to_string(),
        env!("CARGO_PKG_VERSION").to_string(),
    );
    md.insert(
        keys::COMMIT.to_string(),
        env!("CONSENSUS_MC_COMMIT").to_string(),
    );
    md.insert(keys::COMMAND.to_string(), command.to_string());
    if let Some(Shard { k, n }) = shard {
        md.insert(keys::SHARD.to_string(), format!("{k}/{n}"));
    }
    row::schema().with_metadata(md.into_iter().collect::<std::collections::HashMap<_, _>>())
}

/// The partial file next to an output path.
pub fn partial_path(out: &Path) -> PathBuf {
    PathBuf::from(format!("{}.partial", out.display()))
}

/// Default output path: `results/<name>.arrow`, or `results/shards/<name>/shard-K-of-N.arrow`.
pub fn default_out(s: &Sweep, shard: Option<Shard>, format: Format) -> PathBuf {
    let ext = match format {
        Format::Arrow => "arrow",
        Format::Parquet => "parquet",
    };
    match shard {
        None => PathBuf::from(format!("results/{}.{ext}", s.name)),
        Some(Shard { k, n }) => {
            PathBuf::from(format!("results/shards/{}/shard-{k}-of-{n}.{ext}", s.name))
        }
    }
}

/// One [`Workspaces`] per worker thread of a pool, kept for a whole sweep: the scratch
/// buffers and the graph memo outlive the groups of runs (each group takes its worker's).
#[derive(Debug)]
pub struct WorkerSpaces(Vec<Mutex<Workspaces>>);

impl WorkerSpaces {
    /// Spaces for a pool of `threads` workers.
    pub fn new(threads: usize) -> Self {
        Self((0..threads.max(1)).map(|_| Mutex::default()).collect())
    }

    /// Calls `f` with the calling worker's spaces. They are only ever busy if this worker
    /// re-entered the pool while holding them (nothing under `rows_of_group` does: faer runs
    /// with `Par::Seq`); then `f` gets fresh ones rather than a deadlock. A panic while they
    /// were held (caught per run further down, so never expected) leaves scratch state only:
    /// the poison is ignored.
    fn with_mine<T>(&self, f: impl FnOnce(&mut Workspaces) -> T) -> T {
        let i = rayon::current_thread_index().unwrap_or(0) % self.0.len();
        match self.0[i].try_lock() {
            Ok(mut ws) => f(&mut ws),
            Err(TryLockError::Poisoned(e)) => f(&mut e.into_inner()),
            Err(TryLockError::WouldBlock) => f(&mut Workspaces::default()),
        }
    }
}

/// Rows of a range of runs, computed in parallel, returned in run order.
///
/// Runs go to the workers in groups of up to [`LANES`] consecutive runs (stepped in lanes
/// where they share their structure), as long as that leaves at least four groups per worker;
/// results do not depend on the grouping (the lanes are bit-for-bit the scalar loop). Each
/// group is a task of its own, so a worker that finishes early takes the next group instead
/// of waiting for a share handed out at the start.
pub fn rows_of_runs(s: &Sweep, runs: std::ops::Range<usize>, spaces: &WorkerSpaces) -> Vec<Row> {
    let group = (runs.len() / (4 * rayon::current_num_threads())).clamp(1, LANES);
    let start = runs.start;
    let groups = runs.len().div_ceil(group);
    (0..groups)
        .into_par_iter()
        .with_max_len(1)
        .flat_map_iter(|g| {
            let a = start + g * group;
            spaces.with_mine(|ws| rows_of_group(s, a..(a + group).min(runs.end), ws))
        })
        .collect()
}

/// Runs the sweep (or one shard) into `opts.out`.
pub fn run(s: &Sweep, opts: &Options) -> Result<Summary, EngineError> {
    let start = std::time::Instant::now();
    let out = &opts.out;
    let partial = partial_path(out);
    if out.exists() && !opts.force {
        return Err(EngineError::Exists { path: out.clone() });
    }
    let schema = schema_for(s, opts.shard, &opts.command);
    let chunks = chunk_range(s, opts.shard);

    let (mut writer, done_chunks) = if partial.exists() {
        if opts.resume {
            let theirs = store::metadata(store::stream_schema(&partial)?.as_ref());
            let ours = store::metadata(&schema);
            for key in [keys::SWEEP_TEXT, keys::SEED, keys::SHARD, keys::VERSION] {
                if theirs.get(key) != ours.get(key) {
                    return Err(EngineError::ResumeMismatch {
                        path: partial,
                        reason: format!("its {key} differs from this sweep's"),
                    });
                }
            }
            Partial::resume(&partial, &schema)?
        } else if opts.force {
            (Partial::create(&partial, &schema)?, 0)
        } else {
            return Err(EngineError::PartialExists { path: partial });
        }
    } else {
        (Partial::create(&partial, &schema)?, 0)
    };

    let threads = opts.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| EngineError::Pool {
            threads,
            message: e.to_string(),
        })?;

    let total_runs: usize = chunks.clone().map(|c| runs_of_chunk(s, c).len()).sum();
    let first = chunks.start + done_chunks;
    let resumed_runs: usize = (chunks.start..first.min(chunks.end))
        .map(|c| runs_of_chunk(s, c).len())
        .sum();
    let bar = if opts.progress && std::io::stderr().is_terminal() {
        let pb = indicatif::ProgressBar::new(total_runs as u64);
        pb.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} {pos}/{len} runs [{elapsed_precise}] {per_sec} ETA {eta}",
            )
            .expect("valid template"),
        );
        pb.set_position(resumed_runs as u64);
        Some(pb)
    } else {
        None
    };
    let schema = Arc::new(schema);
    let spaces = WorkerSpaces::new(threads);
    let mut done = resumed_runs;
    let mut rows_written = resumed_runs * s.variants.len();
    for c in first..chunks.end {
        if let Some(stop) = &opts.stop
            && stop.load(Ordering::SeqCst)
        {
            writer.finish()?;
            if let Some(b) = &bar {
                b.abandon();
            }
            return Err(EngineError::Interrupted {
                partial,
                done,
                total: total_runs,
            });
        }
        let runs = runs_of_chunk(s, c);
        let rows = pool.install(|| rows_of_runs(s, runs.clone(), &spaces));
        let batch = row::batch(&rows, schema.clone()).map_err(|source| OutputError::Arrow {
            path: partial.clone(),
            source,
        })?;
        writer.write(&batch)?;
        done += runs.len();
        rows_written += rows.len();
        if let Some(b) = &bar {
            b.set_position(done as u64);
        }
    }
    let partial = writer.finish()?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    store::finalize(&partial, out, opts.format)?;
    Ok(Summary {
        out: out.clone(),
        runs: total_runs,
        rows: rows_written,
        resumed_runs,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// Merges shard files into one file identical to an unsharded run: same sweep, seed,
/// version and commit; shards `0..N` each exactly once; runs contiguous, none missing or
/// repeated.
pub fn merge(shards: &[PathBuf], out: &Path, force: bool) -> Result<(), EngineError> {
    if out.exists() && !force {
        return Err(EngineError::Exists {
            path: out.to_path_buf(),
        });
    }
    if shards.is_empty() {
        return Err(EngineError::Merge("no shard files given".into()));
    }
    let mut parts = Vec::new();
    for path in shards {
        let reader = store::open_file(path)?;
        let md = store::metadata(&reader.schema());
        let shard: Shard = md
            .get(keys::SHARD)
            .ok_or_else(|| {
                EngineError::Merge(format!(
                    "{}: not a shard file (no {} metadata)",
                    path.display(),
                    keys::SHARD
                ))
            })?
            .parse()
            .map_err(|e| EngineError::Merge(format!("{}: {e}", path.display())))?;
        parts.push((shard, path.clone(), md));
    }
    parts.sort_by_key(|p| p.0.k);
    let n = parts[0].0.n;
    let (_, first_path, first_md) = &parts[0];
    for (shard, path, md) in &parts {
        if shard.n != n {
            return Err(EngineError::Merge(format!(
                "{} is shard {}/{}, {} has N = {n}",
                path.display(),
                shard.k,
                shard.n,
                first_path.display()
            )));
        }
        for key in [
            keys::SWEEP_TEXT,
            keys::SEED,
            keys::VERSION,
            keys::COMMIT,
            keys::COMMAND,
        ] {
            if md.get(key) != first_md.get(key) {
                return Err(EngineError::Merge(format!(
                    "{} and {} differ in {key}",
                    path.display(),
                    first_path.display()
                )));
            }
        }
    }
    let ks: Vec<usize> = parts.iter().map(|p| p.0.k).collect();
    if ks != (0..n).collect::<Vec<_>>() {
        return Err(EngineError::Merge(format!(
            "need shards 0..{n} exactly once, got {ks:?}"
        )));
    }
    let total: usize = first_md
        .get(keys::RUNS_TOTAL)
        .and_then(|t| t.parse().ok())
        .unwrap_or(0);
    let mut md = first_md.clone();
    md.remove(keys::SHARD);
    let schema =
        row::schema().with_metadata(md.into_iter().collect::<std::collections::HashMap<_, _>>());

    // Stream every batch in shard order; row p must belong to run p / V (variants in order).
    let sweep = Sweep::parse(
        first_md
            .get(keys::SWEEP_TEXT)
            .map(|s| s.as_str())
            .unwrap_or(""),
        first_path,
    )?;
    let v = sweep.variants.len() as u64;
    let mut position = 0u64;
    let mut error: Option<String> = None;
    let mut readers = Vec::new();
    for (_, path, _) in &parts {
        readers.push((path.clone(), store::open_file(path)?));
    }
    let checked = readers
        .into_iter()
        .flat_map(|(path, reader)| {
            reader.map(move |b| {
                b.map_err(|source| OutputError::Arrow {
                    path: path.clone(),
                    source,
                })
            })
        })
        .map(|b| {
            let b = b?;
            let runs = b
                .column_by_name("run")
                .and_then(|c| {
                    c.as_any()
                        .downcast_ref::<arrow_array::UInt64Array>()
                        .cloned()
                })
                .ok_or_else(|| OutputError::Arrow {
                    path: out.to_path_buf(),
                    source: arrow_schema::ArrowError::SchemaError("no UInt64 column `run`".into()),
                })?;
            for r in runs.values().iter().copied() {
                if r != position / v && error.is_none() {
                    error = Some(format!(
                        "row {position} is run {r}, expected run {}: a run is missing or repeated",
                        position / v
                    ));
                }
                position += 1;
            }
            Ok(b)
        });
    let tmp = PathBuf::from(format!("{}.merging", out.display()));
    let res = store::write_final(&tmp, &schema, checked, Format::Arrow);
    let check = match (&res, &error) {
        (Err(e), _) => Err(EngineError::Merge(e.to_string())),
        (Ok(()), Some(e)) => Err(EngineError::Merge(e.clone())),
        (Ok(()), None) if position != total as u64 * v => Err(EngineError::Merge(format!(
            "the shards hold {position} rows, the sweep has {total} runs x {v} variants"
        ))),
        _ => Ok(()),
    };
    match check {
        Ok(()) => std::fs::rename(&tmp, out).map_err(|source| {
            EngineError::Output(OutputError::Io {
                path: out.to_path_buf(),
                source,
            })
        }),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}
