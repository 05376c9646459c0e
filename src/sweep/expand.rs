//! `[[variants]]` entries into variants, and absolute gains (`[gains]`).
//!
//! **Grid axes inside a variant.** Any numeric key of an entry's `law`, `switching`, `design`
//! or `gains` may be a list; the entry expands into one variant per value, the product of its
//! lists (axes in the order law, switching, design, gains; keys of `law` and `switching` in
//! alphabetical order; the first axis varies slowest). Labels come from the entry's `label`:
//! as a template when it names the lists in braces (`"bl_{phi}"`, or with the full key,
//! `"bl_{switching.phi}"`), else as `label[phi=0.01]` (`label[k_p=1,k_d=2]` for several).
//! Every expanded variant runs on the same scenarios (they are drawn per run, before any
//! variant), and every variant of one entry draws the same values for its own distributions:
//! a variant's own stream is keyed by the label *as written* ([`Variant::base`]).
//!
//! **Absolute gains.** `[gains]` (shared) and a variant's `gains` give `alpha, m, z, k, gamma`
//! as values instead of `[design]` fractions. A parameter takes one form at each level: both
//! `design.k` and `gains.k` at the same level is an error naming both. A variant's override
//! (of either form) replaces the shared value. A distribution is drawn once per run unless its
//! table says `per = "agent"`.

use toml::Spanned;

use super::param::{GridAxis, Num, Parser};
use super::spec::{DesignSweep, GainsSweep, V, VariantSpec};
use super::{DesignDraw, LimitsDraw, SpecError, Variant, bounds};
use crate::scenario::{LawSpec, SwitchingSpec};

/// One absolute gain: its value and whether a distribution is drawn per agent.
#[derive(Debug, Clone, PartialEq)]
pub struct Gain {
    pub num: Num,
    /// `per = "agent"`: every agent draws its own value (default: one value per run).
    pub per_agent: bool,
}

/// Absolute gains; `None` = not given at this level.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GainsDraw {
    pub alpha: Option<Gain>,
    pub m: Option<Gain>,
    pub z: Option<Gain>,
    pub k: Option<Gain>,
    pub gamma: Option<Gain>,
}

impl GainsDraw {
    pub fn is_empty(&self) -> bool {
        self.alpha.is_none()
            && self.m.is_none()
            && self.z.is_none()
            && self.k.is_none()
            && self.gamma.is_none()
    }
}

/// Which parameters a variant takes as absolute values (the others are design fractions).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GainForms {
    pub alpha: bool,
    pub m: bool,
    pub z: bool,
    pub k: bool,
    pub gamma: bool,
}

impl GainForms {
    pub fn any(&self) -> bool {
        self.alpha || self.m || self.z || self.k || self.gamma
    }
}

/// The parameters, in the order they are drawn.
pub(crate) const PARAMS: [&str; 5] = ["alpha", "m", "z", "k", "gamma"];

fn design_field<'a>(d: &'a DesignSweep, name: &str) -> &'a Option<V> {
    match name {
        "alpha" => &d.alpha,
        "m" => &d.m,
        "z" => &d.z,
        "k" => &d.k,
        _ => &d.gamma,
    }
}

fn gains_field<'a>(g: &'a GainsSweep, name: &str) -> &'a Option<V> {
    match name {
        "alpha" => &g.alpha,
        "m" => &g.m,
        "z" => &g.z,
        "k" => &g.k,
        _ => &g.gamma,
    }
}

impl GainsDraw {
    pub fn get(&self, name: &str) -> Option<&Gain> {
        match name {
            "alpha" => self.alpha.as_ref(),
            "m" => self.m.as_ref(),
            "z" => self.z.as_ref(),
            "k" => self.k.as_ref(),
            _ => self.gamma.as_ref(),
        }
    }
    fn get_mut(&mut self, name: &str) -> &mut Option<Gain> {
        match name {
            "alpha" => &mut self.alpha,
            "m" => &mut self.m,
            "z" => &mut self.z,
            "k" => &mut self.k,
            _ => &mut self.gamma,
        }
    }
}

fn design_get<'a>(d: &'a DesignDraw, name: &str) -> Option<&'a Num> {
    match name {
        "alpha" => d.alpha.as_ref(),
        "m" => d.m.as_ref(),
        "z" => d.z.as_ref(),
        "k" => d.k.as_ref(),
        _ => d.gamma.as_ref(),
    }
}

