//! `tuning.method = "cmaes"`: every law's gains searched over continuous ranges by a seeded
//! CMA-ES ([`crate::studies::cmaes`]) with the same number of evaluations for every law, once per
//! constraint (`"free"`, `"bound"`), ranked lexicographically (`docs/comparison.md`, *The
//! search*).
//!
//! A range is written in a `[[variants]]` entry in place of a value:
//! `design = { k = { tune = [0.05, 0.95] } }`, `law = { k_p = { tune = [0.1, 100.0], scale =
//! "log" } }`. The search runs in the unit cube of the entry's ranges (a log range is searched
//! in `ln`), starts at its centre with step size 0.3, and each generation of every law runs as
//! one sweep on the tuning set (`OUT/tuning-ARM-CONSTRAINT-gNN.arrow`): candidate `c` of
//! generation `g` is the variant `LABEL[gG.cC]`.

use std::collections::BTreeMap;

use super::{
    Arm, Candidate, LawTuning, ObjectiveTerm, STATISTICS, TuneError, TuneOptions, TunePlan, better,
    chosen_entry, claims_bound, parse_arm, run_or_keep, spec_err, statistic,
};
use crate::analysis::summary::{GroupSummary, summarize};
use crate::error::InputError;
use crate::mc::engine::Options;
use crate::store::table::Table;
use crate::studies::cmaes::Cmaes;
use crate::sweep::SpecError;
use crate::sweep::spec::TuningSpec;

/// One tuned key of an entry and its range.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Range {
    /// Relative to the entry: `design.k`, `law.k_p`, `switching.phi`.
    pub key: String,
    pub lo: f64,
    pub hi: f64,
    /// Searched in `ln` (the range spans decades).
    pub log: bool,
}

impl Range {
    /// The value at position `u` in `[0, 1]` of the range.
    pub fn value(&self, u: f64) -> f64 {
        if self.log {
            (self.lo.ln() + u * (self.hi.ln() - self.lo.ln())).exp()
        } else {
            self.lo + u * (self.hi - self.lo)
        }
    }

    /// The position in `[0, 1]` of `x`.
    pub fn unit(&self, x: f64) -> f64 {
        if self.log {
            (x.ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln())
        } else {
            (x - self.lo) / (self.hi - self.lo)
        }
    }
}

/// Within this share of a range's width of an end, a chosen value is reported on that edge.
pub(crate) const EDGE: f64 = 0.01;

/// A tuning of every law: without a constraint, or under the velocity bound for all.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Constraint {
    Free,
    Bound,
}

impl Constraint {
    pub fn name(self) -> &'static str {
        match self {
            Constraint::Free => "free",
            Constraint::Bound => "bound",
        }
    }
}

/// The checked `cmaes` settings.
#[derive(Debug, Clone)]
pub struct Cma {
    pub evaluations: usize,
    pub population: usize,
    pub constraints: Vec<Constraint>,
    /// Per `[[variants]]` entry, its ranges (empty: the entry is evaluated as written).
    pub ranges: Vec<Vec<Range>>,
}

impl Cma {
    pub fn generations(&self) -> usize {
        self.evaluations / self.population
    }
}

const TUNED_TABLES: [&str; 4] = ["law", "design", "switching", "gains"];

/// The `{ tune = [lo, hi] }` values of every `[[variants]]` entry of `root`, each replaced by
/// its range's centre (so the sweep parses and the start point is checked like any value).
pub(super) fn extract_ranges(root: &mut toml::Table) -> Result<Vec<Vec<Range>>, SpecError> {
    let Some(toml::Value::Array(entries)) = root.get_mut("variants") else {
        return Ok(vec![]);
    };
    let mut all = Vec::new();
    for (i, e) in entries.iter_mut().enumerate() {
        let mut ranges = Vec::new();
        if let Some(e) = e.as_table_mut() {
            for t in TUNED_TABLES {
                let Some(toml::Value::Table(sub)) = e.get_mut(t) else {
                    continue;
                };
                for (k, v) in sub.iter_mut() {
                    let Some(spec) = v.as_table().filter(|x| x.contains_key("tune")) else {
                        continue;
                    };
                    let key = format!("variants[{i}].{t}.{k}");
                    let r = range_of(spec, &format!("{t}.{k}"), &key)?;
                    *v = toml::Value::Float(r.value(0.5));
                    ranges.push(r);
                }
            }
        }
        all.push(ranges);
    }
    Ok(all)
}

