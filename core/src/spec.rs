//! The shared vocabulary of the scenario files and of the compiled problem: the limits and
//! known bounds (Assumptions 1 and 3), which law runs (the paper's, eqs. (u) and (sigma), or a
//! baseline), its reference velocity and switching term, and which measurements a law uses.
//! It sits at the bottom of the module graph: the scenario format ([`crate::scenario`], which
//! re-exports these types), the compiled [`crate::problem::Problem`], the controllers and the
//! simulator all read it, and it reads none of them.

use serde::{Deserialize, Serialize};

/// Constraints and the known bounds of the uncertainty (Assumptions 1 and 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Velocity bounds, eq. (constraints_2), `v_min < v_max`.
    pub v_min: f64,
    pub v_max: f64,
    /// Input bound `|u_i| <= u_max`, > 0.
    pub u_max: f64,
    /// Known lower bound of `b_i(t)`, > 0 (Assumption 1).
    pub b_min: f64,
    /// Known upper bound of `b_i(t)`: not used by the law, only by the sampled-data allowance.
    pub b_max: f64,
    /// Known bound of `|tau_i(t)|`, >= 0 (Assumption 1).
    pub tau_max: f64,
    /// Manipulators only: bound of the damping `phi_i` (Assumption 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi_max: Option<f64>,
    /// Manipulators only: bound of the gravity coefficient `g_i` (the paper's `tau_max` of
    /// Assumption 3, kept apart from the external disturbance bound, see `docs/theory.md`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub g_max: Option<f64>,
}

/// The one list of baseline laws. Each entry `Type file { gains }` is a variant
/// `LawSpec::Type` (`kind = "file"` in scenarios and sweeps, and the `law` column) whose fields
/// are the gains as a scenario writes them (with their defaults), and the type
/// `controller::baseline::Type` with the same fields, implemented in
/// `core/src/controller/baseline/file.rs`: the file that holds the law, the measurements it uses
/// and its checks beyond finite positive gains. Adding a baseline is that file and one entry
/// here (ARCHITECTURE.md).
#[macro_export]
macro_rules! for_each_baseline {
    ($then:ident) => {
        $then! {
            /// `u_i = sat_{u_max}(-k_p eta_i - k_d (v_i - v_r))`: what a practitioner tries first.
            SaturatedPd saturated_pd {
                #[serde(default = "one")] k_p: f64,
                #[serde(default = "two")] k_d: f64,
            },
            /// Ren 2008 bounded, own velocity only (Ren & Beard 2008, eq. 4.21):
            /// `u_i = -c_i [sum_j a_ij tanh(k_r (x_i - x_j)) + tanh(k_v (v_i - v_r))]`,
            /// `c_i = u_max / (d_i + 1)`.
            Ren2008Bounded ren2008_bounded {
                #[serde(default = "one")] k_r: f64,
                #[serde(default = "two")] k_v: f64,
            },
            /// Ren 2008 bounded with relative velocities (eq. 4.13), needs neighbours'
            /// velocities: `u_i = -c_i sum_j a_ij [tanh(k_r (x_i - x_j)) + tanh(k_v (v_i - v_j))]`,
            /// `c_i = u_max / (2 d_i)`.
            Ren2008Relative ren2008_relative {
                #[serde(default = "one")] k_r: f64,
                #[serde(default = "two")] k_v: f64,
            },
            /// Velocity-free bounded law of the Abdessameud–Tayebi type, as reconstructed in
            /// `docs/laws.md` (not checked against their paper): `dpsi_i/dt = -a (psi_i + b x_i)
            /// - b v_r`, `theta_i = psi_i + b x_i`, `u_i = -c_i [sum_j a_ij tanh(k_r (x_i - x_j))
            /// + tanh(theta_i)]`, `c_i = u_max / (d_i + 1)`. The `- b v_r` term (ours) centres
            /// `theta` on `v - v_r`.
            VelocityFreeBounded velocity_free_bounded {
                #[serde(default = "one")] k_r: f64,
                #[serde(default = "two")] a: f64,
                #[serde(default = "two")] b: f64,
            },
            /// Fixed-time consensus with disturbance rejection of Liu, Wang & Yu (YAC 2016),
            /// eqs. (2), (3), (5), saturated at `u_max` (the source has no input bound); needs
            /// neighbours' velocities. Defaults: the source's example (Sec. IV). `f` is `F`, the
            /// known bound of the disturbance; default the scenario's `tau_max`. See
            /// `docs/laws.md`.
            Liu2016FixedTime liu2016_fixed_time {
                #[serde(default = "two")] c1: f64,
                #[serde(default = "two")] c2: f64,
                #[serde(default = "quarter")] c3: f64,
                #[serde(default = "one")] c4: f64,
                #[serde(default = "two")] gamma1: f64,
                #[serde(default = "two")] gamma2: f64,
                #[serde(default, skip_serializing_if = "Option::is_none")] f: Option<f64>,
            },
        }
    };
}

