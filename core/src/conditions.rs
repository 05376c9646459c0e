//! The theorems' parameter conditions ((parameter), (parameter_new), (parameter_new2), (E2)),
//! evaluated per agent with both sides and the margin, the graph hypothesis, the fixed-time
//! bound of the proof of Theorem 1 and the sampled-data allowance (`docs/theory.md`).

use serde::Serialize;

use crate::controller::reference::{self, GraphNeed, Reference, WithReference};
use crate::design::KCondition;
use crate::fastmath::Exact;
use crate::graph::structure::connectivity;
use crate::problem::{PlantParams, Problem};

/// One inequality `lhs < rhs` (or `<=`), for one agent or for all.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Inequality {
    /// The inequality as the paper writes it.
    pub name: &'static str,
    pub agent: Option<usize>,
    pub lhs: f64,
    pub rhs: f64,
    /// `<` rather than `<=`.
    pub strict: bool,
    pub holds: bool,
    /// `rhs - lhs`: how far inside (> 0) or outside (< 0) the condition the value is.
    pub margin: f64,
}

impl Inequality {
    /// A non-strict inequality holds up to the rounding of its own bound (a few ulps): the
    /// paper's `z = 0.1` sits exactly on `z <= Delta - m = 1 - 0.9`, which evaluates to
    /// `0.09999999999999998` in floating point.
    fn new(name: &'static str, agent: Option<usize>, lhs: f64, rhs: f64, strict: bool) -> Self {
        let rounding = 8.0 * f64::EPSILON * lhs.abs().max(rhs.abs());
        let holds = if strict {
            lhs < rhs
        } else {
            lhs <= rhs + rounding
        };
        Self {
            name,
            agent,
            lhs,
            rhs,
            strict,
            holds,
            margin: rhs - lhs,
        }
    }
}

/// The theorem (or unproven extension) that covers a scenario, and its conditions.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Conditions {
    /// Which result the scenario falls under, e.g. `Theorem 2 (asymmetric bounds)`.
    pub result: &'static str,
    /// The equation label of its parameter conditions.
    pub equations: &'static str,
    /// False for combinations the paper does not prove (filtered with asymmetric bounds,
    /// manipulators with filtered or rho references, switching other than `sgn`, the linear
    /// reference, the baselines).
    pub proven: bool,
    /// False when no result of the paper covers the law at all (a baseline, or the ablation
    /// with the linear reference): nothing is promised, and a results row's
    /// `conditions_hold` is null. True for the paper's law, proven or an extension.
    pub theorem: bool,
    pub notes: Vec<&'static str>,
    /// The graph hypothesis: `strongly connected` or `has a spanning tree`.
    pub graph_requirement: &'static str,
    pub graph_holds: bool,
    pub inequalities: Vec<Inequality>,
    pub fixed_time: FixedTime,
    /// `a_max` and the sampled-data allowance `h a_max`.
    pub a_max: f64,
    pub allowance: f64,
}

impl Conditions {
    /// Every inequality and the graph hypothesis hold.
    pub fn all_hold(&self) -> bool {
        self.graph_holds && self.inequalities.iter().all(|q| q.holds)
    }
}

/// The fixed-time bound `T = max_i (T_i1 + T_i2)` of the proof of Theorem 1.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct FixedTime {
    /// Reaching-phase bound from this run's `e_i(0)`: `(|e_i(0)| - z_i)^+ / (b_min (u_max - alpha_i))`.
    pub t1_instance: Vec<f64>,
    /// The paper's worst case `(Delta + m - z_i) / (b_min (u_max - alpha_i))`.
    pub t1_worst: Vec<f64>,
    /// Sliding-phase bound `lambda_i / (2^((gamma_i-1)/2) a_i (gamma_i - 1)) + sqrt(2) / mu_i`
    /// (infinite when `a_i <= 0`, `mu_i <= 0` or `gamma_i <= 1`).
    pub t2: Vec<f64>,
    /// `mu_i`, the margin of the k condition.
    pub mu: Vec<f64>,
    /// `max_i (T_i1 + T_i2)` with the instance `T_i1`; `None` when not finite.
    pub bound: Option<f64>,
    /// `max_i (T_i1 + T_i2)` with the worst-case `T_i1`; `None` when not finite.
    pub bound_worst: Option<f64>,
}