fn range_of(spec: &toml::Table, rel: &str, key: &str) -> Result<Range, SpecError> {
    if let Some(other) = spec.keys().find(|k| *k != "tune" && *k != "scale") {
        return Err(spec_err(
            key,
            format!(
                "unknown key `{other}` in a range: write {{ tune = [lo, hi] }} or {{ tune = [lo, hi], scale = \"log\" }}"
            ),
        ));
    }
    let ends: Option<Vec<f64>> = spec["tune"].as_array().and_then(|a| {
        a.iter()
            .map(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)))
            .collect()
    });
    let Some([lo, hi]) = ends
        .as_deref()
        .map(|e| <[f64; 2]>::try_from(e).ok())
        .flatten()
    else {
        return Err(spec_err(
            &format!("{key}.tune"),
            "expected two numbers [lo, hi]",
        ));
    };
    let log = match spec.get("scale").map(|s| s.as_str()) {
        None | Some(Some("linear")) => false,
        Some(Some("log")) => true,
        Some(_) => {
            return Err(spec_err(
                &format!("{key}.scale"),
                "expected \"linear\" or \"log\"",
            ));
        }
    };
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(spec_err(
            &format!("{key}.tune"),
            format!("[{lo}, {hi}]: a range needs finite ends with lo < hi"),
        ));
    }
    if log && lo <= 0.0 {
        return Err(spec_err(
            &format!("{key}.tune"),
            format!("[{lo}, {hi}]: a log range needs lo > 0"),
        ));
    }
    Ok(Range {
        key: rel.to_string(),
        lo,
        hi,
        log,
    })
}

/// Checks the `cmaes` settings of `[tuning]`.
pub(super) fn settings(t: &TuningSpec, ranges: Vec<Vec<Range>>) -> Result<Cma, SpecError> {
    let population = t.population.unwrap_or(8);
    if population < 4 {
        return Err(spec_err(
            "tuning.population",
            format!(
                "{population}: CMA-ES ranks a generation and recombines its better half: give at least 4"
            ),
        ));
    }
    let evaluations = t.evaluations.unwrap_or(48);
    if evaluations == 0 || evaluations % population != 0 {
        return Err(spec_err(
            "tuning.evaluations",
            format!(
                "{evaluations}: the budget per law must be a positive multiple of tuning.population ({population}), so that every law gets the same whole generations"
            ),
        ));
    }
    let names = t
        .constraints
        .clone()
        .unwrap_or_else(|| vec!["free".into(), "bound".into()]);
    let mut constraints = Vec::new();
    for (i, n) in names.iter().enumerate() {
        let c = match n.as_str() {
            "free" => Constraint::Free,
            "bound" => Constraint::Bound,
            _ => {
                return Err(spec_err(
                    &format!("tuning.constraints[{i}]"),
                    format!("`{n}`: expected \"free\" or \"bound\""),
                ));
            }
        };
        if constraints.contains(&c) {
            return Err(spec_err(
                &format!("tuning.constraints[{i}]"),
                format!("`{n}` is listed twice"),
            ));
        }
        constraints.push(c);
    }
    if constraints.is_empty() {
        return Err(spec_err(
            "tuning.constraints",
            "no constraint: give \"free\", \"bound\" or both",
        ));
    }
    if ranges.iter().all(|r| r.is_empty()) {
        return Err(spec_err(
            "variants",
            "`cmaes` searches the { tune = [lo, hi] } ranges of the [[variants]] entries, and none has one",
        ));
    }
    Ok(Cma {
        evaluations,
        population,
        constraints,
        ranges,
    })
}

