//! Execution of a sweep: a rayon pool of `threads` workers, runs processed in fixed chunks of
//! [`runs_per_batch`] runs (one record batch each, rows in run order), each batch appended to
//! the partial stream as soon as it is complete (lane groups are filled across two chunks,
//! [`Carry`], so a chunk is written when the next one is simulated). Memory is two chunks of
//! rows, whatever the number of runs. The chunking depends only on the sweep, so every thread count, every
//! resume point writes the same batches: the same bytes. A shard is a range of runs
//! ([`shard_runs`]); its batches are the unsharded batches cut at its ends ([`pieces`]), and
//! [`merge`] joins the cut ones again.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, TryLockError};

use arrow_array::RecordBatch;
use arrow_schema::Schema;
use rayon::prelude::*;

pub use super::estimate::{Estimate, LimitError, ResourceLimits, estimate};
use super::run::{self as per_run, Workspaces};
use super::stopping::{self as stopping, StopRecord, Tallies};
use crate::error::{InputError, OutputError};
use crate::sim::StopFlag;
use crate::store::lock::{LockError, OutputLock};
use crate::store::row::{self, Row};
use crate::store::{self, Format, Partial, keys};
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
    /// Set to stop: the runs in flight stop within a few thousand steps and their batch is
    /// not written (Ctrl-C, SIGTERM).
    pub stop: Option<Arc<AtomicBool>>,
    /// Resume a partial file written by another build (version or commit).
    pub allow_other_build: bool,
    /// Refuse to start above these.
    pub limits: ResourceLimits,
    /// Check everything (sweep, shard, limits, output path) and stop before simulating.
    pub dry_run: bool,
}

impl Options {
    /// Options for writing `out` with every default: all cores, no shard, Arrow, no
    /// overwrite, no resume, no progress display.
    pub fn new(out: PathBuf, command: impl Into<String>) -> Self {
        Self {
            threads: None,
            shard: None,
            out,
            format: Format::Arrow,
            force: false,
            resume: false,
            progress: false,
            command: command.into(),
            stop: None,
            allow_other_build: false,
            limits: ResourceLimits::default(),
            dry_run: false,
        }
    }
}

fn interrupted(partial: &Option<PathBuf>, done: &usize, total: &usize) -> String {
    match partial {
        Some(p) => format!(
            "interrupted: {done} of {total} runs are complete and kept in {} (the runs in flight were dropped); continue with --resume",
            p.display()
        ),
        None => format!(
            "interrupted before the first batch of {total} runs was complete: nothing was kept"
        ),
    }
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
    #[error("{path}: is a folder; --out takes a file name")]
    NotAFile { path: PathBuf },
    #[error(
        "{path}: is a symbolic link; the files written beside an output are never reached through one (its target would be overwritten): remove it"
    )]
    Symlink { path: PathBuf },
    #[error(
        "{path}: a partial results file exists; pass --resume to continue it or --force to start again"
    )]
    PartialExists { path: PathBuf },
    #[error("{path}: cannot resume: {reason}")]
    ResumeMismatch { path: PathBuf, reason: String },
    #[error(
        "{path}: written by build {theirs}, this is build {ours}; rows of two builds would be mixed in one file. Pass --allow-other-build to resume it anyway, or --force to start again"
    )]
    OtherBuild {
        path: PathBuf,
        theirs: String,
        ours: String,
    },
    #[error(
        "{path}: another process is writing this output ({holder}); wait for it, or stop it first"
    )]
    Locked { path: PathBuf, holder: String },
    #[error("{}", interrupted(partial, done, total))]
    Interrupted {
        /// The partial file, when it holds complete batches.
        partial: Option<PathBuf>,
        done: usize,
        total: usize,
    },
    #[error("--shard {k}/{n}: the sweep has {runs} runs, so at most {runs} shards")]
    Shards { k: usize, n: usize, runs: usize },
    #[error(transparent)]
    Limit(#[from] LimitError),
    #[error("cannot merge: {0}")]
    Merge(String),
    #[error("cannot replay: {0}")]
    Replay(String),
    #[error("cannot convert: {0}")]
    Convert(String),
    #[error("cannot start {threads} worker threads: {message}")]
    Pool { threads: usize, message: String },
}

impl From<LockError> for EngineError {
    fn from(e: LockError) -> Self {
        match e {
            LockError::Held { path, holder } => EngineError::Locked { path, holder },
            LockError::Io(e) => EngineError::Output(e),
        }
    }
}

/// `w` as one word of a POSIX shell command: as it is when it holds only letters, digits and
/// `_-./,:=@%+`; otherwise in single quotes (a label `tanh_bl[phi=0.001]` is a glob in zsh).
pub fn shell_word(w: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "_-./,:=@%+".contains(c);
    if !w.is_empty() && w.chars().all(plain) {
        w.to_string()
    } else {
        format!("'{}'", w.replace('\'', "'\\''"))
    }
}

/// What a finished `run` did.
#[derive(Debug, Clone)]
pub struct Summary {
    pub out: PathBuf,
    pub runs: usize,
    pub rows: usize,
    /// The rows with no simulated result, by outcome.
    pub failed: Failed,
    pub resumed_runs: usize,
    pub seconds: f64,
    /// The cost estimate, as printed.
    pub estimate: String,
    /// An interrupt came after the last run had finished: the file was completed anyway.
    pub interrupt_ignored: bool,
    /// The partial file came from another build (`--allow-other-build`): its build.
    pub other_build: Option<String>,
    /// A sweep with `[stopping]`: where and why it stopped (recorded in the file).
    pub stop: Option<StopRecord>,
}

/// The rows of a results file that hold no simulated result, by outcome.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Failed {
    pub invalid_scenario: usize,
    pub non_finite: usize,
    pub panicked: usize,
}

impl Failed {
    pub fn total(&self) -> usize {
        self.invalid_scenario + self.non_finite + self.panicked
    }

