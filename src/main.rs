//! The `consensus-mc` command: argument parsing and exit codes over the library.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use consensus_mc::{conditions, reproduce, scenario, sim};

#[derive(Parser)]
#[command(name = "consensus-mc", version, about = "Monte-Carlo engine for robust consensus controllers (Wang, Zuo & Wang, arXiv:2303.00505)")]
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
    /// Reproduce the paper's simulation study (7 manipulators, symmetric and asymmetric bounds).
    Reproduce {
        #[arg(long, default_value = "results/paper")]
        out: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Simulate { scenario, json, trace, trace_samples } => {
            let (_, p) = scenario::load(&scenario)?;
            let mut tr = trace.as_ref().map(|_| sim::Trace::new(trace_samples));
            let m = sim::simulate(&p, &mut sim::Workspace::new(), tr.as_mut());
            if let (Some(path), Some(tr)) = (&trace, &tr) {
                tr.write_arrow(path)?;
            }
            if json {
                println!("{}", serde_json::to_string_pretty(&m).context("metrics to JSON")?);
            } else {
                print!("{}", sim::render(&m));
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Conditions { scenario, json } => {
            let (_, p) = scenario::load(&scenario)?;
            let c = conditions::evaluate(&p);
            if json {
                println!("{}", serde_json::to_string_pretty(&c).context("conditions to JSON")?);
            } else {
                print!("{}", conditions::render(&c));
            }
            Ok(if c.all_hold() { ExitCode::SUCCESS } else { ExitCode::from(1) })
        }
        Command::Reproduce { out } => {
            let summary = reproduce::run(&out)?;
            print!("{summary}");
            Ok(ExitCode::SUCCESS)
        }
    }
}
