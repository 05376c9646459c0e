//! The `consensus-mc` command: argument parsing, one small function per subcommand calling
//! the library, and one place (`exit_code`) mapping typed errors to the exit-code table.
//! The binary (`cli/src/main.rs`) is [`main`] called with the build's identity, which only
//! the binary knows at build time ([`crate::build_info`]):
//!
//! | code | meaning |
//! |---|---|
//! | 0 | success (also: stdout closed early, e.g. `| head`) |
//! | 1 | a check failed (a condition, a replay mismatch, a regression check) |
//! | 2 | bad input: a file, key, field or argument that cannot be used; output refused |
//! | 3 | an I/O or environment error (cannot write, disk full, no threads) |
//! | 4 | `run`, `tune`, `sensitivity`: the files are complete, but no row holds a simulated result (every one `invalid_scenario`, `non_finite` or `panicked`) |
//! | 130 | interrupted (Ctrl-C, SIGTERM) |

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use crate::build_info::{self, Build};
use crate::studies::{self, reproduce};
use crate::{analysis, conditions, error, mc, scenario, sim, sweep};
use anyhow::Context;
use clap::{Args, Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "consensus-mc",
    about = "Monte-Carlo engine for robust consensus controllers (Wang, Zuo & Wang, arXiv:2303.00505)",
    after_help = "Exit codes: 0 ok, 1 a check failed, 2 bad input, 3 I/O or environment error, 4 a sweep whose every row failed (invalid, non-finite or panicked), 130 interrupted."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Print tables whole, however wide (by default a table wider than 100 columns is cut
    /// into several under each other, each with the row's label, and legends are wrapped).
    #[arg(long, global = true)]
    wide: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate one scenario file and print its metrics.
    Simulate(SimulateArgs),
    /// Print the theorem's conditions, the fixed-time bound and the sampled-data allowance.
    /// Exit 0 if every condition holds, 1 if one fails, 2 for bad input.
    Conditions(ConditionsArgs),
    /// Run a sweep file: every (run, variant) as one row of an Arrow IPC file.
    Run(RunArgs),
    /// Merge shard files into one file identical to an unsharded run.
    Merge(MergeArgs),
    /// Check a sweep file and print its runs, rows, agent-steps, memory and time estimate and
    /// its first scenario, without running it.
    Validate(ValidateArgs),
    /// Print the concrete scenario JSON of one run of a sweep (for `simulate`).
    Scenario(ScenarioArgs),
    /// Re-simulate one run of a results file from its embedded sweep and compare the metrics.
    Replay(ReplayArgs),
    /// Quantile bands over time of the disagreement D(t), max |v_i| and max |u_i| over one
    /// variant's runs of a results file, re-simulated from its embedded sweep: a CSV, a figure
    /// (SVG and PNG) and a short table.
    Ensemble(EnsembleArgs),
    /// Statistics per group (default: per variant) of a results file.
    Summarize(SummarizeArgs),
    /// Every variant against a baseline, paired by run index.
    Compare(CompareArgs),
    /// Consensus time regressed on graph covariates with censoring as censoring: a Cox model
    /// (Efron ties, Wald intervals) and bootstrap intervals of Spearman's and the partial
    /// Spearman correlation (docs/commands.md).
    Regress(RegressArgs),
    /// Check a results file against a reference summary (exit 1 if anything got worse).
    Check(CheckArgs),
    /// Search a scenario's free parameters for a counterexample to the theorem that covers
    /// it (docs/falsify.md); exit 1 if one is found.
    Falsify(FalsifyArgs),
    /// Recompute a study's claims (every number its report quotes) from its results files
    /// (docs/claims.md); exit 1 if one does not hold or is not quoted as recomputed.
    Claims(ClaimsArgs),
    /// Write a Markdown report with SVG figures of a results file into a folder.
    Report(ReportArgs),
    /// Write the robustness study's report (docs/effects.md): one results file per effect,
    /// each with that effect's level as its only grid axis.
    Robustness(RobustnessArgs),
    /// Convert a results file between Arrow IPC and Parquet (same rows, columns and metadata).
    Convert(ConvertArgs),
    /// Print the results schema (one row per run and variant) as Markdown.
    Schema,
    /// Print every law this program knows: its `kind`, whether it is the paper's, a baseline
    /// (docs/laws.md) or registered by a program built on the library (docs/extending.md),
    /// its default gains and the measurements it uses; then every plant.
    Laws,
    /// Tune every law's gains per arm on a tuning set of its own ([tuning] of the sweep), then
    /// evaluate the chosen gains on held-out runs; optionally write the comparison report.
    Tune(TuneArgs),
    /// Variance-based sensitivity ([sensitivity] of the sweep): Sobol' first-order and total
    /// indices of the restricted consensus time and peak |v| to the named factors, with
    /// bootstrap intervals, from a Saltelli design run through the engine.
    Sensitivity(SensitivityArgs),
    /// Reproduce the paper's simulation study (7 manipulators, symmetric and asymmetric bounds).
    Reproduce(ReproduceArgs),
    /// Print a shell completion script: `consensus-mc completions bash > ~/.local/share/bash-completion/completions/consensus-mc`.
    Completions(CompletionsArgs),
}

#[derive(Args)]
struct SimulateArgs {
    /// Scenario file (JSON; docs/scenario.md, or `consensus-mc scenario` of a sweep's run).
    scenario: PathBuf,
    /// Print the metrics as JSON (non-finite numbers as "inf", "-inf", "nan").
    #[arg(long)]
    json: bool,
    /// Write the time series (t, agent, x, v, u, e, r, and each one's min/max over the samples
    /// between two kept ones) as an Arrow IPC file.
    #[arg(long)]
    trace: Option<PathBuf>,
    /// Largest number of time samples kept in the trace (decimated evenly).
    #[arg(long, default_value_t = 2000)]
    trace_samples: usize,
    #[command(flatten)]
    limits: LimitArgs,
}

#[derive(Args)]
struct ConditionsArgs {
    /// Scenario file (JSON).
    scenario: PathBuf,
    /// Print the conditions as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct RunArgs {
    /// Sweep file (TOML; docs/sweep.md).
    sweep: PathBuf,
    /// Output file (default results/<name>.arrow; shards: results/shards/<name>/shard-K-of-N.arrow).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads, 1 to 1024 (default: all cores). The output does not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
    threads: Option<u16>,
    /// Run only shard K of N (0 <= K < N); `merge` joins the shards.
    #[arg(long)]
    shard: Option<mc::engine::Shard>,
    /// Container of the final file.
    #[arg(long, value_enum, default_value_t = FormatArg::Arrow)]
    format: FormatArg,
    /// Overwrite an existing output (and discard a partial file).
    #[arg(long)]
    force: bool,
    /// Continue from the partial file of an interrupted run.
    #[arg(long)]
    resume: bool,
    /// No progress bar (and no estimate line).
    #[arg(long)]
    quiet: bool,
    /// Continue a partial file written by another build (version or commit).
    #[arg(long)]
    allow_other_build: bool,
    #[command(flatten)]
    limits: LimitArgs,
    /// Check the sweep, the shard, the limits and the output path, print the estimate, and
    /// stop before simulating anything.
    #[arg(long)]
    dry_run: bool,
}

/// Resource limits (the estimate is printed with the progress bar; docs/reliability.md).
#[derive(Args)]
struct LimitArgs {
    /// Largest estimated memory to start with, e.g. 8G (default), 512M, 64G.
    #[arg(long, value_parser = parse_bytes)]
    max_memory: Option<u64>,
    /// Largest estimated number of agent-steps to start with (default 1e12).
    #[arg(long, value_parser = parse_positive)]
    max_agent_steps: Option<f64>,
}

impl LimitArgs {
    fn limits(&self) -> mc::engine::ResourceLimits {
        let d = mc::engine::ResourceLimits::default();
        mc::engine::ResourceLimits {
            max_memory: self.max_memory.unwrap_or(d.max_memory),
            max_agent_steps: self.max_agent_steps.unwrap_or(d.max_agent_steps),
        }
    }
}

fn parse_bytes(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let (num, mult) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => {
            let m: u64 = match c.to_ascii_uppercase() {
                'K' => 1 << 10,
                'M' => 1 << 20,
                'G' => 1 << 30,
                'T' => 1 << 40,
                'B' => 1,
                _ => return Err(format!("`{s}`: a size is a number with K, M, G or T")),
            };
            (&t[..i], m)
        }
        _ => (t, 1),
    };
    let x: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: a size is a number with K, M, G or T, e.g. 16G"))?;
    let b = x * mult as f64;
    if b.is_finite() && b > 0.0 && b < u64::MAX as f64 {
        Ok(b as u64)
    } else {
        Err(format!("`{s}`: must be a positive size"))
    }
}

