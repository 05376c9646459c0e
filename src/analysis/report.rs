//! `report`: a results file as a folder with a Markdown page (`README.md`: the sweep, seed,
//! commit and command, the summary and comparison tables) and SVG figures (`figures.rs`).
//!
//! ```no_run
//! use consensus_mc::{analysis::report, store::table::Table};
//! let t = Table::read("results/ci.arrow".as_ref())?;
//! let r = report::write_report(&t, "results/ci-report".as_ref(), None)?;
//! println!("{} and {} figures", r.readme.display(), r.figures.len());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::path::{Path, PathBuf};

use super::compare::{self, Comparison};
pub use super::error::ReportError;
use super::figures::{self, Figure, Groups, NotDrawn};
use super::summary::{GroupSummary, summarize};
use crate::error::OutputError;
use crate::stats::{CensoredSummary, Rate};
use crate::store::keys;
use crate::store::table::Table;

/// What `write_report` wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportSummary {
    /// The Markdown page, `out/README.md`.
    pub readme: PathBuf,
    /// Every figure written, in the order of the page.
    pub figures: Vec<PathBuf>,
    /// The variant the others were compared with (`None` for a single variant).
    pub baseline: Option<String>,
    /// Rows of the table.
    pub rows: usize,
}

/// Writes `out/README.md` and the figures `out/*.svg` for the results table `t`; the
/// comparison is against `baseline` (default: the table's first variant).
pub fn write_report(
    t: &Table,
    out: &Path,
    baseline: Option<&str>,
) -> Result<ReportSummary, ReportError> {
    std::fs::create_dir_all(out).map_err(|source| OutputError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let groups = Groups::by_variant(t)?;
    let baseline = match baseline {
        Some(b) if !groups.names.iter().any(|n| n == b) => {
            return Err(ReportError::UnknownBaseline {
                path: t.path.clone(),
                baseline: b.into(),
                variants: groups.names.join(", "),
            });
        }
        Some(b) => Some(b.to_string()),
        None => groups.names.first().cloned(),
    };
    let summary = summarize(t, &["variant".into()])?;
    let comparison = match &baseline {
        Some(b) if groups.names.len() > 1 => Some(compare::compare(t, b)?),
        _ => None,
    };

    let horizon = super::summary::horizon(t);
    let drawn: Vec<figures::Drawing> = vec![
        figures::consensus_time_km(t, &groups, horizon, out)?,
        Ok(figures::peak_velocity(t, &groups, out)?),
        Ok(figures::chattering(t, &groups, out)?),
        figures::consensus_vs_connectivity(t, &groups, out)?,
    ];
    let (mut figs, mut skipped): (Vec<Figure>, Vec<NotDrawn>) = (Vec::new(), Vec::new());
    for d in drawn {
        match d {
            Ok(f) => figs.push(f),
            Err(n) => {
                // No file for a figure with nothing to show, not even an older one.
                for f in [
                    out.join(&n.file),
                    super::chart::png_path(&out.join(&n.file)),
                ] {
                    let _ = std::fs::remove_file(f);
                }
                skipped.push(n);
            }
        }
    }
    figs.extend(figures::boundary_layer(t, out)?);

    let page = page(
        t,
        &groups,
        &summary,
        baseline.as_deref(),
        comparison.as_deref(),
        &figs,
        &skipped,
    );
    let readme = out.join("README.md");
    crate::io::write_text(&readme, &page)?;
    Ok(ReportSummary {
        readme,
        figures: figs.iter().map(|f| out.join(&f.file)).collect(),
        baseline,
        rows: t.rows,
    })
}

/// The Markdown page.
fn page(
    t: &Table,
    groups: &Groups,
    summary: &[GroupSummary],
    baseline: Option<&str>,
    comparison: Option<&[Comparison]>,
    figs: &[Figure],
    skipped: &[NotDrawn],
) -> String {
    let mut s = header_markdown(t, groups);
    s.push_str(&stopping_markdown(t));
    s.push_str("\n## Summary per variant\n\n");
    let h = summary
        .iter()
        .find_map(|g| g.consensus_time_km.horizon)
        .map(|h| format!("{h} s"))
        .unwrap_or_else(|| "the horizon".into());
    s.push_str(&format!(
        "Consensus time is right-censored: a run that did not converge (or went non-finite) is \
         censored at the horizon ({h}); `> T` means beyond it. Intervals are 95 %: Wilson score \
         intervals for the rates (consensus of all runs, velocity beyond the allowance `h a_max` \
         of the simulated runs), Brookmeyer–Crowley intervals (log-log transform of the \
         Greenwood variance) for the Kaplan–Meier median; the restricted mean (RMST, the mean of \
         min(consensus time, horizon)) is given ± one standard error; the median over the \
         converged runs alone is conditional on converging. v > bound counts any excess, \
         sliding/bound is the largest sliding time over the fixed-time bound. Conditions hold: \
         the inequalities and the graph hypothesis of the result that covers the run hold; \
         admissible: that result is also one the paper proves (`proven`), so only these rows \
         test a theorem (an unproven extension, such as the filtered reference with asymmetric \
         bounds, or a switching term other than sgn, is never admissible).\n\n",
    ));
    s.push_str(&summary_markdown(summary));
    match (baseline, comparison) {
        (Some(b), Some(c)) => {
            s.push_str(&format!("\n## Against the baseline `{}`\n\n", cell(b)));
            s.push_str(
                "Paired by run (the variants share their scenarios). ΔRMST keeps every pair, \
                 censored or not: the difference of restricted mean consensus times (variant minus \
                 baseline) with a paired bootstrap 95 % interval (2000 resamples of runs, seeded); \
                 first: pairs where the variant / the baseline converged first / neither, with the \
                 exact two-sided sign-test p-value. Δt, ratio and faster are over the pairs where \
                 both converged (medians with bootstrap 95 % intervals). Δ consensus rate and Δ \
                 violation rate are over all pairs, with Newcombe's paired 95 % interval and the \
                 exact McNemar test of the discordant pairs. Each p-value is followed by its \
                 Holm-adjusted value over this table's variants (one family per column; \
                 docs/statistics.md).\n\n",
            );
            s.push_str(&compare_markdown(c));
        }
        _ if groups.names.is_empty() => s.push_str("\nNo rows: nothing to compare.\n"),
        _ => s.push_str("\nOne variant only: nothing to compare.\n"),
    }
    if let Some(by) = by_connectivity(t) {
        s.push_str("\n## Consensus time by algebraic connectivity\n\n");
        s.push_str(
            "Runs cut into quartile bins of the algebraic connectivity of their graph (the same \
             runs in each variant's bin); consensus rate with its Wilson 95 % interval, \
             Kaplan–Meier median with its Brookmeyer–Crowley 95 % interval, restricted mean up to \
             the horizon ± one standard error (runs that did not converge censored at the \
             horizon).\n\n",
        );
        s.push_str(&km_markdown(&by));
    }
    s.push_str(&regress_markdown(t, groups));
    s.push_str(
        "\n## Figures\n\nEach figure is an SVG with a PNG beside it (300 dpi at one column, \
         3.5 in, wide).\n",
    );
    for f in figs {
        let png = std::path::Path::new(&f.file).with_extension("png");
        s.push_str(&format!(
            "\n### {}\n\n![{}]({})\n\n{} (PNG: [{}]({}).)\n",
            f.title,
            f.caption.replace(['[', ']'], ""),
            f.file,
            f.caption,
            png.display(),
            png.display()
        ));
    }
    for n in skipped {
        s.push_str(&format!(
            "\n### {}\n\nNot drawn: {}. (No file `{}` is written.)\n",
            n.title, n.reason, n.file
        ));
    }
    s
}

/// The page's title and the table of where its rows came from.
fn header_markdown(t: &Table, groups: &Groups) -> String {
    let meta = |k: &str| t.metadata.get(k).map(String::as_str).unwrap_or("unknown");
    let name = meta(keys::SWEEP_NAME);
    let mut s = format!("# Report: sweep `{}`\n\n", cell(name));
    s.push_str("| | |\n|---|---|\n");
    for (k, v) in [
        ("sweep", format!("`{}`", cell(name))),
        ("seed", format!("`{}`", cell(meta(keys::SEED)))),
        ("commit", format!("`{}`", cell(meta(keys::COMMIT)))),
        ("version", format!("`{}`", cell(meta(keys::VERSION)))),
        ("command", format!("`{}`", cell(meta(keys::COMMAND)))),
        (
            "results file",
            format!("`{}`", cell(&t.path.display().to_string())),
        ),
        (
            "rows",
            match t.metadata.get(keys::RUNS_TOTAL) {
                Some(runs) => format!(
                    "{} ({} runs × {} variants)",
                    t.rows,
                    cell(runs),
                    groups.names.len()
                ),
                None => format!("{} ({} variants)", t.rows, groups.names.len()),
            },
        ),
    ] {
        s.push_str(&format!("| {k} | {v} |\n"));
    }
    if let Some(shard) = t.metadata.get(keys::SHARD) {
        s.push_str(&format!(
            "| shard | `{}` (a part of the sweep only) |\n",
            cell(shard)
        ));
    }
    s
}

/// The regression of consensus time on the graph, per variant, where the file's graphs vary
/// (empty otherwise).
fn regress_markdown(t: &Table, groups: &Groups) -> String {
    let Some(terms) = super::regress::report_terms(t) else {
        return String::new();
    };
    let mut s = String::new();
    s.push_str("\n## Consensus time against connectivity and degree\n\n");
    s.push_str(&format!(
        "Consensus time regressed on the graph, per variant, with the runs that did not \
         converge censored at the horizon (`consensus-mc regress FILE --variant V \
         --covariates {}`; docs/statistics.md): the terms that vary in this file among \
         log algebraic connectivity, log minimum in-degree, log n, log mean edge weight and \
         the graph family. The coefficient of `log(algebraic_connectivity)` is its effect \
         with the degree (and the rest) held fixed; the partial Spearman correlation says \
         the same without a model.\n",
        terms.join(",")
    ));
    for v in &groups.names {
        s.push_str(&format!("\n### `{}`\n\n", cell(v)));
        let opts = super::regress::RegressOptions {
            variant: Some(v.clone()),
            covariates: terms.clone(),
            ..Default::default()
        };
        match super::regress::regress(t, &opts) {
            Ok(r) => s.push_str(&super::regress::markdown(&r)),
            Err(e) => s.push_str(&format!("Not fitted: {e}.\n")),
        }
    }
    s
}

/// Text safe inside a Markdown table cell.
pub fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

pub fn num(x: Option<f64>, digits: usize) -> String {
    match x {
        Some(v) if v.is_finite() => format!("{v:.digits$}"),
        _ => "–".into(),
    }
}

pub(crate) fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:.1} %", 100.0 * x)
    } else {
        "–".into()
    }
}

