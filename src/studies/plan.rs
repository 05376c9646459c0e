//! `consensus-mc validate`: a sweep checked and described before anything runs: its runs,
//! rows, agent-steps, memory and a time estimate (from one run simulated here), and its first
//! scenario. Uses the same checks as `run --dry-run` (`Sweep::load`, the shard, the limits).

use std::time::Instant;

use crate::mc::engine::{self, EngineError, Shard};
use crate::mc::estimate::{self, Estimate, ResourceLimits};
use crate::mc::run::rows_of_run;
use crate::scenario::Scenario;
use crate::sim::Workspace;
use crate::sweep::{Sweep, sample};

/// What `validate` found.
#[derive(Debug, Clone)]
pub struct Validation {
    pub estimate: Estimate,
    /// Runs of the shard (all runs without one).
    pub runs: u64,
    pub threads: usize,
    /// The first run of the shard (0 without one).
    pub first_run: usize,
    /// The first run's scenario of the first variant.
    pub first: Scenario,
    /// Wall time of simulating the first run (every variant) on this thread, when it was timed.
    pub run0_seconds: Option<f64>,
}

/// Checks `s` (with `shard` and `limits`) and describes it; with `time`, simulates run 0 of
/// every variant once to estimate the wall time.
pub fn plan(
    s: &Sweep,
    shard: Option<Shard>,
    threads: usize,
    limits: &ResourceLimits,
    time: bool,
) -> Result<Validation, EngineError> {
    let runs = engine::shard_runs(s, shard)?;
    let est = estimate::estimate(s);
    est.check(runs.len() as u64, threads, limits)?;
    let drawn = sample::draw(s, runs.start).map_err(|m| {
        EngineError::Input(crate::error::InputError::Spec {
            path: s.path.clone(),
            key: String::new(),
            line: None,
            reason: format!("run {} cannot be drawn: {m}", runs.start),
        })
    })?;
    let (first, _) = sample::variant_scenario(s, &drawn, 0);
    let run0_seconds = time.then(|| {
        let t = Instant::now();
        rows_of_run(s, runs.start, &mut Workspace::new());
        t.elapsed().as_secs_f64()
    });
    Ok(Validation {
        estimate: est,
        runs: runs.len() as u64,
        threads,
        first_run: runs.start,
        first,
        run0_seconds,
    })
}

/// The plan as text: one fact per line, then the first scenario as JSON.
pub fn render(s: &Sweep, p: &Validation) -> String {
    let e = &p.estimate;
    let v = s.variants.len();
    let labels: Vec<&str> = s.variants.iter().map(|x| x.label.as_str()).collect();
    let mut out = format!(
        "{}: valid sweep `{}`, seed {}\n",
        s.path.display(),
        s.name,
        s.seed
    );
    let line = |k: &str, v: String| format!("  {k:<12} {v}\n");
    out += &line(
        "runs",
        format!(
            "{}{}",
            p.runs,
            if p.runs != e.runs {
                format!(" (of {})", e.runs)
            } else {
                String::new()
            }
        ),
    );
    out += &line("variants", format!("{v}: {}", labels.join(", ")));
    out += &line("rows", format!("{}", p.runs * v as u64));
    out += &line(
        "steps/run",
        format!(
            "{} (horizon {} s, step {} s)",
            e.steps_per_run, s.horizon, s.step
        ),
    );
    out += &line("agent-steps", estimate::si(e.agent_steps_of(p.runs)));
    out += &line(
        "memory",
        format!(
            "{} with {} threads (largest graph {} agents)",
            estimate::bytes(e.memory(p.threads)),
            p.threads,
            e.n_max
        ),
    );
    out += &line(
        "time",
        match p.run0_seconds {
            Some(t) => {
                // Run 0's agent-steps against the sweep's: runs differ in size, so this is
                // the order of magnitude, not a promise.
                let per_run = e.agent_steps_of(1).max(1.0);
                let total = t * e.agent_steps_of(p.runs) / per_run / p.threads as f64;
                format!(
                    "about {} with {} threads (run {} took {:.2} s on one thread; runs in lanes are faster, larger graphs slower)",
                    duration(total),
                    p.threads,
                    p.first_run,
                    t
                )
            }
            None => "not timed (--no-time)".into(),
        },
    );
    out += &format!(
        "first scenario (run {r}, variant `{}`; `consensus-mc scenario {} --run N` prints any):\n",
        labels[0],
        s.path.display(),
        r = p.first_run
    );
    out += &crate::json::to_string_pretty(&p.first).unwrap_or_default();
    out.push('\n');
    out
}

fn duration(s: f64) -> String {
    if !s.is_finite() {
        return format!("{s}");
    }
    if s < 1.0 {
        "under 1 s".into()
    } else if s < 90.0 {
        format!("{s:.0} s")
    } else if s < 5400.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}