/// The tracking errors `e_i(0) = v_i(0) - r_i(0)` at the first sample, with each reference's
/// own `r_i` (`controller::reference`, in the exact math mode: libm's `tanh`), so that a
/// reference is written once, for the step loop and for this report alike.
pub fn initial_errors(p: &Problem) -> Vec<f64> {
    struct Errors<'a>(&'a Problem, Vec<f64>);
    impl WithReference for Errors<'_> {
        type Out = Vec<f64>;
        fn call<R: Reference>(self, rf: R) -> Vec<f64> {
            let Errors(p, eta) = self;
            (0..p.n())
                .map(|i| p.v0[i] - rf.r::<Exact, f64>(&p.gains, i, eta[i], p.x0[i], p.xhat0[i]))
                .collect()
        }
    }
    let mut eta = vec![0.0; p.n()];
    p.graph.laplacian_apply(&p.x0, &mut eta);
    reference::with(p.reference, Errors(p, eta))
}

fn opt(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// Evaluates the conditions of the result that covers `p`. With implementation effects on
/// (`docs/effects.md`) no theorem covers the run: the conditions of the ideal loop are shown
/// for orientation only.
pub fn evaluate(p: &Problem) -> Conditions {
    let mut c = if p.law.is_paper() {
        paper(p)
    } else {
        baseline(p)
    };
    if matches!(p.plant, PlantParams::External(_)) {
        c.theorem = false;
        c.proven = false;
        c.fixed_time = FixedTime::default();
        if p.law.is_paper() {
            c.result = "a registered plant (no theorem of the paper covers it)";
            c.notes.push("the inequalities shown are the paper's for the double integrator, for orientation only; the plant's drift bound enters Assumption 1 (tau_max + drift < b_min u_max, checked when the scenario is read) and the allowance h a_max");
        } else {
            c.notes.push("the plant is a registered one (docs/extending.md): its drift bound enters Assumption 1 and the allowance h a_max");
        }
    }
    if p.effects.as_ref().is_some_and(|e| e.any_on()) {
        c.theorem = false;
        c.proven = false;
        c.notes.push("implementation effects are on (delay, packet loss, noise, quantisation or actuator): no theorem of the paper covers the run; the conditions of the ideal loop are shown for orientation only");
    }
    c
}

fn paper(p: &Problem) -> Conditions {
    let l = &p.limits;
    let d = &p.derived;
    let manipulator = matches!(p.plant, PlantParams::Manipulator { .. });
    let symmetric = p.symmetric();
    let mut notes = Vec::new();

    let facts = reference::facts(p.reference);
    let cover = facts.cover(manipulator, symmetric);
    let (result, equations, mut proven, theorem) =
        (cover.result, cover.equations, cover.proven, cover.theorem);
    notes.extend(cover.note);
    if !p.switching.theorems() {
        notes.push("the theorems use sgn(e); with a boundary layer or implicit switching |u| <= u_max still holds but e settles in a band, not at 0, so the fixed-time argument does not apply as stated");
        proven = false;
    }
    if manipulator && l.tau_max > 0.0 {
        notes.push("an external disturbance on the manipulator adds to the gravity bound: tau_max in (parameter_new2) becomes g_max + tau_max (docs/theory.md)");
    }

    let conn = connectivity(&p.graph);
    let graph_requirement = facts.graph.describe();
    let graph_holds = match facts.graph {
        GraphNeed::SpanningTree => conn.has_spanning_tree,
        GraphNeed::StronglyConnected => conn.strongly_connected,
    };

    let inequalities = inequalities(p, manipulator, facts.graph_free, theorem);
    let fixed_time = fixed_time(p);

    Conditions {
        result,
        equations,
        proven,
        theorem,
        notes,
        graph_requirement,
        graph_holds,
        inequalities,
        fixed_time,
        a_max: d.a_max,
        allowance: d.allowance,
    }
}

/// The inequalities of the paper's conditions for `p`, in the order the report lists them:
/// Assumption 1 (or 3), the margin `m`, then each agent's; for the ablation that no theorem
/// covers (`theorem` false), the linear reference's `k_i |eta_i(0)| <= m` too.
fn inequalities(
    p: &Problem,
    manipulator: bool,
    graph_free: bool,
    theorem: bool,
) -> Vec<Inequality> {
    let (l, d, g, n) = (&p.limits, &p.derived, &p.gains, p.n());
    let delta = d.delta;
    let mut q = Vec::new();
    if manipulator {
        q.push(Inequality::new(
            "tau_max + phi_max vbar < b_min u_max (Assumption 3)",
            None,
            d.tau_eff,
            l.b_min * l.u_max,
            true,
        ));
    } else {
        q.push(Inequality::new(
            "tau_max < b_min u_max (Assumption 1)",
            None,
            l.tau_max,
            l.b_min * l.u_max,
            true,
        ));
    }
    q.push(Inequality::new(
        "m < (v_max - v_min)/2",
        None,
        g.m,
        delta,
        true,
    ));
    for i in 0..n {
        q.push(Inequality::new(
            "gamma_i > 1",
            Some(i),
            1.0,
            g.gamma[i],
            true,
        ));
        q.push(Inequality::new(
            "tau_max/b_min < alpha_i",
            Some(i),
            d.tau_eff / l.b_min,
            g.alpha[i],
            true,
        ));
        q.push(Inequality::new(
            "alpha_i < u_max",
            Some(i),
            g.alpha[i],
            l.u_max,
            true,
        ));
        q.push(Inequality::new(
            "z_i <= (v_max - v_min)/2 - m",
            Some(i),
            g.z[i],
            delta - g.m,
            false,
        ));
        let rhs = KCondition::of(
            l.b_min,
            g.alpha[i],
            d.tau_eff,
            p.graph.in_degree(i),
            graph_free,
            delta,
        )
        .bound();
        let name = if graph_free {
            "k_i < (b_min alpha_i - tau_max)/(v_max - v_min)"
        } else {
            "k_i < (b_min alpha_i - tau_max)/(d_i (v_max - v_min))"
        };
        q.push(Inequality::new(name, Some(i), g.k[i], rhs, true));
    }
    if !theorem {
        let mut eta = vec![0.0; n];
        p.graph.laplacian_apply(&p.x0, &mut eta);
        for (i, e) in eta.iter().enumerate() {
            q.push(Inequality::new(
                "k_i |eta_i(0)| <= m (linear reference inside [v_r - m, v_r + m] at t = 0)",
                Some(i),
                g.k[i] * e.abs(),
                g.m,
                false,
            ));
        }
    }
    q
}

/// A baseline law: no theorem of the paper. Only Assumption 1 (or 3) and "has a spanning
/// tree" (without which no law reaches consensus) are reported; the velocity bound is not
/// promised.
fn baseline(p: &Problem) -> Conditions {
    let l = &p.limits;
    let d = &p.derived;
    let conn = connectivity(&p.graph);
    let external = p.law.is_external();
    Conditions {
        result: if external {
            "a registered law (no theorem of the paper; the velocity bound is not promised)"
        } else {
            "baseline (no theorem of the paper; the velocity bound is not promised)"
        },
        equations: "-",
        proven: false,
        theorem: false,
        notes: vec![if external {
            "a registered law is checked by its own rules only: its gains, the graph and Assumption 1/3 (docs/extending.md)"
        } else {
            "baselines keep |u| <= u_max by construction; only the graph and Assumption 1/3 are checked"
        }],
        graph_requirement: "has a spanning tree",
        graph_holds: conn.has_spanning_tree,
        inequalities: vec![Inequality::new(
            "tau_max < b_min u_max (Assumption 1, or 3 with the manipulator's terms)",
            None,
            d.tau_eff,
            l.b_min * l.u_max,
            true,
        )],
        fixed_time: fixed_time(p),
        a_max: d.a_max,
        allowance: d.allowance,
    }
}

/// The fixed-time bound of the proof of Theorem 1 (`docs/theory.md`), per agent and overall
/// (empty, without a bound, for a baseline law and for the linear reference, which no theorem
/// covers).
pub fn fixed_time(p: &Problem) -> FixedTime {
    let facts = reference::facts(p.reference);
    if !p.law.is_paper() || !facts.theorem() || matches!(p.plant, PlantParams::External(_)) {
        return FixedTime::default();
    }
    let l = &p.limits;
    let g = &p.gains;
    let n = p.n();
    let delta = p.derived.delta;
    let tau_eff = p.derived.tau_eff;
    let graph_free = facts.graph_free;
    let e0 = initial_errors(p);
    let mut ft = FixedTime {
        t1_instance: Vec::with_capacity(n),
        t1_worst: Vec::with_capacity(n),
        t2: Vec::with_capacity(n),
        mu: Vec::with_capacity(n),
        bound: None,
        bound_worst: None,
    };
    let (mut tb, mut tw) = (0.0f64, 0.0f64);
    for i in 0..n {
        let a = l.b_min * (l.u_max - g.alpha[i]);
        let mu = KCondition::of(
            l.b_min,
            g.alpha[i],
            tau_eff,
            p.graph.in_degree(i),
            graph_free,
            delta,
        )
        .mu(g.k[i]);
        let t1i = if a > 0.0 {
            (e0[i].abs() - g.z[i]).max(0.0) / a
        } else {
            f64::INFINITY
        };
        let t1w = if a > 0.0 {
            (delta + g.m - g.z[i]).max(0.0) / a
        } else {
            f64::INFINITY
        };
        let gm = g.gamma[i];
        let t2 = if a > 0.0 && mu > 0.0 && gm > 1.0 {
            g.lambda[i] / (2f64.powf((gm - 1.0) / 2.0) * a * (gm - 1.0)) + 2f64.sqrt() / mu
        } else {
            f64::INFINITY
        };
        tb = tb.max(t1i + t2);
        tw = tw.max(t1w + t2);
        ft.t1_instance.push(t1i);
        ft.t1_worst.push(t1w);
        ft.t2.push(t2);
        ft.mu.push(mu);
    }
    ft.bound = opt(tb);
    ft.bound_worst = opt(tw);

    ft
}

/// The conditions as a readable table.
/// `name` with the agent index `a` in place of the subscript `_i` (`alpha_i` → `alpha_3`).
fn with_index(name: &str, a: usize) -> String {
    let c: Vec<char> = name.chars().collect();
    let mut out = String::with_capacity(name.len() + 4);
    let mut k = 0;
    while k < c.len() {
        let subscript = c[k] == '_'
            && c.get(k + 1) == Some(&'i')
            && !c.get(k + 2).is_some_and(|x| x.is_ascii_alphanumeric());
        if subscript {
            out.push_str(&format!("_{a}"));
            k += 2;
        } else {
            out.push(c[k]);
            k += 1;
        }
    }
    out
}

pub fn render(c: &Conditions) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "result:     {} — conditions {}{}",
        c.result,
        c.equations,
        if c.proven { "" } else { " [unproven]" }
    );
    for note in &c.notes {
        let _ = writeln!(s, "note:       {note}");
    }
    let _ = writeln!(
        s,
        "graph:      {} — {}",
        c.graph_requirement,
        if c.graph_holds { "holds" } else { "FAILS" }
    );
    // Each inequality as it reads, with the agent's index in place of `i` and its two
    // sides evaluated: `k_3 < (b_min alpha_3 - tau_max)/(v_max - v_min)   0.5 < 0.61`.
    use crate::text::{Align::*, table};
    let rows: Vec<Vec<String>> = c
        .inequalities
        .iter()
        .map(|q| {
            let name = match q.agent {
                Some(a) => with_index(q.name, a),
                None => q.name.to_string(),
            };
            // `lhs < rhs` is stored; a condition written `a > b` reads `rhs > lhs`.
            let evaluated = if q.name.contains(" > ") || q.name.contains(" >= ") {
                let op = if q.strict { ">" } else { ">=" };
                format!("{:.6} {op} {:.6}", q.rhs, q.lhs)
            } else {
                let op = if q.strict { "<" } else { "<=" };
                format!("{:.6} {op} {:.6}", q.lhs, q.rhs)
            };
            vec![
                name,
                evaluated,
                format!("{:+.6}", q.margin),
                if q.holds { "holds" } else { "FAILS" }.to_string(),
            ]
        })
        .collect();
    s.push('\n');
    s.push_str(&table(
        &[
            ("condition", Left),
            ("evaluated", Right),
            ("margin", Right),
            ("verdict", Left),
        ],
        &rows,
    ));
    let fmt = |x: Option<f64>| {
        x.map(|t| format!("{t:.4} s"))
            .unwrap_or_else(|| "none (a margin is not positive)".into())
    };
    let _ = writeln!(
        s,
        "\nfixed-time bound T = max_i (T_i1 + T_i2): {} (this initial state), {} (worst case)",
        fmt(c.fixed_time.bound),
        fmt(c.fixed_time.bound_worst)
    );
    let _ = writeln!(
        s,
        "sampled-data allowance h a_max = {:.6} (a_max = {:.6})",
        c.allowance, c.a_max
    );
    let _ = writeln!(
        s,
        "verdict:    {}",
        if c.all_hold() {
            "every condition holds"
        } else {
            "a condition FAILS"
        }
    );
    s
}
