//! The `consensus-mc` command: argument parsing and exit codes over the library.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use consensus_mc::{analysis, conditions, mc, reproduce, scenario, sim, sweep};

#[derive(Parser)]
#[command(
    name = "consensus-mc",
    version,
    about = "Monte-Carlo engine for robust consensus controllers (Wang, Zuo & Wang, arXiv:2303.00505)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate one scenario file and print its metrics.
    Simulate {
        scenario: PathBuf,
        /// Print the metrics as JSON.
        #[arg(long)]
        json: bool,
        /// Write the time series (t, agent, x, v, u, e, r) as an Arrow IPC file.
        #[arg(long)]
        trace: Option<PathBuf>,
        /// Largest number of time samples kept in the trace (decimated evenly).
        #[arg(long, default_value_t = 2000)]
        trace_samples: usize,
    },
    /// Print the theorem's conditions, the fixed-time bound and the sampled-data allowance.
    /// Exit 0 if every condition holds, 1 if one fails, 2 for bad input.
    Conditions {
        scenario: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Run a sweep file: every (run, variant) as one row of an Arrow IPC file.
    Run {
        sweep: PathBuf,
        /// Output file (default results/<name>.arrow; shards: results/shards/<name>/shard-K-of-N.arrow).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores). The output does not depend on it.
        #[arg(long)]
        threads: Option<usize>,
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
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Merge shard files into one file identical to an unsharded run.
    Merge {
        shards: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        force: bool,
    },
    /// Print the concrete scenario JSON of one run of a sweep (for `simulate`).
    Scenario {
        sweep: PathBuf,
        #[arg(long)]
        run: usize,
        /// Variant label (default: the first).
        #[arg(long)]
        variant: Option<String>,
    },
    /// Re-simulate one run of a results file from its embedded sweep and compare the metrics.
    Replay {
        file: PathBuf,
        #[arg(long)]
        run: usize,
        #[arg(long)]
        variant: Option<String>,
        /// Also write that variant's time series as an Arrow IPC file.
        #[arg(long)]
        trace: Option<PathBuf>,
    },
    /// Statistics per group (default: per variant) of a results file.
    Summarize {
        file: PathBuf,
        /// Grouping columns, comma-separated (e.g. variant,graph_family).
        #[arg(long, value_delimiter = ',', default_value = "variant")]
        by: Vec<String>,
        #[arg(long, conflicts_with = "csv")]
        json: bool,
        #[arg(long)]
        csv: bool,
    },
    /// Every variant against a baseline, paired by run index.
    Compare {
        file: PathBuf,
        #[arg(long)]
        baseline: String,
        #[arg(long)]
        json: bool,
    },
    /// Check a results file against a reference summary (exit 1 if anything got worse).
    Check {
        file: PathBuf,
        #[arg(long)]
        reference: PathBuf,
        /// Write the reference from this file instead of checking.
        #[arg(long)]
        write_reference: bool,
        #[arg(long)]
        force: bool,
    },
    /// Write a Markdown report with SVG figures of a results file into a folder.
    Report {
        file: PathBuf,
        /// Output folder (README.md and *.svg).
        #[arg(long)]
        out: PathBuf,
        /// Variant the others are compared with (default: the first).
        #[arg(long)]
        baseline: Option<String>,
    },
    /// Print the results schema (one row per run and variant) as Markdown.
    Schema,
    /// Reproduce the paper's simulation study (7 manipulators, symmetric and asymmetric bounds).
    Reproduce {
        #[arg(long, default_value = "results/paper")]
        out: PathBuf,
    },
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum FormatArg {
    Arrow,
    Parquet,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            match e.downcast_ref::<mc::engine::EngineError>() {
                Some(mc::engine::EngineError::Interrupted { .. }) => ExitCode::from(130),
                Some(mc::engine::EngineError::Output(_)) => ExitCode::from(1),
                _ => ExitCode::from(2),
            }
        }
    }
}

