//! `consensus-mc falsify`: a seeded search for a counterexample to the theorem that covers a
//! scenario (`docs/falsify.md`).
//!
//! A falsification file names a scenario, its **free parameters** (JSON paths into the
//! scenario, each with a range: `initial.v.3 = [-1, 1]`, `controller.params.explicit.k = [0.1,
//! 0.6]`), the **objective** it maximises and a budget. Each candidate is the scenario with the
//! free parameters set; it is validated, its conditions evaluated (`conditions::evaluate`)
//! and simulated. CMA-ES ([`crate::studies::cmaes`]) ranks every generation: candidates inside the
//! theorem's hypotheses (every condition holds, a proven result covers the run) first, then
//! by the objective (largest first), then by the smallest relative margin of the conditions
//! (closest to the edge first). A **counterexample** is a candidate inside the hypotheses
//! whose objective is above zero:
//!
//! - `v_excess`: `max(v_hi - v_max, v_min - v_lo) - h a_max`, signed (negative: how close the
//!   velocity came to its bounds; positive: it left them by more than the sampling allowance);
//! - `u_excess`: `max |u| - u_max`, signed;
//! - `sliding`: `sliding_time / T_bound - 1` (the sliding phase began after the fixed-time
//!   bound; a run that never slid within the horizon, with `T_bound` below the horizon, counts
//!   at `horizon / T_bound - 1`, a lower bound).
//!
//! The worst candidate is written as a scenario file, so `consensus-mc simulate` replays it.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::InputError;
use crate::scenario::Scenario;
use crate::studies::cmaes::Cmaes;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Spec {
    /// The scenario file, relative to this file.
    scenario: String,
    /// `v_excess`, `u_excess` or `sliding`.
    objective: String,
    seed: u64,
    /// Candidates simulated in all; a multiple of `population`.
    evaluations: usize,
    /// Candidates per generation (>= 4).
    #[serde(default = "population")]
    population: usize,
    /// Candidates outside the theorem's hypotheses rank last (default true). With false the
    /// search ignores them, and what it finds is not a counterexample to the theorem.
    #[serde(default = "yes")]
    require_conditions: bool,
    /// Path -> [lo, hi].
    free: std::collections::BTreeMap<String, [f64; 2]>,
}

fn population() -> usize {
    16
}
fn yes() -> bool {
    true
}

/// One simulated candidate.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Evaluation {
    pub generation: usize,
    /// The free parameters' values, in the order of [`Falsified::free`].
    pub point: Vec<f64>,
    /// `None`: the candidate is not a valid scenario (the reason in `invalid`).
    pub objective: Option<f64>,
    pub invalid: Option<String>,
    /// Every condition holds and a proven result covers the run.
    pub inside: bool,
    /// Smallest `(rhs - lhs) / |rhs|` over the conditions.
    pub min_rel_margin: Option<f64>,
    pub v_excess: Option<f64>,
    pub allowance: Option<f64>,
    pub sliding_time: Option<f64>,
    pub fixed_time_bound: Option<f64>,
}

/// The search's record.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Falsified {
    pub scenario: String,
    pub objective: String,
    pub seed: u64,
    pub population: usize,
    pub require_conditions: bool,
    pub free: Vec<(String, f64, f64)>,
    pub result: String,
    pub evaluations: Vec<Evaluation>,
    /// Index into `evaluations` of the worst candidate (first in the ranking).
    pub worst: usize,
    /// A candidate inside the hypotheses with an objective above zero.
    pub counterexample: bool,
}

fn bad(path: &Path, key: &str, reason: impl Into<String>) -> InputError {
    InputError::Spec {
        path: path.to_path_buf(),
        key: key.to_string(),
        line: None,
        reason: reason.into(),
    }
}

/// The value at a dotted JSON path (`initial.v.3`), for writing.
fn slot<'a>(v: &'a mut serde_json::Value, path: &str) -> Option<&'a mut serde_json::Value> {
    let mut x = v;
    for part in path.split('.') {
        x = match part.parse::<usize>() {
            Ok(i) => x.get_mut(i)?,
            Err(_) => x.get_mut(part)?,
        };
    }
    x.is_number().then_some(x)
}

