//! The validated, compiled form of a [`Scenario`](crate::scenario::Scenario): what the
//! simulator reads. Built only by [`crate::scenario::validate`], so every invariant the step
//! loop relies on (lengths, signs, bounds) holds.

use crate::graph::Digraph;
use crate::spec::{
    EffectsSpec, LawSpec, Limits, NoiseKind, QuantSpec, ReferenceKind, SwitchingSpec,
};
use crate::uncertainty::Signal;

/// Plant parameters per agent.
#[derive(Debug, Clone, PartialEq)]
pub enum PlantParams {
    /// eq. (agent).
    DoubleIntegrator,
    /// eq. (manipulator): damping `phi_i` and gravity coefficient `g_i`.
    Manipulator { phi: Vec<f64>, g: Vec<f64> },
    /// A registered plant (`docs/extending.md`).
    External(crate::spec::ExternalPlant),
}

impl PlantParams {
    pub fn name(&self) -> &'static str {
        match self {
            PlantParams::DoubleIntegrator => "double_integrator",
            PlantParams::Manipulator { .. } => "manipulator",
            PlantParams::External(e) => e.def().name(),
        }
    }
}

/// Gains of eq. (u) per agent, as columns, with the constants the step loop needs precomputed.
#[derive(Debug, Clone, PartialEq)]
pub struct Gains {
    /// Common `m` of the reference velocity.
    pub m: f64,
    /// Centre of the velocity bounds `v_r = (v_max + v_min)/2` (0 when symmetric).
    pub v_r: f64,
    pub alpha: Vec<f64>,
    pub z: Vec<f64>,
    pub k: Vec<f64>,
    pub gamma: Vec<f64>,
    /// `lambda_i = z_i^gamma_i`.
    pub lambda: Vec<f64>,
    /// `u_max - alpha_i`.
    pub c1: Vec<f64>,
    /// `lambda_i alpha_i`.
    pub c2: Vec<f64>,
    /// `k_i / m`.
    pub kap: Vec<f64>,
}

impl Gains {
    /// Panics unless every column has `n` entries. Called before the step loops, it also
    /// tells the compiler that indexing them by an agent `i < n` cannot fail, so the agent
    /// loops carry no bounds checks and vectorise.
    #[inline(always)]
    pub(crate) fn check_len(&self, n: usize) {
        for c in [
            &self.alpha,
            &self.z,
            &self.k,
            &self.gamma,
            &self.lambda,
            &self.c1,
            &self.c2,
            &self.kap,
        ] {
            assert_eq!(c.len(), n, "gains of {n} agents");
        }
    }
}

/// Quantities derived from the limits and the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Derived {
    /// `Delta = (v_max - v_min)/2`.
    pub delta: f64,
    /// `vbar = max(|v_max|, |v_min|)`.
    pub vbar: f64,
    /// The disturbance bound the conditions use: `tau_max` (eq. (agent)) or
    /// `g_max + tau_max + phi_max vbar` (eq. (manipulator), `docs/theory.md`).
    pub tau_eff: f64,
    /// Largest acceleration, `b_max u_max + tau_max` (+ `phi_max vbar + g_max` for manipulators).
    pub a_max: f64,
    /// Sampled-data allowance `h a_max` on the velocity bounds (`docs/theory.md`).
    pub allowance: f64,
    /// Band `delta` of `sliding_time`.
    pub sliding_band: f64,
}

/// A checked scenario, ready to simulate.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    pub name: Option<String>,
    pub graph: Digraph,
    pub plant: PlantParams,
    pub limits: Limits,
    pub b: Vec<Signal>,
    pub tau: Vec<Signal>,
    /// The control law; everything below about the reference, switching and gains describes
    /// the paper's law (for a baseline: the default design on tanh, only `gains.v_r` is used).
    pub law: LawSpec,
    pub reference: ReferenceKind,
    pub switching: SwitchingSpec,
    pub gains: Gains,
    pub x0: Vec<f64>,
    pub v0: Vec<f64>,
    pub xhat0: Vec<f64>,
    /// Sampling period `h`.
    pub h: f64,
    /// Number of control samples `K = round(T / h)`.
    pub steps: usize,
    /// `eps` of `consensus_time`.
    pub consensus_tol: f64,
    pub derived: Derived,
    /// Weights `omega_i / k_i` of the Lyapunov function `V = sum_i (omega_i / k_i)
    /// ln cosh(k_i eta_i / m)` of Theorem 1's proof, when it is tracked
    /// ([`crate::sim::lyapunov::attach`]); `None` = not tracked.
    pub lyapunov: Option<Vec<f64>>,
    /// tanh, pow and sinusoids: vectorisable (default) or libm ([`crate::fastmath`]).
    pub math: crate::fastmath::MathMode,
    /// Implementation effects (delay, loss, noise, quantisation, actuator); `None` = the
    /// paper's ideal loop.
    pub effects: Option<Effects>,
}

