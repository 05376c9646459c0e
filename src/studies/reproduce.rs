//! The paper's simulation study (Section 5): seven single-link manipulators, eq. (manipulator),
//! with `b_i = 1, phi_i = 0.8, g_i = 0.5, u_max = 2, gamma = 1.5, alpha = 1.8, k = 0.5,
//! z = 0.1`; symmetric bounds `[-1, 1]` with `m = 0.9` and asymmetric `[0.5, 1.5]` with
//! `m = 0.4`.
//!
//! What the paper leaves out, chosen here (and stated in every output):
//! - Fig. 1 is empty: the topology is [`paper7_edges`], a directed ring `i-1 -> i` with the
//!   chords `4 -> 1`, `0 -> 3`, `2 -> 5` (strongly connected, in-degrees 1 or 2 at unit weight);
//! - the weights `a_ij` are not given: the study runs unit weights (outside the paper's own k
//!   condition, which needs `d_i < 0.5` symmetric and `d_i < 0.2` asymmetric, `docs/theory.md`) and
//!   weights [`SMALL_WEIGHT`] with which every condition holds;
//! - the initial states are not given: [`X0`], [`V0_SYMMETRIC`], [`V0_ASYMMETRIC`].

use std::fmt::Write as _;
use std::path::Path;

use crate::analysis::figures::trajectory;
use crate::conditions::{self, Conditions};
use crate::error::OutputError;
use crate::io::write_text;
use crate::scenario::{
    ControllerSpec, GraphSpec, InitialState, Limits, OneOrEach, ParamSpec, PerAgent, PlantSpec,
    Realisation, ReferenceKind, Scenario, SwitchingSpec, Tolerances, UncertaintySpec,
};
use crate::sim::{self, RunMetrics, Trace, Workspace};

/// In-neighbour lists of the chosen 7-node digraph, as edges `(j, i)`: agent `i` hears `j`.
pub(crate) const PAPER7: [(usize, usize); 10] = [
    (6, 0),
    (0, 1),
    (4, 1),
    (1, 2),
    (2, 3),
    (0, 3),
    (3, 4),
    (4, 5),
    (2, 5),
    (5, 6),
];
/// Weight with which every condition of (parameter_new2) holds in both cases
/// (largest in-degree 0.16 < 0.2).
pub const SMALL_WEIGHT: f64 = 0.08;
pub const X0: [f64; 7] = [-2.0, 1.5, -0.5, 3.0, 0.8, -1.2, 2.2];
pub const V0_SYMMETRIC: [f64; 7] = [0.9, -0.95, 0.3, -0.5, 0.0, 0.7, -0.2];
pub const V0_ASYMMETRIC: [f64; 7] = [0.55, 1.45, 0.9, 1.2, 0.6, 1.0, 1.35];
/// Sampling period of the study.
pub(crate) const STEP: f64 = 1e-3;

/// The chosen digraph's edges `(j, i, w)`.
pub fn paper7_edges(w: f64) -> Vec<(usize, usize, f64)> {
    PAPER7.iter().map(|&(j, i)| (j, i, w)).collect()
}

/// One case of the study.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Case {
    /// `symmetric` or `asymmetric`.
    pub bounds: &'static str,
    /// `unit` or `small` weights.
    pub weights: &'static str,
    pub weight: f64,
    pub horizon: f64,
}

/// The four cases: both bounds, unit and small weights.
pub const CASES: [Case; 4] = [
    Case {
        bounds: "symmetric",
        weights: "unit",
        weight: 1.0,
        horizon: 30.0,
    },
    Case {
        bounds: "symmetric",
        weights: "small",
        weight: SMALL_WEIGHT,
        horizon: 200.0,
    },
    Case {
        bounds: "asymmetric",
        weights: "unit",
        weight: 1.0,
        horizon: 30.0,
    },
    Case {
        bounds: "asymmetric",
        weights: "small",
        weight: SMALL_WEIGHT,
        horizon: 200.0,
    },
];

impl Case {
    pub fn name(&self) -> String {
        format!("{}_{}_weights", self.bounds, self.weights)
    }

    /// The concrete scenario of this case.
    pub fn scenario(&self) -> Scenario {
        let symmetric = self.bounds == "symmetric";
        let (v_min, v_max, m, v0) = if symmetric {
            (-1.0, 1.0, 0.9, V0_SYMMETRIC)
        } else {
            (0.5, 1.5, 0.4, V0_ASYMMETRIC)
        };
        Scenario {
            name: Some(format!(
                "paper's simulation study, {} bounds [{v_min}, {v_max}], {} weights a_ij = {}",
                self.bounds, self.weights, self.weight
            )),
            graph: GraphSpec {
                n: 7,
                edges: paper7_edges(self.weight),
            },
            plant: PlantSpec::Manipulator {
                phi: PerAgent::All(0.8),
                g: PerAgent::All(0.5),
            },
            limits: Limits {
                v_min,
                v_max,
                u_max: 2.0,
                b_min: 1.0,
                b_max: 1.0,
                tau_max: 0.0,
                phi_max: Some(0.8),
                g_max: Some(0.5),
            },
            uncertainty: UncertaintySpec {
                b: OneOrEach::All(Realisation::Constant { value: 1.0 }),
                tau: OneOrEach::All(Realisation::Constant { value: 0.0 }),
            },
            controller: ControllerSpec::paper(
                ReferenceKind::Tanh,
                SwitchingSpec::default(),
                ParamSpec::Explicit {
                    m,
                    alpha: PerAgent::All(1.8),
                    z: PerAgent::All(0.1),
                    k: PerAgent::All(0.5),
                    gamma: PerAgent::All(1.5),
                },
            ),
            initial: InitialState {
                x: X0.to_vec(),
                v: v0.to_vec(),
                xhat: None,
            },
            step: STEP,
            horizon: self.horizon,
            tolerances: Tolerances::default(),
            math: Default::default(),
            effects: None,
        }
    }
}