/// Both forms of one parameter at one level: the error names both keys.
pub(crate) fn check_one_form(
    p: &Parser,
    prefix: &str,
    design: &DesignSweep,
    gains: &GainsSweep,
) -> Result<(), SpecError> {
    for name in PARAMS {
        if let (Some(_), Some(g)) = (design_field(design, name), gains_field(gains, name)) {
            let (d, gk) = if prefix.is_empty() {
                (format!("design.{name}"), format!("gains.{name}"))
            } else {
                (
                    format!("{prefix}.design.{name}"),
                    format!("{prefix}.gains.{name}"),
                )
            };
            return Err(p.err(
                &gk,
                g,
                format!(
                    "`{d}` and `{gk}` both set {name}: give it either as a fraction of its \
                     admissible range (design) or as an absolute value (gains), not both"
                ),
            ));
        }
    }
    Ok(())
}

/// Parses one absolute gain: a value, or a distribution table with `per = "run" | "agent"`.
fn gain(p: &mut Parser, key: &str, v: &V) -> Result<Gain, SpecError> {
    let toml::Value::Table(t) = v.get_ref() else {
        return Ok(Gain {
            num: p.num(key, v)?,
            per_agent: false,
        });
    };
    let Some(per) = t.get("per") else {
        return Ok(Gain {
            num: p.num(key, v)?,
            per_agent: false,
        });
    };
    let per_agent = match per.as_str() {
        Some("run") => false,
        Some("agent") => true,
        _ => {
            return Err(p.err(
                key,
                v,
                "`per` takes \"run\" (one value for every agent of a run, the default) or \"agent\" (one draw per agent)",
            ));
        }
    };
    if per_agent && key.ends_with(".m") {
        return Err(p.err(
            key,
            v,
            "m is common to all agents (eq. (r)): it cannot be drawn per agent",
        ));
    }
    let mut rest = t.clone();
    rest.remove("per");
    if rest.is_empty() {
        return Err(p.err(
            key,
            v,
            "`per` goes with a distribution: add one of uniform, log_uniform, normal, choice",
        ));
    }
    let inner = Spanned::new(v.span(), toml::Value::Table(rest));
    Ok(Gain {
        num: p.num(key, &inner)?,
        per_agent,
    })
}

/// Parses a `gains` table (`prefix` is `gains` or `variants[i].gains`).
pub(crate) fn gains_of(
    p: &mut Parser,
    prefix: &str,
    g: &GainsSweep,
) -> Result<GainsDraw, SpecError> {
    let mut out = GainsDraw::default();
    for name in PARAMS {
        if let Some(v) = gains_field(g, name) {
            *out.get_mut(name) = Some(gain(p, &format!("{prefix}.{name}"), v)?);
        }
    }
    Ok(out)
}

/// A grid axis of one entry: its key relative to the entry (`switching.phi`), the name its
/// labels use and its values.
#[derive(Debug, Clone, PartialEq)]
struct VariantAxis {
    key: String,
    name: String,
    values: Vec<f64>,
}