/// A number in scientific notation when it is very small or large.
pub(crate) fn sci(x: f64) -> String {
    if !x.is_finite() {
        "–".into()
    } else if x == 0.0 {
        "0".into()
    } else if (1e-2..1e4).contains(&x.abs()) {
        format!("{x:.3}")
    } else {
        format!("{x:.2e}")
    }
}

/// A rate with its Wilson interval, `89.2 % (86.8 – 91.3)`.
pub(crate) fn rate_ci(r: &Option<Rate>) -> String {
    match r {
        Some(r) => format!(
            "{:.1} % ({:.1} – {:.1})",
            100.0 * r.rate,
            100.0 * r.lo,
            100.0 * r.hi
        ),
        None => "–".into(),
    }
}

/// A time of a censored summary, `> T` beyond the horizon.
pub(crate) fn km_time(x: Option<f64>, c: &CensoredSummary) -> String {
    match (x, c.horizon) {
        (Some(v), _) if v.is_finite() => format!("{v:.2}"),
        (None, Some(h)) if c.n > 0 => format!("> {h}"),
        _ => "–".into(),
    }
}

/// The summary table (`summarize`) as a Markdown table.
pub(crate) fn summary_markdown(s: &[GroupSummary]) -> String {
    let by_variant = s
        .iter()
        .all(|g| g.group.starts_with("variant=") && !g.group.contains(", "));
    let mut out = format!(
        "| {} | runs | consensus (95 % CI) | KM median ct (s) (95 % CI) | KM quartiles (s) | RMST ± SE (s) | median ct of converged (s) | v > allow. (95 % CI) | v > bound | max v excess | max u excess | chattering median (1/s) | switches median (1/s) | sliding/bound max | conditions hold | admissible (proven, conditions hold) | t10 KM median / RMST ± SE (s) | t100 KM median / RMST ± SE (s) | IAE mean ± SE | control energy median | outcomes |\n",
        if by_variant { "variant" } else { "group" }
    );
    out.push_str(&format!("|---{}|---|\n", "|---:".repeat(19)));
    for g in s {
        let name = if by_variant {
            &g.group["variant=".len()..]
        } else {
            &g.group
        };
        let km = &g.consensus_time_km;
        let median = if km.n == 0 {
            "–".into()
        } else {
            format!(
                "{} ({} – {})",
                km_time(km.median.estimate, km),
                km_time(km.median.lo, km),
                km_time(km.median.hi, km)
            )
        };
        let quartiles = if km.n == 0 {
            "–".into()
        } else {
            format!(
                "{} – {}",
                km_time(km.q1.estimate, km),
                km_time(km.q3.estimate, km)
            )
        };
        let rmst = km
            .rmst
            .filter(|r| r.estimate.is_finite())
            .map(|r| format!("{:.2} ± {:.2}", r.estimate, r.se))
            .unwrap_or_else(|| "–".into());
        let outcomes: Vec<String> = g.outcomes.iter().map(|(k, v)| format!("{k} {v}")).collect();
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            cell(name),
            g.runs,
            rate_ci(&g.consensus),
            median,
            quartiles,
            rmst,
            num(g.consensus_time_median, 2),
            rate_ci(&g.v_beyond_allowance),
            pct(g.v_any_excess_rate),
            sci(g.max_v_excess),
            sci(g.max_u_excess),
            g.chattering_median.map(sci).unwrap_or_else(|| "–".into()),
            g.switch_rate_median.map(sci).unwrap_or_else(|| "–".into()),
            num(g.worst_sliding_ratio, 3),
            g.conditions_hold_rate
                .map(pct)
                .unwrap_or_else(|| "–".into()),
            g.admissible
                .as_ref()
                .map(|r| pct(r.rate))
                .unwrap_or_else(|| "–".into()),
            censored_cell(&g.t10_km),
            censored_cell(&g.t100_km),
            super::summary::mean_text(&g.iae, 3).replace('-', "–"),
            g.control_energy_median.map(sci).unwrap_or_else(|| "–".into()),
            cell(&outcomes.join(", "))
        ));
    }
    out
}