    /// Counts the failed rows of a batch of results (its `outcome` column).
    pub fn count(&mut self, b: &RecordBatch) -> Result<(), String> {
        let col = b
            .column_by_name("outcome")
            .and_then(|c| c.as_any().downcast_ref::<arrow_array::StringArray>())
            .ok_or("no outcome column of strings")?;
        col.iter().for_each(|o| self.add(o));
        Ok(())
    }

    /// Counts one row's `outcome` if it is a failed one.
    pub fn add(&mut self, outcome: Option<&str>) {
        match outcome {
            Some("invalid_scenario") => self.invalid_scenario += 1,
            Some("non_finite") => self.non_finite += 1,
            Some("panicked") => self.panicked += 1,
            _ => {}
        }
    }

    /// `3 invalid_scenario, 1 panicked` (the outcomes that occur).
    pub fn describe(&self) -> String {
        [
            (self.invalid_scenario, "invalid_scenario"),
            (self.non_finite, "non_finite"),
            (self.panicked, "panicked"),
        ]
        .iter()
        .filter(|(c, _)| *c > 0)
        .map(|(c, name)| format!("{c} {name}"))
        .collect::<Vec<_>>()
        .join(", ")
    }
}

impl Summary {
    /// Whether the file holds rows and none of them has a simulated result (every row
    /// `invalid_scenario`, `non_finite` or `panicked`): `run` says so and exits 4.
    pub fn all_failed(&self) -> bool {
        self.rows > 0 && self.failed.total() == self.rows
    }

    /// What `consensus-mc run` prints when the sweep `s` has run with `opts`: the totals, and
    /// what the user should know (resumed from another build, an interrupt that came too
    /// late, where `[stopping]` stopped) and, with progress on, the next command to run.
    pub fn messages(&self, s: &Sweep, opts: &Options) -> Vec<String> {
        let variants = s.variants.len();
        if opts.dry_run {
            return vec![format!(
                "{}: would write {} runs x {variants} variants ({})",
                self.out.display(),
                self.runs,
                self.estimate
            )];
        }
        let mut m = Vec::new();
        if let Some(b) = &self.other_build {
            m.push(format!(
                "note: the first {} runs come from build {b}, the rest from build {} (recorded in the file)",
                self.resumed_runs,
                this_build()
            ));
        }
        if self.interrupt_ignored {
            m.push(
                "the interrupt came after the last run had finished: the sweep is complete".into(),
            );
        }
        if let Some(st) = &self.stop {
            m.push(stopping::describe(st));
        }
        if self.failed.total() > 0 {
            m.push(format!(
                "{}: {} of {} rows have no simulated result ({}){}",
                if self.all_failed() {
                    "error"
                } else {
                    "warning"
                },
                self.failed.total(),
                self.rows,
                self.failed.describe(),
                if self.failed.invalid_scenario + self.failed.panicked > 0 {
                    "; the `message` column says why"
                } else {
                    ""
                }
            ));
        }
        m.push(format!(
            "{}: {} runs x {variants} variants = {} rows in {:.1} s{}",
            self.out.display(),
            self.runs,
            self.rows,
            self.seconds,
            if self.resumed_runs > 0 {
                format!(" ({} runs taken from the partial file)", self.resumed_runs)
            } else {
                String::new()
            }
        ));
        if opts.progress {
            let o = self.out.display();
            m.push(if opts.shard.is_some() {
                format!(
                    "next: when every shard is done, `consensus-mc merge {}/*.{} --out FILE`",
                    self.out
                        .parent()
                        .map_or(".".into(), |p| p.display().to_string()),
                    opts.format.name()
                )
            } else {
                let stem = self
                    .out
                    .file_stem()
                    .map_or("results".into(), |x| x.to_string_lossy().to_string());
                let (o, stem) = (shell_word(&o.to_string()), shell_word(&stem));
                format!(
                    "next: `consensus-mc summarize {o}`, `consensus-mc compare {o} --baseline {}`, `consensus-mc report {o} --out results/studies/{stem}`",
                    shell_word(&s.variants[0].label)
                )
            });
        }
        m
    }
}

/// The worker threads when none are asked for: every core the process may use.
pub(crate) fn default_threads() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// A stop flag set by Ctrl-C (SIGINT, and SIGTERM with the `termination` feature of
/// `ctrlc`): the first interrupt asks the runs in flight to stop (their batch is not
/// written, the complete batches stay in the partial file); a second one exits at once with
/// code 130.
pub(crate) fn stop_on_ctrl_c() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let _ = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            crate::note!(
                "\nsecond interrupt: exiting now (the partial file keeps the complete batches; --resume continues it)"
            );
            std::process::exit(130);
        }
        crate::note!(
            "\ninterrupt: stopping the runs in flight (they are not written); press Ctrl-C again to exit at once"
        );
    });
    stop
}

/// Runs per record batch: `batch_rows` (default 1,024) rows, in whole runs
/// ([`Sweep::runs_per_batch`]).
pub fn runs_per_batch(s: &Sweep) -> usize {
    s.runs_per_batch()
}

/// The runs of shard `k` of `n`: `[k R / n, (k + 1) R / n)` of the sweep's `R` runs, so the
/// shards differ by at most one run; all runs without a shard. More shards than runs is an
/// error (a shard would have nothing to do).
pub fn shard_runs(s: &Sweep, shard: Option<Shard>) -> Result<Range<usize>, EngineError> {
    let total = s.total_runs();
    match shard {
        None => Ok(0..total),
        Some(Shard { k, n }) if n > total => Err(EngineError::Shards { k, n, runs: total }),
        Some(Shard { k, n }) => {
            // In u128: k R can exceed u64 for the largest sweeps.
            let cut = |k: usize| (k as u128 * total as u128 / n as u128) as usize;
            Ok(cut(k)..cut(k + 1))
        }
    }
}