fn as_f64(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// The lists of a `law` or `switching` table, as axes.
fn table_axes(
    p: &Parser,
    entry: &str,
    what: &str,
    v: &Option<V>,
    axes: &mut Vec<VariantAxis>,
) -> Result<(), SpecError> {
    let Some(v) = v else { return Ok(()) };
    let Some(t) = v.get_ref().as_table() else {
        return Err(p.err(
            &format!("{entry}.{what}"),
            v,
            format!(
                "expected a table such as {{ kind = \"...\", ... }}, got {}",
                v.get_ref().type_str()
            ),
        ));
    };
    for (k, x) in t {
        let Some(xs) = x.as_array() else { continue };
        let key = format!("{entry}.{what}.{k}");
        let vals: Option<Vec<f64>> = xs.iter().map(as_f64).collect();
        match vals {
            Some(vals) if !vals.is_empty() && vals.iter().all(|x| x.is_finite()) => {
                axes.push(VariantAxis {
                    key: format!("{what}.{k}"),
                    name: k.clone(),
                    values: vals,
                })
            }
            Some(vals) if vals.is_empty() => {
                return Err(p.err(&key, v, "an empty list gives a grid axis with no value"));
            }
            _ => {
                return Err(p.err(&key, v, "a list (grid axis) must hold finite numbers"));
            }
        }
    }
    Ok(())
}

/// The entry's `law` or `switching` table with the axes' values of one grid point.
fn substituted(v: &V, what: &str, axes: &[VariantAxis], coords: &[usize]) -> toml::Value {
    let prefix = format!("{what}.");
    let value_of = |key: &str| {
        axes.iter()
            .zip(coords)
            .find(|(a, _)| a.key.strip_prefix(&prefix) == Some(key))
            .map(|(a, c)| toml::Value::Float(a.values[*c]))
    };
    // The table's entries, each list of an axis replaced by its value at the point: the lists
    // themselves are never copied (a copy per point made a 20,000-value list take seconds).
    let t = v
        .get_ref()
        .as_table()
        .map(|t| {
            t.iter()
                .map(|(k, x)| (k.clone(), value_of(k).unwrap_or_else(|| x.clone())))
                .collect()
        })
        .unwrap_or_default();
    toml::Value::Table(t)
}

/// A parsed `design` or `gains` override, with its lists moved out into axes: each list is
/// recorded as `Num::Grid(k)` into `scratch` and becomes an axis `design.k` / `gains.k`.
fn lift_axes(
    scratch: &[GridAxis],
    what: &str,
    nums: Vec<(&str, &mut Num)>,
    axes: &mut Vec<VariantAxis>,
) {
    for (name, n) in nums {
        if let Num::Grid(g) = n
            && let GridAxis::Num { values, .. } = &scratch[*g]
        {
            axes.push(VariantAxis {
                key: format!("{what}.{name}"),
                name: name.to_string(),
                values: values.clone(),
            });
            // Replaced per grid point; the index now points at this entry's axis.
            *n = Num::Grid(axes.len() - 1);
        }
    }
}

/// Fixes the entry's axis placeholders (`Num::Grid(entry axis)`) to a grid point.
fn fix(n: &Num, axes: &[VariantAxis], coords: &[usize]) -> Num {
    match n {
        Num::Grid(a) => Num::Fixed(axes[*a].values[coords[*a]]),
        other => other.clone(),
    }
}

/// The label of grid point `coords` of an entry labelled `label`.
fn label_of(
    entry: &str,
    label: &str,
    axes: &[VariantAxis],
    coords: &[usize],
) -> Result<String, SpecError> {
    let placeholders = placeholders(label);
    let name_of = |a: &VariantAxis| {
        if axes.iter().filter(|b| b.name == a.name).count() > 1 {
            a.key.clone()
        } else {
            a.name.clone()
        }
    };
    let err = |reason: String| SpecError::new(format!("{entry}.label"), reason);
    if placeholders.is_empty() {
        if axes.is_empty() {
            return Ok(label.to_string());
        }
        let parts: Vec<String> = axes
            .iter()
            .zip(coords)
            .map(|(a, &c)| format!("{}={}", name_of(a), a.values[c]))
            .collect();
        return Ok(format!("{label}[{}]", parts.join(",")));
    }
    let mut out = label.to_string();
    let mut named = vec![false; axes.len()];
    for ph in &placeholders {
        let Some(k) = axes
            .iter()
            .position(|a| a.key == *ph || (a.name == *ph && name_of(a) == a.name))
        else {
            let lists: Vec<String> = axes.iter().map(name_of).collect();
            return Err(err(format!(
                "the template names {{{ph}}}, which is not a list of this variant{}",
                if lists.is_empty() {
                    String::from(" (it has none)")
                } else {
                    format!(" (its lists: {})", lists.join(", "))
                }
            )));
        };
        named[k] = true;
        out = out.replace(
            &format!("{{{ph}}}"),
            &format!("{}", axes[k].values[coords[k]]),
        );
    }
    if let Some(k) = named.iter().position(|n| !n) {
        return Err(err(format!(
            "the template `{label}` does not name the list {}: every list must appear, e.g. {{{}}}, or the labels repeat",
            name_of(&axes[k]),
            name_of(&axes[k])
        )));
    }
    Ok(out)
}

/// The `{...}` names of a label template.
fn placeholders(label: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = label;
    while let Some(a) = rest.find('{') {
        let Some(b) = rest[a..].find('}') else { break };
        out.push(rest[a + 1..a + b].to_string());
        rest = &rest[a + b + 1..];
    }
    out
}

/// The shared forms, for the effective forms of each variant.
pub struct Shared<'a> {
    pub gains: &'a GainsDraw,
}

