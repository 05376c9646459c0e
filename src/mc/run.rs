//! The rows of one run: draw the scenario once, compute the graph facts once, simulate every
//! variant on it. A run that cannot be drawn, a variant whose scenario is rejected and a
//! simulation that panics each become rows with their outcome, never a lost sweep.

use std::panic::{AssertUnwindSafe, catch_unwind};

use super::row::{CondSummary, Params, Row};
use crate::conditions;
use crate::graph::structure::facts;
use crate::scenario::{self, SwitchingSpec};
use crate::sim::{self, Workspace};
use crate::sweep::{Sweep, Variant, sample};

fn switching_name(s: &SwitchingSpec) -> &'static str {
    match s {
        SwitchingSpec::Sign => "sign",
        SwitchingSpec::BoundaryLayer { .. } => "boundary_layer",
        SwitchingSpec::Implicit => "implicit",
    }
}

fn reference_name(r: crate::scenario::ReferenceKind) -> &'static str {
    match r {
        crate::scenario::ReferenceKind::Tanh => "tanh",
        crate::scenario::ReferenceKind::Filtered => "filtered",
        crate::scenario::ReferenceKind::Rho => "rho",
    }
}

fn skeleton(s: &Sweep, run: usize, v: &Variant) -> Row {
    Row {
        run: run as u64,
        grid_point: (run / s.runs) as u32,
        replicate: (run % s.runs) as u32,
        variant: v.label.clone(),
        reference: v.reference.map(reference_name).unwrap_or("-").into(),
        switching: switching_name(&v.switching).into(),
        switching_phi: match v.switching {
            SwitchingSpec::BoundaryLayer { phi } => Some(phi),
            _ => None,
        },
        law: v.law.name().into(),
        information: v.law.information().describe(),
        ..Row::default()
    }
}

fn panic_message(e: Box<dyn std::any::Any + Send>) -> String {
    e.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| e.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic without message".into())
}

/// Every variant's row for run `run`, in the sweep's variant order.
pub fn rows_of_run(s: &Sweep, run: usize, ws: &mut Workspace) -> Vec<Row> {
    let drawn = match catch_unwind(|| sample::draw(s, run)) {
        Ok(Ok(d)) => d,
        Ok(Err(msg)) => return invalid(s, run, "invalid_scenario", msg),
        Err(e) => return invalid(s, run, "panicked", panic_message(e)),
    };
    let gfacts = facts(&drawn.graph, s.spectrum_limit);
    let mut rows = Vec::with_capacity(s.variants.len());
    for (vi, var) in s.variants.iter().enumerate() {
        let mut row = skeleton(s, run, var);
        row.graph_family = Some(drawn.family.clone());
        row.graph = Some(gfacts.clone());
        row.b_kind = Some(drawn.b_kind.clone());
        row.tau_kind = Some(drawn.tau_kind.clone());
        let (sc, fr) = sample::variant_scenario(s, &drawn, vi);
        row.limits = Some(sc.limits.clone());
        row.fractions = Some(fr);
        let mut p = match scenario::validate(&sc) {
            Ok(p) => p,
            Err(e) => {
                row.outcome = "invalid_scenario".into();
                row.message = Some(e.to_string());
                rows.push(row);
                continue;
            }
        };
        if let SwitchingSpec::Implicit = var.switching {
            row.switching_phi =
                Some(p.h * p.limits.b_min * p.gains.alpha.iter().cloned().fold(0.0, f64::max));
        }
        if s.lyapunov {
            sim::lyapunov::attach(&mut p, s.spectrum_limit);
        }
        let g = &p.gains;
        let fold = |xs: &[f64]| {
            xs.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                })
        };
        let ((alpha_min, alpha_max), (z_min, _), (k_min, k_max)) =
            (fold(&g.alpha), fold(&g.z), fold(&g.k));
        row.params = Some(Params {
            m: g.m,
            alpha_min,
            alpha_max,
            z_min,
            k_min,
            k_max,
        });
        let c = conditions::evaluate(&p);
        row.conditions = Some(CondSummary {
            result: c.result.to_string(),
            proven: c.proven,
            graph_holds: c.graph_holds,
            all_hold: var.law.is_paper().then(|| c.all_hold()),
            min_rel_margin: c
                .inequalities
                .iter()
                .map(|q| {
                    if q.rhs.is_finite() {
                        q.margin / q.rhs.abs().max(f64::MIN_POSITIVE)
                    } else {
                        f64::INFINITY
                    }
                })
                .fold(f64::INFINITY, f64::min),
        });
        match catch_unwind(AssertUnwindSafe(|| sim::simulate(&p, ws, None))) {
            Ok(m) => {
                row.outcome = m.outcome.as_str().into();
                row.metrics = Some(m);
            }
            Err(e) => {
                *ws = Workspace::new();
                row.outcome = "panicked".into();
                row.message = Some(panic_message(e));
            }
        }
        rows.push(row);
    }
    rows
}

fn invalid(s: &Sweep, run: usize, outcome: &str, msg: String) -> Vec<Row> {
    s.variants
        .iter()
        .map(|v| {
            let mut r = skeleton(s, run, v);
            r.outcome = outcome.into();
            r.message = Some(msg.clone());
            r
        })
        .collect()
}