/// The record batches of a range of runs: cut at the multiples of [`runs_per_batch`], so the
/// batches of shards concatenate into those of the unsharded run (a batch that straddles a
/// shard boundary is two pieces, joined again by `merge`). With `[stopping]` they are also cut
/// at its checkpoints (the multiples of `every`), so that a stop ends on a batch.
pub fn pieces(s: &Sweep, runs: Range<usize>) -> Vec<Range<usize>> {
    let b = runs_per_batch(s);
    let every = s.stopping.as_ref().map(|st| st.every);
    let mut out = Vec::new();
    let mut a = runs.start;
    while a < runs.end {
        let mut end = ((a / b + 1) * b).min(runs.end);
        if let Some(e) = every {
            end = end.min((a / e + 1) * e);
        }
        out.push(a..end);
        a = end;
    }
    out
}

/// The runs a batch holds, as its `run` column says.
fn runs_column(b: &RecordBatch) -> Result<&[u64], String> {
    b.column_by_name("run")
        .and_then(|c| c.as_any().downcast_ref::<arrow_array::UInt64Array>())
        .map(|a| &a.values()[..])
        .ok_or_else(|| "no UInt64 column `run`".to_string())
}

/// Checks that a batch holds exactly the rows of `runs` (each run's `v` variants, in order).
fn check_piece(b: &RecordBatch, runs: &Range<usize>, v: usize) -> Result<(), String> {
    let col = runs_column(b)?;
    let want = runs.len().checked_mul(v).ok_or("row count overflows")?;
    if col.len() != want {
        return Err(format!(
            "a batch of runs {}..{} holds {} rows, expected {want}",
            runs.start,
            runs.end,
            col.len()
        ));
    }
    for (p, &r) in col.iter().enumerate() {
        let expect = (runs.start + p / v) as u64;
        if r != expect {
            return Err(format!(
                "row {p} of the batch of runs {}..{} is run {r}, expected run {expect}",
                runs.start, runs.end
            ));
        }
    }
    Ok(())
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
    let build = crate::build_info::get();
    md.insert(keys::COMMIT.to_string(), build.commit.clone());
    md.insert(keys::DIRTY.to_string(), build.dirty_text().to_string());
    md.insert(keys::RUSTC.to_string(), build.rustc.clone());
    md.insert(keys::COMMAND.to_string(), command.to_string());
    if let Some(Shard { k, n }) = shard {
        md.insert(keys::SHARD.to_string(), format!("{k}/{n}"));
    }
    for (k, v) in &s.metadata {
        md.insert(k.clone(), v.clone());
    }
    row::schema(s.effects.is_some())
        .with_metadata(md.into_iter().collect::<std::collections::HashMap<_, _>>())
}

/// The partial file next to an output path.
pub fn partial_path(out: &Path) -> PathBuf {
    PathBuf::from(format!("{}.partial", out.display()))
}

/// Default output path: `results/<name>.arrow`, or `results/shards/<name>/shard-K-of-N.arrow`.
pub(crate) fn default_out(s: &Sweep, shard: Option<Shard>, format: Format) -> PathBuf {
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

/// The progress bar of `run`: runs, rows, agent-steps per second (from the estimate's mean
/// agent-steps per run), elapsed time and ETA, redrawn every second.
fn progress_bar(
    runs: u64,
    resumed: u64,
    variants: u64,
    est: &super::estimate::Estimate,
) -> indicatif::ProgressBar {
    let per_run = est.agent_steps_of(1);
    let pb = indicatif::ProgressBar::new(runs);
    pb.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} {pos}/{len} runs, {rows} rows [{elapsed_precise}] {steps} agent-steps/s, ETA {eta}",
        )
        .expect("valid template")
        .with_key(
            "rows",
            move |st: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = write!(w, "{}", st.pos() * variants);
            },
        )
        .with_key(
            "steps",
            move |st: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = write!(w, "{}", super::estimate::si(st.per_sec() * per_run));
            },
        ),
    );
    pb.set_position(resumed);
    pb.reset_eta();
    pb.enable_steady_tick(std::time::Duration::from_secs(1));
    pb
}

/// One [`Workspaces`] per worker thread of a pool, kept for a whole sweep: the scratch
/// buffers and the graph memo outlive the groups of runs (each group takes its worker's).
#[derive(Debug)]
pub struct WorkerSpaces(Vec<Mutex<Workspaces>>, StopFlag, Arc<AtomicU64>);

impl WorkerSpaces {
    /// Spaces for a pool of `threads` workers.
    pub fn new(threads: usize) -> Self {
        Self::with_stop(threads, StopFlag::default())
    }

    /// Spaces whose step loops stop when `stop` is raised.
    pub(crate) fn with_stop(threads: usize, stop: StopFlag) -> Self {
        Self(
            (0..threads.max(1))
                .map(|_| Mutex::new(Workspaces::with_stop(stop.clone())))
                .collect(),
            stop,
            Arc::new(AtomicU64::new(0)),
        )
    }

    /// Runs finished by these workers so far (counted per group of runs as it ends; for the
    /// progress display, which polls it: it changes no result).
    pub(crate) fn runs_done(&self) -> Arc<AtomicU64> {
        self.2.clone()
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
            Err(TryLockError::WouldBlock) => f(&mut Workspaces::with_stop(self.1.clone())),
        }
    }
}

