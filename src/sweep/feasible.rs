//! Load-time checks that a sweep's values can work: a value fixed in the sweep (or a grid
//! value) that no draw can make valid is an error at load (exit 2, with the key path and
//! line), not a sweep whose every row comes out `invalid_scenario`.
//!
//! The question asked of each key is "can some draw at every grid point be valid?": a grid
//! value is fixed for its grid point, a distribution may still draw a valid value. So a key's
//! most favourable value at its worst grid point is compared ([`floor`], [`ceil`]). Values the
//! controller's design reads (the fractions `alpha`, `z`, `k`) must be valid for every draw,
//! like the limits: an invalid fraction never gives a meaningful run.

use super::param::{GridAxis, Num, Parser};
use super::spec::{SweepSpec, V};
use super::{SpecError, Sweep, bounds};

/// The largest, over grid points, of the smallest value a draw can give: the value every
/// grid point can reach downwards.
fn floor(n: &Num, axes: &[GridAxis]) -> f64 {
    match n {
        Num::Grid(a) => match &axes[*a] {
            GridAxis::Num { values, .. } => {
                values.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            }
            GridAxis::Text { .. } => f64::NAN,
        },
        other => bounds(other, axes).0,
    }
}

/// The smallest, over grid points, of the largest value a draw can give.
fn ceil(n: &Num, axes: &[GridAxis]) -> f64 {
    match n {
        Num::Grid(a) => match &axes[*a] {
            GridAxis::Num { values, .. } => values.iter().copied().fold(f64::INFINITY, f64::min),
            GridAxis::Text { .. } => f64::NAN,
        },
        other => bounds(other, axes).1,
    }
}

/// Every value a parameter can take (for deterministic ones: fixed, grid, choice).
fn values(n: &Num, axes: &[GridAxis]) -> Option<Vec<f64>> {
    match n {
        Num::Fixed(x) => Some(vec![*x]),
        Num::Grid(a) => match &axes[*a] {
            GridAxis::Num { values, .. } => Some(values.clone()),
            GridAxis::Text { .. } => None,
        },
        Num::Choice(xs) => Some(xs.clone()),
        _ => None,
    }
}

/// Drawn counts are rounded to the nearest integer.
fn int(x: f64) -> f64 {
    x.round().max(0.0)
}

/// Smallest number of agents of each graph family (`paper7` has exactly 7).
fn min_agents(family: &str) -> f64 {
    match family {
        "spanning_tree" | "no_spanning_tree" | "directed_ring" | "directed_path" | "in_star"
        | "out_star" | "complete" => 2.0,
        "bidirectional_ring" => 3.0,
        "paper7" => 7.0,
        _ => 1.0,
    }
}

/// Free ordered pairs for extra edges of a random family of `n` agents (root size `r`,
/// `sources` source components), as in `graph::families` (skeleton edges subtracted).
fn free_pairs(family: &str, n: f64, r: f64, sources: f64) -> f64 {
    let tri = |a: f64, b: f64| -> f64 {
        // sum of k for k in a..b
        if b <= a {
            0.0
        } else {
            (a + b - 1.0) * (b - a) / 2.0
        }
    };
    match family {
        "strongly_connected" => n * (n - 1.0) - if n >= 2.0 { n } else { 0.0 },
        "spanning_tree" => {
            let r = r.clamp(1.0, (n - 1.0).max(1.0));
            let allowed = r * (r - 1.0) + tri(r, n);
            let skeleton = if r >= 2.0 { r } else { 0.0 } + (n - r);
            allowed - skeleton
        }
        "no_spanning_tree" => {
            let s = sources.clamp(2.0, n.max(2.0));
            tri(s, n) - (n - s)
        }
        _ => f64::INFINITY,
    }
}

struct Ctx<'a> {
    p: Parser<'a>,
    axes: &'a [GridAxis],
}

impl Ctx<'_> {
    fn err(&self, key: &str, v: Option<&V>, reason: String) -> SpecError {
        match v {
            Some(v) => self.p.err(key, v, reason),
            None => SpecError {
                key: key.into(),
                line: None,
                reason,
            },
        }
    }
}

fn fmt(x: f64) -> String {
    format!("{x}")
}