macro_rules! law_spec {
    ($(
        $(#[$doc:meta])*
        $kind:ident $file:ident { $($(#[$attr:meta])* $field:ident: $ty:ty,)* },
    )*) => {
        /// Which control law runs (`docs/laws.md`): the paper's, one of the baselines of
        /// [`for_each_baseline`], or a law registered by a program built on the library
        /// ([`LawSpec::External`], `docs/extending.md`). Baselines never promise the velocity
        /// bound; each keeps `|u_i| <= u_max` by construction. `v_r = (v_max + v_min)/2` is the
        /// velocity they steer to. What a baseline uses and checks is in its file
        /// (`controller::baseline`, which also gives `information` and `check_gains`).
        ///
        /// Written in scenarios and sweeps as a table with its `kind` (the law's name) and its
        /// gains; an unknown `kind` is refused with the list of the laws this program knows.
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        pub enum LawSpec {
            /// The paper's law, eqs. (u) and (sigma).
            #[default]
            Paper,
            $(
                $(#[$doc])*
                $kind { $($field: $ty,)* },
            )*
            /// A law registered by a program built on the library (`extension::Registry`).
            External(ExternalLaw),
        }

        /// The built-in laws as scenarios write them (the serde form of [`LawSpec`] without
        /// [`LawSpec::External`]).
        #[derive(Serialize, Deserialize)]
        #[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
        enum Builtin {
            Paper,
            $(
                $kind { $($(#[$attr])* $field: $ty,)* },
            )*
        }

        impl From<Builtin> for LawSpec {
            fn from(b: Builtin) -> LawSpec {
                match b {
                    Builtin::Paper => LawSpec::Paper,
                    $(Builtin::$kind { $($field,)* } => LawSpec::$kind { $($field,)* },)*
                }
            }
        }

        impl LawSpec {
            /// Every baseline's name (its file, its `kind`), in the order of the list.
            pub const BASELINES: &'static [&'static str] = &[$(stringify!($file),)*];

            /// The built-in form, `None` for a registered law.
            fn builtin(&self) -> Option<Builtin> {
                match *self {
                    LawSpec::Paper => Some(Builtin::Paper),
                    $(LawSpec::$kind { $($field,)* } => Some(Builtin::$kind { $($field,)* }),)*
                    LawSpec::External(_) => None,
                }
            }

            /// The law's name as in output columns.
            pub fn name(&self) -> &'static str {
                match self {
                    LawSpec::Paper => "paper",
                    $(LawSpec::$kind { .. } => stringify!($file),)*
                    LawSpec::External(e) => e.def().name(),
                }
            }

            /// The gains as `(name, value)` pairs, in the list's order (an optional gain
            /// only when given; a registered law's in the order of its names).
            pub fn gains(&self) -> Vec<(&'static str, f64)> {
                match *self {
                    LawSpec::Paper => vec![],
                    $(LawSpec::$kind { $($field,)* } => [$((stringify!($field), Gain::value($field)),)*]
                        .into_iter()
                        .filter_map(|(g, v)| Some((g, v?)))
                        .collect(),)*
                    LawSpec::External(e) => e.pairs().collect(),
                }
            }
        }
    };
}

for_each_baseline!(law_spec);

/// A gain's value as written: a number, or an optional one.
trait Gain {
    fn value(self) -> Option<f64>;
}

impl Gain for f64 {
    fn value(self) -> Option<f64> {
        Some(self)
    }
}

impl Gain for Option<f64> {
    fn value(self) -> Option<f64> {
        self
    }
}

fn one() -> f64 {
    1.0
}
fn two() -> f64 {
    2.0
}
fn quarter() -> f64 {
    0.25
}

impl LawSpec {
    pub fn is_paper(&self) -> bool {
        matches!(self, LawSpec::Paper)
    }

    /// A law registered by a program built on the library (not the paper's, not a baseline).
    pub fn is_external(&self) -> bool {
        matches!(self, LawSpec::External(_))
    }

    /// Every law this program knows, as `kind` names it: `paper`, the baselines, then the
    /// registered laws.
    pub fn names() -> Vec<&'static str> {
        std::iter::once("paper")
            .chain(LawSpec::BASELINES.iter().copied())
            .chain(external_laws().iter().map(|d| d.name()))
            .collect()
    }
}

impl Serialize for LawSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        match (self.builtin(), self) {
            (Some(b), _) => b.serialize(s),
            (None, LawSpec::External(e)) => {
                let mut m = s.serialize_map(Some(1 + e.def().gain_names().len()))?;
                m.serialize_entry("kind", e.def().name())?;
                for (g, v) in e.pairs() {
                    m.serialize_entry(g, &v)?;
                }
                m.end()
            }
            (None, _) => unreachable!("every law but a registered one has a built-in form"),
        }
    }
}

impl<'de> Deserialize<'de> for LawSpec {
    /// The law's table: a built-in `kind` as serde derives it, a registered one through its
    /// own gains' `Deserialize` ([`LawDef::parse`]); any other `kind` is refused with the
    /// names of the laws this program knows.
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let (kind, table) = tagged::<D>(d, "law")?;
        if kind == "paper" || LawSpec::BASELINES.contains(&kind.as_str()) {
            return Builtin::deserialize(toml::Value::Table(table))
                .map(LawSpec::from)
                .map_err(|e| D::Error::custom(e.message()));
        }
        let laws = external_laws();
        let Some(index) = laws.iter().position(|l| l.name() == kind) else {
            return Err(D::Error::custom(unknown("law", &kind, &LawSpec::names())));
        };
        let mut rest = table;
        rest.remove("kind");
        let gains = laws[index].parse(rest).map_err(D::Error::custom)?;
        Ok(LawSpec::External(ExternalLaw {
            index: index as u16,
            gains,
        }))
    }
}

/// A table tagged by its `kind` (a law's or a plant's, `what`), as scenarios and sweeps write
/// them: the kind and the whole table.
pub fn tagged<'de, D: serde::Deserializer<'de>>(
    d: D,
    what: &str,
) -> Result<(String, toml::Table), D::Error> {
    use serde::de::Error;
    let table = toml::Table::deserialize(d)?;
    match table.get("kind") {
        Some(toml::Value::String(k)) => Ok((k.clone(), table)),
        Some(other) => Err(D::Error::custom(format!(
            "`kind` must be a {what}'s name (a string), got {other}"
        ))),
        None => Err(D::Error::missing_field("kind")),
    }
}

/// The refusal of an unknown `kind`, naming every one this program knows.
pub fn unknown(what: &str, kind: &str, names: &[&str]) -> String {
    format!(
        "unknown {what} `{kind}`: the {what}s are {}",
        names
            .iter()
            .map(|n| format!("`{n}`"))
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// The most gains a registered law may have.
pub const MAX_GAINS: usize = 8;

/// A registered law with its gains: which law (its place among the registered ones) and its
/// gains' values in the order of [`LawDef::gain_names`]. Plain data, so a [`LawSpec`] stays
/// `Copy` and lane groups compare laws by value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExternalLaw {
    index: u16,
    gains: [f64; MAX_GAINS],
}

impl ExternalLaw {
    /// The law's place among the registered ones.
    pub fn index(&self) -> usize {
        self.index as usize
    }
    /// Its definition.
    pub fn def(&self) -> &'static dyn LawDef {
        external_laws()[self.index()].as_ref()
    }
    /// The gains' values, in the order of [`LawDef::gain_names`].
    pub fn values(&self) -> &[f64] {
        &self.gains[..self.def().gain_names().len()]
    }
    /// `(name, value)` of each gain.
    pub fn pairs(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
        self.def()
            .gain_names()
            .iter()
            .copied()
            .zip(self.values().iter().copied())
    }
}

/// What the scenario and sweep layers know of a registered law: its name, its gains, the
/// measurements it uses, and how its table is read and checked. Made by
/// `extension::Registry::law` from the law's own gains struct (`docs/extending.md`); nothing
/// here runs the law (the step loop's side is `sim::external`).
pub trait LawDef: Send + Sync + 'static {
    /// The law's `kind` in scenarios and sweeps and its name in the `law` column.
    fn name(&self) -> &'static str;
    /// Its gains' names (at most [`MAX_GAINS`]).
    fn gain_names(&self) -> &'static [&'static str];
    /// The measurements it uses.
    fn information(&self) -> Information;
    /// The gains of a table without its `kind` (the law's own serde rules: defaults, unknown
    /// keys), as values in the order of [`LawDef::gain_names`]; the reason on failure.
    fn parse(&self, table: toml::Table) -> Result<[f64; MAX_GAINS], String>;
    /// The law's own checks of its gains (beyond every gain finite and at most
    /// [`MAX_MAGNITUDE`] in magnitude, checked for every law): the gain's name and the reason.
    fn check(&self, gains: &[f64]) -> Result<(), (&'static str, String)>;
}

static EXTERNAL_LAWS: std::sync::OnceLock<Vec<Box<dyn LawDef>>> = std::sync::OnceLock::new();

/// The registered laws (none unless a program registered some at its start).
pub(crate) fn external_laws() -> &'static [Box<dyn LawDef>] {
    EXTERNAL_LAWS.get().map_or(&[], |v| v.as_slice())
}