/// Rows of a range of runs, computed in parallel, returned in run order.
///
/// Every run is prepared (drawn, its problems built), then each variant's runs are bucketed
/// into lane groups of up to [`crate::sim::lanes::LANES`] runs of the same size and law over
/// the whole range ([`per_run::lane_tasks`]; a range whose prepared problems would exceed
/// [`super::estimate::PREPARED_BYTES`] is taken in chunks that do not), and the groups are
/// simulated as tasks of their own, so lanes are as full as the range allows and a worker
/// that finishes early takes the next group. The results do not depend on the threads or the grouping (the lanes are
/// bit-for-bit the scalar loop).
pub fn rows_of_runs(s: &Sweep, runs: std::ops::Range<usize>, spaces: &WorkerSpaces) -> Vec<Row> {
    // Prepared problems are held in chunks of a bounded size (large graphs), each chunk
    // bucketed and simulated on its own; the rows do not depend on the chunks.
    let chunk = estimate(s).prepared_runs(rayon::current_num_threads());
    let mut rows = Vec::with_capacity(runs.len() * s.variants.len());
    let mut a = runs.start;
    while a < runs.end {
        let b = (a + chunk).min(runs.end);
        rows.extend(rows_of_chunk(s, a..b, spaces));
        a = b;
    }
    rows
}

/// The runs of the record batches not yet written, for [`Job::write`]: lane groups are filled
/// across batches. Each batch's runs are prepared and bucketed with those carried from the
/// batch before; a partial lane group of the new batch's runs alone waits for the next batch's
/// runs ([`per_run::lane_tasks_now`]), every other group is simulated, and each batch whose
/// runs are all simulated is handed back, in order. So a batch is written one batch later
/// than it would be alone, and the last batch of the range leaves nothing waiting. Batch by
/// batch, the main job's lanes (93 runs per batch, four graph sizes) did useful work in 82 %
/// of their agent-steps; filled across batches, 98 %. The grouping changes no byte (a lane is bit-for-bit its run alone).
/// A range whose two batches' prepared problems would exceed [`super::estimate::PREPARED_BYTES`]
/// is taken batch by batch with [`rows_of_runs`] instead.
struct Carry {
    carries: bool,
    /// Prepared runs of the batches not yet handed back, in run order.
    preps: Vec<per_run::Prepared>,
    /// Those batches' ranges of runs.
    pieces: std::collections::VecDeque<Range<usize>>,
    /// Rows simulated or rejected so far, for the progress counter.
    rows_done: AtomicU64,
}

impl Carry {
    fn new(s: &Sweep, threads: usize) -> Self {
        Self {
            carries: 2 * runs_per_batch(s) <= estimate(s).prepared_runs(threads),
            preps: Vec::new(),
            pieces: Default::default(),
            rows_done: AtomicU64::new(0),
        }
    }

    /// Takes the runs of `piece` (`last`: the range's last), and returns the batches that are
    /// complete now, each with its rows in run order. Call it inside the pool.
    fn round(
        &mut self,
        s: &Sweep,
        piece: Range<usize>,
        last: bool,
        spaces: &WorkerSpaces,
    ) -> Vec<(Range<usize>, Vec<Row>)> {
        if !self.carries {
            return vec![(piece.clone(), rows_of_runs(s, piece, spaces))];
        }
        let variants = s.variants.len().max(1) as u64;
        let wait_from = if last { usize::MAX } else { self.preps.len() };
        let fresh: Vec<per_run::Prepared> = piece
            .clone()
            .into_par_iter()
            .with_max_len(1)
            .map(|r| spaces.with_mine(|ws| per_run::prepare(s, r, &mut ws.graph)))
            .collect();
        // A rejected variant's row is complete already: it counts as done now.
        let rejected: u64 = fresh
            .iter()
            .map(|p| s.variants.len() as u64 - p.pending() as u64)
            .sum();
        count_rows(&self.rows_done, rejected, variants, spaces);
        self.preps.extend(fresh);
        self.pieces.push_back(piece);
        let tasks = per_run::lane_tasks_now(&self.preps, rayon::current_num_threads(), wait_from);
        let preps = &self.preps;
        let results: Vec<Vec<per_run::Simulated>> = tasks
            .par_iter()
            .with_max_len(1)
            .map(|t| {
                let res = spaces.with_mine(|ws| per_run::simulate_task(preps, t, ws));
                count_rows(&self.rows_done, t.runs.len() as u64, variants, spaces);
                res
            })
            .collect();
        per_run::record_results(&mut self.preps, &tasks, results);
        let mut out = Vec::new();
        while let Some(p) = self.pieces.front() {
            if self.preps[..p.len()].iter().any(|r| r.pending() > 0) {
                break;
            }
            let p = self.pieces.pop_front().expect("a front");
            let mut done: Vec<per_run::Prepared> = self.preps.drain(..p.len()).collect();
            out.push((p, per_run::take_rows(&mut done)));
        }
        out
    }
}

/// Adds `rows` to `done`, and the runs they complete to the workers' progress counter (a run
/// is `variants` rows).
fn count_rows(done: &AtomicU64, rows: u64, variants: u64, spaces: &WorkerSpaces) {
    let before = done.fetch_add(rows, Ordering::Relaxed);
    spaces.2.fetch_add(
        (before + rows) / variants - before / variants,
        Ordering::Relaxed,
    );
}

fn rows_of_chunk(s: &Sweep, runs: std::ops::Range<usize>, spaces: &WorkerSpaces) -> Vec<Row> {
    let mut preps: Vec<per_run::Prepared> = runs
        .into_par_iter()
        .with_max_len(1)
        .map(|r| spaces.with_mine(|ws| per_run::prepare(s, r, &mut ws.graph)))
        .collect();
    let tasks = per_run::lane_tasks(&preps, rayon::current_num_threads());
    // The progress counter counts whole runs: a run's share is one row per variant.
    let (variants, rows_done) = (s.variants.len().max(1) as u64, AtomicU64::new(0));
    let results: Vec<Vec<per_run::Simulated>> = tasks
        .par_iter()
        .with_max_len(1)
        .map(|t| {
            let res = spaces.with_mine(|ws| per_run::simulate_task(&preps, t, ws));
            count_rows(&rows_done, t.runs.len() as u64, variants, spaces);
            res
        })
        .collect();
    let rows = per_run::apply(&mut preps, &tasks, results);
    // Variants whose scenario was rejected were never simulated: count their runs at the end.
    let counted = rows_done.load(Ordering::Relaxed) / variants;
    let all = (rows.len() as u64) / variants;
    spaces
        .2
        .fetch_add(all.saturating_sub(counted), Ordering::Relaxed);
    rows
}