/// A law that claims the velocity bound is searched strictly inside its proven region: the
/// design fractions of the strict inequalities (`alpha`, `m`, `k`) in `(0, 1)`, `z` in
/// `(0, 1]`, the exponent `gamma` above 1.
pub(super) fn check_proven_region(
    arm: &Arm,
    cma: &Cma,
    labels: &[String],
) -> Result<(), SpecError> {
    for (i, ranges) in cma.ranges.iter().enumerate() {
        let Some(v) = arm.tuning.variants.iter().find(|v| v.base == labels[i]) else {
            continue;
        };
        if !claims_bound(v) {
            continue;
        }
        for r in ranges {
            let (ok, what) = match r.key.as_str() {
                "design.alpha" | "design.m" | "design.k" => (
                    r.lo > 0.0 && r.hi < 1.0,
                    "inside (0, 1): its inequality is strict",
                ),
                "design.z" => (r.lo > 0.0 && r.hi <= 1.0, "inside (0, 1]"),
                "design.gamma" => (r.lo > 1.0, "above 1: gamma_i > 1 is strict"),
                _ => (true, ""),
            };
            if !ok {
                return Err(spec_err(
                    &format!("variants[{i}].{}.tune", r.key),
                    format!(
                        "[{}, {}]: `{}` claims the velocity bound, so its search stays strictly in the proven region: the fraction {} must lie {what}",
                        r.lo, r.hi, labels[i], r.key
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The ranking terms of a constraint: under `bound` the violation rate first, then the
/// objective, then IAE and t100 (unless the objective names them already).
pub(super) fn terms(objective: &[ObjectiveTerm], c: Option<Constraint>) -> Vec<ObjectiveTerm> {
    let mut t = Vec::new();
    if c == Some(Constraint::Bound) {
        t.push(ObjectiveTerm {
            maximize: false,
            statistic: "violation_rate".into(),
        });
    }
    t.extend(objective.iter().cloned());
    for s in TIE_BREAK {
        if !t.iter().any(|x| x.statistic == s) {
            t.push(ObjectiveTerm {
                maximize: false,
                statistic: s.into(),
            });
        }
    }
    t
}

/// The secondary objective that breaks ties: `min iae_mean`, then `min t100_rmst`.
pub(crate) const TIE_BREAK: [&str; 2] = ["iae_mean", "t100_rmst"];

/// Every statistic of a candidate's rows.
pub(super) fn stats_of(g: Option<&&GroupSummary>) -> BTreeMap<String, Option<f64>> {
    STATISTICS
        .iter()
        .map(|(n, _)| (n.to_string(), g.and_then(|g| statistic(g, n))))
        .collect()
}

/// What one (arm, constraint) search produced.
pub(super) struct Searched {
    pub laws: Vec<LawTuning>,
    pub rows: usize,
    pub failed: usize,
    pub files: Vec<String>,
}

/// Searches every law's ranges on `arm`'s tuning set under `constraint`.
pub(super) fn search_arm(
    plan: &TunePlan,
    cma: &Cma,
    arm: &Arm,
    arm_index: usize,
    constraint: Constraint,
    opts: &TuneOptions,
    run_opts: &dyn Fn(std::path::PathBuf, &str) -> Options,
) -> Result<Searched, TuneError> {
    let labels = plan.labels();
    let ci = cma
        .constraints
        .iter()
        .position(|&c| c == constraint)
        .unwrap_or(0);
    let mut es: Vec<Option<Cmaes>> = cma
        .ranges
        .iter()
        .enumerate()
        .map(|(l, r)| {
            (!r.is_empty()).then(|| {
                let stream = ((arm_index as u64 * 4 + ci as u64) << 16) + l as u64;
                Cmaes::centred(r.len(), cma.population, plan.seed, stream)
            })
        })
        .collect();
    let mut found: Vec<Vec<Candidate>> = vec![Vec::new(); labels.len()];
    let terms = terms(&plan.objective, Some(constraint));
    let (mut rows, mut failed, mut files) = (0, 0, Vec::new());
    for g in 0..cma.generations() {
        let asked: Vec<Option<Vec<Vec<f64>>>> =
            es.iter_mut().map(|e| e.as_mut().map(|e| e.ask())).collect();
        let sweep = generation_sweep(plan, cma, arm, arm_index, constraint, g, &asked)?;
        let file = opts.out.join(format!(
            "tuning-{}-{}-g{:02}.arrow",
            arm.name,
            constraint.name(),
            g + 1
        ));
        let (r, f) = run_or_keep(
            &sweep,
            &run_opts(
                file.clone(),
                &format!("tuning, {}, generation {}", constraint.name(), g + 1),
            ),
        )?;
        (rows, failed) = (rows + r, failed + f);
        files.push(super::file_name(&file));
        let table = Table::read(&file)?;
        let groups = summarize(&table, &["variant".to_string()])?;
        let by_label: BTreeMap<&str, &GroupSummary> = groups
            .iter()
            .map(|s| (s.group.strip_prefix("variant=").unwrap_or(&s.group), s))
            .collect();
        for (l, xs) in asked.iter().enumerate() {
            let Some(xs) = xs else { continue };
            let start = found[l].len();
            for (c, u) in xs.iter().enumerate() {
                let label = candidate_label(&labels[l], g, c);
                let grp = by_label.get(label.as_str());
                let violations = grp.and_then(|s| s.v_beyond_allowance).map(|r| r.count);
                found[l].push(Candidate {
                    label,
                    point: point_of(&cma.ranges[l], u),
                    runs: grp.map(|s| s.runs).unwrap_or(0),
                    stats: stats_of(grp),
                    admissible: constraint == Constraint::Free || violations == Some(0),
                    rank: 0,
                });
            }
            let batch = &found[l][start..];
            let mut order: Vec<usize> = (0..batch.len()).collect();
            order.sort_by(|&a, &b| better(&terms, &batch[a], &batch[b]));
            if let Some(e) = es[l].as_mut() {
                e.tell(&order);
            }
        }
    }
    let laws = labels
        .iter()
        .enumerate()
        .map(|(l, label)| law_tuning(cma, arm, l, label, &terms, std::mem::take(&mut found[l])))
        .collect();
    Ok(Searched {
        laws,
        rows,
        failed,
        files,
    })
}

fn candidate_label(label: &str, g: usize, c: usize) -> String {
    format!("{label}[g{}.c{}]", g + 1, c + 1)
}

fn point_of(ranges: &[Range], u: &[f64]) -> Vec<(String, f64)> {
    ranges
        .iter()
        .zip(u)
        .map(|(r, &x)| (r.key.clone(), r.value(x)))
        .collect()
}

/// The law's record: every evaluated candidate ranked, the best chosen, its edges.
fn law_tuning(
    cma: &Cma,
    arm: &Arm,
    l: usize,
    label: &str,
    terms: &[ObjectiveTerm],
    mut candidates: Vec<Candidate>,
) -> LawTuning {
    let claims = arm
        .tuning
        .variants
        .iter()
        .find(|v| v.base == label)
        .is_some_and(claims_bound);
    let mut order: Vec<usize> = (0..candidates.len()).collect();
    // Stable: a complete tie (every term equal, IAE and t100 included) keeps the order of
    // evaluation.
    order.sort_by(|&a, &b| better(terms, &candidates[a], &candidates[b]));
    for (r, &i) in order.iter().enumerate() {
        candidates[i].rank = r + 1;
    }
    let best = order.first().map(|&i| &candidates[i]);
    let ranges = cma.ranges[l].clone();
    let chosen_point = best.map(|b| b.point.clone()).unwrap_or_default();
    let edges = ranges
        .iter()
        .zip(&chosen_point)
        .filter_map(|(r, (_, x))| {
            let u = r.unit(*x);
            if u <= EDGE {
                Some(format!("{} lower", r.key))
            } else if u >= 1.0 - EDGE {
                Some(format!("{} upper", r.key))
            } else {
                None
            }
        })
        .collect();
    let note = match best {
        None => Some("no range: evaluated as written".to_string()),
        Some(b) if !b.admissible => Some(
            "no candidate kept the velocity bound on every tuning run: the one with the fewest violations is evaluated".into(),
        ),
        Some(_) => None,
    };
    LawTuning {
        law: label.to_string(),
        claims_velocity_bound: claims,
        chosen: best
            .map(|b| b.label.clone())
            .unwrap_or_else(|| label.to_string()),
        chosen_point,
        note,
        candidates,
        ranges,
        edges,
    }
}

/// The tuning sweep of one generation: every law's samples as variants, on the tuning set.
fn generation_sweep(
    plan: &TunePlan,
    cma: &Cma,
    arm: &Arm,
    arm_index: usize,
    constraint: Constraint,
    g: usize,
    asked: &[Option<Vec<Vec<f64>>>],
) -> Result<crate::sweep::Sweep, InputError> {
    let mut t = arm.table.clone();
    t.insert("runs".into(), toml::Value::Integer(plan.tuning_runs as i64));
    t.insert(
        "replicate_offset".into(),
        toml::Value::Integer(plan.replicate_offset as i64),
    );
    t.insert(
        "name".into(),
        toml::Value::String(format!(
            "{}-tune-{}-{}-g{:02}",
            plan.name,
            arm.name,
            constraint.name(),
            g + 1
        )),
    );
    let labels = plan.labels();
    let mut variants = Vec::new();
    for (l, xs) in asked.iter().enumerate() {
        let Some(xs) = xs else { continue };
        for (c, u) in xs.iter().enumerate() {
            let mut e = chosen_entry(&plan.entries[l], &point_of(&cma.ranges[l], u));
            e.insert(
                "label".into(),
                toml::Value::String(candidate_label(&labels[l], g, c)),
            );
            variants.push(toml::Value::Table(e));
        }
    }
    t.insert("variants".into(), toml::Value::Array(variants));
    let spec = plan.spec_of_arm(arm_index);
    parse_arm(&t, &plan.path, arm_index, spec)
}