/// Checks the graph keys against every family the sweep can draw.
fn graph(c: &Ctx, spec: &SweepSpec, s: &Sweep) -> Result<(), SpecError> {
    let (g, gs, axes) = (&s.graph, &spec.graph, c.axes);
    let n_top = int(ceil(&g.n, axes));
    let families = g.family.values(axes);
    for family in &families {
        graph_family(c, spec, s, family, n_top, families.len() > 1)?;
    }
    if !families.contains(&"circulant") && !g.offsets.is_empty() {
        return Err(c.err(
            "graph.offsets",
            None,
            "offsets belong to the circulant family, which graph.family cannot draw".into(),
        ));
    }
    // Uniform weights need w_lo <= w_hi for some draw at every grid point.
    if g.weights.values(axes).contains(&"uniform") {
        let (lo, hi) = (floor(&g.w_lo, axes), ceil(&g.w_hi, axes));
        if lo > hi {
            return Err(c.err(
                "graph.w_lo",
                gs.w_lo.as_ref(),
                format!(
                    "uniform weights need w_lo <= w_hi; w_lo is at least {} and w_hi at most {}",
                    fmt(lo),
                    fmt(hi)
                ),
            ));
        }
    }
    for (key, n, v) in [
        ("graph.root_size", &g.root_size, gs.root_size.as_ref()),
        ("graph.sources", &g.sources, gs.sources.as_ref()),
    ] {
        let ok = match values(n, axes) {
            Some(xs) => xs.iter().all(|x| x.fract() == 0.0),
            None => true,
        };
        if !ok {
            return Err(c.err(key, v, "must be an integer".into()));
        }
    }
    Ok(())
}

/// The keys of one family the sweep can draw (`n_top`: the largest `n`; `several`: the family
/// is one of several `graph.family` can draw).
fn graph_family(
    c: &Ctx,
    spec: &SweepSpec,
    s: &Sweep,
    family: &str,
    n_top: f64,
    several: bool,
) -> Result<(), SpecError> {
    let (g, gs, axes) = (&s.graph, &spec.graph, c.axes);
    let min = min_agents(family);
    if family == "paper7" {
        let ok = values(&g.n, axes).is_some_and(|xs| xs.iter().all(|&x| int(x) == 7.0));
        if !ok {
            return Err(c.err(
                "graph.n",
                Some(&gs.n),
                "paper7 is the paper's 7-agent graph: n must be 7 for every run".into(),
            ));
        }
        return Ok(());
    }
    if n_top < min {
        return Err(c.err(
            "graph.n",
            Some(&gs.n),
            format!(
                "{family} needs n >= {min}, and n can be {} at most{}",
                fmt(n_top),
                if several {
                    " (graph.family can draw it)"
                } else {
                    ""
                }
            ),
        ));
    }
    if family == "spanning_tree" {
        let (lo, hi) = (
            int(floor(&g.root_size, axes)),
            int(ceil(&g.root_size, axes)),
        );
        if hi < 1.0 || lo >= n_top {
            return Err(c.err(
                "graph.root_size",
                gs.root_size.as_ref(),
                format!(
                    "spanning_tree needs 1 <= root_size < n (n up to {}), root_size is {}",
                    fmt(n_top),
                    if lo == hi {
                        fmt(lo)
                    } else {
                        format!("{}..{}", fmt(lo), fmt(hi))
                    }
                ),
            ));
        }
    }
    if family == "no_spanning_tree" {
        let (lo, hi) = (int(floor(&g.sources, axes)), int(ceil(&g.sources, axes)));
        if hi < 2.0 || lo > n_top {
            return Err(c.err(
                "graph.sources",
                gs.sources.as_ref(),
                format!(
                    "no_spanning_tree needs 2 <= sources <= n (n up to {}), sources is {}",
                    fmt(n_top),
                    if lo == hi {
                        fmt(lo)
                    } else {
                        format!("{}..{}", fmt(lo), fmt(hi))
                    }
                ),
            ));
        }
    }
    // A value of n that the sweep names (fixed, a grid value or one of a choice) is drawn for
    // some runs as it is: each must fit the family, not only the largest.
    if let Some(small) = values(&g.n, axes)
        .into_iter()
        .flatten()
        .map(int)
        .find(|&n| n < min)
    {
        return Err(c.err(
            "graph.n",
            Some(&gs.n),
            format!(
                "{family} needs n >= {min}, and n can be {}{}: every run that draws it would be invalid",
                fmt(small),
                if several {
                    " (graph.family can draw it)"
                } else {
                    ""
                }
            ),
        ));
    }
    check_extra(c, spec, s, family, n_top)?;
    if family == "circulant" {
        check_circulant(c, s)?;
    }
    Ok(())
}

