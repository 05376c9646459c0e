//! Raw scenario → checked [`Problem`]. Every error names the field as a key path (and the
//! agent), and says what is wrong and what is allowed.

use std::path::Path;

use super::{
    ControllerSpec, InitialState, LawSpec, Limits, OneOrEach, ParamSpec, PerAgent, PlantSpec,
    Realisation, ReferenceKind, Scenario, UncertaintySpec,
};
use crate::controller::reference;
use crate::design;
use crate::error::{FieldError, InputError};
use crate::graph::Digraph;
use crate::problem::{Derived, Gains, PlantParams, Problem};
use crate::uncertainty::Signal;

/// Parses scenario JSON. `path` is used only in messages.
pub fn parse(text: &str, path: &Path) -> Result<Scenario, InputError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let field = e.path().to_string();
        let inner = e.into_inner();
        let (line, column) = (inner.line(), inner.column());
        let mut message = inner.to_string();
        if let Some(cut) = message.rfind(" at line ") {
            message.truncate(cut);
        }
        let message = if field.is_empty() || field == "." {
            message
        } else {
            format!("{field}: {message}")
        };
        InputError::Parse {
            path: path.to_path_buf(),
            line,
            column,
            message,
        }
    })
}

/// Reads, parses and validates a scenario file.
pub fn load(path: &Path) -> Result<(Scenario, Problem), InputError> {
    let text = InputError::read(path)?;
    let sc = parse(&text, path)?;
    let p = validate(&sc).map_err(|e| e.in_file(path))?;
    Ok((sc, p))
}

fn finite(field: &str, x: f64) -> Result<f64, FieldError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(FieldError::new(
            field,
            format!("{x} is not a finite number"),
        ))
    }
}

fn positive(field: &str, x: f64) -> Result<f64, FieldError> {
    finite(field, x)?;
    if x > 0.0 {
        Ok(x)
    } else {
        Err(FieldError::new(field, format!("must be > 0, got {x}")))
    }
}

fn per_agent(field: &str, v: &PerAgent, n: usize) -> Result<Vec<f64>, FieldError> {
    let out = match v {
        PerAgent::All(x) => vec![*x; n],
        PerAgent::Each(xs) => {
            if xs.len() != n {
                return Err(FieldError::new(
                    field,
                    format!("has {} values, the graph has {n} agents", xs.len()),
                ));
            }
            xs.clone()
        }
    };
    for (i, &x) in out.iter().enumerate() {
        if !x.is_finite() {
            return Err(FieldError::agent(
                field,
                i,
                format!("{x} is not a finite number"),
            ));
        }
    }
    Ok(out)
}

fn one_or_each<'a, T>(
    field: &str,
    v: &'a OneOrEach<T>,
    n: usize,
) -> Result<Vec<&'a T>, FieldError> {
    match v {
        OneOrEach::All(x) => Ok(vec![x; n]),
        OneOrEach::Each(xs) if xs.len() == n => Ok(xs.iter().collect()),
        OneOrEach::Each(xs) => Err(FieldError::new(
            field,
            format!("has {} entries, the graph has {n} agents", xs.len()),
        )),
    }
}

/// Checks the limits and Assumption 1 / Assumption 3; returns the derived quantities except
/// the sliding band.
pub fn check_limits(l: &Limits, manipulator: bool, h: f64) -> Result<Derived, FieldError> {
    check_limits_with(l, manipulator, h, None)
}