/// The checked implementation effects of a run ([`EffectsSpec`]): what the step loop's
/// effect stage ([`crate::sim::effects`]) reads.
#[derive(Debug, Clone, PartialEq)]
pub struct Effects {
    /// The scenario's effects as given (recorded in rows).
    pub spec: EffectsSpec,
    /// Delay of every edge in samples, in the graph's CSR order (in-neighbours of agent 0
    /// first), all 0 without a delay.
    pub delays: Vec<u32>,
    /// Loss probability per edge and sample (0 = none).
    pub p_loss: f64,
    /// A Gilbert–Elliott channel per edge in place of `p_loss` (then 0).
    pub burst: Option<crate::spec::GilbertElliottSpec>,
    /// Noise kind and levels of own position, own velocity and received positions.
    pub noise: Option<(NoiseKind, [f64; 3])>,
    pub quantiser: Option<QuantSpec>,
    /// The per-agent effects of the list [`crate::for_each_effect`] (the actuator's rate
    /// limit and lag, ...), compiled.
    pub agent: crate::effects::AgentEffects,
}

impl Effects {
    /// Whether any effect changes the loop: a delay or a loss, noise, a quantiser, an effect
    /// of the list (a rate limit, a lag, ...), or the continuous world. With none (every
    /// level zero, or only `world = "held"`) the run is bit for bit the ideal loop, and the
    /// theorems' conditions apply to it as to one without `effects`.
    pub(crate) fn any_on(&self) -> bool {
        self.max_delay() > 0
            || self.p_loss > 0.0
            || self.burst.is_some_and(|g| g.mean_loss() > 0.0)
            || self
                .noise
                .is_some_and(|(_, levels)| levels.iter().any(|&l| l > 0.0))
            || self.quantiser.is_some()
            || self.agent.any()
            || self.spec.world == crate::spec::World::Continuous
    }

    /// `max_ij d_ij`.
    pub fn max_delay(&self) -> u32 {
        self.delays.iter().copied().max().unwrap_or(0)
    }
    /// The effects in a few words, e.g. `delay 3, loss 0.1`.
    pub fn describe(&self) -> String {
        let s = &self.spec;
        let mut parts = Vec::new();
        if let Some(d) = &s.delay {
            parts.push(format!("delay {} samples ({:?})", d.samples, d.per_edge).to_lowercase());
        }
        if let Some(p) = s.p_loss {
            parts.push(format!("packet loss {p}"));
        }
        if let Some(g) = &s.gilbert_elliott {
            parts.push(format!(
                "gilbert-elliott loss (good->bad {}, bad->good {}, loss {} / {}: mean {})",
                g.p_good_bad,
                g.p_bad_good,
                g.loss_good,
                g.loss_bad,
                g.mean_loss()
            ));
        }
        if let Some(n) = &s.noise {
            parts.push(format!(
                "{} noise ({}, {}, {}){}",
                n.kind.name(),
                n.position,
                n.velocity,
                n.received,
                if s.noise_scale.is_sample() {
                    ""
                } else {
                    " per sqrt(s)"
                }
            ));
        }
        if let Some(q) = &s.quantisation {
            parts.push(format!("{} quantisation {}", q.name(), q.level()));
        }
        crate::effects::AgentEffects::describe(s, &mut parts);
        if !s.world.is_held() {
            parts.push("b and tau continuous between samples".to_string());
        }
        parts.join(", ")
    }
}

impl Problem {
    pub fn n(&self) -> usize {
        self.graph.n()
    }
    /// Simulated horizon `T = K h`.
    pub fn horizon(&self) -> f64 {
        self.steps as f64 * self.h
    }
    /// True when `v_min = -v_max` (Theorem 1 and Corollary 1 are stated for this case).
    pub fn symmetric(&self) -> bool {
        self.limits.v_min == -self.limits.v_max
    }
}
