//! `consensus-mc claims`: every number a study's report quotes, recomputed from its results
//! files (`docs/claims.md`).
//!
//! A claims file (TOML) lists statements. Each names a results file, what is computed from it
//! (`summary` of one variant, as `summarize --json` gives it, `compare` of a variant with a
//! baseline, as `compare --json` gives it, or `regress`, the censored regression of
//! consensus time on covariates as `regress --json` gives it), the values it reads (JSON paths into that object:
//! `rmst_diff`, `rmst_diff_ci.1`, `consensus.lo`), the condition that makes it hold (`hi < 0
//! and d < -0.1`) and the text that quotes it, with `{name}` (or `{name:N}` for N decimals,
//! `{name:%N}` for a percentage) where a value goes. The check recomputes every value, says
//! whether each condition holds, renders each statement, and with `quoted_in` finds the
//! rendered text (whitespace-insensitive) in the files that quote it, so that a report or
//! README quoting a number the data no longer gives fails the check.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::analysis::compare;
use crate::analysis::regress;
use crate::analysis::summary::summarize;
use crate::error::InputError;
use crate::store::table::Table;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    /// The study's name (printed).
    study: String,
    /// The results folder, relative to the claims file's folder (`--results` replaces it).
    results: String,
    claims: Vec<Spec>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Spec {
    id: String,
    statement: String,
    /// A results file in the results folder.
    file: String,
    #[serde(default)]
    summary: Option<Variant>,
    #[serde(default)]
    compare: Option<Pair>,
    #[serde(default)]
    regress: Option<Regress>,
    /// Name -> JSON path into the summary, comparison or regression object.
    values: BTreeMap<String, String>,
    /// Decimals of `{name}` (default 3).
    #[serde(default)]
    digits: Option<usize>,
    /// Clauses `a OP b` joined by `and` and `or` (`and` binds tighter); `a`, `b` value names
    /// or numbers; OP one of `<`, `<=`, `>`, `>=`, `==`, `!=`.
    holds: String,
    /// Files (relative to the claims file's folder) that quote the rendered statement.
    #[serde(default)]
    quoted_in: Vec<String>,
}

/// A group of `summarize --by BY`: `variant = V` (the group `variant=V` of the default
/// grouping), or `by` and the group's label as `summarize` prints it.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Variant {
    #[serde(default)]
    variant: Option<String>,
    #[serde(default)]
    by: Option<String>,
    #[serde(default)]
    group: Option<String>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Pair {
    variant: String,
    baseline: String,
}

/// The object `consensus-mc regress FILE --json` prints with these options (each left out
/// takes `regress`'s default; `covariates` comma-separated as on the command line).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Regress {
    #[serde(default)]
    variant: Option<String>,
    #[serde(default)]
    covariates: Option<String>,
    #[serde(default)]
    all_rows: Option<bool>,
    /// `COLUMN=V1|V2`.
    #[serde(default)]
    only: Option<String>,
    #[serde(default)]
    x: Option<String>,
    #[serde(default)]
    given: Option<String>,
    #[serde(default)]
    strata: Option<String>,
    #[serde(default)]
    resamples: Option<usize>,
    #[serde(default)]
    seed: Option<u64>,
}

impl Regress {
    fn options(&self, path: &Path, key: &str) -> Result<regress::RegressOptions, InputError> {
        let d = regress::RegressOptions::default();
        let only = match &self.only {
            Some(o) => Some(regress::parse_only(o).ok_or_else(|| {
                bad(
                    path,
                    &format!("{key}.regress.only"),
                    format!("`{o}`: expected COLUMN=VALUE or COLUMN=V1|V2"),
                )
            })?),
            None => None,
        };
        Ok(regress::RegressOptions {
            variant: self.variant.clone(),
            covariates: self.covariates.as_ref().map_or(d.covariates, |c| {
                c.split(',').map(|t| t.trim().to_string()).collect()
            }),
            all_rows: self.all_rows.unwrap_or(d.all_rows),
            only,
            x: self.x.clone().unwrap_or(d.x),
            given: self.given.clone().unwrap_or(d.given),
            strata: self.strata.clone().or(d.strata),
            resamples: self.resamples.unwrap_or(d.resamples),
            seed: self.seed.unwrap_or(d.seed),
        })
    }
}

/// One claim recomputed.
#[derive(Debug, Clone, Serialize)]
pub struct Recomputed {
    pub id: String,
    pub values: BTreeMap<String, f64>,
    pub holds: bool,
    pub rendered: String,
    /// Files that should quote the rendered statement and do not.
    pub missing_quotes: Vec<String>,
}