/// Registers the laws' definitions, once per process (`extension::install`); `false` if
/// laws were registered already.
pub fn install_laws(laws: Vec<Box<dyn LawDef>>) -> bool {
    EXTERNAL_LAWS.set(laws).is_ok()
}

/// A registered plant with its parameters: which plant (its place among the registered ones)
/// and its parameters' values in the order of [`PlantDef::param_names`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExternalPlant {
    index: u16,
    params: [f64; MAX_GAINS],
}

impl ExternalPlant {
    /// The plant's place among the registered ones.
    pub fn index(&self) -> usize {
        self.index as usize
    }
    /// Its definition.
    pub fn def(&self) -> &'static dyn PlantDef {
        external_plants()[self.index()].as_ref()
    }
    /// The parameters' values, in the order of [`PlantDef::param_names`].
    pub fn values(&self) -> &[f64] {
        &self.params[..self.def().param_names().len()]
    }
    /// `(name, value)` of each parameter.
    pub fn pairs(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
        self.def()
            .param_names()
            .iter()
            .copied()
            .zip(self.values().iter().copied())
    }
    /// The registered plant named by `table`'s `kind` with the rest of the table as its
    /// parameters; `Ok(None)` when no plant of that name is registered.
    pub fn parse(kind: &str, mut table: toml::Table) -> Result<Option<ExternalPlant>, String> {
        let Some(index) = external_plants().iter().position(|d| d.name() == kind) else {
            return Ok(None);
        };
        table.remove("kind");
        let params = external_plants()[index].parse(table)?;
        Ok(Some(ExternalPlant {
            index: index as u16,
            params,
        }))
    }
}