/// Refuses an output path that cannot be written before any work: a folder, or an existing
/// file without `--force`.
pub(crate) fn check_out(out: &Path, force: bool) -> Result<(), EngineError> {
    // The files written beside the output are never reached through a link: a link there
    // (in a shared folder, placed by anyone) would have its target overwritten.
    for ext in ["partial", "tmp", "lock"] {
        let side = PathBuf::from(format!("{}.{ext}", out.display()));
        if std::fs::symlink_metadata(&side).is_ok_and(|m| m.file_type().is_symlink()) {
            return Err(EngineError::Symlink { path: side });
        }
    }
    if out.is_dir() {
        return Err(EngineError::NotAFile {
            path: out.to_path_buf(),
        });
    }
    if out.exists() && !force {
        return Err(EngineError::Exists {
            path: out.to_path_buf(),
        });
    }
    Ok(())
}

/// The lines where two texts differ (`-` the first's, `+` the second's, with the line
/// number), at most 20 of them: what a resumed sweep's mismatch prints instead of both texts.
fn line_diff(a: &str, b: &str) -> String {
    let (la, lb): (Vec<&str>, Vec<&str>) = (a.lines().collect(), b.lines().collect());
    let mut out = Vec::new();
    for i in 0..la.len().max(lb.len()) {
        let (x, y) = (la.get(i), lb.get(i));
        if x != y {
            if let Some(x) = x {
                out.push(format!("  line {}: - {x}", i + 1));
            }
            if let Some(y) = y {
                out.push(format!("  line {}: + {y}", i + 1));
            }
        }
    }
    let more = out.len().saturating_sub(20);
    out.truncate(20);
    if more > 0 {
        out.push(format!("  ... and {more} more lines"));
    }
    out.join("\n")
}

/// The build that wrote a file, as `version commit`, `-dirty` after a dirty tree's commit
/// (as [`this_build`]).
fn build_of(md: &BTreeMap<String, String>) -> String {
    let dirty = if md.get(keys::DIRTY).is_some_and(|d| d == "true") {
        "-dirty"
    } else {
        ""
    };
    format!(
        "{} {}{dirty}",
        md.get(keys::VERSION).map_or("?", |s| s.as_str()),
        md.get(keys::COMMIT).map_or("?", |s| s.as_str())
    )
}

/// This build, as `version commit`, `-dirty` after a dirty tree's commit.
pub fn this_build() -> String {
    crate::build_info::get().describe()
}

/// How the run starts: a fresh partial file, or one continued from its complete batches.
struct Start {
    writer: Partial,
    /// Batches already in the partial file.
    done: usize,
    other_build: Option<String>,
    /// Those batches (for a sweep with `[stopping]`: its tallies are fed them again).
    batches: Vec<RecordBatch>,
}

fn open_partial(
    s: &Sweep,
    opts: &Options,
    schema: &Schema,
    pieces: &[Range<usize>],
) -> Result<Start, EngineError> {
    let partial = partial_path(&opts.out);
    let fresh = |schema: &Schema| -> Result<Start, EngineError> {
        Ok(Start {
            writer: Partial::create(&partial, schema)?,
            done: 0,
            other_build: None,
            batches: Vec::new(),
        })
    };
    let prefix = match std::fs::symlink_metadata(&partial) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return fresh(schema),
        Err(source) => {
            return Err(OutputError::Io {
                path: partial,
                source,
            }
            .into());
        }
        Ok(_) => store::inspect(&partial)?,
    };
    // A partial with no complete batch (killed before its first one) holds nothing to keep.
    let (theirs, batches) = match prefix {
        Some((theirs, batches)) if !batches.is_empty() => (theirs, batches),
        _ => return fresh(schema),
    };
    if opts.force {
        return fresh(schema);
    }
    if !opts.resume {
        return Err(EngineError::PartialExists { path: partial });
    }
    let theirs = store::metadata(theirs.as_ref());
    let ours = store::metadata(schema);
    for key in [keys::SWEEP_TEXT, keys::SEED, keys::SHARD, keys::RUNS_TOTAL] {
        if theirs.get(key) != ours.get(key) {
            let (t, o) = (
                theirs.get(key).map_or("none", |s| s.as_str()),
                ours.get(key).map_or("none", |s| s.as_str()),
            );
            return Err(EngineError::ResumeMismatch {
                path: partial,
                reason: if key == keys::SWEEP_TEXT {
                    format!(
                        "its sweep differs from this run's (- the partial file's line, + this sweep's):\n{}",
                        line_diff(t, o)
                    )
                } else {
                    format!("its {key} differs from this run's ({t} instead of {o})")
                },
            });
        }
    }
    let mut other_build = None;
    let mut schema = schema.clone();
    if [keys::VERSION, keys::COMMIT, keys::DIRTY]
        .iter()
        .any(|k| theirs.get(*k) != ours.get(*k))
    {
        if !opts.allow_other_build {
            return Err(EngineError::OtherBuild {
                path: partial,
                theirs: build_of(&theirs),
                ours: build_of(&ours),
            });
        }
        // The file says that its first rows come from another build.
        let mut md = schema.metadata().clone();
        md.insert(keys::RESUMED_FROM.to_string(), build_of(&theirs));
        schema = schema.with_metadata(md);
        other_build = Some(build_of(&theirs));
    }
    if batches.len() > pieces.len() {
        return Err(EngineError::ResumeMismatch {
            path: partial,
            reason: format!(
                "it holds {} batches, this run has {}",
                batches.len(),
                pieces.len()
            ),
        });
    }
    for (b, piece) in batches.iter().zip(pieces) {
        check_piece(b, piece, s.variants.len()).map_err(|reason| EngineError::ResumeMismatch {
            path: partial.clone(),
            reason,
        })?;
    }
    Ok(Start {
        writer: Partial::resume(&partial, &schema, &batches)?,
        done: batches.len(),
        other_build,
        batches,
    })
}