/// A manipulator's bounds `phi_max`, `g_max` checked and Assumption 3: the disturbance bound
/// `g_max + tau_max + phi_max vbar` the law must dominate, and `a_max`.
fn manipulator_terms(
    l: &Limits,
    u_max: f64,
    b_min: f64,
    b_max: f64,
    tau_max: f64,
    vbar: f64,
) -> Result<(f64, f64), FieldError> {
    let phi_max = l
        .phi_max
        .ok_or_else(|| FieldError::new("limits.phi_max", "required for a manipulator plant"))?;
    let g_max = l
        .g_max
        .ok_or_else(|| FieldError::new("limits.g_max", "required for a manipulator plant"))?;
    for (f, x) in [("limits.phi_max", phi_max), ("limits.g_max", g_max)] {
        if !(x.is_finite() && x >= 0.0) {
            return Err(FieldError::new(
                f,
                format!("must be finite and >= 0, got {x}"),
            ));
        }
    }
    let tau_eff = g_max + tau_max + phi_max * vbar;
    // Assumption 3: b_min u_max - tau_max - phi_max vbar > 0 (gravity bound g_max in the
    // paper's tau_max; an external disturbance adds to it).
    if !(b_min * u_max - tau_eff > 0.0) {
        return Err(FieldError::new(
            "limits",
            format!(
                "Assumption 3 fails: b_min u_max - (g_max + tau_max) - phi_max vbar = {} * {} - {} - {} * {} = {} must be > 0",
                b_min,
                u_max,
                g_max + tau_max,
                phi_max,
                vbar,
                b_min * u_max - tau_eff
            ),
        ));
    }
    Ok((tau_eff, b_max * u_max + tau_eff))
}

/// [`check_limits`] for a plant whose own terms add `drift` to the disturbance bound (a
/// registered plant, `docs/extending.md`): `tau_max + drift < b_min u_max` (Assumption 1 with
/// the plant's terms, as Assumption 3 adds the manipulator's) and `a_max = b_max u_max +
/// tau_max + drift`. `drift` is taken from the limits once they are checked.
pub fn check_limits_with(
    l: &Limits,
    manipulator: bool,
    h: f64,
    drift: Option<(&str, &dyn Fn(&Limits) -> f64)>,
) -> Result<Derived, FieldError> {
    let v_min = finite("limits.v_min", l.v_min)?;
    let v_max = finite("limits.v_max", l.v_max)?;
    if v_min >= v_max {
        return Err(FieldError::new(
            "limits.v_min",
            format!("must be < v_max, got v_min = {v_min}, v_max = {v_max}"),
        ));
    }
    let u_max = positive("limits.u_max", l.u_max)?;
    let b_min = positive("limits.b_min", l.b_min)?;
    let b_max = finite("limits.b_max", l.b_max)?;
    if b_max < b_min {
        return Err(FieldError::new(
            "limits.b_max",
            format!("must be >= b_min = {b_min}, got {b_max}"),
        ));
    }
    let tau_max = finite("limits.tau_max", l.tau_max)?;
    if tau_max < 0.0 {
        return Err(FieldError::new(
            "limits.tau_max",
            format!("must be >= 0, got {tau_max}"),
        ));
    }
    let delta = (v_max - v_min) / 2.0;
    let vbar = v_max.abs().max(v_min.abs());
    let (tau_eff, a_max) = if manipulator {
        manipulator_terms(l, u_max, b_min, b_max, tau_max, vbar)?
    } else {
        for (f, x) in [("limits.phi_max", l.phi_max), ("limits.g_max", l.g_max)] {
            if x.is_some() {
                return Err(FieldError::new(
                    f,
                    "only a manipulator plant has this bound",
                ));
            }
        }
        if let Some((name, drift)) = drift {
            let d = drift(l);
            if !(d.is_finite() && d >= 0.0) {
                return Err(FieldError::new(
                    "plant",
                    format!("the plant `{name}`'s drift bound must be finite and >= 0, got {d}"),
                ));
            }
            let tau_eff = tau_max + d;
            if !(tau_eff < b_min * u_max) {
                return Err(FieldError::new(
                    "limits",
                    format!(
                        "Assumption 1 with the plant's own terms fails: tau_max + drift = {tau_max} + {d} = {tau_eff} must be < b_min u_max = {}",
                        b_min * u_max
                    ),
                ));
            }
            return Ok(Derived {
                delta,
                vbar,
                tau_eff,
                a_max: b_max * u_max + tau_eff,
                allowance: h * (b_max * u_max + tau_eff),
                sliding_band: 0.0,
            });
        }
        if !(tau_max < b_min * u_max) {
            return Err(FieldError::new(
                "limits.tau_max",
                format!(
                    "Assumption 1 fails: tau_max = {tau_max} must be < b_min u_max = {}",
                    b_min * u_max
                ),
            ));
        }
        (tau_max, b_max * u_max + tau_max)
    };
    Ok(Derived {
        delta,
        vbar,
        tau_eff,
        a_max,
        allowance: h * a_max,
        sliding_band: 0.0,
    })
}