/// The search's settings checked, and its free parameters as `(path, lo, hi)`, each a number
/// of the scenario `base` (read from `sc_path`).
fn checked_free(
    path: &Path,
    spec: &Spec,
    base: &serde_json::Value,
    sc_path: &Path,
) -> Result<Vec<(String, f64, f64)>, InputError> {
    if spec.population < 4 {
        return Err(bad(path, "population", "at least 4"));
    }
    if spec.evaluations == 0 || spec.evaluations % spec.population != 0 {
        return Err(bad(
            path,
            "evaluations",
            format!(
                "{}: a positive multiple of population ({})",
                spec.evaluations, spec.population
            ),
        ));
    }
    if spec.free.is_empty() {
        return Err(bad(
            path,
            "free",
            "no free parameter: give at least one path = [lo, hi]",
        ));
    }
    let free: Vec<(String, f64, f64)> = spec
        .free
        .iter()
        .map(|(k, [lo, hi])| (k.clone(), *lo, *hi))
        .collect();
    for (k, lo, hi) in &free {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(bad(
                path,
                &format!("free.\"{k}\""),
                format!("[{lo}, {hi}]: finite ends with lo < hi"),
            ));
        }
        let mut probe = base.clone();
        if slot(&mut probe, k).is_none() {
            return Err(bad(
                path,
                &format!("free.\"{k}\""),
                format!("no number at `{k}` in {}", sc_path.display()),
            ));
        }
    }
    Ok(free)
}

/// Runs the search of the falsification file `path`; writes `out/falsify.json`,
/// `out/worst.json` (the worst candidate as a scenario) and `out/README.md`.
pub fn falsify(
    path: &Path,
    out: &Path,
    threads: Option<usize>,
) -> Result<Falsified, anyhow::Error> {
    let text = InputError::read(path)?;
    let spec: Spec = toml::from_str(&text).map_err(|e| bad(path, "", e.message()))?;
    let base_dir = path.parent().unwrap_or(Path::new("."));
    let sc_path = base_dir.join(&spec.scenario);
    let (sc, _) = crate::scenario::load(&sc_path)?;
    let base = serde_json::to_value(&sc)?;
    let kind = Objective::parse(&spec.objective).ok_or_else(|| {
        bad(
            path,
            "objective",
            format!(
                "`{}`: expected v_excess, u_excess or sliding",
                spec.objective
            ),
        )
    })?;
    let free = checked_free(path, &spec, &base, &sc_path)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()?;
    let mut es = Cmaes::centred(free.len(), spec.population, spec.seed, 0);
    let mut evaluations: Vec<Evaluation> = Vec::new();
    for g in 0..spec.evaluations / spec.population {
        let asked = es.ask();
        let batch: Vec<Evaluation> = pool.install(|| {
            asked
                .par_iter()
                .map(|u| {
                    let point: Vec<f64> = free
                        .iter()
                        .zip(u)
                        .map(|((_, lo, hi), x)| lo + x * (hi - lo))
                        .collect();
                    evaluate(&base, &free, &point, kind, g)
                })
                .collect()
        });
        let mut order: Vec<usize> = (0..batch.len()).collect();
        order.sort_by(|&a, &b| rank(&batch[a], &batch[b], spec.require_conditions));
        es.tell(&order);
        evaluations.extend(batch);
    }
    let worst = (0..evaluations.len())
        .min_by(|&a, &b| {
            rank(&evaluations[a], &evaluations[b], spec.require_conditions).then(a.cmp(&b))
        })
        .unwrap_or(0);
    let w = &evaluations[worst];
    let counterexample = w.inside && w.objective.is_some_and(|o| o > 0.0);
    let result = {
        let mut x = base.clone();
        set(&mut x, &free, &w.point);
        let s: Scenario = serde_json::from_value(x.clone())?;
        let p = crate::scenario::validate(&s).map_err(|e| e.in_file(&sc_path))?;
        crate::conditions::evaluate(&p).result.to_string()
    };
    let rec = Falsified {
        scenario: spec.scenario.clone(),
        objective: spec.objective.clone(),
        seed: spec.seed,
        population: spec.population,
        require_conditions: spec.require_conditions,
        free,
        result,
        evaluations,
        worst,
        counterexample,
    };
    write(out, &rec, &base)?;
    Ok(rec)
}