/// What the scenario and sweep layers know of a registered plant: its name, its parameters,
/// how its table is read and checked, and the bound of its own terms (the step loop's side
/// is `sim::external`).
pub trait PlantDef: Send + Sync + 'static {
    /// The plant's `kind` in scenarios and sweeps.
    fn name(&self) -> &'static str;
    /// Its parameters' names (at most [`MAX_GAINS`]).
    fn param_names(&self) -> &'static [&'static str];
    /// The parameters of a table without its `kind`, in the order of
    /// [`PlantDef::param_names`]; the reason on failure.
    fn parse(&self, table: toml::Table) -> Result<[f64; MAX_GAINS], String>;
    /// The plant's own checks of its parameters: the parameter's name and the reason.
    fn check(&self, params: &[f64]) -> Result<(), (&'static str, String)>;
    /// The bound of `|dv/dt - (b u + tau)|` over the velocity bounds (the plant's own terms):
    /// it adds to `tau_max` in Assumption 1 and in `a_max`, as the manipulator's damping and
    /// gravity do.
    fn drift(&self, params: &[f64], limits: &Limits) -> f64;
}

static EXTERNAL_PLANTS: std::sync::OnceLock<Vec<Box<dyn PlantDef>>> = std::sync::OnceLock::new();

/// The registered plants (none unless a program registered some at its start).
pub(crate) fn external_plants() -> &'static [Box<dyn PlantDef>] {
    EXTERNAL_PLANTS.get().map_or(&[], |v| v.as_slice())
}