/// A censored time as `KM median / RMST ± SE` (`> T` beyond the horizon, `–` without data).
pub(crate) fn censored_cell(c: &Option<crate::stats::CensoredSummary>) -> String {
    match c {
        Some(c) if c.n > 0 => {
            let rmst = c
                .rmst
                .filter(|r| r.estimate.is_finite())
                .map(|r| format!("{:.2} ± {:.2}", r.estimate, r.se))
                .unwrap_or_else(|| "–".into());
            format!("{} / {}", km_time(c.median.estimate, c), rmst)
        }
        _ => "–".into(),
    }
}

/// The summary by variant and quartile bin of algebraic connectivity, when the table has a
/// spectrum for at least eight runs.
fn by_connectivity(t: &Table) -> Option<Vec<GroupSummary>> {
    let lam = t.f64("algebraic_connectivity").ok()?;
    let finite = lam.iter().flatten().filter(|x| x.is_finite()).count();
    let runs = t
        .metadata
        .get(keys::RUNS_TOTAL)
        .and_then(|r| r.parse::<usize>().ok());
    if finite < 8 || runs.is_some_and(|r| r < 8) {
        return None;
    }
    summarize(t, &["variant".into(), "algebraic_connectivity:4".into()]).ok()
}

/// A compact table of censored consensus-time statistics per group.
pub(crate) fn km_markdown(s: &[GroupSummary]) -> String {
    let mut out = String::from(
        "| group | runs | consensus (95 % CI) | KM median ct (s) (95 % CI) | RMST ± SE (s) |\n|---|---:|---:|---:|---:|\n",
    );
    for g in s {
        let km = &g.consensus_time_km;
        let median = if km.n == 0 {
            "–".into()
        } else {
            format!(
                "{} ({} – {})",
                km_time(km.median.estimate, km),
                km_time(km.median.lo, km),
                km_time(km.median.hi, km)
            )
        };
        let rmst = km
            .rmst
            .map(|r| format!("{:.2} ± {:.2}", r.estimate, r.se))
            .unwrap_or_else(|| "–".into());
        let name = g.group.strip_prefix("variant=").unwrap_or(&g.group);
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | {} |\n",
            cell(name),
            g.runs,
            rate_ci(&g.consensus),
            median,
            rmst
        ));
    }
    out
}

