//! `robustness`: the report of the robustness study beyond the paper (`docs/effects.md`).
//!
//! Each input file is one sweep whose only grid axis is the level of one implementation effect
//! (`[effects]`, e.g. `delay = [0, 2, 5, ...]`), so every level runs the same scenarios. For
//! every variant and level the report gives:
//! - the consensus rate with its Wilson 95 % interval;
//! - the consensus time as a right-censored time: the Kaplan–Meier median with its 95 %
//!   interval, and the restricted mean ± SE;
//! - the share of runs whose velocity left the bounds by more than the sampling allowance
//!   `h a_max`, with its Wilson interval, and the largest excess;
//! - the median chattering.
//!
//! For each effect and variant it states where the guarantees break, judged by the Wilson
//! 95 % intervals and not by point estimates ([`break_level`]): the first level, in order of
//! severity, whose interval lies wholly beyond the threshold (the velocity-violation rate
//! above 5 %; the consensus rate below 95 % and below 50 %). Where no level is wholly beyond
//! and one straddles the threshold, the report says "not resolved at N runs" instead of naming
//! a level.
//!
//! The steady-state disagreement `disagreement_tail` (the mean of `D` over the last tenth of
//! the horizon) is given per level beside the consensus rate: its median with the
//! order-statistic 95 % interval.
//!
//! Each effect also gets a figure, `robustness_<effect>.svg` (and its PNG), of both rates
//! against the level.
//!
//! "None up to L" means that at every level of the grid, up to the most severe one `L`, the
//! interval lies wholly on the safe side of the threshold.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::analysis::error::ReportError;
use crate::analysis::report::{cell, km_time, rate_ci, sci};
use crate::analysis::summary::{GroupSummary, rmst_text, summarize};
use crate::error::OutputError;
use crate::stats::Rate;
use crate::store::keys;
use crate::store::table::{Table, TableError};
use crate::sweep::Sweep;
use crate::sweep::param::GridAxis;

/// The velocity-violation rate above which the bound counts as broken.
pub(crate) const VELOCITY_BREAKS_ABOVE: f64 = 0.05;
/// The consensus rate below which consensus counts as lost.
pub(crate) const CONSENSUS_LOST_BELOW: f64 = 0.5;
/// The consensus rate below which consensus counts as degraded.
pub(crate) const CONSENSUS_DEGRADED_BELOW: f64 = 0.95;

/// One level of one variant.
#[derive(Debug, Clone)]
pub struct Level {
    pub value: f64,
    /// The level as the report writes it (the value, or the word of a text axis).
    pub label: String,
    pub summary: GroupSummary,
}

/// One variant's statistics over the levels, in order of severity.
#[derive(Debug, Clone)]
pub struct Curve {
    pub variant: String,
    pub levels: Vec<Level>,
}

/// Which way a rate breaks its threshold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Side {
    /// A rate that must stay low (violations): broken when the interval is wholly above.
    Above,
    /// A rate that must stay high (consensus): broken when the interval is wholly below.
    Below,
}

/// Where a rate breaks its threshold over a curve's levels, judged by Wilson 95 % intervals,
/// never by the point estimate alone.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Verdict<'a> {
    /// `at`: the first level, in order of severity, whose interval lies wholly beyond the
    /// threshold; `unresolved_from`: an earlier level whose interval straddles it (the
    /// break may start there).
    Breaks {
        at: &'a Level,
        unresolved_from: Option<&'a Level>,
    },
    /// Every level's interval lies wholly on the safe side.
    Holds,
    /// No level's interval is wholly beyond the threshold, and `first`'s (the first of them)
    /// straddles it: the runs do not tell.
    NotResolved { first: &'a Level },
}