/// `extra` fits the family's free pairs at the largest `n` and at every `n` the sweep names.
fn check_extra(
    c: &Ctx,
    spec: &SweepSpec,
    s: &Sweep,
    family: &str,
    n_top: f64,
) -> Result<(), SpecError> {
    let (g, gs, axes) = (&s.graph, &spec.graph, c.axes);
    if let (Some(e), Some(ev)) = (&g.extra, &gs.extra) {
        let want = int(floor(e, axes));
        // The largest n a distribution can draw, and every n the sweep names.
        let mut ns = vec![n_top];
        ns.extend(values(&g.n, axes).into_iter().flatten().map(int));
        for n in ns {
            let free = free_pairs(
                family,
                n,
                int(ceil(&g.root_size, axes)),
                int(floor(&g.sources, axes)),
            );
            if want > free {
                return Err(c.err(
                    "graph.extra",
                    Some(ev),
                    format!(
                        "{family} with n = {} has room for {} extra edges, extra asks for {}",
                        fmt(n),
                        fmt(free.max(0.0)),
                        fmt(want)
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// A circulant's offsets give edges at every `n` the sweep names.
fn check_circulant(c: &Ctx, s: &Sweep) -> Result<(), SpecError> {
    let (g, axes) = (&s.graph, c.axes);
    if g.offsets.contains(&0) {
        return Err(c.err(
            "graph.offsets",
            None,
            "an offset of 0 would be a self loop".into(),
        ));
    }
    if let Some(ns) = values(&g.n, axes) {
        for n in ns.iter().map(|&x| int(x) as i64) {
            if n > 0 && g.offsets.iter().all(|o| o.rem_euclid(n) == 0) {
                return Err(c.err(
                    "graph.offsets",
                    None,
                    format!("with n = {n} every offset is a multiple of n: the graph has no edge"),
                ));
            }
        }
    }
    Ok(())
}

/// A design fraction: its name, drawn and raw values, the allowed range, and why.
type FractionCheck<'a> = (&'a str, &'a Option<Num>, &'a Option<V>, f64, f64, &'a str);

/// The design fractions of the shared design and of every variant: valid for every draw.
fn design(c: &Ctx, spec: &SweepSpec, s: &Sweep) -> Result<(), SpecError> {
    let axes = c.axes;
    let mut all = vec![("design".to_string(), &s.design, &spec.design)];
    // Every variant, those expanded from an entry's lists too (each at its own grid point),
    // named by the entry it comes from (its template is the variant's `base` label).
    for v in &s.variants {
        if let Some((i, vs)) = spec
            .variants
            .iter()
            .enumerate()
            .find(|(_, vs)| vs.label == v.base)
        {
            all.push((format!("variants[{i}].design"), &v.design, &vs.design));
        }
    }
    for (key, d, ds) in all {
        let checks: [FractionCheck; 3] = [
            (
                "alpha",
                &d.alpha,
                &ds.alpha,
                f64::MIN_POSITIVE,
                1.0 - 1e-12,
                "the alpha fraction must stay in (0, 1): alpha_i = alpha_lo + alpha (u_max - alpha_lo) must lie between tau_max / b_min and u_max",
            ),
            (
                "z",
                &d.z,
                &ds.z,
                f64::MIN_POSITIVE,
                f64::MAX,
                "the z fraction must be > 0 (z_i = z (Delta - m) > 0; above 1 it leaves its bound)",
            ),
            (
                "k",
                &d.k,
                &ds.k,
                f64::MIN_POSITIVE,
                f64::MAX,
                "the k fraction must be > 0 (k_i > 0; above 1 it leaves its bound)",
            ),
        ];
        for (name, n, v, lo, hi, why) in checks {
            if let Some(n) = n
                && !n.within(axes, lo, hi)
            {
                return Err(c.err(&format!("{key}.{name}"), v.as_ref(), why.into()));
            }
        }
    }
    Ok(())
}

/// A manipulator's per-agent damping and gravity must lie in `[0, phi_max]`, `[0, g_max]`
/// for every draw (each run draws one per agent: a share of bad draws spoils most runs).
fn plant(c: &Ctx, spec: &SweepSpec, s: &Sweep) -> Result<(), SpecError> {
    let axes = c.axes;
    for (key, x, xv, bound) in [
        ("plant.phi", &s.phi, &spec.plant.phi, &s.limits.phi_max),
        ("plant.g", &s.g, &spec.plant.g, &s.limits.g_max),
    ] {
        if let (Some(x), Some(b)) = (x, bound) {
            let (lo, hi) = bounds(x, axes);
            let top = bounds(b, axes).0;
            if lo < 0.0 || hi > top {
                return Err(c.err(
                    key,
                    xv.as_ref(),
                    format!(
                        "must stay in [0, {}] (its bound in [limits]) for every draw, can be {lo}..{hi}",
                        fmt(top)
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Every check of this module.
pub(super) fn check(spec: &SweepSpec, s: &Sweep, text: &str) -> Result<(), SpecError> {
    let c = Ctx {
        p: Parser::new(text),
        axes: &s.axes,
    };
    graph(&c, spec, s)?;
    design(&c, spec, s)?;
    plant(&c, spec, s)?;
    Ok(())
}
