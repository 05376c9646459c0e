//! Running until a precision is reached (`[stopping]`, [`crate::sweep::stopping`]): the
//! per-variant tallies of the rows written so far, fed batch by batch in run order, and the
//! check at a checkpoint. The statistics are those of `summarize` (`docs/statistics.md`):
//! the consensus rate over all of a variant's rows and the violation rate (`v_excess > h
//! a_max`) over its simulated rows with their Wilson intervals
//! ([`crate::stats::wilson`]), the restricted mean consensus time up to the
//! horizon from the Kaplan–Meier fit ([`crate::stats::KaplanMeier::rmst`]) with
//! `± 1.96 SE`. They depend only on the rows, so the stopping point does too: the same for
//! any thread count, and the same when a partial file is resumed (its batches are fed again).

use std::collections::HashMap;

use arrow_array::{Array, Float64Array, RecordBatch, StringArray};
use serde::Serialize;

use crate::stats::{KaplanMeier, Obs, Z95, censor_time, wilson};
use crate::sweep::Sweep;
use crate::sweep::stopping::{Stat, Stopping, Target};

/// What the rows of one variant say so far.
#[derive(Debug, Clone, Default)]
struct Tally {
    rows: usize,
    converged: usize,
    simulated: usize,
    beyond: usize,
    obs: Vec<Obs>,
}

/// The tallies of every variant of a sweep.
#[derive(Debug, Clone)]
pub(crate) struct Tallies {
    labels: Vec<String>,
    index: HashMap<String, usize>,
    tallies: Vec<Tally>,
    /// Runs fed so far.
    pub runs: usize,
}

/// One target of one variant at a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Achieved {
    pub statistic: Stat,
    pub target: Target,
    /// The estimate and its 95 % interval (`None`: no information yet, e.g. no simulated row).
    pub estimate: Option<f64>,
    pub lo: Option<f64>,
    pub hi: Option<f64>,
    /// `(hi - lo) / 2`.
    pub half_width: Option<f64>,
    /// Observations behind it (rows; simulated rows for the violation rate; censored
    /// observations for the RMST).
    pub n: usize,
    pub met: bool,
}

/// One variant at a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VariantCheck {
    pub variant: String,
    pub rows: usize,
    pub targets: Vec<Achieved>,
}

/// The check at one checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(crate) struct StopCheck {
    /// Runs up to the checkpoint.
    pub runs: usize,
    /// Every target of every variant met.
    pub met: bool,
    pub variants: Vec<VariantCheck>,
}

/// What the final file records (`consensus_mc.stopping`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StopRecord {
    /// `targets_met`: every variant met every target at the checkpoint `runs`; `max_runs`:
    /// the cap was reached first (the achieved values say by how much they were missed).
    pub reason: &'static str,
    /// Runs in the file (the checkpoint where the sweep stopped).
    pub runs: usize,
    pub every: usize,
    pub max_runs: usize,
    pub variants: Vec<VariantCheck>,
}

impl StopRecord {
    pub fn json(&self) -> String {
        crate::json::to_string_pretty(self).expect("a stop record serialises")
    }
}

/// Whether run count `end` (runs `0..end` done) is a checkpoint of `st`.
pub(crate) fn is_checkpoint(st: &Stopping, end: usize) -> bool {
    end > 0 && (end.is_multiple_of(st.every) || end == st.max_runs)
}

fn f64_col<'a>(b: &'a RecordBatch, name: &str) -> Result<&'a Float64Array, String> {
    b.column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<Float64Array>())
        .ok_or_else(|| format!("no Float64 column `{name}`"))
}

fn str_col<'a>(b: &'a RecordBatch, name: &str) -> Result<&'a StringArray, String> {
    b.column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<StringArray>())
        .ok_or_else(|| format!("no Utf8 column `{name}`"))
}

fn opt(a: &Float64Array, i: usize) -> Option<f64> {
    (!a.is_null(i)).then(|| a.value(i))
}

impl Tallies {
    pub fn new(s: &Sweep) -> Self {
        let labels: Vec<String> = s.variants.iter().map(|v| v.label.clone()).collect();
        Self {
            index: labels
                .iter()
                .enumerate()
                .map(|(i, l)| (l.clone(), i))
                .collect(),
            tallies: vec![Tally::default(); labels.len()],
            labels,
            runs: 0,
        }
    }