/// Registers the plants' definitions, once per process (`extension::install`).
pub fn install_plants(plants: Vec<Box<dyn PlantDef>>) -> bool {
    EXTERNAL_PLANTS.set(plants).is_ok()
}

/// The one list of reference velocities. Each entry `Type file` is a variant of
/// [`ReferenceKind`] (named `file` in scenarios, sweeps and the `reference` column) and the
/// type `controller::reference::Type` of `core/src/controller/reference/file.rs`, the file that
/// holds everything about it: its law, the result that covers it and the conditions that
/// result asks for. Adding a reference is that file and one entry here (ARCHITECTURE.md).
#[macro_export]
macro_rules! for_each_reference {
    ($then:ident) => {
        $then! {
            Tanh tanh,
            Filtered filtered,
            Rho rho,
            Linear linear,
        }
    };
}

macro_rules! reference_kind {
    ($($kind:ident $file:ident,)*) => {
        /// Reference velocity `r_i`: one of the types of `controller::reference`, whose
        /// documentation gives its law and the result that covers it.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
        #[serde(rename_all = "snake_case")]
        pub enum ReferenceKind {
            $(
                #[doc = concat!("`", stringify!($file), "`: `controller::reference::", stringify!($kind), "`.")]
                $kind,
            )*
        }

        impl ReferenceKind {
            /// Every reference, in the order of [`for_each_reference`].
            pub const ALL: &'static [ReferenceKind] = &[$(ReferenceKind::$kind,)*];

            /// Its name in scenarios, sweeps and the `reference` column.
            pub fn name(self) -> &'static str {
                match self {
                    $(ReferenceKind::$kind => stringify!($file),)*
                }
            }
        }
    };
}

for_each_reference!(reference_kind);

/// The one list of switching terms, the value that replaces `sgn(e_i)` in eq. (u). Each
/// entry `Type file` or `Type file { parameters }` is a variant of [`SwitchingSpec`]
/// (`kind = "file"` in scenarios and sweeps, and the `switching` column) with the parameters
/// as a scenario writes them, and the struct `controller::switching::Type` with the same
/// fields, implemented in `core/src/controller/switching/file.rs`: the file that holds the term,
/// whether the theorems cover it, its layer width and its checks beyond finite positive
/// parameters. Adding a switching term is that file and one entry here (ARCHITECTURE.md).
/// The first entry is the default: the paper's.
#[macro_export]
macro_rules! for_each_switching {
    ($then:ident) => {
        $then! {
            /// The paper's `sgn(e_i)`.
            Sign sign,
            /// `sat(e_i / phi)`, a boundary layer of width `phi` > 0 (beyond the paper).
            BoundaryLayer boundary_layer { phi: f64, },
            /// Implicit (consistent) discretisation with nominal `b_min`:
            /// `sat(w / (h b_min alpha_i))`, `w` the predicted next error (`docs/theory.md`,
            /// Acary & Brogliato 2010).
            Implicit implicit,
        }
    };
}