/// A paired rate difference in percentage points with its interval.
fn pp(d: Option<f64>, ci: Option<(f64, f64)>) -> String {
    match (d, ci) {
        (Some(d), Some((lo, hi))) => format!(
            "{:+.1} pp ({:+.1} to {:+.1})",
            100.0 * d,
            100.0 * lo,
            100.0 * hi
        ),
        _ => "–".into(),
    }
}

/// A p-value with its Holm-adjusted value.
fn holm_text(p: Option<f64>, holm: Option<f64>) -> String {
    match p {
        Some(_) => format!("{} ({})", compare::p_text(p), compare::p_text(holm)),
        None => "–".into(),
    }
}

/// The comparison table (`compare`) as a Markdown table.
pub(crate) fn compare_markdown(cs: &[Comparison]) -> String {
    let ci = |x: Option<(f64, f64)>| {
        x.filter(|(a, b)| a.is_finite() && b.is_finite())
            .map(|(a, b)| format!("{a:.3} – {b:.3}"))
            .unwrap_or_else(|| "–".into())
    };
    let mut out = String::from(
        "| variant | baseline | pairs | both / only variant / only baseline / neither | Δ consensus rate (95 % CI) | McNemar p (Holm) | ΔRMST (s) | ΔRMST 95 % CI (s) | first: variant / baseline / neither | sign test p (Holm) | Δt median (s) | Δt 95 % CI (s) | t ratio median | ratio 95 % CI | faster | Δ violation rate (95 % CI) | McNemar p (Holm) | Δ chattering median (1/s) | Δ energy median |\n",
    );
    out.push_str(&format!("|---|---{}|\n", "|---:".repeat(17)));
    for c in cs {
        out.push_str(&format!(
            "| `{}` | `{}` | {} | {} / {} / {} / {} | {} | {} | {} | {} | {} / {} / {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            cell(&c.variant),
            cell(&c.baseline),
            c.pairs,
            c.both_converged,
            c.only_variant_converged,
            c.only_baseline_converged,
            c.neither_converged,
            pp(c.consensus_rate_diff, c.consensus_rate_diff_ci),
            holm_text(c.consensus_mcnemar_p, c.consensus_mcnemar_p_holm),
            num(c.rmst_diff, 3),
            ci(c.rmst_diff_ci),
            c.variant_first,
            c.baseline_first,
            c.first_ties,
            holm_text(c.sign_test_p, c.sign_test_p_holm),
            num(c.time_diff_median, 3),
            ci(c.time_diff_ci),
            num(c.time_ratio_median, 3),
            ci(c.time_ratio_ci),
            c.share_faster.map(pct).unwrap_or_else(|| "–".into()),
            pp(
                (c.pairs > 0).then_some(c.violation_rate_diff),
                c.violation_rate_diff_ci,
            ),
            holm_text(c.violation_mcnemar_p, c.violation_mcnemar_p_holm),
            c.chattering_diff_median.map(sci).unwrap_or_else(|| "–".into()),
            c.energy_diff_median.map(sci).unwrap_or_else(|| "–".into()),
        ));
    }
    out
}