fn variant_index(s: &sweep::Sweep, label: Option<&str>) -> anyhow::Result<usize> {
    match label {
        None => Ok(0),
        Some(l) => s.variants.iter().position(|v| v.label == l).ok_or_else(|| {
            let all: Vec<_> = s.variants.iter().map(|v| v.label.as_str()).collect();
            anyhow::anyhow!(
                "no variant `{l}` in {}; the variants are {}",
                s.path.display(),
                all.join(", ")
            )
        }),
    }
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Simulate {
            scenario,
            json,
            trace,
            trace_samples,
        } => {
            let (_, mut p) = scenario::load(&scenario)?;
            sim::lyapunov::attach(&mut p, consensus_mc::graph::spectra::DEFAULT_SPECTRUM_LIMIT);
            let mut tr = trace.as_ref().map(|_| sim::Trace::new(trace_samples));
            let m = sim::simulate(&p, &mut sim::Workspace::new(), tr.as_mut());
            if let (Some(path), Some(tr)) = (&trace, &tr) {
                tr.write_arrow(path)?;
            }
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&m).context("metrics to JSON")?
                );
            } else {
                print!("{}", sim::render(&m));
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Conditions { scenario, json } => {
            let (_, p) = scenario::load(&scenario)?;
            let c = conditions::evaluate(&p);
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&c).context("conditions to JSON")?
                );
            } else {
                print!("{}", conditions::render(&c));
            }
            Ok(if c.all_hold() {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            })
        }
        Command::Run {
            sweep,
            out,
            threads,
            shard,
            format,
            force,
            resume,
            quiet,
        } => {
            let s = sweep::Sweep::load(&sweep)?;
            let format = match format {
                FormatArg::Arrow => mc::store::Format::Arrow,
                FormatArg::Parquet => mc::store::Format::Parquet,
            };
            let out = out.unwrap_or_else(|| mc::engine::default_out(&s, shard, format));
            let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
            {
                let stop = stop.clone();
                let _ = ctrlc::set_handler(move || {
                    eprintln!(
                        "\ninterrupt: finishing the runs in flight, then stopping (the partial file is kept)"
                    );
                    stop.store(true, std::sync::atomic::Ordering::SeqCst);
                });
            }
            let opts = mc::engine::Options {
                threads,
                shard,
                out,
                format,
                force,
                resume,
                progress: !quiet,
                command: format!("consensus-mc run {}", sweep.display()),
                stop: Some(stop),
            };
            let sum = mc::engine::run(&s, &opts)?;
            eprintln!(
                "{}: {} runs x {} variants = {} rows in {:.1} s{}",
                sum.out.display(),
                sum.runs,
                s.variants.len(),
                sum.rows,
                sum.seconds,
                if sum.resumed_runs > 0 {
                    format!(" ({} runs taken from the partial file)", sum.resumed_runs)
                } else {
                    String::new()
                }
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Merge { shards, out, force } => {
            mc::engine::merge(&shards, &out, force)?;
            eprintln!("{}: merged {} shards", out.display(), shards.len());
            Ok(ExitCode::SUCCESS)
        }
        Command::Scenario {
            sweep,
            run,
            variant,
        } => {
            let s = sweep::Sweep::load(&sweep)?;
            anyhow::ensure!(
                run < s.total_runs(),
                "--run {run} is outside 0..{} of {}",
                s.total_runs(),
                sweep.display()
            );
            let v = variant_index(&s, variant.as_deref())?;
            let drawn = sweep::sample::draw(&s, run)
                .map_err(|m| anyhow::anyhow!("run {run} cannot be drawn: {m}"))?;
            let (sc, _) = sweep::sample::variant_scenario(&s, &drawn, v);
            println!(
                "{}",
                serde_json::to_string_pretty(&sc).context("scenario to JSON")?
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Replay {
            file,
            run,
            variant,
            trace,
        } => {
            let mismatches = mc::replay::replay(&file, run, variant.as_deref())?;
            if let Some(path) = trace {
                let s = mc::replay::embedded_sweep(&file)?;
                let v = variant_index(&s, variant.as_deref())?;
                let drawn = sweep::sample::draw(&s, run)
                    .map_err(|m| anyhow::anyhow!("run {run} cannot be drawn: {m}"))?;
                let (sc, _) = sweep::sample::variant_scenario(&s, &drawn, v);
                let p = scenario::validate(&sc).map_err(|e| anyhow::anyhow!("run {run}: {e}"))?;
                let mut tr = sim::Trace::new(2000);
                sim::simulate(&p, &mut sim::Workspace::new(), Some(&mut tr));
                tr.write_arrow(&path)?;
            }
            if mismatches.is_empty() {
                println!("run {run}: every column matches the file");
                Ok(ExitCode::SUCCESS)
            } else {
                for m in &mismatches {
                    println!(
                        "run {run} variant {}: {} differs: file {} vs now {}",
                        m.variant, m.column, m.file, m.now
                    );
                }
                Ok(ExitCode::from(1))
            }
        }
        Command::Summarize {
            file,
            by,
            json,
            csv,
        } => {
            let t = analysis::table::Table::read(&file)?;
            let s = analysis::summary::summarize(&t, &by)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&s)?);
            } else if csv {
                print!("{}", analysis::summary::csv(&s));
            } else {
                print!("{}", analysis::summary::render(&s));
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Compare {
            file,
            baseline,
            json,
        } => {
            let t = analysis::table::Table::read(&file)?;
            let c = analysis::compare::compare(&t, &baseline)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&c)?);
            } else {
                print!("{}", analysis::compare::render(&c));
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Check {
            file,
            reference,
            write_reference,
            force,
        } => {
            let t = analysis::table::Table::read(&file)?;
            if write_reference {
                anyhow::ensure!(
                    force || !reference.exists(),
                    "{}: exists; pass --force to overwrite",
                    reference.display()
                );
                let r = analysis::check::reference_of(&t)?;
                consensus_mc::io::write_text(
                    &reference,
                    &(serde_json::to_string_pretty(&r)? + "\n"),
                )?;
                eprintln!(
                    "{}: reference written from {}",
                    reference.display(),
                    file.display()
                );
                return Ok(ExitCode::SUCCESS);
            }
            let text = std::fs::read_to_string(&reference)
                .with_context(|| format!("{}: cannot read", reference.display()))?;
            let r: analysis::check::Reference = serde_json::from_str(&text)
                .with_context(|| format!("{}: not a reference file", reference.display()))?;
            let c = analysis::check::check(&t, &r)?;
            print!("{}", analysis::check::render(&c));
            Ok(if c.passed() {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            })
        }
        Command::Report {
            file,
            out,
            baseline,
        } => {
            let t = analysis::table::Table::read(&file)?;
            let r = analysis::report::write_report(&t, &out, baseline.as_deref())?;
            eprintln!(
                "{}: report of {} rows with {} figures",
                r.readme.display(),
                r.rows,
                r.figures.len()
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Schema => {
            print!("{}", mc::row::schema_markdown());
            Ok(ExitCode::SUCCESS)
        }
        Command::Reproduce { out } => {
            let summary = reproduce::run(&out)?;
            print!("{summary}");
            Ok(ExitCode::SUCCESS)
        }
    }
}