/// Runs the sweep (or one shard) into `opts.out`.
///
/// In order, before anything is simulated: the shard's runs, the cost estimate against
/// `opts.limits`, the output path, the output's lock (a second process on the same output
/// is refused), the worker pool, then the partial file (continued with `resume`). Every
/// batch is synced as it is written; before the final rename the file is checked to hold
/// exactly the rows of the runs, in order.
pub fn run(s: &Sweep, opts: &Options) -> Result<Summary, EngineError> {
    let start = std::time::Instant::now();
    let out = &opts.out;
    check_shardable(s, opts)?;
    let runs = shard_runs(s, opts.shard)?;
    let threads = opts.threads.unwrap_or_else(default_threads);
    let est = estimate(s);
    est.check(runs.len() as u64, threads, &opts.limits)?;
    let described = est.describe(runs.len() as u64, threads);
    check_out(out, opts.force)?;
    if opts.dry_run {
        return Ok(Summary {
            out: out.clone(),
            runs: runs.len(),
            rows: 0,
            failed: Failed::default(),
            resumed_runs: 0,
            seconds: 0.0,
            estimate: described,
            interrupt_ignored: false,
            other_build: None,
            stop: None,
        });
    }
    let _lock = OutputLock::acquire(out)?;
    // Checked again under the lock: a process that held it may have just finished.
    check_out(out, opts.force)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| EngineError::Pool {
            threads,
            message: e.to_string(),
        })?;
    if opts.progress {
        crate::note!("{}: {described}", out.display());
    }

    let schema = schema_for(s, opts.shard, &opts.command);
    let pieces = pieces(s, runs.clone());
    let v = s.variants.len();
    let Start {
        mut writer,
        done: done_pieces,
        other_build,
        batches: resumed,
    } = open_partial(s, opts, &schema, &pieces)?;
    let partial = writer.path().to_path_buf();
    let resumed_runs: usize = pieces[..done_pieces].iter().map(|p| p.len()).sum();
    let mut watch = StopWatch::new(s, &runs);
    watch.resume(&resumed, &pieces, &partial)?;
    drop(resumed);

    let job = Job {
        s,
        pool,
        spaces: WorkerSpaces::with_stop(threads, StopFlag::new(opts.stop.clone())),
        schema: Arc::new(schema),
        stop: opts.stop.clone(),
    };
    let progress = Progress::start(opts.progress, &job.spaces, &runs, resumed_runs, v, &est);
    let mut count = Count {
        done: resumed_runs,
        written: done_pieces,
    };
    let complete = job.write(
        &pieces[done_pieces..],
        &mut writer,
        &mut count,
        &progress,
        &mut watch,
    );
    let complete = match complete {
        Ok(c) => c,
        Err(e) => {
            progress.finish(None);
            drop(writer);
            if count.written == 0 {
                // Nothing worth keeping: a header-only partial would only block the next run.
                let _ = std::fs::remove_file(&partial);
            }
            return Err(e);
        }
    };
    progress.finish(Some(complete));
    let partial = writer.finish()?;
    if !complete {
        let kept = count.written > 0;
        if !kept {
            let _ = std::fs::remove_file(&partial);
        }
        return Err(EngineError::Interrupted {
            partial: kept.then_some(partial),
            done: count.done,
            total: runs.len(),
        });
    }
    let interrupt_ignored = job.stopped();

    // A stopped sweep keeps the batches up to its checkpoint; its record goes into the file.
    let (kept, stop, extra) = watch.finish(pieces.len());
    let pieces = &pieces[..kept];
    let runs = runs.start..pieces.last().map_or(runs.start, |p| p.end);
    let (rows, failed) = finalize_checked(s, opts, &partial, &extra, pieces, &runs)?;
    Ok(Summary {
        out: out.clone(),
        runs: runs.len(),
        rows,
        failed,
        resumed_runs,
        seconds: start.elapsed().as_secs_f64(),
        estimate: described,
        interrupt_ignored,
        other_build,
        stop,
    })
}

/// A sweep with `[stopping]` runs whole: where it stops depends on every row before the
/// checkpoint, which no shard sees.
fn check_shardable(s: &Sweep, opts: &Options) -> Result<(), EngineError> {
    match (opts.shard, &s.stopping) {
        (Some(Shard { k, n }), Some(_)) => Err(EngineError::Input(InputError::Spec {
            path: s.path.clone(),
            key: "stopping".into(),
            line: None,
            reason: format!(
                "--shard {k}/{n}: a sweep with [stopping] cannot be sharded: where it stops depends on every row before the checkpoint, which no shard sees (docs/sweep.md, Stopping, says how to split such a study)"
            ),
        })),
        _ => Ok(()),
    }
}

/// What writing one `run`'s batches needs besides the partial file: the sweep, the pool and
/// its workers' spaces, the schema, and the stop flag (Ctrl-C).
struct Job<'a> {
    s: &'a Sweep,
    pool: rayon::ThreadPool,
    spaces: WorkerSpaces,
    schema: Arc<Schema>,
    stop: Option<Arc<AtomicBool>>,
}

/// The runs done and the batches written so far, those of a resumed file included.
struct Count {
    done: usize,
    written: usize,
}