/// Expands the `[[variants]]` entries (see the module docs) and checks each variant.
pub fn variants(
    p: &mut Parser,
    specs: &[VariantSpec],
    shared: &Shared<'_>,
) -> Result<Vec<Variant>, SpecError> {
    let mut out: Vec<Variant> = Vec::new();
    let mut written = std::collections::HashSet::new();
    for (i, v) in specs.iter().enumerate() {
        let entry = format!("variants[{i}]");
        check_label(&entry, &v.label, &mut written)?;
        check_one_form(p, &entry, &v.design, &v.gains)?;
        let mut axes: Vec<VariantAxis> = Vec::new();
        table_axes(p, &entry, "law", &v.law, &mut axes)?;
        table_axes(p, &entry, "switching", &v.switching, &mut axes)?;
        // design and gains: parsed with a scratch parser, whose grid axes are this entry's.
        let mut scratch = Parser::new(p.src);
        let mut design = super::design_of(&mut scratch, &format!("{entry}.design"), &v.design)?;
        let mut gains = gains_of(&mut scratch, &format!("{entry}.gains"), &v.gains)?;
        lift_design_and_gains(
            std::mem::take(&mut scratch.axes),
            &mut design,
            &mut gains,
            &mut axes,
        );
        let points: usize = axes.iter().map(|a| a.values.len()).product();
        for point in 0..points {
            let mut coords = vec![0; axes.len()];
            let mut rest = point;
            for (a, axis) in axes.iter().enumerate().rev() {
                coords[a] = rest % axis.values.len();
                rest /= axis.values.len();
            }
            let label = label_of(&entry, &v.label, &axes, &coords)?;
            let law = match &v.law {
                None => LawSpec::Paper,
                Some(x) => substituted(x, "law", &axes, &coords)
                    .try_into::<LawSpec>()
                    .map_err(|e| p.err(&format!("{entry}.law"), x, e.message().to_string()))?,
            };
            let switching = match &v.switching {
                None => SwitchingSpec::default(),
                Some(x) => substituted(x, "switching", &axes, &coords)
                    .try_into::<SwitchingSpec>()
                    .map_err(|e| {
                        p.err(&format!("{entry}.switching"), x, e.message().to_string())
                    })?,
            };
            let d = DesignDraw {
                alpha: design.alpha.as_ref().map(|n| fix(n, &axes, &coords)),
                m: design.m.as_ref().map(|n| fix(n, &axes, &coords)),
                z: design.z.as_ref().map(|n| fix(n, &axes, &coords)),
                k: design.k.as_ref().map(|n| fix(n, &axes, &coords)),
                gamma: design.gamma.as_ref().map(|n| fix(n, &axes, &coords)),
            };
            let fixg = |g: &Option<Gain>| {
                g.as_ref().map(|g| Gain {
                    num: fix(&g.num, &axes, &coords),
                    per_agent: g.per_agent,
                })
            };
            let gd = GainsDraw {
                alpha: fixg(&gains.alpha),
                m: fixg(&gains.m),
                z: fixg(&gains.z),
                k: fixg(&gains.k),
                gamma: fixg(&gains.gamma),
            };
            let key = if points > 1 {
                format!("{entry} ({label})")
            } else {
                entry.clone()
            };
            let mut var = checked(&key, v, label, law, switching, d, gd, shared)?;
            var.point = axes
                .iter()
                .zip(&coords)
                .map(|(a, &c)| (a.key.clone(), a.values[c]))
                .collect();
            out.push(var);
        }
    }
    let mut seen = std::collections::HashSet::new();
    for v in &out {
        if !seen.insert(v.label.clone()) {
            return Err(SpecError::new(
                "variants",
                format!(
                    "two variants are labelled `{}` (an expanded label repeats another's): labels must be unique",
                    v.label
                ),
            ));
        }
    }
    Ok(out)
}

/// An entry's label is non-empty, unique among the entries, and one line of printable text.
fn check_label(
    entry: &str,
    label: &str,
    written: &mut std::collections::HashSet<String>,
) -> Result<(), SpecError> {
    if label.is_empty() || !written.insert(label.to_string()) {
        return Err(SpecError::new(
            format!("{entry}.label"),
            format!("`{}` must be non-empty and unique", label),
        ));
    }
    // A label is printed in tables, hints and file names: no line breaks, tabs or
    // terminal escape codes.
    if let Some(c) = label.chars().find(|c| c.is_control()) {
        return Err(SpecError::new(
            format!("{entry}.label"),
            format!(
                "{:?} holds the control character {:?}: a label is one line of printable text",
                label, c
            ),
        ));
    }
    Ok(())
}