    /// Adds the rows of a batch of `runs` whole runs (the engine's row check has its layout).
    pub fn add(&mut self, b: &RecordBatch, runs: usize) -> Result<(), String> {
        let variant = str_col(b, "variant")?;
        let outcome = str_col(b, "outcome")?;
        let ct = f64_col(b, "consensus_time")?;
        let v_excess = f64_col(b, "v_excess")?;
        let allowance = f64_col(b, "allowance")?;
        let horizon = f64_col(b, "horizon")?;
        for i in 0..b.num_rows() {
            let label = variant.value(i);
            let &k = self
                .index
                .get(label)
                .ok_or_else(|| format!("row {i} has variant `{label}`, not one of the sweep's"))?;
            let t = &mut self.tallies[k];
            t.rows += 1;
            let outcome = outcome.value(i);
            if outcome == "converged" {
                t.converged += 1;
            }
            // As `summarize`: simulated rows are those with a v_excess.
            if let Some(v) = opt(v_excess, i) {
                t.simulated += 1;
                if v > opt(allowance, i).unwrap_or(0.0) {
                    t.beyond += 1;
                }
            }
            // As `summary::consensus_observations`.
            if let Some(h) = opt(horizon, i) {
                let o = match outcome {
                    "converged" => opt(ct, i).and_then(|c| censor_time(true, Some(c), h)),
                    "not_converged" | "non_finite" => censor_time(true, None, h),
                    _ => None,
                };
                t.obs.extend(o);
            }
        }
        self.runs += runs;
        Ok(())
    }

    /// The targets of `st` on the rows fed so far.
    pub fn check(&self, st: &Stopping, horizon: f64) -> StopCheck {
        let variants: Vec<VariantCheck> = self
            .labels
            .iter()
            .zip(&self.tallies)
            .map(|(label, t)| VariantCheck {
                variant: label.clone(),
                rows: t.rows,
                targets: st
                    .targets
                    .iter()
                    .map(|&(stat, target)| achieved(t, stat, target, horizon))
                    .collect(),
            })
            .collect();
        StopCheck {
            runs: self.runs,
            met: variants.iter().all(|v| v.targets.iter().all(|a| a.met)),
            variants,
        }
    }
}

fn achieved(t: &Tally, statistic: Stat, target: Target, horizon: f64) -> Achieved {
    let interval = match statistic {
        Stat::ConsensusRate => wilson(t.converged, t.rows).map(|r| (r.rate, r.lo, r.hi, t.rows)),
        Stat::ViolationRate => {
            wilson(t.beyond, t.simulated).map(|r| (r.rate, r.lo, r.hi, t.simulated))
        }
        Stat::Rmst => (!t.obs.is_empty()).then(|| {
            let r = KaplanMeier::fit(&t.obs).rmst(horizon);
            (
                r.estimate,
                r.estimate - Z95 * r.se,
                r.estimate + Z95 * r.se,
                t.obs.len(),
            )
        }),
    };
    match interval {
        Some((estimate, lo, hi, n)) => Achieved {
            statistic,
            target,
            estimate: Some(estimate),
            lo: Some(lo),
            hi: Some(hi),
            half_width: Some((hi - lo) / 2.0),
            n,
            met: target.met(lo, hi),
        },
        None => Achieved {
            statistic,
            target,
            estimate: None,
            lo: None,
            hi: None,
            half_width: None,
            n: 0,
            met: false,
        },
    }
}

/// One line per variant and target: where the sweep stopped and what it achieved.
pub fn describe(r: &StopRecord) -> String {
    let mut s = match r.reason {
        "targets_met" => format!(
            "stopped at run {} of at most {}: every variant met its targets (checked every {} runs)",
            r.runs, r.max_runs, r.every
        ),
        _ => format!(
            "reached max_runs = {} without meeting every target (checked every {} runs)",
            r.max_runs, r.every
        ),
    };
    let g = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{x:.4e}"));
    for v in &r.variants {
        for a in &v.targets {
            s.push_str(&format!(
                "\n  {}: {} = {} [{}, {}], half-width {} (target {}: {})",
                v.variant,
                a.statistic.name(),
                g(a.estimate),
                g(a.lo),
                g(a.hi),
                g(a.half_width),
                a.target.describe(),
                if a.met { "met" } else { "not met" }
            ));
        }
    }
    s
}