impl Job<'_> {
    fn stopped(&self) -> bool {
        self.stop.as_ref().is_some_and(|f| f.load(Ordering::SeqCst))
    }

    /// Simulates the runs of `todo` piece by piece and appends each piece's batch to
    /// `writer` as soon as it is complete (lane groups filled across pieces: [`Carry`]),
    /// until the last piece or `watch`'s stopping point. `Ok(false)`: the stop flag came
    /// first; a run stopped midway has incomplete metrics, so its batch is not written, nor
    /// any batch after it.
    fn write(
        &self,
        todo: &[Range<usize>],
        writer: &mut Partial,
        count: &mut Count,
        progress: &Progress,
        watch: &mut StopWatch,
    ) -> Result<bool, EngineError> {
        if watch.at.is_some() {
            return Ok(true);
        }
        let mut carry = Carry::new(self.s, self.pool.current_num_threads());
        for (i, piece) in todo.iter().enumerate() {
            if self.stopped() {
                return Ok(false);
            }
            let last = i + 1 == todo.len();
            let done = self
                .pool
                .install(|| carry.round(self.s, piece.clone(), last, &self.spaces));
            if self.stopped() {
                return Ok(false);
            }
            for (piece, rows) in done {
                let batch = row::batch(&rows, self.schema.clone()).map_err(|source| {
                    OutputError::Arrow {
                        path: writer.path().to_path_buf(),
                        source,
                    }
                })?;
                writer.write(&batch)?;
                count.done += piece.len();
                count.written += 1;
                progress.set(count.done);
                let stops = watch
                    .feed(&batch, &piece, count.written)
                    .map_err(|reason| OutputError::Incomplete {
                        path: writer.path().to_path_buf(),
                        reason,
                    })?;
                if stops {
                    return Ok(true);
                }
            }
        }
        Ok(true)
    }
}

/// The progress of one `run` on a terminal: the bar, and a thread that polls the workers'
/// run counter (per group of runs, not per batch) and redraws at least every second. It
/// reads only a counter, so it cannot change a byte. Off the terminal, nothing.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    end: Arc<AtomicBool>,
    poller: Option<std::thread::JoinHandle<()>>,
}

impl Progress {
    fn start(
        show: bool,
        spaces: &WorkerSpaces,
        runs: &Range<usize>,
        resumed: usize,
        variants: usize,
        est: &Estimate,
    ) -> Self {
        let bar = (show && std::io::stderr().is_terminal())
            .then(|| progress_bar(runs.len() as u64, resumed as u64, variants as u64, est));
        let end = Arc::new(AtomicBool::new(false));
        let poller = bar.as_ref().map(|pb| {
            let (pb, counter, end) = (pb.clone(), spaces.runs_done(), end.clone());
            let base = resumed as u64;
            std::thread::spawn(move || {
                while !end.load(Ordering::Relaxed) {
                    pb.set_position(base + counter.load(Ordering::Relaxed));
                    std::thread::sleep(std::time::Duration::from_millis(200));
                }
            })
        });
        Self { bar, end, poller }
    }

    fn set(&self, done: usize) {
        if let Some(b) = &self.bar {
            b.set_position(done as u64);
        }
    }

    /// Stops the poller; `Some(true)` (every run written) clears the bar, `Some(false)` (an
    /// interrupt) leaves it standing, `None` (an error) leaves it as it is.
    fn finish(mut self, complete: Option<bool>) {
        self.end.store(true, Ordering::Relaxed);
        if let Some(p) = self.poller.take() {
            let _ = p.join();
        }
        match (&self.bar, complete) {
            (Some(b), Some(true)) => b.finish_and_clear(),
            (Some(b), Some(false)) => b.abandon(),
            _ => {}
        }
    }
}

/// `[stopping]` in one `run`: the tallies of the rows so far (batch by batch, in run order)
/// and the checkpoint where every target was met or the cap reached (the number of batches
/// up to it, and its check). It does nothing for a sweep without `[stopping]`.
struct StopWatch<'a> {
    s: &'a Sweep,
    /// The last run of this run's range.
    end: usize,
    tallies: Option<Tallies>,
    at: Option<(usize, stopping::StopCheck)>,
}

impl<'a> StopWatch<'a> {
    fn new(s: &'a Sweep, runs: &Range<usize>) -> Self {
        Self {
            s,
            end: runs.end,
            tallies: s.stopping.as_ref().map(|_| Tallies::new(s)),
            at: None,
        }
    }

    /// Adds batch number `batches` (1-based), the rows of `piece`. True when the sweep stops
    /// there: a checkpoint where every target is met, or the last run.
    fn feed(
        &mut self,
        b: &RecordBatch,
        piece: &Range<usize>,
        batches: usize,
    ) -> Result<bool, String> {
        let (Some(st), Some(t)) = (&self.s.stopping, self.tallies.as_mut()) else {
            return Ok(false);
        };
        t.add(b, piece.len())?;
        if !stopping::is_checkpoint(st, piece.end) {
            return Ok(false);
        }
        let c = t.check(st, self.s.horizon);
        let stops = c.met || piece.end == self.end;
        if stops {
            self.at = Some((batches, c));
        }
        Ok(stops)
    }

    /// Feeds the batches of a resumed partial file; one that holds runs past its stopping
    /// point is an error.
    fn resume(
        &mut self,
        resumed: &[RecordBatch],
        pieces: &[Range<usize>],
        partial: &Path,
    ) -> Result<(), EngineError> {
        let mismatch = |reason: String| EngineError::ResumeMismatch {
            path: partial.to_path_buf(),
            reason,
        };
        for (i, (b, piece)) in resumed.iter().zip(pieces).enumerate() {
            if self.feed(b, piece, i + 1).map_err(mismatch)? {
                if let Some((k, c)) = &self.at
                    && *k < resumed.len()
                {
                    return Err(mismatch(format!(
                        "it holds runs past its stopping point (every target was met at run {}); start again with --force",
                        c.runs
                    )));
                }
                break;
            }
        }
        Ok(())
    }