/// [`Verdict`] by level index over `rates`, in order of severity: `Ok(Some((at,
/// straddling)))` breaks at `at`, `Ok(None)` holds, `Err(first)` is not resolved. A level
/// without a rate (no simulated row) counts as straddling.
pub(crate) fn break_index(
    rates: &[Option<Rate>],
    threshold: f64,
    side: Side,
) -> Result<Option<(usize, Option<usize>)>, usize> {
    let mut straddles = None;
    for (i, r) in rates.iter().enumerate() {
        let (beyond, safe) = match (r, side) {
            (None, _) => (false, false),
            (Some(r), Side::Above) => (r.lo > threshold, r.hi <= threshold),
            (Some(r), Side::Below) => (r.hi < threshold, r.lo >= threshold),
        };
        if beyond {
            return Ok(Some((i, straddles)));
        }
        if !safe && straddles.is_none() {
            straddles = Some(i);
        }
    }
    match straddles {
        Some(first) => Err(first),
        None => Ok(None),
    }
}

/// The break level of `rate` against `threshold` over `c`'s levels ([`Verdict`]).
pub(crate) fn break_level<'a>(
    c: &'a Curve,
    rate: impl Fn(&GroupSummary) -> Option<Rate>,
    threshold: f64,
    side: Side,
) -> Verdict<'a> {
    let rates: Vec<Option<Rate>> = c.levels.iter().map(|l| rate(&l.summary)).collect();
    match break_index(&rates, threshold, side) {
        Ok(Some((at, from))) => Verdict::Breaks {
            at: &c.levels[at],
            unresolved_from: from.map(|i| &c.levels[i]),
        },
        Ok(None) => Verdict::Holds,
        Err(first) => Verdict::NotResolved {
            first: &c.levels[first],
        },
    }
}

impl Curve {
    /// Where the velocity bound breaks: the violation rate wholly above 5 %.
    pub(crate) fn velocity_breaks(&self) -> Verdict<'_> {
        break_level(
            self,
            |s| s.v_beyond_allowance,
            VELOCITY_BREAKS_ABOVE,
            Side::Above,
        )
    }
    /// Where consensus is lost: the consensus rate wholly below 50 %.
    pub(crate) fn consensus_lost(&self) -> Verdict<'_> {
        break_level(self, |s| s.consensus, CONSENSUS_LOST_BELOW, Side::Below)
    }
    /// Where consensus degrades: the consensus rate wholly below 95 %.
    pub(crate) fn consensus_degraded(&self) -> Verdict<'_> {
        break_level(self, |s| s.consensus, CONSENSUS_DEGRADED_BELOW, Side::Below)
    }
}

/// One effect's sweep and its curves.
#[derive(Debug, Clone)]
pub struct EffectStudy {
    pub path: PathBuf,
    pub sweep: String,
    /// The grid key, e.g. `effects.delay`.
    pub key: String,
    /// The sweep file's first comment line: what the effect is.
    pub title: String,
    /// Levels run from the largest value to the smallest (the rate limit: smaller is harsher).
    pub descending: bool,
    pub runs: usize,
    pub horizon: Option<f64>,
    pub commit: String,
    pub curves: Vec<Curve>,
    /// `effects.world`: every metric, continuous minus held, run by run.
    pub paired: Option<String>,
    /// The figure's x axis description: the effect, what its level is, and its unit.
    pub axis: String,
    /// Set by [`write`] when two studies share a key: the sweep's name without `robustness_`.
    pub id: Option<String>,
}

/// What the level of effect `key` is and its unit, for the figure's axis (the sweep's
/// text gives the noise kind, its `step` the length of a control sample).
fn level_axis(key: &str, text: &str, step: f64) -> String {
    let noise = text
        .parse::<toml::Table>()
        .ok()
        .and_then(|v| Some(v.get("effects")?.get("noise")?.as_str()?.to_string()))
        .unwrap_or_else(|| "gaussian".into());
    let density = text
        .parse::<toml::Table>()
        .ok()
        .and_then(|v| Some(v.get("effects")?.get("noise_scale")?.as_str()? == "density"))
        .unwrap_or(false);
    let spread = if noise == "uniform" {
        "half-width"
    } else {
        "std. dev."
    };
    let h = crate::analysis::chart::tick_label(step * 1e3);
    // A density's unit is the quantity's per sqrt(s); a sample's level its own.
    let noise_axis = |what: &str, unit: &str| {
        if density {
            format!("{what} noise density ({unit} / sqrt(s), h = {h} ms)")
        } else {
            format!("{what} noise, {noise} {spread} ({unit}, h = {h} ms)")
        }
    };
    match key.trim_start_matches("effects.") {
        "delay" => format!("delay (control samples, h = {h} ms)"),
        "p_loss" => "packet-loss probability (–)".into(),
        "noise_velocity" => noise_axis("velocity", "v"),
        "noise_position" => noise_axis("position", "x"),
        "noise_received" => noise_axis("received-x", "x"),
        "design.m" => "margin m, fraction of (v_max - v_min)/2 (–)".into(),
        "quantisation_step" => "quantisation step q (units of x)".into(),
        "rate_limit" => "rate limit of u (units of u per s)".into(),
        "actuator_lag" => "actuator lag T_a (s)".into(),
        "world" => "model of the plant between samples (–)".into(),
        other => format!("{other} (units of the [effects] key, docs/effects.md)"),
    }
}