macro_rules! switching_spec {
    ($(#[$doc0:meta])* $kind0:ident $file0:ident, $(
        $(#[$doc:meta])*
        $kind:ident $file:ident $({ $($field:ident: $ty:ty,)* })?,
    )*) => {
        /// The switching term that replaces `sgn(e_i)` in eq. (u): one of the list
        /// [`for_each_switching`], whose file in `controller::switching` holds its law and
        /// its facts (`check`, `layer_width`, `theorems` are generated there).
        #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
        #[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
        pub enum SwitchingSpec {
            $(#[$doc0])*
            #[default]
            $kind0,
            $(
                $(#[$doc])*
                $kind $({ $($field: $ty,)* })?,
            )*
        }

        impl SwitchingSpec {
            /// Every switching term's name (its file, its `kind`), in the order of the list.
            pub const ALL: &'static [&'static str] =
                &[stringify!($file0), $(stringify!($file),)*];

            /// Its name in scenarios, sweeps and the `switching` column.
            pub fn name(&self) -> &'static str {
                match self {
                    SwitchingSpec::$kind0 => stringify!($file0),
                    $(SwitchingSpec::$kind { .. } => stringify!($file),)*
                }
            }

            /// The parameters as `(name, value)` pairs, in the entry's order.
            pub fn parameters(&self) -> Vec<(&'static str, f64)> {
                match *self {
                    SwitchingSpec::$kind0 => vec![],
                    $(SwitchingSpec::$kind $({ $($field,)* })? => vec![$($((stringify!($field), $field),)*)?],)*
                }
            }

            /// The paper's own term (the default).
            pub fn is_paper(&self) -> bool {
                matches!(self, SwitchingSpec::$kind0)
            }
        }
    };
}

for_each_switching!(switching_spec);

/// Which measurements a control law uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Information {
    pub own_velocity: bool,
    pub neighbour_positions: bool,
    pub neighbour_velocities: bool,
}

impl Information {
    /// The paper's law: own velocity and in-neighbours' positions.
    pub const PAPER: Information = Information {
        own_velocity: true,
        neighbour_positions: true,
        neighbour_velocities: false,
    };

    /// Own velocity and in-neighbours' positions and velocities (the relative-velocity laws).
    pub const RELATIVE: Information = Information {
        neighbour_velocities: true,
        ..Information::PAPER
    };

    /// A short description such as `own velocity + neighbour positions`.
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if self.own_velocity {
            parts.push("own velocity");
        }
        if self.neighbour_positions {
            parts.push("neighbour positions");
        }
        if self.neighbour_velocities {
            parts.push("neighbour velocities");
        }
        parts.join(" + ")
    }
}

/// The number of sampling periods `step` in `horizon` when `horizon` is a positive whole
/// multiple of `step` (to 1e-9 relative), `None` otherwise: the one rule sweeps and scenarios
/// check their `step` and `horizon` by (`step` itself is checked finite and > 0 first).
/// The magnitude no number of a scenario or sweep may exceed (a gain, a bound, a level, a
/// time in seconds): every physical study is far below it, and below it no product the loop
/// forms (`b_max u_max`, a gain times an error squared, `x_spread^2`) overflows. A value
/// beyond is refused with its key.
pub const MAX_MAGNITUDE: f64 = 1e9;

pub fn whole_steps(step: f64, horizon: f64) -> Option<usize> {
    let k = (horizon / step).round();
    (horizon.is_finite()
        && horizon > 0.0
        && k >= 1.0
        && (k * step - horizon).abs() <= 1e-9 * horizon.max(1.0))
    .then_some(k as usize)
}

/// The largest communication delay, in samples, a scenario may ask for: each agent keeps a
/// ring buffer of its last `delay + 1` messages, so the limit bounds the memory of a run
/// (`(delay + 1) n` positions and velocities).
pub const MAX_DELAY: u32 = 10_000;

/// The one list of implementation effects that are one file each: per-agent effects with one
/// level, between an agent's measurement and its law or between its law and its plant. Each
/// entry `Type name { column: "..." }`, its doc comment the level's meaning, is
///
/// - the field `name: Option<f64>` of [`EffectsSpec`] (scenarios: `"effects": {"name": x}`) and
///   of the sweep's `[effects]` (`name = x`, any value: fixed, grid axis, distribution), with
///   its column `name` in a results file (the literal: its description in `docs/schema.md`);
/// - the type `effects::Type` of `core/src/effects/name.rs` (`effects::AgentEffect`): its
///   check, its compiled form for a run and its steps (`measure`, `actuate`, `limit`).
///
/// The order of the list is the order of the fields, of the columns, of the levels' draws in
/// a sweep and of the steps in the loop. Adding such an effect is that file and one entry
/// here (ARCHITECTURE.md, "A new implementation effect"); effects of the network (delays,
/// losses, the noise and quantisation of messages, the continuous world) are fields of
/// [`EffectsSpec`] of their own.
#[macro_export]
macro_rules! for_each_effect {
    ($then:ident) => {
        $then! {
            /// Actuator rate limit `|du/dt| <= rate_limit` (units of `u` per second), > 0: the applied
            /// input moves at most `rate_limit h` per sample, from 0 before the first sample.
            RateLimit rate_limit {
                column: "actuator rate limit |du/dt| <= rate_limit, per second (null: none)",
            },
            /// First-order actuator lag `T_a` > 0, s: the applied input follows the computed one as
            /// `u_a <- u_a + (u - u_a)(1 - exp(-h / T_a))` at each sample, from 0, held over the step.
            ActuatorLag actuator_lag {
                column: "first-order actuator lag T_a, s (null: none)",
            },
        }
    };
}

