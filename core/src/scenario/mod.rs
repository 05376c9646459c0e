//! The scenario: one fully concrete run as plain data (serde), exactly as it sits in a JSON
//! file. [`validate`] turns it into a checked [`Problem`](crate::problem::Problem) the
//! simulator runs; the format is documented in `docs/scenario.md`.

mod effects;
mod validate;

pub use crate::spec::{
    DelayPerEdge, DelaySpec, EffectsSpec, GilbertElliottSpec, LawSpec, Limits, NoiseKind,
    NoiseScale, NoiseSpec, QuantSpec, ReferenceKind, SwitchingSpec, World,
};
pub use effects::{compile as compile_effects, effect_stream};
pub use validate::{check_limits, check_limits_with, load, parse, validate};

use serde::{Deserialize, Serialize};

/// One run: graph, plant, uncertainty, limits, controller, initial state and numerics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Free text shown in reports.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    pub graph: GraphSpec,
    pub plant: PlantSpec,
    pub limits: Limits,
    pub uncertainty: UncertaintySpec,
    pub controller: ControllerSpec,
    pub initial: InitialState,
    /// Sampling period `h` of the digital controller, seconds, > 0.
    pub step: f64,
    /// Simulated time `T`, seconds, a positive multiple of `step` (rounded to the nearest).
    pub horizon: f64,
    #[serde(default)]
    pub tolerances: Tolerances,
    /// `fast` (default: vectorisable tanh, `|e|^1.5` by sqrt, sine recurrence) or `exact`
    /// (libm everywhere); see `crate::fastmath`.
    #[serde(default, skip_serializing_if = "crate::fastmath::MathMode::is_fast")]
    pub math: crate::fastmath::MathMode,
    /// Implementation effects beyond the paper (delay, packet loss, noise, quantisation,
    /// actuator); none by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effects: Option<EffectsSpec>,
}

/// Graph as an explicit edge list: each edge `[j, i, a_ij]` means agent `i` hears agent `j`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraphSpec {
    pub n: usize,
    pub edges: Vec<(usize, usize, f64)>,
}

/// The plant of every agent: a built-in one, or one registered by a program built on the
/// library (`docs/extending.md`), written as a table with its `kind` and its parameters.
#[derive(Debug, Clone, PartialEq)]
pub enum PlantSpec {
    /// eq. (agent): `dv_i/dt = b_i(t) u_i + tau_i(t)`.
    DoubleIntegrator,
    /// eq. (manipulator) as `dv_i/dt = b_i(t) u_i - phi_i v_i - g_i sin(x_i) + tau_i(t)`.
    Manipulator {
        /// Damping `phi_i = B_i / I_i`, 1/s, `0 <= phi_i <= phi_max`.
        phi: PerAgent,
        /// Gravity coefficient `g_i = M_i g l_i / I_i`, rad/s^2, `0 <= g_i <= g_max`.
        g: PerAgent,
    },
    /// A registered plant with its parameters.
    External(crate::spec::ExternalPlant),
}

/// The built-in plants as scenarios write them (the serde form of [`PlantSpec`]).
#[derive(Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
enum BuiltinPlant {
    DoubleIntegrator,
    Manipulator { phi: PerAgent, g: PerAgent },
}

impl PlantSpec {
    /// The built-in plants' names.
    pub const BUILT_IN: &'static [&'static str] = &["double_integrator", "manipulator"];

    /// Every plant this program knows: the built-in ones, then the registered ones.
    pub fn names() -> Vec<&'static str> {
        PlantSpec::BUILT_IN
            .iter()
            .copied()
            .chain(crate::spec::external_plants().iter().map(|d| d.name()))
            .collect()
    }
}

impl Serialize for PlantSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        match self {
            PlantSpec::DoubleIntegrator => BuiltinPlant::DoubleIntegrator.serialize(s),
            PlantSpec::Manipulator { phi, g } => {
                let mut m = s.serialize_map(Some(3))?;
                m.serialize_entry("kind", "manipulator")?;
                m.serialize_entry("phi", phi)?;
                m.serialize_entry("g", g)?;
                m.end()
            }
            PlantSpec::External(e) => {
                let mut m = s.serialize_map(Some(1 + e.def().param_names().len()))?;
                m.serialize_entry("kind", e.def().name())?;
                for (k, v) in e.pairs() {
                    m.serialize_entry(k, &v)?;
                }
                m.end()
            }
        }
    }
}