fn compile_signal(
    field: &str,
    i: usize,
    r: &Realisation,
    adversarial: Signal,
) -> Result<Signal, FieldError> {
    let sig = match r {
        Realisation::Constant { value } => Signal::Constant(finite(field, *value)?),
        Realisation::Sines { offset, terms } => {
            finite(&format!("{field}.offset"), *offset)?;
            let mut ts = Vec::with_capacity(terms.len());
            for (k, t) in terms.iter().enumerate() {
                let f = format!("{field}.terms[{k}]");
                ts.push((
                    finite(&f, t.amplitude)?,
                    finite(&f, t.frequency)?,
                    finite(&f, t.phase)?,
                ));
            }
            Signal::Sines {
                offset: *offset,
                terms: ts,
            }
        }
        Realisation::Switching { times, levels } => {
            if levels.len() != times.len() + 1 {
                return Err(FieldError::agent(
                    field,
                    i,
                    format!(
                        "needs one more level than switch times, got {} levels and {} times",
                        levels.len(),
                        times.len()
                    ),
                ));
            }
            for w in times.windows(2) {
                if !(w[0] < w[1]) {
                    return Err(FieldError::agent(
                        format!("{field}.times"),
                        i,
                        "switch times must increase strictly",
                    ));
                }
            }
            for &x in times.iter().chain(levels) {
                finite(field, x)?;
            }
            Signal::Switching {
                times: times.clone(),
                levels: levels.clone(),
            }
        }
        Realisation::Adversarial => adversarial,
    };
    Ok(sig)
}

fn check_range(
    field: &str,
    i: usize,
    s: &Signal,
    lo: f64,
    hi: f64,
    what: &str,
) -> Result<(), FieldError> {
    let (a, b) = s.range();
    if a < lo || b > hi {
        return Err(FieldError::agent(
            field,
            i,
            format!(
                "{} realisation takes values in [{a}, {b}], outside the declared bounds {what} = [{lo}, {hi}]",
                s.kind()
            ),
        ));
    }
    Ok(())
}