/// Every claim of a file recomputed.
#[derive(Debug, Clone, Serialize)]
pub struct Checked {
    pub study: String,
    pub results: PathBuf,
    pub claims: Vec<Recomputed>,
}

impl Checked {
    /// Every claim holds and is quoted as rendered.
    pub fn passed(&self) -> bool {
        self.claims
            .iter()
            .all(|c| c.holds && c.missing_quotes.is_empty())
    }
}

fn bad(path: &Path, key: &str, reason: impl Into<String>) -> InputError {
    InputError::Spec {
        path: path.to_path_buf(),
        key: key.to_string(),
        line: None,
        reason: reason.into(),
    }
}

/// Recomputes the claims of `path` from the results folder (`results`, or the file's own).
pub fn check(path: &Path, results: Option<&Path>) -> Result<Checked, InputError> {
    let text = InputError::read(path)?;
    let file: File = toml::from_str(&text).map_err(|e| InputError::Spec {
        path: path.to_path_buf(),
        key: String::new(),
        line: e
            .span()
            .map(|s| text[..s.start].bytes().filter(|b| *b == b'\n').count() + 1),
        reason: e.message().to_string(),
    })?;
    let base = path.parent().unwrap_or(Path::new("."));
    let folder = results.map_or_else(|| base.join(&file.results), Path::to_path_buf);
    let mut objects: BTreeMap<String, Objects> = BTreeMap::new();
    let mut claims = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    for (i, c) in file.claims.iter().enumerate() {
        let key = format!("claims[{i}]");
        if !seen.insert(c.id.clone()) {
            return Err(bad(
                path,
                &format!("{key}.id"),
                format!("`{}` is used twice", c.id),
            ));
        }
        let o = match objects.entry(c.file.clone()) {
            std::collections::btree_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::btree_map::Entry::Vacant(e) => {
                e.insert(Objects::read(&folder.join(&c.file))?)
            }
        };
        let object = o.select(c, path, &key)?;
        let mut values = BTreeMap::new();
        for (name, p) in &c.values {
            let v = lookup(&object, p).ok_or_else(|| {
                bad(
                    path,
                    &format!("{key}.values.{name}"),
                    format!("`{p}` gives no number in {} (claim `{}`)", c.file, c.id),
                )
            })?;
            values.insert(name.clone(), v);
        }
        let holds = holds(&c.holds, &values).map_err(|r| bad(path, &format!("{key}.holds"), r))?;
        let rendered = render(&c.statement, &values, c.digits.unwrap_or(3))
            .map_err(|r| bad(path, &format!("{key}.statement"), r))?;
        let missing_quotes = c
            .quoted_in
            .iter()
            .filter(|q| {
                std::fs::read_to_string(base.join(q))
                    .map(|t| !squash(&t).contains(&squash(&rendered)))
                    .unwrap_or(true)
            })
            .cloned()
            .collect();
        claims.push(Recomputed {
            id: c.id.clone(),
            values,
            holds,
            rendered,
            missing_quotes,
        });
    }
    Ok(Checked {
        study: file.study,
        results: folder,
        claims,
    })
}

/// A results file's summaries and comparisons as JSON objects, computed once.
struct Objects {
    table: Table,
    summary: BTreeMap<String, Vec<serde_json::Value>>,
    compare: BTreeMap<String, Vec<serde_json::Value>>,
    /// By the options' `Debug` text.
    regress: BTreeMap<String, serde_json::Value>,
}

impl Objects {
    fn read(path: &Path) -> Result<Self, InputError> {
        let table = Table::read(path).map_err(|e| InputError::Read {
            path: path.to_path_buf(),
            source: std::io::Error::other(e.to_string()),
        })?;
        Ok(Self {
            table,
            summary: BTreeMap::new(),
            compare: BTreeMap::new(),
            regress: BTreeMap::new(),
        })
    }