fn parse_positive(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(format!("`{s}`: must be a positive number, e.g. 1e13")),
    }
}

#[derive(Args)]
struct MergeArgs {
    /// Shard files of one sweep (`run --shard K/N`), in any order, Arrow or Parquet.
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// Merged output file (written in the shards' container).
    #[arg(long)]
    out: PathBuf,
    /// Overwrite an existing output.
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct ScenarioArgs {
    /// Sweep file (TOML).
    sweep: PathBuf,
    /// Run index, 0 to runs - 1 of the sweep.
    #[arg(long)]
    run: usize,
    /// Variant label (default: the first).
    #[arg(long)]
    variant: Option<String>,
}

#[derive(Args)]
struct ReplayArgs {
    /// Results file (Arrow IPC or Parquet) with its sweep embedded.
    file: PathBuf,
    /// Run index to re-simulate.
    #[arg(long)]
    run: usize,
    /// Compare (and trace) only this variant's row (default: every variant of the run).
    #[arg(long)]
    variant: Option<String>,
    /// Also write the run's time series as an Arrow IPC file: of --variant, else of every
    /// variant (told apart by the `variant` column).
    #[arg(long)]
    trace: Option<PathBuf>,
}

#[derive(Args)]
struct EnsembleArgs {
    /// Results file (Arrow IPC or Parquet) with its sweep embedded.
    file: PathBuf,
    /// The variant whose runs are summarised.
    #[arg(long)]
    variant: String,
    /// Only the runs A to B - 1 (`A..B`; default: every run of the variant in the file).
    #[arg(long, value_parser = parse_run_range)]
    runs: Option<std::ops::Range<usize>>,
    /// Largest number of time samples per run (the trace's decimation; each sample's max |v|
    /// and max |u| are taken over the steps it stands for).
    #[arg(long, default_value_t = 500)]
    samples: usize,
    /// Output folder: ensemble.csv, ensemble.svg, ensemble.png (default: beside FILE,
    /// `<stem>-ensemble-<variant>`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads, 1 to 1024 (default: all cores). The output does not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
    threads: Option<u16>,
    /// Overwrite the files in an existing, non-empty output folder.
    #[arg(long)]
    force: bool,
}

/// `A..B` (half-open, as Rust writes it). An empty range is refused by `ensemble` itself,
/// with the file named.
fn parse_run_range(s: &str) -> Result<std::ops::Range<usize>, String> {
    let bad = || format!("`{s}`: a range of runs is A..B, e.g. 0..20");
    let (a, b) = s.split_once("..").ok_or_else(bad)?;
    let a = a.trim().parse().map_err(|_| bad())?;
    let b = b.trim().parse().map_err(|_| bad())?;
    Ok(a..b)
}

#[derive(Args)]
struct SummarizeArgs {
    /// Results file (Arrow IPC or Parquet).
    file: PathBuf,
    /// Grouping columns, comma-separated (e.g. variant,graph_family).
    #[arg(long, value_delimiter = ',', default_value = "variant")]
    by: Vec<String>,
    /// Print the statistics as JSON.
    #[arg(long, conflicts_with = "csv")]
    json: bool,
    /// Print the statistics as CSV (one line per group).
    #[arg(long)]
    csv: bool,
}

#[derive(Args)]
struct FalsifyArgs {
    /// The falsification file (TOML: scenario, objective, seed, budget, [free] ranges).
    file: PathBuf,
    /// Output folder: falsify.json, worst.json (a scenario), README.md.
    #[arg(long)]
    out: PathBuf,
    /// Worker threads (default: all cores). The result does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
}

#[derive(Args)]
struct ClaimsArgs {
    /// The claims file (e.g. results/studies/comparison/claims.toml).
    file: PathBuf,
    /// The results folder (default: the claims file's `results`, relative to it).
    #[arg(long)]
    results: Option<PathBuf>,
    /// Recompute and print every value, but do not fail on a condition or a quote (the
    /// quick version of a study: its numbers are not the study's).
    #[arg(long)]
    resolve_only: bool,
    /// Also write the recomputed claims as Markdown here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// JSON instead of the table.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct CompareArgs {
    /// Results file (Arrow IPC or Parquet).
    file: PathBuf,
    /// Variant label every other variant is compared with (paired by run index).
    #[arg(long)]
    baseline: String,
    /// Print the comparison as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct RegressArgs {
    /// Results file (Arrow IPC or Parquet).
    file: PathBuf,
    /// The variant whose runs are fitted (default: the file's only variant).
    #[arg(long)]
    variant: Option<String>,
    /// Terms, comma-separated: `log(COLUMN)`, a numeric `COLUMN`, or a text or boolean column
    /// (one indicator per level beside the first); `mean_edge_weight` is derived.
    #[arg(long, value_delimiter = ',', default_value = analysis::regress::DEFAULT_COVARIATES)]
    covariates: Vec<String>,
    /// Keep the runs whose conditions do not hold (default: fitted runs are inside them).
    #[arg(long)]
    all_rows: bool,
    /// Fit only the runs whose column has one of these values: `COLUMN=V1|V2`
    /// (e.g. `graph_family=erdos_renyi|strongly_connected`).
    #[arg(long, value_parser = parse_only)]
    only: Option<(String, Vec<String>)>,
    /// The rank correlations' covariate and the one the partial correlation is given.
    #[arg(long, default_value = "algebraic_connectivity")]
    x: String,
    #[arg(long, default_value = "min_in_degree")]
    given: String,
    /// Column whose values are the strata of the per-stratum rank correlation of x with
    /// given (default: grid_point when the file has several).
    #[arg(long)]
    strata: Option<String>,
    /// Bootstrap resamples of the rank correlations' intervals.
    #[arg(long, default_value_t = 2000)]
    resamples: usize,
    /// Seed of the bootstrap (ChaCha8).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print the fit as JSON.
    #[arg(long)]
    json: bool,
}

fn parse_only(s: &str) -> Result<(String, Vec<String>), String> {
    analysis::regress::parse_only(s)
        .ok_or_else(|| format!("`{s}`: expected COLUMN=VALUE or COLUMN=V1|V2"))
}

impl RegressArgs {
    fn options(&self) -> analysis::regress::RegressOptions {
        analysis::regress::RegressOptions {
            variant: self.variant.clone(),
            covariates: self.covariates.clone(),
            all_rows: self.all_rows,
            only: self.only.clone(),
            x: self.x.clone(),
            given: self.given.clone(),
            strata: self.strata.clone(),
            resamples: self.resamples,
            seed: self.seed,
        }
    }
}

#[derive(Args)]
struct CheckArgs {
    /// Results file (Arrow IPC or Parquet).
    file: PathBuf,
    /// Reference summary (JSON, e.g. results/reference/ci.json) to check against or write.
    #[arg(long)]
    reference: PathBuf,
    /// Write the reference from this file instead of checking.
    #[arg(long)]
    write_reference: bool,
    /// With --write-reference: overwrite an existing reference.
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct ReportArgs {
    /// Results file (Arrow IPC or Parquet).
    file: PathBuf,
    /// Output folder (README.md and *.svg).
    #[arg(long)]
    out: PathBuf,
    /// Variant the others are compared with (default: the first).
    #[arg(long)]
    baseline: Option<String>,
    /// Overwrite the report in an existing, non-empty output folder.
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct RobustnessArgs {
    /// Results files, one per effect (Arrow IPC or Parquet), in the report's order.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Output folder (README.md).
    #[arg(long)]
    out: PathBuf,
    /// Overwrite the report in an existing, non-empty output folder.
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct ConvertArgs {
    /// Results file to convert (Arrow IPC or Parquet, recognised by its content).
    file: PathBuf,
    /// Container to write.
    #[arg(long, value_enum)]
    to: FormatArg,
    /// Output file (default: FILE with the extension .arrow or .parquet).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Overwrite an existing output.
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct TuneArgs {
    /// The sweep file with a [tuning] section (e.g. sweeps/comparison.toml).
    sweep: PathBuf,
    /// Results folder: tuning-ARM.arrow, ARM.arrow, tuning.json, tuning.md, timing.json
    /// (default results/<name>/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also write the comparison report (README.md, tuning.md, one folder per arm) here.
    #[arg(long)]
    report: Option<PathBuf>,
    /// The law the paired differences are taken against.
    #[arg(long, default_value = "tanh_sign")]
    baseline: String,
    /// Only write the report from the results folder of an earlier `tune` (needs --report).
    #[arg(long, requires = "report")]
    report_only: bool,
    /// Worker threads, 1 to 1024 (default: all cores). The results do not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
    threads: Option<u16>,
    /// Overwrite existing results files.
    #[arg(long)]
    force: bool,
    /// Continue an interrupted `tune`: the arms' complete files are kept (their sweeps
    /// checked), a partial file is continued, the rest is run.
    #[arg(long, conflicts_with = "force")]
    resume: bool,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
}

#[derive(Args)]
struct SensitivityArgs {
    /// The sweep file with a [sensitivity] section (e.g. sweeps/sensitivity.toml).
    sweep: PathBuf,
    /// Results folder: design.arrow (every run), sensitivity.json, sensitivity.md
    /// (default results/<name>-sensitivity/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads, 1 to 1024 (default: all cores). The results do not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
    threads: Option<u16>,
    /// Overwrite an existing design.arrow.
    #[arg(long)]
    force: bool,
    /// Keep a complete design.arrow of this very design (or continue its partial file) and
    /// compute the indices again.
    #[arg(long, conflicts_with = "force")]
    resume: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Print sensitivity.json to stdout instead of the Markdown tables.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct ReproduceArgs {
    /// Output folder (one subfolder per study scenario).
    #[arg(long, default_value = "results/paper")]
    out: PathBuf,
    /// Overwrite an existing, non-empty output folder.
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct ValidateArgs {
    /// Sweep file (TOML; docs/sweep.md).
    sweep: PathBuf,
    /// Describe only shard K of N (0 <= K < N).
    #[arg(long)]
    shard: Option<mc::engine::Shard>,
    /// Worker threads the memory and time estimates assume (default: all cores).
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
    threads: Option<u16>,
    /// Do not simulate the first run to estimate the time.
    #[arg(long)]
    no_time: bool,
    #[command(flatten)]
    limits: LimitArgs,
}

#[derive(Args)]
struct CompletionsArgs {
    /// Shell to write the completion script for (to stdout).
    #[arg(value_enum)]
    shell: clap_complete::Shell,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum FormatArg {
    Arrow,
    Parquet,
}

impl FormatArg {
    fn format(self) -> crate::store::Format {
        match self {
            FormatArg::Arrow => crate::store::Format::Arrow,
            FormatArg::Parquet => crate::store::Format::Parquet,
        }
    }
}

/// What a subcommand found, beyond success: a failed check exits 1.
enum Done {
    Ok,
    CheckFailed,
    /// A sweep ran and wrote its file, but no row holds a simulated result.
    AllFailed,
}

/// The `consensus-mc` command on this process's arguments, for the build `build` (its
/// identity written into every results file): what `cli/src/main.rs` calls.
pub fn main(build: Build) -> ExitCode {
    main_with(build, crate::extension::Registry::new())
}

/// The command line of a program built on the library, with its own laws
/// (`docs/extending.md`): every subcommand, and the registry's laws usable by name in every
/// scenario and sweep. The registry is installed before anything is read; a law that could
/// not be registered is an error (exit 2) naming it.
///
/// ```no_run
/// use consensus_mc::{build_info::Build, extension::Registry};
/// # #[derive(Default, serde::Serialize, serde::Deserialize)]
/// # struct MyLaw;
/// fn main() -> std::process::ExitCode {
///     consensus_mc::cli::main_with(Build::unknown(), Registry::new() /* .law::<MyLaw>() */)
/// }
/// ```
pub fn main_with(build: Build, registry: crate::extension::Registry) -> ExitCode {
    if let Err(e) = crate::extension::install(registry) {
        crate::note!("error: the registry of laws: {e}");
        return ExitCode::from(2);
    }
    // Once per process: clap keeps `&'static str`s.
    let version: &'static str = Box::leak(build.describe().into_boxed_str());
    build_info::set(build);
    let matches = <Cli as clap::CommandFactory>::command()
        .version(version)
        .get_matches();
    let cli = match <Cli as clap::FromArgMatches>::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    crate::analysis::text::set_width((!cli.wide).then_some(crate::analysis::text::DEFAULT_WIDTH));
    let result = match cli.command {
        Command::Simulate(a) => simulate(a),
        Command::Conditions(a) => conditions_cmd(a),
        Command::Run(a) => run(a),
        Command::Merge(a) => merge(a),
        Command::Scenario(a) => scenario_cmd(a),
        Command::Replay(a) => replay(a),
        Command::Ensemble(a) => ensemble(a),
        Command::Summarize(a) => summarize(a),
        Command::Compare(a) => compare(a),
        Command::Regress(a) => regress(a),
        Command::Check(a) => check(a),
        Command::Claims(a) => claims(a),
        Command::Falsify(a) => falsify(a),
        Command::Report(a) => report(a),
        Command::Robustness(a) => robustness(a),
        Command::Convert(a) => convert(a),
        Command::Schema => out(&crate::store::row::schema_markdown()).map(|()| Done::Ok),
        Command::Laws => out(&laws_text()).map(|()| Done::Ok),
        Command::Tune(a) => tune(a),
        Command::Sensitivity(a) => sensitivity(a),
        Command::Reproduce(a) => reproduce_cmd(a),
        Command::Validate(a) => validate(a),
        Command::Completions(a) => {
            let mut cmd = <Cli as clap::CommandFactory>::command();
            let mut buf = Vec::new();
            clap_complete::generate(a.shell, &mut cmd, "consensus-mc", &mut buf);
            out(&String::from_utf8_lossy(&buf)).map(|()| Done::Ok)
        }
    };
    match result {
        Ok(Done::Ok) => ExitCode::SUCCESS,
        Ok(Done::CheckFailed) => ExitCode::from(1),
        Ok(Done::AllFailed) => ExitCode::from(4),
        Err(e) => {
            crate::note!("error: {}", message(&e));
            ExitCode::from(exit_code(&e))
        }
    }
}

/// The exit code of an error: the first typed error of the chain decides (see the table at
/// the top of this file).
fn exit_code(e: &anyhow::Error) -> u8 {
    use error::{InputError, OutputError};
    use mc::engine::EngineError;
    const CHECK_FAILED: u8 = 1;
    const BAD_INPUT: u8 = 2;
    const ENVIRONMENT: u8 = 3;
    const INTERRUPTED: u8 = 130;
    for cause in e.chain() {
        if let Some(e) = cause.downcast_ref::<EngineError>() {
            return match e {
                EngineError::Interrupted { .. } => INTERRUPTED,
                EngineError::Output(_) | EngineError::Pool { .. } => ENVIRONMENT,
                EngineError::Input(_)
                | EngineError::Exists { .. }
                | EngineError::NotAFile { .. }
                | EngineError::Symlink { .. }
                | EngineError::PartialExists { .. }
                | EngineError::ResumeMismatch { .. }
                | EngineError::OtherBuild { .. }
                | EngineError::Locked { .. }
                | EngineError::Shards { .. }
                | EngineError::Limit(_)
                | EngineError::Merge(_)
                | EngineError::Replay(_)
                | EngineError::Convert(_) => BAD_INPUT,
            };
        }
        if let Some(e) = cause.downcast_ref::<studies::ensemble::EnsembleError>() {
            return match e {
                studies::ensemble::EnsembleError::Output(_) => ENVIRONMENT,
                studies::ensemble::EnsembleError::Engine(
                    EngineError::Output(_) | EngineError::Pool { .. },
                ) => ENVIRONMENT,
                _ => BAD_INPUT,
            };
        }
        if let Some(e) = cause.downcast_ref::<crate::store::table::TableError>() {
            return match e {
                crate::store::table::TableError::Output(_) => ENVIRONMENT,
                _ => BAD_INPUT,
            };
        }
        if let Some(e) = cause.downcast_ref::<analysis::report::ReportError>() {
            return match e {
                analysis::report::ReportError::Output(_) => ENVIRONMENT,
                analysis::report::ReportError::Table(crate::store::table::TableError::Output(
                    _,
                )) => ENVIRONMENT,
                _ => BAD_INPUT,
            };
        }
        if cause.is::<InputError>()
            || cause.is::<error::FieldError>()
            || cause.is::<mc::engine::LimitError>()
        {
            return BAD_INPUT;
        }
        if cause.is::<OutputError>() || cause.is::<std::io::Error>() {
            return ENVIRONMENT;
        }
    }
    let _ = CHECK_FAILED; // 1 is never an error: a failed check is `Done::CheckFailed`.
    BAD_INPUT
}

/// The error and its causes in one line, each OS message once (typed errors already quote
/// their source in their own message).
fn message(e: &anyhow::Error) -> String {
    let mut s = String::new();
    for cause in e.chain() {
        let c = cause.to_string();
        if !s.contains(&c) {
            if !s.is_empty() {
                s.push_str(": ");
            }
            s.push_str(&c);
        }
    }
    s
}

/// Set once stdout has been closed by its reader: nothing more is written to it.
static STDOUT_CLOSED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Writes to stdout. A closed pipe (`| head -1`) ends the output there and nothing else: the
/// command goes on, and its verdict and exit code are those it would have had.
fn out(text: &str) -> anyhow::Result<()> {
    use std::sync::atomic::Ordering;
    if STDOUT_CLOSED.load(Ordering::Relaxed) {
        return Ok(());
    }
    let mut stdout = std::io::stdout().lock();
    match stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush())
    {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {
            STDOUT_CLOSED.store(true, Ordering::Relaxed);
            Ok(())
        }
        r => Ok(r?),
    }
}

fn outln(text: &str) -> anyhow::Result<()> {
    out(&format!("{text}\n"))
}

/// JSON on stdout, non-finite numbers as "inf", "-inf", "nan" (`crate::json`).
fn json<T: serde::Serialize>(x: &T) -> anyhow::Result<()> {
    outln(&crate::json::to_string_pretty(x).context("to JSON")?)
}

fn simulate(a: SimulateArgs) -> anyhow::Result<Done> {
    let (sc, mut p) = scenario::load(&a.scenario)?;
    let trace_samples = a.trace.as_ref().map(|_| a.trace_samples);
    mc::estimate::estimate_scenario(&sc, trace_samples).check(1, 1, &a.limits.limits())?;
    sim::lyapunov::attach(&mut p, crate::graph::spectra::DEFAULT_SPECTRUM_LIMIT);
    let mut tr = a.trace.as_ref().map(|_| sim::Trace::new(a.trace_samples));
    let m = sim::simulate(&p, &mut sim::Workspace::new(), tr.as_mut());
    let bound = conditions::fixed_time(&p);
    if let (Some(path), Some(tr)) = (&a.trace, &tr) {
        crate::note!(
            "{}",
            crate::store::trace::write_scenario_trace(path, &a.scenario, &sc, tr, p.n())?
        );
    }
    if let Some(e) = &p.effects {
        crate::note!(
            "{}: implementation effects on ({}): no theorem covers this run (docs/effects.md)",
            a.scenario.display(),
            e.describe()
        );
    }
    if a.json {
        json(&Simulated {
            metrics: &m,
            fixed_time_bound: bound.bound,
            fixed_time_bound_worst: bound.bound_worst,
        })?
    } else {
        let opt = |x: Option<f64>| x.map_or_else(|| "none".into(), |v| format!("{v:.6}"));
        out(&format!(
            "{}{:<26} {} (worst case {})\n",
            sim::render(&m),
            "fixed_time_bound (s)",
            opt(bound.bound),
            opt(bound.bound_worst)
        ))?
    }
    Ok(Done::Ok)
}

/// What `simulate --json` prints: the run's metrics, then the fixed-time bound of its
/// scenario (from the conditions, `conditions::fixed_time`: a fact of the scenario, not of
/// the simulation).
#[derive(serde::Serialize)]
struct Simulated<'a> {
    #[serde(flatten)]
    metrics: &'a sim::RunMetrics,
    fixed_time_bound: Option<f64>,
    fixed_time_bound_worst: Option<f64>,
}

fn conditions_cmd(a: ConditionsArgs) -> anyhow::Result<Done> {
    let (_, p) = scenario::load(&a.scenario)?;
    let c = conditions::evaluate(&p);
    if a.json {
        json(&c)?;
    } else {
        out(&conditions::render(&c))?;
    }
    Ok(if c.all_hold() {
        Done::Ok
    } else {
        Done::CheckFailed
    })
}

fn run(a: RunArgs) -> anyhow::Result<Done> {
    let s = sweep::Sweep::load(&a.sweep)?;
    let format = a.format.format();
    let out = a
        .out
        .unwrap_or_else(|| mc::engine::default_out(&s, a.shard, format));
    let opts = mc::engine::Options {
        threads: a.threads.map(usize::from),
        shard: a.shard,
        format,
        force: a.force,
        resume: a.resume,
        progress: !a.quiet,
        stop: Some(mc::engine::stop_on_ctrl_c()),
        allow_other_build: a.allow_other_build,
        limits: a.limits.limits(),
        dry_run: a.dry_run,
        ..mc::engine::Options::new(out, format!("consensus-mc run {}", a.sweep.display()))
    };
    let started = std::time::SystemTime::now();
    let sum = mc::engine::run(&s, &opts)?;
    if !opts.dry_run {
        let threads = opts.threads.unwrap_or_else(mc::engine::default_threads);
        mc::provenance::write(&sum.out, started, Some(threads), Some(sum.rows))?;
    }
    for m in sum.messages(&s, &opts) {
        crate::note!("{m}");
    }
    Ok(if sum.all_failed() {
        Done::AllFailed
    } else {
        Done::Ok
    })
}

fn merge(a: MergeArgs) -> anyhow::Result<Done> {
    let started = std::time::SystemTime::now();
    mc::engine::merge(&a.shards, &a.out, a.force)?;
    mc::provenance::write(&a.out, started, None, None)?;
    crate::note!("{}: merged {} shards", a.out.display(), a.shards.len());
    Ok(Done::Ok)
}

fn scenario_cmd(a: ScenarioArgs) -> anyhow::Result<Done> {
    let s = sweep::Sweep::load(&a.sweep)?;
    json(
        &s.scenario_of(a.run, a.variant.as_deref())
            .map_err(anyhow::Error::msg)?,
    )?;
    Ok(Done::Ok)
}

fn replay(a: ReplayArgs) -> anyhow::Result<Done> {
    let mismatches = studies::replay::replay(&a.file, a.run, a.variant.as_deref())?;
    outln(&studies::replay::build_line(&a.file)?)?;
    if let Some(path) = &a.trace {
        crate::note!(
            "{}",
            studies::replay::write_trace(&a.file, a.run, a.variant.as_deref(), path)?
        );
    }
    out(&studies::replay::render(a.run, &mismatches))?;
    Ok(if mismatches.is_empty() {
        Done::Ok
    } else {
        Done::CheckFailed
    })
}

fn ensemble(a: EnsembleArgs) -> anyhow::Result<Done> {
    let dir = a.out.unwrap_or_else(|| {
        let label: String = a
            .variant
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || "_.-".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let stem = a
            .file
            .file_stem()
            .map_or("results".into(), |s| s.to_string_lossy());
        a.file.with_file_name(format!("{stem}-ensemble-{label}"))
    });
    check_out_dir(&dir, a.force)?;
    let opts = studies::ensemble::EnsembleOptions {
        variant: a.variant,
        runs: a.runs,
        samples: a.samples,
        threads: a.threads.map(usize::from),
    };
    let e = studies::ensemble::ensemble(&a.file, &opts)
        .map_err(studies::ensemble::EnsembleError::into_anyhow)?;
    let written = crate::studies::ensemble::figure::write_ensemble(&dir, &e)?;
    out(&e.render())?;
    for (run, why) in &e.skipped {
        crate::note!("warning: run {run} not simulated: {why}");
    }
    crate::note!(
        "{}",
        written
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(Done::Ok)
}

fn summarize(a: SummarizeArgs) -> anyhow::Result<Done> {
    let t = crate::store::table::Table::read(&a.file)?;
    let s = analysis::summary::summarize(&t, &a.by)?;
    if a.json {
        json(&s)?;
    } else if a.csv {
        out(&analysis::summary::csv(&s))?;
    } else {
        out(&analysis::summary::render(&s))?;
    }
    Ok(Done::Ok)
}

fn compare(a: CompareArgs) -> anyhow::Result<Done> {
    let t = crate::store::table::Table::read(&a.file)?;
    let c = analysis::compare::compare(&t, &a.baseline)?;
    if a.json {
        json(&c)?;
    } else {
        out(&analysis::compare::render(&c))?;
    }
    Ok(Done::Ok)
}

fn regress(a: RegressArgs) -> anyhow::Result<Done> {
    let t = crate::store::table::Table::read(&a.file)?;
    let r = analysis::regress::regress(&t, &a.options())?;
    if a.json {
        json(&r)?;
    } else {
        out(&analysis::regress::markdown(&r))?;
    }
    Ok(Done::Ok)
}

fn check(a: CheckArgs) -> anyhow::Result<Done> {
    let t = crate::store::table::Table::read(&a.file)?;
    if a.write_reference {
        if a.reference.exists() && !a.force {
            return Err(mc::engine::EngineError::Exists { path: a.reference }.into());
        }
        let r = analysis::check::reference_of(&t)?;
        let text = crate::json::to_string_pretty(&r)? + "\n";
        crate::io::write_text(&a.reference, &text)?;
        crate::note!(
            "{}: reference written from {}",
            a.reference.display(),
            a.file.display()
        );
        return Ok(Done::Ok);
    }
    let c = analysis::check::check(
        &t,
        &analysis::check::RegressionReference::load(&a.reference)?,
    )?;
    out(&analysis::check::render(&c))?;
    Ok(if c.passed() {
        Done::Ok
    } else {
        Done::CheckFailed
    })
}

fn falsify(a: FalsifyArgs) -> anyhow::Result<Done> {
    let r = studies::falsify::falsify(&a.file, &a.out, a.threads)?;
    crate::note!(
        "{}: {} candidates, {}",
        studies::falsify::describe(&a.out).display(),
        r.evaluations.len(),
        if r.counterexample {
            "a counterexample found"
        } else {
            "no counterexample found"
        }
    );
    Ok(if r.counterexample {
        Done::CheckFailed
    } else {
        Done::Ok
    })
}

fn claims(a: ClaimsArgs) -> anyhow::Result<Done> {
    let c = analysis::claims::check(&a.file, a.results.as_deref())?;
    let md = analysis::claims::render_markdown(&c);
    if let Some(o) = &a.out {
        crate::io::write_text(o, &md)?;
    }
    if a.json {
        json(&c)?;
    } else {
        out(&md)?;
    }
    Ok(if a.resolve_only || c.passed() {
        Done::Ok
    } else {
        Done::CheckFailed
    })
}

/// Refuses to write into an existing, non-empty folder without `--force` (as `run` and
/// `merge` refuse an existing file), and a path that is a file.
fn check_out_dir(out: &std::path::Path, force: bool) -> anyhow::Result<()> {
    if out.exists() && !out.is_dir() {
        anyhow::bail!(error::InputError::Results {
            path: out.to_path_buf(),
            reason: "is a file; --out takes a folder".into(),
        });
    }
    let non_empty = std::fs::read_dir(out).is_ok_and(|mut d| d.next().is_some());
    if non_empty && !force {
        return Err(mc::engine::EngineError::Exists {
            path: out.to_path_buf(),
        }
        .into());
    }
    Ok(())
}

fn validate(a: ValidateArgs) -> anyhow::Result<Done> {
    let s = match sweep::Sweep::load(&a.sweep) {
        Ok(s) => s,
        // A sweep searched by `tune` (ranges): its plan checked, its budget said.
        Err(e) => match studies::tune::plan(&a.sweep) {
            Ok(p) if p.search.is_some() => {
                out(&studies::tune::plan_summary(&p))?;
                return Ok(Done::Ok);
            }
            _ => return Err(e.into()),
        },
    };
    let threads = a
        .threads
        .map_or_else(mc::engine::default_threads, usize::from);
    let p = studies::plan::plan(&s, a.shard, threads, &a.limits.limits(), !a.no_time)?;
    out(&studies::plan::render(&s, &p))?;
    Ok(Done::Ok)
}

fn report(a: ReportArgs) -> anyhow::Result<Done> {
    let t = crate::store::table::Table::read(&a.file)?;
    check_out_dir(&a.out, a.force)?;
    let r = analysis::report::write_report(&t, &a.out, a.baseline.as_deref())?;
    crate::note!(
        "{}: report of {} rows with {} figures",
        r.readme.display(),
        r.rows,
        r.figures.len()
    );
    Ok(Done::Ok)
}

fn robustness(a: RobustnessArgs) -> anyhow::Result<Done> {
    check_out_dir(&a.out, a.force)?;
    let r = studies::robustness::write(&a.files, &a.out)?;
    crate::note!(
        "{}: robustness report of {} effects",
        r.readme.display(),
        r.effects
    );
    Ok(Done::Ok)
}

fn convert(a: ConvertArgs) -> anyhow::Result<Done> {
    let to = a.to.format();
    let out = a
        .out
        .unwrap_or_else(|| studies::convert::default_out(&a.file, to));
    let c = studies::convert::convert(&a.file, &out, to, a.force)?;
    crate::note!(
        "{}: {} rows converted from {} to {}",
        c.out.display(),
        c.rows,
        c.from.name(),
        c.to.name()
    );
    Ok(Done::Ok)
}

fn tune(a: TuneArgs) -> anyhow::Result<Done> {
    use studies::tune;
    let plan = tune::plan(&a.sweep)?;
    let out = a
        .out
        .unwrap_or_else(|| PathBuf::from(format!("results/{}", plan.name)));
    if !a.report_only {
        let opts = tune::TuneOptions {
            out: out.clone(),
            threads: a.threads.map(usize::from),
            force: a.force,
            resume: a.resume,
            progress: !a.quiet,
            stop: Some(mc::engine::stop_on_ctrl_c()),
            command: format!("consensus-mc tune {}", a.sweep.display()),
        };
        let r = tune::tune(&plan, &opts).map_err(tune::TuneError::into_inner)?;
        crate::note!(
            "{}: {} arms, {} tuning rows, {} evaluation rows; chosen gains in tuning.md",
            out.display(),
            r.arms.len(),
            r.tuning_rows,
            r.evaluation_rows
        );
        let rows = r.tuning_rows + r.evaluation_rows;
        if r.failed_rows > 0 {
            let all = r.failed_rows == rows;
            crate::note!(
                "{}: {} of {rows} rows have no simulated result (invalid_scenario, non_finite or panicked; the `message` column says why)",
                if all { "error" } else { "warning" },
                r.failed_rows
            );
            if all {
                return Ok(Done::AllFailed);
            }
        }
    }
    if let Some(dir) = &a.report {
        tune::write_report(&out, dir, &a.baseline).map_err(tune::TuneError::into_inner)?;
        crate::note!("{}: comparison report", dir.join("README.md").display());
    }
    Ok(Done::Ok)
}

fn sensitivity(a: SensitivityArgs) -> anyhow::Result<Done> {
    use studies::sensitivity as sens;
    let plan = sens::plan(&a.sweep)?;
    let out_dir = a
        .out
        .unwrap_or_else(|| PathBuf::from(format!("results/{}-sensitivity", plan.name)));
    let opts = sens::SensitivityOptions {
        out: out_dir.clone(),
        threads: a.threads.map(usize::from),
        force: a.force,
        resume: a.resume,
        progress: !a.quiet,
        stop: Some(mc::engine::stop_on_ctrl_c()),
        command: format!("consensus-mc sensitivity {}", a.sweep.display()),
    };
    let r = sens::sensitivity(&plan, &opts).map_err(sens::SensitivityError::into_inner)?;
    if a.json {
        out(&format!(
            "{}\n",
            crate::json::to_string_pretty(&r).context("JSON of the indices")?
        ))?;
    } else {
        out(&sens::markdown(&r))?;
    }
    crate::note!(
        "{}: {} factors, {} design points x {} replicates, {} runs per variant; design.arrow, sensitivity.json, sensitivity.md",
        out_dir.display(),
        r.factors.len(),
        r.design_points,
        r.replicates,
        r.runs_total
    );
    if r.outputs.iter().all(|o| o.base_rows_dropped == o.base_rows) {
        crate::note!(
            "error: no base row has a value at all its design points (the `outcome` column of design.arrow says why)"
        );
        return Ok(Done::AllFailed);
    }
    Ok(Done::Ok)
}

fn reproduce_cmd(a: ReproduceArgs) -> anyhow::Result<Done> {
    check_out_dir(&a.out, a.force)?;
    let summary = reproduce::run(&a.out)?;
    out(&summary)?;
    crate::note!(
        "{}: the study's summary (README.md) and one folder per scenario (scenario, conditions, metrics, trace, figure)",
        a.out.display()
    );
    Ok(Done::Ok)
}

/// Every law this program knows: `kind`, where it comes from, its default gains and the
/// measurements it uses.
fn laws_text() -> String {
    use crate::analysis::text::Align;
    use crate::spec::LawSpec;
    let mut rows = Vec::new();
    for name in LawSpec::names() {
        let law: LawSpec = match toml::from_str(&format!("kind = \"{name}\"")) {
            Ok(l) => l,
            Err(e) => {
                rows.push(vec![
                    name.into(),
                    format!("(its defaults do not read: {})", e.message()),
                    String::new(),
                    String::new(),
                ]);
                continue;
            }
        };
        let from = match law {
            LawSpec::Paper => "paper",
            LawSpec::External(_) => "registered",
            _ => "baseline",
        };
        let gains = law
            .gains()
            .iter()
            .map(|(g, v)| format!("{g} = {v}"))
            .collect::<Vec<_>>()
            .join(", ");
        rows.push(vec![
            name.into(),
            from.into(),
            gains,
            law.information().describe(),
        ]);
    }
    let left = Align::Left;
    let mut text = crate::analysis::text::table(
        &[
            ("kind", left),
            ("from", left),
            ("default gains", left),
            ("measurements", left),
        ],
        &rows,
    );
    let mut plants = Vec::new();
    for name in crate::scenario::PlantSpec::names() {
        let (from, params) = match crate::spec::ExternalPlant::parse(name, toml::Table::new()) {
            Ok(Some(e)) => (
                "registered",
                e.pairs()
                    .map(|(k, v)| format!("{k} = {v}"))
                    .collect::<Vec<_>>()
                    .join(", "),
            ),
            Ok(None) if name == "manipulator" => {
                ("built in", "phi, g per agent (docs/scenario.md)".into())
            }
            Ok(None) => ("built in", String::new()),
            Err(e) => ("registered", format!("(its defaults do not read: {e})")),
        };
        plants.push(vec![name.to_string(), from.into(), params]);
    }
    text.push('\n');
    text.push_str(&crate::analysis::text::table(
        &[
            ("plant", left),
            ("from", left),
            ("default parameters", left),
        ],
        &plants,
    ));
    text
}