/// `(m, alpha, z, k, gamma)`: `m` shared, the others per agent.
type GainVectors = (f64, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

fn gains_from(
    params: &ParamSpec,
    reference: ReferenceKind,
    g: &Digraph,
    l: &Limits,
    d: &Derived,
) -> Result<GainVectors, FieldError> {
    let n = g.n();
    let (m, alpha, z, k, gamma) = match params {
        ParamSpec::Explicit {
            m,
            alpha,
            z,
            k,
            gamma,
        } => (
            *m,
            per_agent("controller.params.explicit.alpha", alpha, n)?,
            per_agent("controller.params.explicit.z", z, n)?,
            per_agent("controller.params.explicit.k", k, n)?,
            per_agent("controller.params.explicit.gamma", gamma, n)?,
        ),
        ParamSpec::Design(f) => {
            for (name, x) in [
                ("alpha", f.alpha),
                ("m", f.m),
                ("z", f.z),
                ("k", f.k),
                ("gamma", f.gamma),
            ] {
                finite(&format!("controller.params.design.{name}"), x)?;
            }
            let p = design::place(
                f,
                g.in_degrees(),
                d.delta,
                l.u_max,
                l.b_min,
                d.tau_eff,
                !reference::facts(reference).graph_free,
            );
            (p.m, p.alpha, p.z, p.k, p.gamma)
        }
    };
    let base = match params {
        ParamSpec::Explicit { .. } => "controller.params.explicit",
        ParamSpec::Design(_) => "controller.params.design (placed value)",
    };
    if !(m.is_finite() && m > 0.0) {
        return Err(FieldError::new(
            format!("{base}.m"),
            format!("m must be finite and > 0, got {m}"),
        ));
    }
    for (name, xs) in [("alpha", &alpha), ("z", &z), ("k", &k), ("gamma", &gamma)] {
        for (i, &x) in xs.iter().enumerate() {
            if !(x.is_finite() && x > 0.0) {
                return Err(FieldError::agent(
                    format!("{base}.{name}"),
                    i,
                    format!("must be finite and > 0, got {x}"),
                ));
            }
        }
    }
    Ok((m, alpha, z, k, gamma))
}

/// The paper's law needs `reference` and `params`; a baseline has neither (nor a switching
/// term). Returns the reference and parameters the problem carries (for a baseline, the
/// default design on the tanh reference: only `v_r` is read from them).
fn check_law(c: &ControllerSpec) -> Result<(ReferenceKind, ParamSpec), FieldError> {
    match c.law {
        LawSpec::Paper => {
            let r = c.reference.ok_or_else(|| {
                FieldError::new(
                    "controller.reference",
                    "required by the paper's law (tanh, filtered, rho or linear)",
                )
            })?;
            let p = c.params.clone().ok_or_else(|| {
                FieldError::new(
                    "controller.params",
                    "required by the paper's law (explicit or design)",
                )
            })?;
            Ok((r, p))
        }
        law => {
            for (name, given) in [
                ("controller.reference", c.reference.is_some()),
                ("controller.params", c.params.is_some()),
                ("controller.switching", !c.switching.is_paper()),
            ] {
                if given {
                    return Err(FieldError::new(
                        name,
                        format!(
                            "the {} {} has no such setting; give its gains in controller.law",
                            if law.is_external() { "law" } else { "baseline" },
                            law.name()
                        ),
                    ));
                }
            }
            if let Err((g, msg)) = law.check_gains() {
                return Err(FieldError::new(format!("controller.law.{g}"), msg));
            }
            Ok((
                ReferenceKind::Tanh,
                ParamSpec::Design(design::Fractions::default()),
            ))
        }
    }
}

/// Validates a scenario and compiles it into a [`Problem`].
pub fn validate(sc: &Scenario) -> Result<Problem, FieldError> {
    let h = positive("step", sc.step)?;
    let horizon = positive("horizon", sc.horizon)?;
    let Some(steps) = crate::spec::whole_steps(h, horizon) else {
        return Err(FieldError::new(
            "horizon",
            format!("must be a positive multiple of step = {h}, got {horizon}"),
        ));
    };

    check_lengths(sc)?;
    let graph = Digraph::from_edges(sc.graph.n, &sc.graph.edges, "graph")?;
    let n = graph.n();

    let manipulator = matches!(sc.plant, PlantSpec::Manipulator { .. });
    let mut derived = match &sc.plant {
        PlantSpec::External(e) => {
            if let Err((name, msg)) = e.def().check(e.values()) {
                return Err(FieldError::new(format!("plant.{name}"), msg));
            }
            let drift = |l: &Limits| e.def().drift(e.values(), l);
            check_limits_with(&sc.limits, false, h, Some((e.def().name(), &drift)))?
        }
        _ => check_limits(&sc.limits, manipulator, h)?,
    };
    let l = &sc.limits;
    let v_r = (l.v_max + l.v_min) / 2.0;

    let plant = plant_of(&sc.plant, l, n)?;
    let (b, tau) = signals_of(&sc.uncertainty, l, v_r, n)?;

    let c = &sc.controller;
    if let Err((name, msg)) = c.switching.check() {
        return Err(FieldError::new(format!("controller.switching.{name}"), msg));
    }
    let (reference, params) = check_law(c)?;
    let (m, alpha, z, k, gamma) = gains_from(&params, reference, &graph, l, &derived)?;
    let gains = compiled_gains(l, m, v_r, alpha, z, k, gamma);

    let filter_state = reference::facts(reference).filter_state && c.law.is_paper();
    let (x0, v0, xhat0) = initial_of(&sc.initial, l, filter_state, n)?;

    let consensus_tol = positive("tolerances.consensus", sc.tolerances.consensus)?;
    derived.sliding_band = match sc.tolerances.sliding {
        Some(d) => positive("tolerances.sliding", d)?,
        None => {
            let sampled = 2.0 * derived.allowance;
            match c.switching.layer_width(h, l.b_min, &gains.alpha) {
                Some(layer) => sampled.max(layer),
                None => sampled,
            }
        }
    };

    let effects = match &sc.effects {
        Some(e) => Some(super::effects::compile(e, &graph, h)?),
        None => None,
    };
    check_registered_plant(sc)?;
    Ok(Problem {
        name: sc.name.clone(),
        graph,
        plant,
        limits: l.clone(),
        b,
        tau,
        law: c.law,
        reference,
        switching: c.switching,
        gains,
        x0,
        v0,
        xhat0,
        h,
        steps,
        consensus_tol,
        derived,
        lyapunov: None,
        math: sc.math,
        effects,
    })
}

/// `graph.n` comes from the file: it is compared with the per-agent lists before anything is
/// allocated for it (n = 10^12 is an error, not an aborted allocation).
fn check_lengths(sc: &Scenario) -> Result<(), FieldError> {
    for (name, len) in [
        ("initial.x", sc.initial.x.len()),
        ("initial.v", sc.initial.v.len()),
    ] {
        if len != sc.graph.n {
            return Err(FieldError::new(
                name,
                format!("has {len} values, the graph has {} agents", sc.graph.n),
            ));
        }
    }
    Ok(())
}

/// A registered plant runs the built-in laws, in the held world only.
fn check_registered_plant(sc: &Scenario) -> Result<(), FieldError> {
    let c = &sc.controller;
    if let PlantSpec::External(e) = &sc.plant {
        if c.law.is_external() {
            return Err(FieldError::new(
                "controller.law",
                format!(
                    "the registered law {} cannot run on the registered plant {}: a registered plant runs the built-in laws, a registered law the built-in plants",
                    c.law.name(),
                    e.def().name()
                ),
            ));
        }
        if sc
            .effects
            .as_ref()
            .is_some_and(|f| f.world == crate::spec::World::Continuous)
        {
            return Err(FieldError::new(
                "effects.world",
                format!(
                    "the registered plant {} runs in the held world only (b and tau held over each step)",
                    e.def().name()
                ),
            ));
        }
    }
    Ok(())
}

/// The gains as the step loop reads them: the paper's `m`, `v_r`, per agent `alpha_i`, `z_i`,
/// `k_i`, `gamma_i` and what the law computes from them (`c1 = u_max - alpha`, `lambda =
/// z^gamma`, `c2 = lambda alpha`, `kap = k / m`).
fn compiled_gains(
    l: &Limits,
    m: f64,
    v_r: f64,
    alpha: Vec<f64>,
    z: Vec<f64>,
    k: Vec<f64>,
    gamma: Vec<f64>,
) -> Gains {
    let lambda: Vec<f64> = z.iter().zip(&gamma).map(|(z, g)| z.powf(*g)).collect();
    Gains {
        m,
        v_r,
        c1: alpha.iter().map(|a| l.u_max - a).collect(),
        c2: lambda.iter().zip(&alpha).map(|(lam, a)| lam * a).collect(),
        kap: k.iter().map(|k| k / m).collect(),
        lambda,
        alpha,
        z,
        k,
        gamma,
    }
}

/// The plant's parameters: the manipulator's `phi_i` in `[0, phi_max]` and `g_i` in
/// `[0, g_max]` (eq. (manipulator), Assumption 3).
fn plant_of(spec: &PlantSpec, l: &Limits, n: usize) -> Result<PlantParams, FieldError> {
    Ok(match spec {
        PlantSpec::DoubleIntegrator => PlantParams::DoubleIntegrator,
        PlantSpec::External(e) => PlantParams::External(*e),
        PlantSpec::Manipulator { phi, g } => {
            let phi = per_agent("plant.phi", phi, n)?;
            let g_ = per_agent("plant.g", g, n)?;
            let (phi_max, g_max) = (l.phi_max.unwrap_or(0.0), l.g_max.unwrap_or(0.0));
            for i in 0..n {
                if !(0.0..=phi_max).contains(&phi[i]) {
                    return Err(FieldError::agent(
                        "plant.phi",
                        i,
                        format!("phi = {} is outside [0, phi_max = {phi_max}]", phi[i]),
                    ));
                }
                if !(0.0..=g_max).contains(&g_[i]) {
                    return Err(FieldError::agent(
                        "plant.g",
                        i,
                        format!("g = {} is outside [0, g_max = {g_max}]", g_[i]),
                    ));
                }
            }
            PlantParams::Manipulator { phi, g: g_ }
        }
    })
}

/// Each agent's `b_i(t)` in `[b_min, b_max]` and `tau_i(t)` in `[-tau_max, tau_max]`
/// (Assumption 1), compiled; the adversarial disturbance pushes away from `v_r`.
fn signals_of(
    u: &UncertaintySpec,
    l: &Limits,
    v_r: f64,
    n: usize,
) -> Result<(Vec<Signal>, Vec<Signal>), FieldError> {
    let mut b = Vec::with_capacity(n);
    let mut tau = Vec::with_capacity(n);
    let bs = one_or_each("uncertainty.b", &u.b, n)?;
    let ts = one_or_each("uncertainty.tau", &u.tau, n)?;
    for i in 0..n {
        let fb = if matches!(u.b, OneOrEach::All(_)) {
            "uncertainty.b".to_string()
        } else {
            format!("uncertainty.b[{i}]")
        };
        let ft = if matches!(u.tau, OneOrEach::All(_)) {
            "uncertainty.tau".to_string()
        } else {
            format!("uncertainty.tau[{i}]")
        };
        let sb = compile_signal(&fb, i, bs[i], Signal::Constant(l.b_min))?;
        check_range(&fb, i, &sb, l.b_min, l.b_max, "[b_min, b_max]")?;
        let st = compile_signal(
            &ft,
            i,
            ts[i],
            Signal::Outward {
                level: l.tau_max,
                centre: v_r,
            },
        )?;
        check_range(&ft, i, &st, -l.tau_max, l.tau_max, "[-tau_max, tau_max]")?;
        b.push(sb);
        tau.push(st);
    }
    Ok((b, tau))
}

/// The initial positions and velocities (each velocity inside the bounds, as the theorems
/// assume) and the filter state `xhat_i(0)` (only where the law has one; default `x_i(0)`).
#[allow(clippy::type_complexity)]
fn initial_of(
    init: &InitialState,
    l: &Limits,
    filter_state: bool,
    n: usize,
) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>), FieldError> {
    let InitialState { x, v, xhat } = init;
    for (name, xs) in [("initial.x", x), ("initial.v", v)] {
        if xs.len() != n {
            return Err(FieldError::new(
                name,
                format!("has {} values, the graph has {n} agents", xs.len()),
            ));
        }
        for (i, &q) in xs.iter().enumerate() {
            if !q.is_finite() {
                return Err(FieldError::agent(
                    name,
                    i,
                    format!("{q} is not a finite number"),
                ));
            }
        }
    }
    for (i, &q) in v.iter().enumerate() {
        if q < l.v_min || q > l.v_max {
            return Err(FieldError::agent(
                "initial.v",
                i,
                format!(
                    "v = {q} is outside the velocity bounds [{}, {}] (the theorems assume it inside)",
                    l.v_min, l.v_max
                ),
            ));
        }
    }
    let xhat0 = match xhat {
        None => x.clone(),
        Some(_) if !filter_state => {
            return Err(FieldError::new(
                "initial.xhat",
                "only the filtered reference has a filter state",
            ));
        }
        Some(xh) => {
            if xh.len() != n {
                return Err(FieldError::new(
                    "initial.xhat",
                    format!("has {} values, the graph has {n} agents", xh.len()),
                ));
            }
            for (i, &q) in xh.iter().enumerate() {
                if !q.is_finite() {
                    return Err(FieldError::agent(
                        "initial.xhat",
                        i,
                        format!("{q} is not a finite number"),
                    ));
                }
            }
            xh.clone()
        }
    };
    Ok((x.clone(), v.clone(), xhat0))
}