    fn select(
        &mut self,
        c: &Spec,
        path: &Path,
        key: &str,
    ) -> Result<serde_json::Value, InputError> {
        let other = |e: crate::store::table::TableError| bad(path, key, e.to_string());
        match (&c.summary, &c.compare, &c.regress) {
            (None, None, Some(r)) => {
                let opts = r.options(path, key)?;
                let k = format!("{opts:?}");
                if !self.regress.contains_key(&k) {
                    let fit = regress::regress(&self.table, &opts).map_err(|e| {
                        bad(
                            path,
                            &format!("{key}.regress"),
                            format!("claim `{}`: {e}", c.id),
                        )
                    })?;
                    self.regress.insert(k.clone(), to_value(&fit));
                }
                Ok(self.regress[&k].clone())
            }
            (Some(s), None, None) => {
                let by = s.by.clone().unwrap_or_else(|| "variant".into());
                let want = match (&s.group, &s.variant) {
                    (Some(g), _) => g.clone(),
                    (None, Some(v)) if by == "variant" => format!("variant={v}"),
                    _ => {
                        return Err(bad(
                            path,
                            &format!("{key}.summary"),
                            "give variant = V (the default grouping) or by = \"COLUMNS\" with group = \"LABEL\"",
                        ));
                    }
                };
                if !self.summary.contains_key(&by) {
                    let cols: Vec<String> = by.split(',').map(|c| c.trim().to_string()).collect();
                    let g = summarize(&self.table, &cols).map_err(other)?;
                    self.summary
                        .insert(by.clone(), g.iter().map(to_value).collect());
                }
                let groups = &self.summary[&by];
                groups
                    .iter()
                    .find(|g| g["group"] == want.as_str())
                    .cloned()
                    .ok_or_else(|| {
                        bad(
                            path,
                            &format!("{key}.summary"),
                            format!(
                                "no group `{want}` in {} by {by} (groups: {})",
                                c.file,
                                groups
                                    .iter()
                                    .filter_map(|g| g["group"].as_str())
                                    .collect::<Vec<_>>()
                                    .join("; ")
                            ),
                        )
                    })
            }
            (None, Some(p), None) => {
                if !self.compare.contains_key(&p.baseline) {
                    let cs = compare::compare(&self.table, &p.baseline).map_err(other)?;
                    self.compare
                        .insert(p.baseline.clone(), cs.iter().map(to_value).collect());
                }
                self.compare[&p.baseline]
                    .iter()
                    .find(|x| x["variant"] == p.variant.as_str())
                    .cloned()
                    .ok_or_else(|| {
                        bad(
                            path,
                            &format!("{key}.compare.variant"),
                            format!(
                                "no variant `{}` against `{}` in {}",
                                p.variant, p.baseline, c.file
                            ),
                        )
                    })
            }
            _ => Err(bad(
                path,
                key,
                "give exactly one of summary = { variant = ... }, compare = { variant = ..., baseline = ... } and regress = { covariates = ... }",
            )),
        }
    }
}

fn to_value<T: Serialize>(x: &T) -> serde_json::Value {
    // Through the project's JSON writer, so that a value reads as `--json` prints it
    // (non-finite numbers as "inf", "-inf", "nan").
    crate::json::to_string_pretty(x)
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok())
        .unwrap_or(serde_json::Value::Null)
}

/// The number at a dotted path (`a.b.0`); `"inf"`, `"-inf"` read as infinities.
fn lookup(v: &serde_json::Value, path: &str) -> Option<f64> {
    let mut x = v;
    for part in path.split('.') {
        x = match part.parse::<usize>() {
            Ok(i) => x.get(i)?,
            Err(_) => x.get(part)?,
        };
    }
    match x {
        serde_json::Value::Number(n) => n.as_f64(),
        serde_json::Value::Bool(b) => Some(*b as u8 as f64),
        serde_json::Value::String(s) => match s.as_str() {
            "inf" => Some(f64::INFINITY),
            "-inf" => Some(f64::NEG_INFINITY),
            _ => None,
        },
        _ => None,
    }
}

fn operand(s: &str, values: &BTreeMap<String, f64>) -> Result<f64, String> {
    let s = s.trim();
    if let Some(v) = values.get(s) {
        return Ok(*v);
    }
    s.parse::<f64>().map_err(|_| {
        format!(
            "`{s}` is neither a value's name ({}) nor a number",
            values.keys().cloned().collect::<Vec<_>>().join(", ")
        )
    })
}

/// `or` of `and`s of clauses (`and` binds tighter).
fn holds(expr: &str, values: &BTreeMap<String, f64>) -> Result<bool, String> {
    let mut any = false;
    for group in expr.split(" or ") {
        any |= holds_all(group, values)?;
    }
    Ok(any)
}

fn holds_all(expr: &str, values: &BTreeMap<String, f64>) -> Result<bool, String> {
    let mut all = true;
    for clause in expr.split(" and ") {
        let ops = ["<=", ">=", "==", "!=", "<", ">"];
        let Some((op, at)) = ops
            .iter()
            .find_map(|op| clause.find(op).map(|at| (*op, at)))
        else {
            return Err(format!(
                "`{clause}`: expected `a OP b` with OP one of <, <=, >, >=, ==, !="
            ));
        };
        let a = operand(&clause[..at], values)?;
        let b = operand(&clause[at + op.len()..], values)?;
        all &= match op {
            "<" => a < b,
            "<=" => a <= b,
            ">" => a > b,
            ">=" => a >= b,
            "==" => a == b,
            _ => a != b,
        };
    }
    Ok(all)
}