macro_rules! effects_spec {
    ($(
        $(#[$doc:meta])*
        $kind:ident $name:ident { column: $column:literal, },
    )*) => {
        /// Implementation effects between the paper's ideal loop and a digital network of agents
        /// (`docs/effects.md`). Every effect is off unless given; with none given the loop is the
        /// ideal one, bit for bit. With any given, no theorem of the paper covers the run. The
        /// per-agent effects of the list [`for_each_effect`] sit between `quantisation` and `world`.
        #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
        #[serde(deny_unknown_fields)]
        pub struct EffectsSpec {
            /// Key of the run's effect streams (packet loss, noise, drawn delays):
            /// `ChaCha8Rng::seed_from_u64(seed)` on stream `stream`, agent `i` reading from word
            /// `(i + 1) 2^48` of it (the drawn delays from word 0). A sweep writes its master seed
            /// and `64 replicate + 8`.
            #[serde(default)]
            pub seed: u64,
            #[serde(default)]
            pub stream: u64,
            /// Agent `i` uses in-neighbour `j`'s message from `d_ij` samples ago (its own state is
            /// not delayed); before `t = 0` every agent's messages are its initial one.
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub delay: Option<DelaySpec>,
            /// Probability that a message on an edge is lost at a sample, in `[0, 1]` (independent
            /// per edge and sample); the receiver holds the last message it received, and an edge
            /// that has delivered nothing yet adds nothing to the receiver's sums.
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub p_loss: Option<f64>,
            /// Bursty loss in place of `p_loss`: a Gilbert–Elliott two-state channel on every edge
            /// (`docs/effects.md`). Not given with a `p_loss` above 0.
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub gilbert_elliott: Option<GilbertElliottSpec>,
            /// Measurement noise on the agent's own position and velocity and on what it receives.
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub noise: Option<NoiseSpec>,
            /// What a noise level is: `sample` (the default: the standard deviation or half-width of
            /// each sample's draw) or `density` (units per square root of a second: each sample's
            /// level is `level / sqrt(h)`, so that the noise's effect does not depend on `h`).
            #[serde(default, skip_serializing_if = "NoiseScale::is_sample")]
            pub noise_scale: NoiseScale,
            /// Quantisation of the transmitted positions.
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub quantisation: Option<QuantSpec>,
            $(
                $(#[$doc])*
                #[serde(default, skip_serializing_if = "Option::is_none")]
                pub $name: Option<f64>,
            )*
            /// What the plant sees of `b` and `tau` between two samples: `held` (their values at the
            /// sample, the paper's sampled loop) or `continuous` (the signals as they are inside the
            /// step, `docs/effects.md`).
            #[serde(default, skip_serializing_if = "World::is_held")]
            pub world: World,
        }
    };
}

for_each_effect!(effects_spec);

/// What the plant sees of the uncertainty between two samples (the controller holds `u`
/// either way).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum World {
    /// `b(t_k)` and `tau(t_k)` held over the step, like the input.
    #[default]
    Held,
    /// `b(t)` and `tau(t)` at every instant of the step.
    Continuous,
}

impl World {
    pub(crate) fn is_held(&self) -> bool {
        *self == World::Held
    }
    pub fn name(self) -> &'static str {
        match self {
            World::Held => "held",
            World::Continuous => "continuous",
        }
    }
}

