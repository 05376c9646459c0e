//! The implementation effects that are one file each (ARCHITECTURE.md, "A new implementation
//! effect"): per-agent effects with one level, acting on what an agent measures of itself
//! before its law, or on the input between its law and its plant. The list is
//! [`crate::for_each_effect`] (`spec.rs`); each entry's file `<name>.rs` here holds the type of
//! its name implementing [`AgentEffect`]: what a level may be, its check, its compiled form
//! for a run and its steps. From the list come the module declarations, [`AgentEffects`] (the
//! compiled effects of a run, `problem::Effects::agent`) with its check ([`AgentEffects::compile`],
//! every error naming `effects.<name>`), its steps ([`AgentEffects::measure`],
//! [`AgentEffects::actuate`], which the effect stage `sim::effects` calls at width one and in
//! lanes) and its description, and, in the crates above, the field of `EffectsSpec`, the
//! sweep key and the results column.
//!
//! The effects of the network (delays, losses, the noise and quantisation of messages) and
//! the continuous world are not here: they act on the ring buffers of messages, on the edges
//! and on the plant step (`sim::effects::Network`), with draws of a generator shared among
//! them, and keep fields of `EffectsSpec` and of `problem::Effects` of their own.

use crate::error::FieldError;
use crate::spec::EffectsSpec;

/// The levels a sweep may give an effect (every value its key can take is checked against
/// them, e.g. both ends of a distribution), and whether a drawn 0 is the effect off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelRange {
    pub lo: f64,
    pub hi: f64,
    /// Without its ends: `(lo, hi)`; with them, `[lo, hi]`.
    pub open: bool,
    /// A drawn level of 0 leaves the effect off (the ideal point of a grid).
    pub zero_is_off: bool,
}

impl LevelRange {
    /// `(0, inf)`.
    pub const POSITIVE: LevelRange = LevelRange {
        lo: 0.0,
        hi: f64::INFINITY,
        open: true,
        zero_is_off: false,
    };
    /// `[0, inf)`, 0 = off.
    pub const POSITIVE_OR_OFF: LevelRange = LevelRange {
        lo: 0.0,
        hi: f64::INFINITY,
        open: false,
        zero_is_off: true,
    };
}

/// One effect of the list [`crate::for_each_effect`], as a run holds it: compiled from its
/// level once per run, then stepped at every sample for every agent. The steps are written
/// over `f64`: in lanes, each lane steps its own run's effects (`sim::lane_effects`).
pub trait AgentEffect: Copy + std::fmt::Debug + PartialEq + Send + Sync + Sized {
    /// The levels a sweep may give (the scenario's check is [`AgentEffect::compile`]).
    const LEVELS: LevelRange = LevelRange::POSITIVE;
    /// The effect for a run with sampling period `h` at `level` (as the scenario gives it),
    /// or why the level is refused (the error names the key `effects.<name>`; [`positive`]
    /// is the usual check).
    fn compile(level: f64, h: f64) -> Result<Self, String>;
    /// What the agent measures of its own position and velocity (after the noise, before
    /// its law reads them and before it sends them).
    #[inline(always)]
    fn measure(&self, x: f64, v: f64) -> (f64, f64) {
        (x, v)
    }
    /// The actuator's dynamics: what the effect makes of `u` (the computed input, or what the
    /// effects before it in the list made of it), `applied` the input the plant received at
    /// the previous sample (0 before the first).
    #[inline(always)]
    fn actuate(&self, applied: f64, u: f64) -> f64 {
        let _ = applied;
        u
    }
    /// The actuator's limits, after every effect's [`AgentEffect::actuate`]: what the plant
    /// receives of `u`, `applied` as there.
    #[inline(always)]
    fn limit(&self, applied: f64, u: f64) -> f64 {
        let _ = applied;
        u
    }
}

/// `x` if finite and > 0, else the reason.
pub fn positive(x: f64) -> Result<f64, String> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(format!("must be finite and > 0, got {x}"))
    }
}

macro_rules! declare {
    ($(
        $(#[$doc:meta])*
        $kind:ident $name:ident { column: $column:literal, },
    )*) => {
        $(
            pub mod $name;
            pub use $name::$kind;
        )*

        /// The effects of the list [`crate::for_each_effect`] of one run, compiled; `None`:
        /// not given.
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        pub struct AgentEffects {
            $(pub $name: Option<$kind>,)*
        }

        impl AgentEffects {
            /// Every effect's name (its file, its key, its column), in the order of the list.
            pub const NAMES: &'static [&'static str] = &[$(stringify!($name),)*];

            /// The levels a sweep may give each effect, in the order of the list.
            pub const LEVELS: &'static [(&'static str, LevelRange)] =
                &[$((stringify!($name), <$kind as AgentEffect>::LEVELS),)*];

            /// Checks and compiles the effects `e` gives for a run with sampling period `h`,
            /// in the order of the list.
            pub fn compile(e: &EffectsSpec, h: f64) -> Result<AgentEffects, FieldError> {
                Ok(AgentEffects {
                    $($name: match e.$name {
                        None => None,
                        Some(x) => Some(<$kind as AgentEffect>::compile(x, h).map_err(|why| {
                            FieldError::new(concat!("effects.", stringify!($name)), why)
                        })?),
                    },)*
                })
            }

            /// Whether any effect is given.
            pub fn any(&self) -> bool {
                false $(|| self.$name.is_some())*
            }

            /// Every given effect's [`AgentEffect::measure`], in the order of the list.
            #[inline(always)]
            pub fn measure(&self, x: f64, v: f64) -> (f64, f64) {
                let (mut x, mut v) = (x, v);
                $(if let Some(fx) = &self.$name {
                    (x, v) = fx.measure(x, v);
                })*
                (x, v)
            }

            /// The input the plant receives when the law computed `u` and it received
            /// `applied` at the previous sample: every given effect's
            /// [`AgentEffect::actuate`], then every one's [`AgentEffect::limit`], in the order
            /// of the list.
            #[inline(always)]
            pub fn actuate(&self, applied: f64, u: f64) -> f64 {
                let mut u = u;
                $(if let Some(fx) = &self.$name {
                    u = fx.actuate(applied, u);
                })*
                $(if let Some(fx) = &self.$name {
                    u = fx.limit(applied, u);
                })*
                u
            }

            /// The given effects in a few words (`rate limit 50`), in the order of the list.
            pub fn describe(e: &EffectsSpec, parts: &mut Vec<String>) {
                $(if let Some(x) = e.$name {
                    parts.push(format!("{} {x}", stringify!($name).replace('_', " ")));
                })*
            }
        }
    };
}

crate::for_each_effect!(declare);