/// The statement with each `{name}`, `{name:N}`, `{name:%N}` replaced.
fn render(s: &str, values: &BTreeMap<String, f64>, digits: usize) -> Result<String, String> {
    let mut out = String::new();
    let mut rest = s;
    while let Some(open) = rest.find('{') {
        out.push_str(&rest[..open]);
        let close = rest[open..]
            .find('}')
            .ok_or_else(|| format!("an unclosed `{{` in `{s}`"))?
            + open;
        let inner = &rest[open + 1..close];
        let (name, fmt) = inner.split_once(':').unwrap_or((inner, ""));
        let v = *values
            .get(name)
            .ok_or_else(|| format!("`{{{inner}}}` names no value"))?;
        let (v, d) = match fmt.strip_prefix('%') {
            Some(d) => (100.0 * v, d.parse().unwrap_or(1)),
            None => (v, fmt.parse().unwrap_or(digits)),
        };
        out.push_str(&number(v, d));
        rest = &rest[close + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

fn number(v: f64, d: usize) -> String {
    if v.is_infinite() {
        return if v > 0.0 {
            "∞".into()
        } else {
            "−∞".into()
        };
    }
    let t = format!("{v:.d$}");
    // "-0.000" reads as 0.
    if t.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        t.trim_start_matches('-').to_string()
    } else {
        t.replace('-', "−")
    }
}

fn squash(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The check as a Markdown page.
pub(crate) fn render_markdown(c: &Checked) -> String {
    let mut s = format!(
        "# Claims of `{}`\n\nRecomputed by `consensus-mc claims` from the results in `{}`: every value below comes from the data, and each statement is the text the study's report quotes.\n\n| claim | holds | values | quoted |\n|---|---|---|---|\n",
        c.study,
        c.results.display()
    );
    for o in &c.claims {
        s.push_str(&format!(
            "| `{}` | {} | {} | {} |\n",
            o.id,
            if o.holds { "yes" } else { "**no**" },
            o.values
                .iter()
                .map(|(k, v)| format!("{k} = {}", number(*v, 4)))
                .collect::<Vec<_>>()
                .join(", "),
            if o.missing_quotes.is_empty() {
                "yes".to_string()
            } else {
                format!("**missing in** {}", o.missing_quotes.join(", "))
            }
        ));
    }
    s.push_str("\n## Statements\n\n");
    for o in &c.claims {
        s.push_str(&format!("- `{}`: {}\n", o.id, o.rendered));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vals(xs: &[(&str, f64)]) -> BTreeMap<String, f64> {
        xs.iter().map(|(k, v)| (k.to_string(), *v)).collect()
    }

    #[test]
    fn conditions_read_names_numbers_and_every_operator() {
        let v = vals(&[("d", -0.2), ("hi", -0.1)]);
        assert_eq!(holds("hi < 0", &v), Ok(true));
        assert_eq!(holds("hi < 0 and d > -0.1", &v), Ok(false));
        assert_eq!(holds("d <= hi and d != 0 and d == -0.2", &v), Ok(true));
        assert_eq!(holds("hi >= 0", &v), Ok(false));
        assert_eq!(holds("hi >= 0 or d < 0", &v), Ok(true));
        assert_eq!(holds("hi >= 0 or d < 0 and d > 0", &v), Ok(false));
        assert!(holds("hi ~ 0", &v).is_err());
        assert!(holds("x < 0", &v).unwrap_err().contains("neither"));
    }

    #[test]
    fn statements_render_decimals_percentages_and_signs() {
        let v = vals(&[("d", -0.2264), ("r", 0.9166), ("z", -0.0001)]);
        assert_eq!(
            render("Δ {d} s, rate {r:%1} %, {d:1}, {z:2}", &v, 3).unwrap(),
            "Δ −0.226 s, rate 91.7 %, −0.2, 0.00"
        );
        assert!(render("{nope}", &v, 3).is_err());
        assert!(render("{d", &v, 3).is_err());
    }

    #[test]
    fn paths_reach_into_objects_and_arrays() {
        let v: serde_json::Value =
            serde_json::from_str(r#"{"a": {"b": [1.5, "inf"]}, "t": true, "s": "x"}"#).unwrap();
        assert_eq!(lookup(&v, "a.b.0"), Some(1.5));
        assert_eq!(lookup(&v, "a.b.1"), Some(f64::INFINITY));
        assert_eq!(lookup(&v, "t"), Some(1.0));
        assert_eq!(lookup(&v, "s"), None);
        assert_eq!(lookup(&v, "a.c"), None);
    }

    #[test]
    fn quotes_are_found_whatever_the_line_breaks() {
        assert!(squash("a  b\n c").contains(&squash("b c")));
    }
}