/// A Gilbert–Elliott channel, one per edge: a Markov chain over a good and a bad state, each
/// with its own loss probability. At each sample the edge's state moves first (from good to
/// bad with probability `p_good_bad`, from bad to good with `p_bad_good`; at sample 0 it is
/// drawn from the chain's stationary law, bad with probability `pi_bad = p_good_bad /
/// (p_good_bad + p_bad_good)`), then the message is lost with the state's probability. The
/// long-run loss rate is `pi_bad loss_bad + (1 - pi_bad) loss_good`, and a bad spell lasts
/// `1 / p_bad_good` samples on average.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GilbertElliottSpec {
    /// Probability per sample of going from the good state to the bad one, in `[0, 1]`.
    pub p_good_bad: f64,
    /// Probability per sample of going from the bad state to the good one, in `(0, 1]`.
    pub p_bad_good: f64,
    /// Loss probability in the good state, in `[0, 1]` (default 0).
    #[serde(default)]
    pub loss_good: f64,
    /// Loss probability in the bad state, in `[0, 1]` (default 1).
    #[serde(default = "one")]
    pub loss_bad: f64,
}

impl GilbertElliottSpec {
    /// The stationary probability of the bad state.
    pub fn pi_bad(&self) -> f64 {
        self.p_good_bad / (self.p_good_bad + self.p_bad_good)
    }
    /// The long-run loss rate, `pi_bad loss_bad + (1 - pi_bad) loss_good`.
    pub fn mean_loss(&self) -> f64 {
        let pb = self.pi_bad();
        pb * self.loss_bad + (1.0 - pb) * self.loss_good
    }
    /// The mean length of a bad spell, `1 / p_bad_good` samples.
    pub fn mean_burst(&self) -> f64 {
        1.0 / self.p_bad_good
    }
}

/// A communication delay in whole samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DelaySpec {
    /// The delay `d` (constant) or the largest delay (drawn), samples: a whole number in
    /// `[0, MAX_DELAY]`.
    pub samples: f64,
    /// `constant` (every edge `d`, the default) or `uniform` (each edge draws its own delay
    /// uniformly from `0..=d`, once per run).
    #[serde(default)]
    pub per_edge: DelayPerEdge,
}

/// How the delays of the edges are set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DelayPerEdge {
    #[default]
    Constant,
    Uniform,
}

/// Noise added at every sample: to the agent's own position and velocity as it measures
/// them (and sends them), and to each neighbour position it receives. Each level is a
/// standard deviation (`gaussian`) or a half-width (`uniform` on `[-a, a]`), >= 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    pub kind: NoiseKind,
    #[serde(default)]
    pub position: f64,
    #[serde(default)]
    pub velocity: f64,
    #[serde(default)]
    pub received: f64,
}

/// How a noise level is read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseScale {
    /// Each sample's standard deviation (half-width).
    #[default]
    Sample,
    /// A density: each sample's level is `level / sqrt(h)`.
    Density,
}

impl NoiseScale {
    pub(crate) fn is_sample(&self) -> bool {
        *self == NoiseScale::Sample
    }
    pub fn name(self) -> &'static str {
        match self {
            NoiseScale::Sample => "sample",
            NoiseScale::Density => "density",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseKind {
    Gaussian,
    Uniform,
}

impl NoiseKind {
    pub fn name(&self) -> &'static str {
        match self {
            NoiseKind::Gaussian => "gaussian",
            NoiseKind::Uniform => "uniform",
        }
    }
}

/// A quantiser of transmitted positions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum QuantSpec {
    /// `q round(x / q)`, step `q` > 0.
    Uniform { step: f64 },
    /// The nearest level `±ratio^j` (integer `j`) in logarithmic scale,
    /// `sgn(x) ratio^round(ln|x| / ln ratio)`, 0 at 0; `ratio` in `(0, 1)`. Relative error at
    /// most `ratio^(-1/2) - 1`.
    Logarithmic { ratio: f64 },
}

impl QuantSpec {
    pub fn name(&self) -> &'static str {
        match self {
            QuantSpec::Uniform { .. } => "uniform",
            QuantSpec::Logarithmic { .. } => "logarithmic",
        }
    }
    /// The quantiser's parameter: the step or the ratio.
    pub fn level(&self) -> f64 {
        match *self {
            QuantSpec::Uniform { step } => step,
            QuantSpec::Logarithmic { ratio } => ratio,
        }
    }
}