fn set(x: &mut serde_json::Value, free: &[(String, f64, f64)], point: &[f64]) {
    for ((k, _, _), v) in free.iter().zip(point) {
        if let Some(s) = slot(x, k) {
            *s = serde_json::json!(v);
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Objective {
    VExcess,
    UExcess,
    Sliding,
}

impl Objective {
    fn parse(s: &str) -> Option<Self> {
        match s {
            "v_excess" => Some(Self::VExcess),
            "u_excess" => Some(Self::UExcess),
            "sliding" => Some(Self::Sliding),
            _ => None,
        }
    }
}

fn evaluate(
    base: &serde_json::Value,
    free: &[(String, f64, f64)],
    point: &[f64],
    kind: Objective,
    generation: usize,
) -> Evaluation {
    let mut x = base.clone();
    set(&mut x, free, point);
    let mut e = Evaluation {
        generation,
        point: point.to_vec(),
        objective: None,
        invalid: None,
        inside: false,
        min_rel_margin: None,
        v_excess: None,
        allowance: None,
        sliding_time: None,
        fixed_time_bound: None,
    };
    let p = match serde_json::from_value::<Scenario>(x)
        .map_err(|err| err.to_string())
        .and_then(|s| crate::scenario::validate(&s).map_err(|err| err.to_string()))
    {
        Ok(p) => p,
        Err(reason) => {
            e.invalid = Some(reason);
            return e;
        }
    };
    let c = crate::conditions::evaluate(&p);
    e.inside = c.theorem && c.proven && c.all_hold();
    e.min_rel_margin = c
        .inequalities
        .iter()
        .filter(|q| q.rhs.is_finite())
        .map(|q| q.margin / q.rhs.abs().max(f64::MIN_POSITIVE))
        .min_by(f64::total_cmp);
    let m = crate::sim::simulate(&p, &mut crate::sim::Workspace::new(), None);
    e.v_excess = Some(m.v_excess);
    e.allowance = Some(m.allowance);
    e.sliding_time = m.sliding_time;
    e.fixed_time_bound = c.fixed_time.bound;
    e.objective = match kind {
        // Signed: negative is the closest approach to the bounds from inside, so that the
        // search has a slope to climb where no run leaves them.
        Objective::VExcess => {
            Some((m.v_hi - p.limits.v_max).max(p.limits.v_min - m.v_lo) - m.allowance)
        }
        Objective::UExcess => Some(m.peak_abs_u - p.limits.u_max),
        Objective::Sliding => match (m.sliding_time, c.fixed_time.bound) {
            (Some(t), Some(b)) if b > 0.0 => Some(t / b - 1.0),
            (None, Some(b)) if b > 0.0 && b < p.horizon() => Some(p.horizon() / b - 1.0),
            _ => None,
        },
    }
    .filter(|o| o.is_finite());
    e
}

/// `a` before `b`: inside the hypotheses first (when required), then the larger objective
/// (undefined last), then the smaller margin.
fn rank(a: &Evaluation, b: &Evaluation, require: bool) -> std::cmp::Ordering {
    use std::cmp::Ordering;
    if require && a.inside != b.inside {
        return if a.inside {
            Ordering::Less
        } else {
            Ordering::Greater
        };
    }
    let o = match (a.objective, b.objective) {
        (Some(x), Some(y)) => y.total_cmp(&x),
        (Some(_), None) => Ordering::Less,
        (None, Some(_)) => Ordering::Greater,
        (None, None) => Ordering::Equal,
    };
    o.then_with(|| {
        let m = |e: &Evaluation| e.min_rel_margin.unwrap_or(f64::INFINITY);
        m(a).total_cmp(&m(b))
    })
}

fn write(out: &Path, r: &Falsified, base: &serde_json::Value) -> Result<(), anyhow::Error> {
    std::fs::create_dir_all(out)?;
    crate::io::write_text(
        &out.join("falsify.json"),
        &(crate::json::to_string_pretty(r)? + "\n"),
    )?;
    let mut x = base.clone();
    set(&mut x, &r.free, &r.evaluations[r.worst].point);
    if let Some(name) = x.get_mut("name") {
        *name = serde_json::json!(format!(
            "worst candidate of consensus-mc falsify ({})",
            r.objective
        ));
    }
    crate::io::write_text(
        &out.join("worst.json"),
        &(serde_json::to_string_pretty(&x)? + "\n"),
    )?;
    crate::io::write_text(&out.join("README.md"), &markdown(r))?;
    Ok(())
}

fn opt(x: Option<f64>) -> String {
    x.map(|v| format!("{v:.6}")).unwrap_or_else(|| "–".into())
}

/// The search as Markdown.
pub fn markdown(r: &Falsified) -> String {
    let w = &r.evaluations[r.worst];
    let inside = r.evaluations.iter().filter(|e| e.inside).count();
    let invalid = r.evaluations.iter().filter(|e| e.invalid.is_some()).count();
    let mut s = format!(
        "# Falsification of `{}`: objective `{}`\n\nCMA-ES (seed {}, {} candidates per generation, {} candidates in all), candidates inside the theorem's hypotheses ranked first{}. Covered by: {}.\n\n**{}** The worst candidate (`worst.json`, replay it with `consensus-mc simulate`): objective {} (above 0 is a counterexample), inside the hypotheses: {}, smallest relative margin of the conditions {}, v_excess {} against the allowance {}, sliding time {} against the fixed-time bound {}.\n\nCandidates inside the hypotheses: {inside} of {}; not a valid scenario: {invalid}.\n\n| free parameter | range | worst candidate |\n|---|---|---:|\n",
        r.scenario,
        r.objective,
        r.seed,
        r.population,
        r.evaluations.len(),
        if r.require_conditions {
            ""
        } else {
            " (not required: what it finds is not a counterexample to the theorem)"
        },
        r.result,
        if r.counterexample {
            "A counterexample was found."
        } else {
            "No counterexample was found."
        },
        opt(w.objective),
        if w.inside { "yes" } else { "no" },
        opt(w.min_rel_margin),
        opt(w.v_excess),
        opt(w.allowance),
        opt(w.sliding_time),
        opt(w.fixed_time_bound),
        r.evaluations.len(),
    );
    for ((k, lo, hi), v) in r.free.iter().zip(&w.point) {
        s.push_str(&format!("| `{k}` | {lo} – {hi} | {v:.6} |\n"));
    }
    s.push_str("\n## Per generation\n\nThe largest objective among the candidates inside the hypotheses, and their smallest margin.\n\n| generation | inside | best objective | smallest margin |\n|---:|---:|---:|---:|\n");
    let gens = r
        .evaluations
        .iter()
        .map(|e| e.generation)
        .max()
        .unwrap_or(0)
        + 1;
    for g in 0..gens {
        let es: Vec<&Evaluation> = r
            .evaluations
            .iter()
            .filter(|e| e.generation == g && (e.inside || !r.require_conditions))
            .collect();
        let best = es.iter().filter_map(|e| e.objective).max_by(f64::total_cmp);
        let margin = es
            .iter()
            .filter_map(|e| e.min_rel_margin)
            .min_by(f64::total_cmp);
        s.push_str(&format!(
            "| {} | {} | {} | {} |\n",
            g + 1,
            es.len(),
            opt(best),
            opt(margin)
        ));
    }
    s
}

/// Where `falsify` writes, for the command's message.
pub fn describe(out: &Path) -> PathBuf {
    out.join("README.md")
}