fn bad(t: &Table, what: &'static str) -> ReportError {
    ReportError::Table(TableError::Argument {
        path: t.path.clone(),
        arg: "its sweep (the file's metadata)".into(),
        reason: format!("not one effect's robustness sweep: it needs {what}"),
    })
}

/// Reads one effect's results file.
pub fn study(path: &Path) -> Result<EffectStudy, ReportError> {
    let t = Table::read(path)?;
    let text = t
        .metadata
        .get(keys::SWEEP_TEXT)
        .ok_or_else(|| bad(&t, "a results file with its sweep embedded"))?;
    let sweep = Sweep::parse(text, path).map_err(|_| bad(&t, "a sweep that parses"))?;
    // A numeric level, or the world (`held`, `continuous`: levels 0 and 1).
    let (key, values, words): (&String, Vec<f64>, Option<&Vec<String>>) = match &sweep.axes[..] {
        [GridAxis::Num { key, values }] => (key, values.clone(), None),
        [GridAxis::Text { key, values }] if key == "effects.world" => (
            key,
            (0..values.len()).map(|i| i as f64).collect(),
            Some(values),
        ),
        _ => {
            return Err(bad(
                &t,
                "a sweep with exactly one grid axis, the level of one [effects] key",
            ));
        }
    };
    let descending = key == "effects.rate_limit";
    let title = text
        .lines()
        .next()
        .and_then(|l| l.strip_prefix('#'))
        .unwrap_or("")
        .trim()
        .to_string();
    let groups = summarize(&t, &["variant".into(), "grid_point".into()])?;
    let by: BTreeMap<&str, &GroupSummary> = groups.iter().map(|g| (g.group.as_str(), g)).collect();
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| {
        let o = values[a].total_cmp(&values[b]);
        if descending { o.reverse() } else { o }
    });
    let mut curves = Vec::new();
    for v in &sweep.variants {
        let mut levels = Vec::new();
        for &g in &order {
            if let Some(s) = by.get(format!("variant={}, grid_point={g}", v.label).as_str()) {
                levels.push(Level {
                    value: values[g],
                    label: words.map_or_else(|| value(values[g]), |w| w[g].clone()),
                    summary: (*s).clone(),
                });
            }
        }
        curves.push(Curve {
            variant: v.label.clone(),
            levels,
        });
    }
    Ok(EffectStudy {
        id: None,
        axis: level_axis(key, text, sweep.step),
        path: path.to_path_buf(),
        sweep: sweep.name.clone(),
        key: key.clone(),
        title,
        descending,
        runs: sweep.runs,
        horizon: crate::analysis::summary::horizon(&t),
        commit: t.metadata.get(keys::COMMIT).cloned().unwrap_or_default(),
        paired: match words {
            Some(w) => Some(paired_worlds(
                &t,
                w,
                &sweep
                    .variants
                    .iter()
                    .map(|v| v.label.clone())
                    .collect::<Vec<_>>(),
            )?),
            None => None,
        },
        curves,
    })
}

/// The median steady-state disagreement with its interval, `2.1e-3 (1.9e-3 – 2.4e-3)`.
fn tail_text(g: &GroupSummary) -> String {
    match &g.disagreement_tail {
        Some(m) => match (m.lo, m.hi) {
            (Some(lo), Some(hi)) => format!("{} ({} – {})", sci(m.median), sci(lo), sci(hi)),
            _ => sci(m.median),
        },
        None => "–".into(),
    }
}