impl<'de> Deserialize<'de> for PlantSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let (kind, table) = crate::spec::tagged::<D>(d, "plant")?;
        if PlantSpec::BUILT_IN.contains(&kind.as_str()) {
            return BuiltinPlant::deserialize(toml::Value::Table(table))
                .map(|b| match b {
                    BuiltinPlant::DoubleIntegrator => PlantSpec::DoubleIntegrator,
                    BuiltinPlant::Manipulator { phi, g } => PlantSpec::Manipulator { phi, g },
                })
                .map_err(|e| D::Error::custom(e.message()));
        }
        match crate::spec::ExternalPlant::parse(&kind, table).map_err(D::Error::custom)? {
            Some(e) => Ok(PlantSpec::External(e)),
            None => Err(D::Error::custom(crate::spec::unknown(
                "plant",
                &kind,
                &PlantSpec::names(),
            ))),
        }
    }
}

/// A value for every agent: one number for all, or a list of `n`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PerAgent {
    All(f64),
    Each(Vec<f64>),
}

/// Realisations of `b_i(t)` and `tau_i(t)`; one entry for all agents or a list of `n`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UncertaintySpec {
    pub b: OneOrEach<Realisation>,
    pub tau: OneOrEach<Realisation>,
}

/// One value for every agent or one per agent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum OneOrEach<T> {
    Each(Vec<T>),
    All(T),
}

/// A deterministic signal for `b_i(t)` or `tau_i(t)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Realisation {
    /// A constant.
    Constant { value: f64 },
    /// `offset + sum_k amplitude_k sin(frequency_k t + phase_k)` (frequency in rad/s).
    Sines { offset: f64, terms: Vec<SineTerm> },
    /// Piecewise constant: `levels[0]` before `times[0]`, `levels[k]` on `[times[k-1], times[k])`.
    Switching { times: Vec<f64>, levels: Vec<f64> },
    /// The attack on the guarantees: for `tau`, `tau_max * sgn(v_i - v_r)` (pushes the velocity
    /// outward, away from the centre `v_r` of the bounds); for `b`, `b_min` (weakest actuator).
    Adversarial,
}

/// One term `amplitude sin(frequency t + phase)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SineTerm {
    pub amplitude: f64,
    /// rad/s
    pub frequency: f64,
    /// rad
    #[serde(default)]
    pub phase: f64,
}

/// The controller: the paper's law, eqs. (u) and (sigma), with a reference velocity, a
/// switching term and its parameters (the default), or a baseline law (`law`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// `paper` (default) or a baseline with its gains.
    #[serde(default, skip_serializing_if = "LawSpec::is_paper")]
    pub law: LawSpec,
    /// The paper's law only: the reference velocity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<ReferenceKind>,
    /// The paper's law only: the switching term (default `sign`).
    #[serde(default)]
    pub switching: SwitchingSpec,
    /// The paper's law only: its parameters.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub params: Option<ParamSpec>,
}

impl ControllerSpec {
    /// The paper's law with `reference`, `switching` and `params`.
    pub fn paper(reference: ReferenceKind, switching: SwitchingSpec, params: ParamSpec) -> Self {
        Self {
            law: LawSpec::Paper,
            reference: Some(reference),
            switching,
            params: Some(params),
        }
    }
}

/// Controller parameters: explicit values, or fractions of the admissible ranges.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ParamSpec {
    /// Values as given: `m` common; `alpha, z, k, gamma` per agent.
    Explicit {
        m: f64,
        alpha: PerAgent,
        z: PerAgent,
        k: PerAgent,
        gamma: PerAgent,
    },
    /// Fractions of the bounds of the applicable theorem (see [`crate::design`]).
    Design(crate::design::Fractions),
}

/// Initial positions and velocities (and, optionally, the filter states `xhat_i(0)`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialState {
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    /// Filtered reference only; default `xhat_i(0) = x_i(0)`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub xhat: Option<Vec<f64>>,
}

/// Tolerances of the metrics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerances {
    /// `eps` of `consensus_time`: positions agree when `max x - min x <= eps`. Default 1e-2.
    #[serde(default = "default_consensus")]
    pub consensus: f64,
    /// `delta` of `sliding_time`; default `2 h a_max` (at least the boundary-layer width).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sliding: Option<f64>,
}

fn default_consensus() -> f64 {
    1e-2
}

impl Default for Tolerances {
    fn default() -> Self {
        Self {
            consensus: default_consensus(),
            sliding: None,
        }
    }
}