/// Result of one case.
pub struct CaseResult {
    pub case: Case,
    pub conditions: Conditions,
    pub metrics: RunMetrics,
    pub trace: Trace,
}

/// Simulates one case (trace decimated to 1,500 samples).
pub(crate) fn simulate_case(case: &Case) -> CaseResult {
    let p = crate::scenario::validate(&case.scenario()).expect("the study's scenarios are valid");
    let mut trace = Trace::new(1500);
    let metrics = sim::simulate(&p, &mut Workspace::new(), Some(&mut trace));
    CaseResult {
        case: *case,
        conditions: conditions::evaluate(&p),
        metrics,
        trace,
    }
}

fn json<T: serde::Serialize>(x: &T) -> String {
    crate::json::to_string_pretty(x).expect("plain data serialises") + "\n"
}

/// Runs the study and writes, per case under `out/<case>/`: `scenario.json`,
/// `conditions.txt`, `metrics.json`, `trace.arrow`, `trajectories.svg` and `trajectories.png`;
/// and `out/README.md`
/// with the summary. Returns the summary text.
pub fn run(out: &Path) -> Result<String, OutputError> {
    let mut summary = String::new();
    let _ = writeln!(summary, "# Reproduction of the paper's simulation study\n");
    let _ = writeln!(
        summary,
        "Seven single-link manipulators (eq. (manipulator)), b = 1, phi = 0.8, g = 0.5, u_max = 2, gamma = 1.5, \
alpha = 1.8, k = 0.5, z = 0.1; m = 0.9 for bounds [-1, 1] and m = 0.4 for [0.5, 1.5]. Sampled-data, h = {STEP} s, \
RK4 under the held input. Written by `consensus-mc reproduce`.\n"
    );
    let _ = writeln!(
        summary,
        "Chosen here because the paper does not give them: the digraph (ring i-1 -> i with chords 4 -> 1, 0 -> 3, \
2 -> 5; strongly connected), the initial states x(0) = {X0:?}, v(0) = {V0_SYMMETRIC:?} (symmetric) and \
{V0_ASYMMETRIC:?} (asymmetric), and the weights: unit weights, which break the paper's own k condition \
(k < 0.25/d_i symmetric, k < 0.1/d_i asymmetric), and a_ij = {SMALL_WEIGHT}, with which every condition holds.\n"
    );
    let _ = writeln!(
        summary,
        "| case | conditions | consensus time (s) | final D | v range | v excess | peak abs u | sliding time (s) | fixed-time bound (s) |\n|---|---|---|---|---|---|---|---|---|"
    );
    for case in &CASES {
        let r = simulate_case(case);
        let dir = out.join(case.name());
        let sc = case.scenario();
        write_text(&dir.join("scenario.json"), &json(&sc))?;
        write_text(
            &dir.join("conditions.txt"),
            &conditions::render(&r.conditions),
        )?;
        write_text(&dir.join("metrics.json"), &json(&r.metrics))?;
        crate::store::trace::write_traces(
            &dir.join("trace.arrow"),
            &[(
                case.name().as_str(),
                &r.trace,
                crate::store::trace::TraceInfo {
                    scenario_json: json(&sc),
                    source: "consensus-mc reproduce".into(),
                },
            )],
        )?;
        let verdict = if r.conditions.all_hold() {
            "every condition holds"
        } else {
            "a condition fails"
        };
        let title = format!(
            "{} [{}, {}], {} weights",
            case.bounds, sc.limits.v_min, sc.limits.v_max, case.weights
        );
        trajectory::trajectories(
            &dir.join("trajectories.svg"),
            &title,
            &format!("a_ij = {}: {verdict}", case.weight),
            &r.trace,
            7,
            (sc.limits.v_min, sc.limits.v_max),
            sc.limits.u_max,
            trajectory::Units {
                x: "rad",
                v: "rad/s",
                u: "rad/s², b = 1",
            },
        )?;
        let m = &r.metrics;
        let opt = |x: Option<f64>| {
            x.map(|v| format!("{v:.3}"))
                .unwrap_or_else(|| "none".into())
        };
        let failing: Vec<&str> = {
            let mut names: Vec<&str> = r
                .conditions
                .inequalities
                .iter()
                .filter(|q| !q.holds)
                .map(|q| q.name)
                .collect();
            names.dedup();
            names
        };
        let cond = if failing.is_empty() {
            "all hold".to_string()
        } else {
            format!("fails: {}", failing.join("; "))
        };
        let _ = writeln!(
            summary,
            "| [{}]({}/trajectories.svg) | {} | {} | {:.2e} | [{:.4}, {:.4}] | {:.1e} | {:.4} | {} | {} |",
            case.name(),
            case.name(),
            cond,
            opt(m.consensus_time),
            m.final_disagreement,
            m.v_lo,
            m.v_hi,
            m.v_excess,
            m.peak_abs_u,
            opt(m.sliding_time),
            opt(r.conditions.fixed_time.bound),
        );
    }
    write_text(&out.join("README.md"), &summary)?;
    Ok(summary)
}