fn value(x: f64) -> String {
    let s = format!("{x}");
    if s.len() > 8 { format!("{x:e}") } else { s }
}

/// A short tick label: `1e-3` for 0.001, `1e6` for 1000000.
fn tick(x: f64) -> String {
    if x != 0.0 && (x.abs() < 0.01 || x.abs() >= 1e4) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

impl EffectStudy {
    /// The effect's key without `effects.`.
    pub fn name(&self) -> &str {
        self.key.trim_start_matches("effects.")
    }

    /// The study's name in the report and its figure's file: the effect's
    /// ([`EffectStudy::name`]), `.` written `_`, unless another study of the report has the
    /// same key; then the sweep's name without `robustness_`.
    pub fn id(&self) -> String {
        self.id
            .clone()
            .unwrap_or_else(|| self.name().replace('.', "_"))
    }

    fn last(&self, c: &Curve) -> String {
        c.levels
            .last()
            .map(|l| l.label.clone())
            .unwrap_or_else(|| "–".into())
    }

    /// The threshold cell: the break level and the rate there, "none up to L", or "not
    /// resolved at N runs".
    fn threshold(
        &self,
        c: &Curve,
        v: Verdict<'_>,
        stat: impl Fn(&GroupSummary) -> String,
    ) -> String {
        match v {
            Verdict::Breaks {
                at,
                unresolved_from,
            } => {
                let mut s = format!("{} ({})", at.label, stat(&at.summary));
                if let Some(u) = unresolved_from {
                    let _ = write!(s, "; not resolved from {} ({})", u.label, stat(&u.summary));
                }
                s
            }
            Verdict::Holds => format!("none up to {}", self.last(c)),
            Verdict::NotResolved { first } => format!(
                "not resolved at {} runs (from {}: {})",
                first.summary.runs,
                first.label,
                stat(&first.summary)
            ),
        }
    }

    fn thresholds_row(&self, c: &Curve) -> String {
        format!(
            "| `{}` | `{}` | {} | {} | {} |\n",
            self.id(),
            cell(&c.variant),
            self.threshold(c, c.velocity_breaks(), |s| rate_ci(&s.v_beyond_allowance)),
            self.threshold(c, c.consensus_degraded(), |s| rate_ci(&s.consensus)),
            self.threshold(c, c.consensus_lost(), |s| rate_ci(&s.consensus)),
        )
    }

    fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "| variant | {} | consensus (95 % CI) | D tail median (95 % CI) | KM median ct (s) (95 % CI) | RMST ± SE (s) | v > allow. (95 % CI) | max v excess | chattering median (1/s) |",
            self.name()
        );
        s.push_str("|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
        for c in &self.curves {
            for l in &c.levels {
                let g = &l.summary;
                let km = &g.consensus_time_km;
                let q = &km.median;
                let ct = format!(
                    "{} ({} – {})",
                    km_time(q.estimate, km),
                    km_time(q.lo, km),
                    km_time(q.hi, km)
                );
                let _ = writeln!(
                    s,
                    "| `{}` | {} | {} | {} | {} | {} | {} | {} | {} |",
                    cell(&c.variant),
                    l.label,
                    rate_ci(&g.consensus),
                    tail_text(g),
                    ct,
                    rmst_text(km, 2),
                    rate_ci(&g.v_beyond_allowance),
                    sci(g.max_v_excess),
                    g.chattering_median.map(sci).unwrap_or_else(|| "–".into()),
                );
            }
        }
        s
    }
}

/// What `write` wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustnessReport {
    pub readme: PathBuf,
    pub figures: Vec<PathBuf>,
    pub effects: usize,
}

