//! `report`: a results file as a folder with a Markdown page (`README.md`: the sweep, seed,
//! commit and command, the summary and comparison tables) and SVG figures (`figures.rs`).
//!
//! ```no_run
//! use consensus_mc::analysis::{report, table::Table};
//! let t = Table::read("results/ci.arrow".as_ref())?;
//! let r = report::write_report(&t, "results/ci-report".as_ref(), None)?;
//! println!("{} and {} figures", r.readme.display(), r.figures.len());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::path::{Path, PathBuf};

use super::compare::{self, Comparison};
use super::figures::{self, Figure, Groups};
use super::summary::{GroupSummary, summarize};
use super::table::{Table, TableError};
use crate::error::OutputError;
use crate::mc::store::keys;

/// Errors writing a report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(transparent)]
    Table(#[from] TableError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("{path}: no variant `{baseline}` to compare against; the variants are {variants}")]
    UnknownBaseline {
        path: PathBuf,
        baseline: String,
        variants: String,
    },
}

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

    let horizon = t
        .metadata
        .get(keys::SWEEP_TEXT)
        .and_then(|s| s.parse::<toml::Table>().ok())
        .and_then(|v| v.get("horizon").and_then(|h| h.as_float()));
    let mut figs: Vec<Figure> = vec![
        figures::consensus_time_ecdf(t, &groups, horizon, out)?,
        figures::peak_velocity(t, &groups, out)?,
        figures::chattering(t, &groups, out)?,
        figures::consensus_vs_connectivity(t, &groups, out)?,
    ];
    figs.extend(figures::boundary_layer(t, out)?);

    let page = page(
        t,
        &groups,
        &summary,
        baseline.as_deref(),
        comparison.as_deref(),
        &figs,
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
) -> String {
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
    s.push_str("\n## Summary per variant\n\n");
    s.push_str(
        "Consensus time quantiles are over the converged runs; the velocity columns count the \
         simulated runs whose velocity left the bounds by more than the sampled-data allowance \
         `h a_max` (v > allow.) or at all (v > bound); slide/T is the largest sliding time over \
         the fixed-time bound.\n\n",
    );
    s.push_str(&summary_markdown(summary));
    match (baseline, comparison) {
        (Some(b), Some(c)) => {
            s.push_str(&format!("\n## Against the baseline `{}`\n\n", cell(b)));
            s.push_str(
                "Paired by run (the variants share their scenarios): converged both / only the \
                 variant / only the baseline / neither; differences are variant minus baseline \
                 over the runs where both converged, medians with bootstrap 95 % intervals.\n\n",
            );
            s.push_str(&compare_markdown(c));
        }
        _ if groups.names.is_empty() => s.push_str("\nNo rows: nothing to compare.\n"),
        _ => s.push_str("\nOne variant only: nothing to compare.\n"),
    }
    s.push_str("\n## Figures\n");
    for f in figs {
        s.push_str(&format!(
            "\n### {}\n\n![{}]({})\n\n{}\n",
            f.title,
            f.caption.replace(['[', ']'], ""),
            f.file,
            f.caption
        ));
    }
    s
}

/// Text safe inside a Markdown table cell.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

fn num(x: Option<f64>, digits: usize) -> String {
    match x {
        Some(v) if v.is_finite() => format!("{v:.digits$}"),
        _ => "–".into(),
    }
}

fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:.1} %", 100.0 * x)
    } else {
        "–".into()
    }
}

/// A number in scientific notation when it is very small or large.
fn sci(x: f64) -> String {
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

/// The summary table (`summarize`) as a Markdown table.
pub fn summary_markdown(s: &[GroupSummary]) -> String {
    let by_variant = s
        .iter()
        .all(|g| g.group.starts_with("variant=") && !g.group.contains(", "));
    let mut out = format!(
        "| {} | runs | converged | ct median (s) | ct IQR (s) | ct p95 (s) | v > allow. | v > bound | max v excess | max u excess | chattering median (1/s) | switches median (1/s) | slide/T max | conditions hold | outcomes |\n",
        if by_variant { "variant" } else { "group" }
    );
    out.push_str(&format!("|---{}|---|\n", "|---:".repeat(13)));
    for g in s {
        let name = if by_variant {
            &g.group["variant=".len()..]
        } else {
            &g.group
        };
        let iqr = match (g.consensus_time_q1, g.consensus_time_q3) {
            (Some(a), Some(b)) if a.is_finite() && b.is_finite() => format!("{a:.2} – {b:.2}"),
            _ => "–".into(),
        };
        let outcomes: Vec<String> = g.outcomes.iter().map(|(k, v)| format!("{k} {v}")).collect();
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            cell(name),
            g.runs,
            pct(g.consensus_rate),
            num(g.consensus_time_median, 2),
            iqr,
            num(g.consensus_time_p95, 2),
            pct(g.v_beyond_allowance_rate),
            pct(g.v_any_excess_rate),
            sci(g.max_v_excess),
            sci(g.max_u_excess),
            g.chattering_median.map(sci).unwrap_or_else(|| "–".into()),
            g.switch_rate_median.map(sci).unwrap_or_else(|| "–".into()),
            num(g.worst_sliding_ratio, 3),
            g.conditions_hold_rate
                .map(pct)
                .unwrap_or_else(|| "–".into()),
            cell(&outcomes.join(", "))
        ));
    }
    out
}

/// The comparison table (`compare`) as a Markdown table.
pub fn compare_markdown(cs: &[Comparison]) -> String {
    let ci = |x: Option<(f64, f64)>| {
        x.filter(|(a, b)| a.is_finite() && b.is_finite())
            .map(|(a, b)| format!("{a:.3} – {b:.3}"))
            .unwrap_or_else(|| "–".into())
    };
    let mut out = String::from(
        "| variant | baseline | pairs | both / only variant / only baseline / neither | Δt median (s) | Δt 95 % CI (s) | t ratio median | ratio 95 % CI | faster | Δ violation rate | Δ chattering median (1/s) | Δ energy median |\n",
    );
    out.push_str(&format!("|---|---{}|\n", "|---:".repeat(10)));
    for c in cs {
        out.push_str(&format!(
            "| `{}` | `{}` | {} | {} / {} / {} / {} | {} | {} | {} | {} | {} | {:+.1} pp | {} | {} |\n",
            cell(&c.variant),
            cell(&c.baseline),
            c.pairs,
            c.both_converged,
            c.only_variant_converged,
            c.only_baseline_converged,
            c.neither_converged,
            num(c.time_diff_median, 3),
            ci(c.time_diff_ci),
            num(c.time_ratio_median, 3),
            ci(c.time_ratio_ci),
            c.share_faster.map(pct).unwrap_or_else(|| "–".into()),
            100.0 * c.violation_rate_diff,
            c.chattering_diff_median.map(sci).unwrap_or_else(|| "–".into()),
            c.energy_diff_median.map(sci).unwrap_or_else(|| "–".into()),
        ));
    }
    out
}