/// The grid axes of an entry's `design` and `gains` lists (`sc`, read by a scratch parser)
/// lifted into the entry's axes, each value of the lists then read by its coordinate.
fn lift_design_and_gains(
    sc: Vec<GridAxis>,
    design: &mut DesignDraw,
    gains: &mut GainsDraw,
    axes: &mut Vec<VariantAxis>,
) {
    let DesignDraw {
        alpha,
        m,
        z,
        k,
        gamma,
    } = design;
    let d: Vec<(&str, &mut Num)> = [
        ("alpha", alpha.as_mut()),
        ("m", m.as_mut()),
        ("z", z.as_mut()),
        ("k", k.as_mut()),
        ("gamma", gamma.as_mut()),
    ]
    .into_iter()
    .filter_map(|(n, x)| x.map(|x| (n, x)))
    .collect();
    lift_axes(&sc, "design", d, axes);
    let GainsDraw {
        alpha,
        m,
        z,
        k,
        gamma,
    } = gains;
    let g: Vec<(&str, &mut Num)> = [
        ("alpha", alpha.as_mut()),
        ("m", m.as_mut()),
        ("z", z.as_mut()),
        ("k", k.as_mut()),
        ("gamma", gamma.as_mut()),
    ]
    .into_iter()
    .filter_map(|(n, x)| x.map(|x| (n, &mut x.num)))
    .collect();
    lift_axes(&sc, "gains", g, axes);
}

/// One variant's checks (the key names the entry and, for an expanded one, its label).
#[allow(clippy::too_many_arguments)]
fn checked(
    key: &str,
    v: &VariantSpec,
    label: String,
    law: LawSpec,
    switching: SwitchingSpec,
    design: DesignDraw,
    gains: GainsDraw,
    shared: &Shared<'_>,
) -> Result<Variant, SpecError> {
    if let Err((name, msg)) = switching.check() {
        return Err(SpecError::new(format!("{key}.switching.{name}"), msg));
    }
    match (law, v.reference) {
        (LawSpec::Paper, None) => {
            return Err(SpecError::new(
                format!("{key}.reference"),
                "the paper's law needs a reference: tanh, filtered, rho or linear",
            ));
        }
        (LawSpec::Paper, Some(_)) => {}
        (law, _) => {
            if v.reference.is_some()
                || !switching.is_paper()
                || !super::design_is_empty(&design)
                || !gains.is_empty()
            {
                return Err(SpecError::new(
                    key.to_string(),
                    format!(
                        "the {} {} takes only its gains in `law`, no reference, switching, design or gains",
                        if law.is_external() { "law" } else { "baseline" },
                        law.name()
                    ),
                ));
            }
            if let Err((g, msg)) = law.check_gains() {
                return Err(SpecError::new(format!("{key}.law.{g}"), msg));
            }
        }
    }
    let absolute = if law.is_paper() {
        let form = |name: &str| {
            gains.get(name).is_some()
                || design_get(&design, name).is_none() && shared.gains.get(name).is_some()
        };
        GainForms {
            alpha: form("alpha"),
            m: form("m"),
            z: form("z"),
            k: form("k"),
            gamma: form("gamma"),
        }
    } else {
        GainForms::default()
    };
    Ok(Variant {
        label,
        base: v.label.clone(),
        law,
        reference: v.reference,
        switching,
        design,
        gains,
        absolute,
        point: Vec::new(),
    })
}

/// A lower bound of `tau_eff / b_min` over the runs of the sweep (Assumption 1's ratio; for
/// manipulators with the gravity bound, leaving out the damping term, which only adds).
fn min_alpha_lo(l: &LimitsDraw, axes: &[GridAxis], manipulator: bool) -> f64 {
    let b_hi = bounds(&l.b_min, axes).1;
    let mut tau = bounds(&l.tau_max, axes).0;
    if manipulator {
        tau += l.g_max.as_ref().map(|g| bounds(g, axes).0).unwrap_or(0.0);
    }
    tau / b_hi
}