/// The section of a sweep run with `[stopping]`: why it stopped and, per variant and target,
/// the achieved interval (from the file's `consensus_mc.stopping` record); empty otherwise.
fn stopping_markdown(t: &Table) -> String {
    use crate::store::keys as sk;
    let Some(rec) = t
        .metadata
        .get(sk::STOPPING)
        .and_then(|j| serde_json::from_str::<serde_json::Value>(j).ok())
    else {
        return String::new();
    };
    let num = |v: &serde_json::Value| v.as_f64().map_or("-".to_string(), |x| format!("{x:.4e}"));
    let mut s = String::from("\n## Stopping\n\n");
    s.push_str(&format!(
        "The sweep ran until every variant met its targets (`[stopping]`, checked every {} runs, at most {}): {} at run {}. Intervals are 95 % (Wilson for rates, RMST ± 1.96 SE).\n\n",
        rec["every"],
        rec["max_runs"],
        match rec["reason"].as_str() {
            Some("targets_met") => "every target was met",
            _ => "the cap was reached first",
        },
        rec["runs"],
    ));
    s.push_str("| variant | statistic | n | estimate | 95 % interval | half-width | target | met |\n|---|---|---:|---:|---:|---:|---|---|\n");
    for v in rec["variants"].as_array().into_iter().flatten() {
        for a in v["targets"].as_array().into_iter().flatten() {
            let target = match (
                a["target"]["upper"].as_f64(),
                a["target"]["half_width"].as_f64(),
            ) {
                (Some(u), _) => format!("upper < {u}"),
                (_, Some(w)) => format!("half-width <= {w}"),
                _ => "-".into(),
            };
            s.push_str(&format!(
                "| `{}` | {} | {} | {} | {} – {} | {} | {} | {} |\n",
                cell(v["variant"].as_str().unwrap_or("?")),
                a["statistic"].as_str().unwrap_or("?"),
                a["n"],
                num(&a["estimate"]),
                num(&a["lo"]),
                num(&a["hi"]),
                num(&a["half_width"]),
                target,
                if a["met"] == true { "yes" } else { "no" },
            ));
        }
    }
    s
}