    /// The number of the `all` batches to keep, the stop record, and the metadata it adds to
    /// the final file.
    fn finish(self, all: usize) -> (usize, Option<StopRecord>, BTreeMap<String, String>) {
        let mut extra = BTreeMap::new();
        let kept = self.at.as_ref().map_or(all, |(k, _)| *k);
        let stop = match (&self.s.stopping, self.at) {
            (Some(st), Some((_, c))) => {
                let record = StopRecord {
                    reason: if c.met { "targets_met" } else { "max_runs" },
                    runs: c.runs,
                    every: st.every,
                    max_runs: st.max_runs,
                    variants: c.variants,
                };
                extra.insert(
                    crate::store::keys::STOP_REASON.to_string(),
                    record.reason.to_string(),
                );
                extra.insert(crate::store::keys::STOPPING.to_string(), record.json());
                extra.insert(keys::RUNS_TOTAL.to_string(), record.runs.to_string());
                Some(record)
            }
            _ => None,
        };
        (kept, stop, extra)
    }
}

/// Turns the partial file into the final one (`store::finalize`) after the row check:
/// exactly the rows of `runs`, each run's variants, in order, batch by batch as `pieces`
/// cut them. The rows written.
fn finalize_checked(
    s: &Sweep,
    opts: &Options,
    partial: &Path,
    extra: &BTreeMap<String, String>,
    pieces: &[Range<usize>],
    runs: &Range<usize>,
) -> Result<(usize, Failed), EngineError> {
    let v = s.variants.len();
    let expect = runs.len().checked_mul(v).ok_or_else(|| {
        EngineError::Input(InputError::Spec {
            path: s.path.clone(),
            key: "runs".into(),
            line: None,
            reason: "the number of rows overflows".into(),
        })
    })?;
    let position = std::cell::Cell::new(0usize);
    let mut failed = Failed::default();
    let mut next_piece = pieces.iter();
    store::finalize(
        partial,
        &opts.out,
        opts.format,
        extra,
        |b| {
            let piece = next_piece
                .next()
                .ok_or_else(|| format!("more batches than the {} of this run", pieces.len()))?;
            check_piece(b, piece, v)?;
            failed.count(b)?;
            position.set(position.get() + b.num_rows());
            Ok(())
        },
        || {
            let position = position.get();
            if position == expect {
                Ok(())
            } else {
                Err(format!(
                    "holds {position} rows, the run has {} runs x {v} variants = {expect}; another process may have written it: start again with --force",
                    runs.len()
                ))
            }
        },
    )?;
    Ok((position.get(), failed))
}

/// Merges shard files into one file identical to an unsharded run: same sweep, seed,
/// version and commit; shards `0..N` each exactly once; runs contiguous, none missing or
/// repeated; the shards' batches joined again into the unsharded run's batches.
pub fn merge(shards: &[PathBuf], out: &Path, force: bool) -> Result<(), EngineError> {
    // `--force` may replace an output, never one of the inputs being read.
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    };
    if let Some(p) = shards.iter().find(|p| same(p, out)) {
        return Err(EngineError::Merge(format!(
            "--out {} is one of the shards being merged: write the merged file elsewhere",
            p.display()
        )));
    }
    check_out(out, force)?;
    let parts = shard_parts(shards)?;
    let (_, first_path, first_md) = &parts[0];
    let mut md = first_md.clone();
    md.remove(keys::SHARD);
    let sweep = Sweep::parse(
        first_md
            .get(keys::SWEEP_TEXT)
            .map(|s| s.as_str())
            .unwrap_or(""),
        first_path,
    )?;
    let schema = row::schema(sweep.effects.is_some())
        .with_metadata(md.into_iter().collect::<std::collections::HashMap<_, _>>());
    let v = sweep.variants.len();
    let all = pieces(&sweep, 0..sweep.total_runs());
    let _lock = OutputLock::acquire(out)?;
    check_out(out, force)?;

    // Stream every batch in shard order, re-cut into the unsharded batches (a batch cut at
    // a shard boundary is joined again; Parquet shards are read in batches of their own);
    // each batch must hold exactly the rows of its runs.
    let mut readers = Vec::new();
    for (_, path, _) in &parts {
        readers.push(store::open_file(path)?);
    }
    // The merged file is written in the shards' container, which must be one: batches read
    // back from Parquet are laid out differently from Arrow IPC's, so a mixed merge would
    // hold the same table in other bytes than the unsharded run.
    let format = readers[0].format;
    if let Some(((_, path, _), r)) = parts.iter().zip(&readers).find(|(_, r)| r.format != format) {
        return Err(EngineError::Merge(format!(
            "{} is {}, {} is {}: shards of one container only (convert the odd one first: `consensus-mc convert`)",
            path.display(),
            r.format.name(),
            parts[0].1.display(),
            format.name()
        )));
    }
    let schema_ref = Arc::new(schema.clone());
    let sizes = all.iter().map(|r| r.len() * v).collect();
    let batches = readers.into_iter().flat_map(|r| r.batches());
    let mut next = all.iter();
    let iter = store::rechunk(schema_ref, batches, sizes, out).map(move |b| {
        let b = b?;
        let runs = next.next().expect("one piece per batch");
        check_piece(&b, runs, v).map_err(|r| OutputError::Incomplete {
            path: out.to_path_buf(),
            reason: format!("{r}: a run is missing or repeated"),
        })?;
        Ok(b)
    });
    store::write_final(out, &schema, iter, format).map_err(|e| match e {
        OutputError::Incomplete { reason, .. } => EngineError::Merge(reason),
        e => EngineError::Output(e),
    })
}

/// One shard file of a merge: which shard it is, its path and its metadata.
type Part = (Shard, PathBuf, BTreeMap<String, String>);

/// The shard files' metadata in shard order, checked: shards `0..N` of one `N`, each exactly
/// once, of the same sweep text, seed, version, commit, command and resume origin.
fn shard_parts(shards: &[PathBuf]) -> Result<Vec<Part>, EngineError> {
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
            keys::DIRTY,
            keys::COMMAND,
            keys::RESUMED_FROM,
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
    Ok(parts)
}