/// The largest value of `tau_eff / b_min` a run can have.
fn max_alpha_lo(l: &LimitsDraw, axes: &[GridAxis], manipulator: bool) -> f64 {
    let b_lo = bounds(&l.b_min, axes).0;
    let mut tau = bounds(&l.tau_max, axes).1;
    if manipulator {
        let vbar = bounds(&l.v_min, axes)
            .0
            .abs()
            .max(bounds(&l.v_max, axes).1.abs());
        tau += l.g_max.as_ref().map(|g| bounds(g, axes).1).unwrap_or(0.0)
            + l.phi_max.as_ref().map(|g| bounds(g, axes).1).unwrap_or(0.0) * vbar;
    }
    tau / b_lo
}

/// The key (and its line) a variant's value of a parameter came from.
pub(crate) type KeyOf<'a> = dyn Fn(&Variant, &str) -> (String, Option<usize>) + 'a;

/// Absolute gains the law cannot use, for every variant of the paper's law: `alpha` above
/// `u_max` or never above `tau_max / b_min`, non-positive `m`, `z`, `k` or `gamma`, and the
/// combinations with fractions that no run could place (`z` as a fraction of `Delta - m` with
/// `m` reaching `Delta`; `k` as a fraction of its bound with `alpha` at or below
/// `tau_max / b_min`). `spans(variant, name)` gives the key a value came from and its line.
pub fn check_gains(
    p: &Parser,
    variants: &[Variant],
    shared: &GainsDraw,
    spans: &KeyOf<'_>,
    limits: &LimitsDraw,
    manipulator: bool,
) -> Result<(), SpecError> {
    let axes = &p.axes;
    let err = |v: &Variant, name: &str, reason: String| {
        let (key, line) = spans(v, name);
        SpecError { key, line, reason }
    };
    let u_lo = bounds(&limits.u_max, axes).0;
    let delta_lo = (bounds(&limits.v_max, axes).0 - bounds(&limits.v_min, axes).1) / 2.0;
    let (lo_min, lo_max) = (
        min_alpha_lo(limits, axes, manipulator),
        max_alpha_lo(limits, axes, manipulator),
    );
    for v in variants.iter().filter(|v| v.law.is_paper()) {
        let abs = |name: &str| {
            v.gains.get(name).or_else(|| {
                design_get(&v.design, name)
                    .is_none()
                    .then(|| shared.get(name))
                    .flatten()
            })
        };
        for name in PARAMS {
            let Some(g) = abs(name) else { continue };
            let (lo, hi) = bounds(&g.num, axes);
            if !(lo > 0.0) {
                return Err(err(
                    v,
                    name,
                    format!(
                        "{name} can be {lo}: it must be > 0{}",
                        if name == "gamma" {
                            " (the theorems need gamma > 1)"
                        } else {
                            ""
                        }
                    ),
                ));
            }
            if name == "alpha" {
                if hi > u_lo {
                    return Err(err(
                        v,
                        name,
                        format!(
                            "alpha can reach {hi}, above u_max = {u_lo}: eq. (u) keeps |u| <= u_max only for alpha <= u_max"
                        ),
                    ));
                }
                if hi <= lo_min {
                    return Err(err(
                        v,
                        name,
                        format!(
                            "alpha is at most {hi}, never above tau_max / b_min (at least {lo_min} in this sweep): the switching term cannot dominate the disturbance in any run (condition tau_max / b_min < alpha_i)"
                        ),
                    ));
                }
            }
        }
        // Fractions placed on absolute values.
        if let Some(m) = abs("m")
            && abs("z").is_none()
            && bounds(&m.num, axes).1 >= delta_lo
        {
            return Err(err(
                v,
                "m",
                format!(
                    "m can reach {}, not below (v_max - v_min)/2 = {delta_lo}: z as a fraction of (v_max - v_min)/2 - m would not be positive; give z as an absolute value too",
                    bounds(&m.num, axes).1
                ),
            ));
        }
        if let Some(a) = abs("alpha")
            && abs("k").is_none()
            && bounds(&a.num, axes).0 <= lo_max
        {
            return Err(err(
                v,
                "alpha",
                format!(
                    "with k as a fraction of its bound (b_min alpha - tau_max) / (..), alpha must exceed tau_max / b_min in every run, but alpha can be {} and tau_max / b_min up to {lo_max}; give k as an absolute value too",
                    bounds(&a.num, axes).0
                ),
            ));
        }
    }
    Ok(())
}