/// Writes `out/README.md` for the effect studies in `paths`.
pub fn write(paths: &[PathBuf], out: &Path) -> Result<RobustnessReport, ReportError> {
    let mut studies: Vec<EffectStudy> = paths.iter().map(|p| study(p)).collect::<Result<_, _>>()?;
    // Two studies of one key (i.i.d. and bursty loss, two quantisation set-ups) go by their
    // sweeps' names.
    let keys: Vec<String> = studies.iter().map(|st| st.key.clone()).collect();
    for st in &mut studies {
        if keys.iter().filter(|k| **k == st.key).count() > 1 {
            st.id = Some(
                st.sweep
                    .strip_prefix("robustness_")
                    .unwrap_or(&st.sweep)
                    .to_string(),
            );
        }
    }
    std::fs::create_dir_all(out).map_err(|source| OutputError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let mut s = String::from("# Robustness beyond the paper: implementation effects\n\n");
    s.push_str(
        "Each effect of `docs/effects.md` on its own, with its level as the only grid axis of one sweep \
(`sweeps/robustness/`), so every level runs the same scenarios. With any effect on, no theorem of the \
paper covers a run: these are measurements, not checks of a claim. Consensus time is right-censored at \
the horizon (Kaplan–Meier median with its 95 % interval, restricted mean ± SE); rates carry Wilson 95 % \
intervals; a velocity violation is a run whose velocity left `[v_min, v_max]` by more than the sampling \
allowance `h a_max` (`docs/theory.md`). Consensus means `D = max x - min x <= eps` (the sweep's \
`tolerances.consensus`, 0.01 by default) from some sample to the horizon: noise of the order of `eps` keeps `D` \
above it although the agents do not drift apart, so each level also gives the steady-state disagreement `disagreement_tail`, the mean of `D` over the last tenth of the horizon (its median over the runs, with the order-statistic 95 % interval). Definitions: `docs/statistics.md`.\n\n",
    );
    s.push_str("| effect | sweep | runs per level | levels | commit |\n|---|---|---:|---|---|\n");
    for st in &studies {
        let levels: Vec<String> = st
            .curves
            .first()
            .map(|c| c.levels.iter().map(|l| l.label.clone()).collect())
            .unwrap_or_default();
        let _ = writeln!(
            s,
            "| `{}` | `{}` | {} | {} | `{}` |",
            st.id(),
            st.sweep,
            st.runs,
            levels.join(", "),
            st.commit
        );
    }
    let _ = write!(
        s,
        "\n## Where the guarantees break\n\nFor each effect and law, in order of severity (the rate limit from large to small, every \
other effect from small to large), judged by the Wilson 95 % intervals and not by the point estimates: the \
velocity bound breaks at the first level whose violation rate's interval lies wholly above {:.0} % (its \
lower end above), and consensus degrades, or is lost, at the first level whose consensus rate's interval \
lies wholly below {:.0} %, or below {:.0} % (its upper end below). \"none up to L\": at every level up to the \
most severe one L the interval lies wholly on the safe side. \"not resolved at N runs\": no level's interval \
lies wholly beyond the threshold and one (the first named) straddles it, so N runs per level do not tell; \
\"not resolved from L\" beside a break level: an earlier level L straddles the threshold, and the break may \
start there.\n\n| effect | law | velocity bound broken (> {:.0} %) | consensus degraded (< {:.0} %) | consensus lost (< {:.0} %) |\n|---|---|---|---|---|\n",
        100.0 * VELOCITY_BREAKS_ABOVE,
        100.0 * CONSENSUS_DEGRADED_BELOW,
        100.0 * CONSENSUS_LOST_BELOW,
        100.0 * VELOCITY_BREAKS_ABOVE,
        100.0 * CONSENSUS_DEGRADED_BELOW,
        100.0 * CONSENSUS_LOST_BELOW,
    );
    for st in &studies {
        for c in &st.curves {
            s.push_str(&st.thresholds_row(c));
        }
    }
    for st in &studies {
        let _ = write!(
            s,
            "\n## `{}`\n\n{}\n\n{} runs per level, horizon {} s (`{}`).\n\n",
            st.id(),
            st.title,
            st.runs,
            st.horizon
                .map(|h| format!("{h}"))
                .unwrap_or_else(|| "–".into()),
            st.path.display()
        );
        let _ = write!(s, "<!-- figure {} -->\n\n", st.id());
        s.push_str(&st.table());
        if let Some(p) = &st.paired {
            s.push('\n');
            s.push_str(p);
        }
    }
    let mut figures = Vec::new();
    for st in &studies {
        let f = figure(st, out)?;
        s = s.replace(
            &format!("<!-- figure {} -->", st.id()),
            &format!("![{}]({})\n\n{}", f.title, f.file, f.caption),
        );
        figures.push(out.join(&f.file));
    }
    let readme = out.join("README.md");
    crate::io::write_text(&readme, &s)?;
    Ok(RobustnessReport {
        figures,
        readme,
        effects: studies.len(),
    })
}

/// The figure of one effect ([`crate::analysis::figures::robustness_curves`]).
fn figure(st: &EffectStudy, out: &Path) -> Result<crate::analysis::figures::Figure, ReportError> {
    let levels: Vec<String> = st
        .curves
        .first()
        .map(|c| {
            c.levels
                .iter()
                .map(|l| {
                    if st.key == "effects.world" {
                        l.label.clone()
                    } else {
                        tick(l.value)
                    }
                })
                .collect()
        })
        .unwrap_or_default();
    let curves: Vec<crate::analysis::figures::RateCurve> = st
        .curves
        .iter()
        .map(|c| {
            (
                c.variant.clone(),
                c.levels
                    .iter()
                    .map(|l| (l.summary.consensus, l.summary.v_beyond_allowance))
                    .collect(),
            )
        })
        .collect();
    crate::analysis::figures::robustness_curves(
        &st.id(),
        &crate::analysis::figures::Levels {
            labels: &levels,
            axis: &st.axis,
            ordered: st.key != "effects.world",
        },
        &curves,
        out,
    )
}

/// The world study's table: for each variant, the runs of the two worlds paired by
/// replicate (the same draws), and each metric's change `continuous - held`: its median and
/// its largest magnitude, and the runs whose consensus or velocity-bound outcome changed.
fn paired_worlds(t: &Table, words: &[String], order: &[String]) -> Result<String, ReportError> {
    let (Some(held), Some(cont)) = (
        words.iter().position(|w| w == "held"),
        words.iter().position(|w| w == "continuous"),
    ) else {
        return Ok(String::new());
    };
    let variant = t.str("variant")?;
    let grid = t.u64("grid_point")?;
    let rep = t.u64("replicate")?;
    let ct = t.f64("consensus_time")?;
    let within = t.bool("v_within_allowance")?;
    let metrics = [
        ("consensus time (s), both converged", "consensus_time"),
        ("peak abs v", "peak_abs_v"),
        ("v excess", "v_excess"),
        ("peak abs u", "peak_abs_u"),
        ("chattering (1/s)", "chattering"),
        ("final disagreement", "final_disagreement"),
    ];
    let cols: Vec<&[Option<f64>]> = metrics
        .iter()
        .map(|(_, c)| t.f64(c))
        .collect::<Result<_, _>>()?;
    // (variant, replicate) -> (held row, continuous row).
    let mut pairs: BTreeMap<(String, u64), (Option<usize>, Option<usize>)> = BTreeMap::new();
    for i in 0..t.rows {
        let (Some(v), Some(g), Some(r)) = (&variant[i], grid[i], rep[i]) else {
            continue;
        };
        let e = pairs.entry((v.clone(), r)).or_default();
        if g as usize == held {
            e.0 = Some(i);
        } else if g as usize == cont {
            e.1 = Some(i);
        }
    }
    let mut by_variant: BTreeMap<&str, Vec<(usize, usize)>> = BTreeMap::new();
    for ((v, _), (a, b)) in &pairs {
        if let (Some(a), Some(b)) = (a, b) {
            by_variant.entry(v.as_str()).or_default().push((*a, *b));
        }
    }
    let mut s = String::from(
        "Run by run, the same draws in both worlds (paired by replicate): how each metric changes \
when the plant sees `b(t)` and `tau(t)` inside the step instead of their values at the sample. \
Each cell is the median of `continuous - held` over the pairs, then the largest `abs(continuous - held)`.\n\n",
    );
    s.push_str("| variant | pairs | converged: held only / continuous only | velocity bound broken: held only / continuous only |");
    for (name, _) in &metrics {
        let _ = write!(s, " {name}: median Δ, max abs Δ |");
    }
    s.push_str("\n|---|---:|---:|---:|");
    s.push_str(&"---:|".repeat(metrics.len()));
    s.push('\n');
    for v in order {
        let Some(ps) = by_variant.get(v.as_str()) else {
            continue;
        };
        let conv = |i: usize| ct[i].is_some();
        let broke = |i: usize| within[i] == Some(false);
        let count = |f: &dyn Fn(usize) -> bool, a: bool| {
            ps.iter().filter(|&&(h, c)| f(h) == a && f(c) != a).count()
        };
        let _ = write!(
            s,
            "| `{}` | {} | {} / {} | {} / {} |",
            cell(v),
            ps.len(),
            count(&conv, true),
            count(&conv, false),
            count(&broke, true),
            count(&broke, false),
        );
        for col in &cols {
            let d: Vec<f64> = ps
                .iter()
                .filter_map(|&(h, c)| Some(col[c]? - col[h]?))
                .filter(|x| x.is_finite())
                .collect();
            let big = d.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            match crate::stats::median(&d) {
                Some(m) => {
                    let _ = write!(s, " {}, {} |", sci(m), sci(big));
                }
                None => s.push_str(" – |"),
            }
        }
        s.push('\n');
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::wilson;

    fn rates(counts: &[(usize, usize)]) -> Vec<Option<Rate>> {
        counts.iter().map(|&(k, n)| wilson(k, n)).collect()
    }

    #[test]
    fn two_violations_in_a_hundred_are_not_a_break() {
        // 2/100: Wilson 0.55 % to 7.0 %, which straddles 5 %.
        let r = rates(&[(0, 100), (2, 100)]);
        assert_eq!(break_index(&r, VELOCITY_BREAKS_ABOVE, Side::Above), Err(1));
    }

    #[test]
    fn sixty_violations_in_a_hundred_are_a_break() {
        // 60/100: Wilson 50.2 % to 69.1 %, wholly above 5 %.
        let r = rates(&[(0, 100), (60, 100)]);
        assert_eq!(
            break_index(&r, VELOCITY_BREAKS_ABOVE, Side::Above),
            Ok(Some((1, None)))
        );
        // After a straddling level the break is named with it.
        let r = rates(&[(0, 100), (2, 100), (60, 100)]);
        assert_eq!(
            break_index(&r, VELOCITY_BREAKS_ABOVE, Side::Above),
            Ok(Some((2, Some(1))))
        );
    }

    #[test]
    fn no_violation_in_a_hundred_holds_but_not_in_twenty() {
        // 0/100: upper end 3.7 % <= 5 %; 0/20: upper end 16.1 %, which straddles 5 %.
        assert_eq!(
            break_index(&rates(&[(0, 100)]), VELOCITY_BREAKS_ABOVE, Side::Above),
            Ok(None)
        );
        assert_eq!(
            break_index(&rates(&[(0, 20)]), VELOCITY_BREAKS_ABOVE, Side::Above),
            Err(0)
        );
    }

    #[test]
    fn consensus_is_lost_only_when_the_interval_is_wholly_below() {
        // 45/100 (35.6 % to 54.8 %) straddles 50 %; 30/100 (22.0 % to 39.5 %) is below it.
        let r = rates(&[(100, 100), (45, 100), (30, 100)]);
        assert_eq!(
            break_index(&r, CONSENSUS_LOST_BELOW, Side::Below),
            Ok(Some((2, Some(1))))
        );
        assert_eq!(
            break_index(
                &rates(&[(100, 100), (45, 100)]),
                CONSENSUS_LOST_BELOW,
                Side::Below
            ),
            Err(1)
        );
        // 100/100 (96.3 % to 100 %) is above 95 %: degraded at no level.
        assert_eq!(
            break_index(&rates(&[(100, 100)]), CONSENSUS_DEGRADED_BELOW, Side::Below),
            Ok(None)
        );
        // A level without runs tells nothing.
        assert_eq!(
            break_index(&[None], CONSENSUS_DEGRADED_BELOW, Side::Below),
            Err(0)
        );
    }
}
