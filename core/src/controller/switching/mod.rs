//! The switching term of eq. (u): the paper's `sgn(e_i)` and remedies for its sampled-data
//! chattering (`docs/theory.md`), one file each. Each term's value is in `[-1, 1]`, so
//! `|u_i| <= u_max` still holds whichever runs.
//!
//! The list of switching terms is [`crate::for_each_switching`] (`spec.rs`): each entry's
//! parameters are the fields of its `SwitchingSpec` variant and of the struct of the same
//! name declared here, and its file `<name>.rs` implements [`Term`] (whether the theorems
//! cover it, its layer width, its checks, the [`Switching`] the loop runs). [`with`] and
//! `SwitchingSpec`'s `check`, `layer_width`, `given_width` and `theorems` are generated from
//! the list, so nothing else names a switching term.

use super::GainsOf;
use crate::real::Real;
use crate::spec::SwitchingSpec;

/// A switching term as the step loop runs it, chosen once per run (static dispatch).
pub trait Switching: Copy + Send + Sync {
    /// The value replacing `sgn(e_i)` for agent `i`, given `e_i` and `sigma(e_i)`.
    fn value<T: Real>(&self, g: &impl GainsOf<T>, i: usize, e: T, sigma: T) -> T;
}

/// A switching term as the scenario gives it (the struct of its list entry).
pub trait Term: Copy {
    /// The theorems are proved with this term (only `sgn(e_i)`): with any other, the
    /// conditions report says that no theorem covers the run as stated.
    const THEOREMS: bool = false;
    /// The term with example parameters: what the tests that cover every switching term run
    /// ([`SwitchingSpec::EXAMPLES`], `controller::every_law`).
    const EXAMPLE: Self;
    /// What the step loop runs: the parameters themselves, or quantities derived from them
    /// once per run.
    type Switching: Switching;
    /// The term for a run with sampling period `h` and known bound `b_min`.
    fn switching(&self, h: f64, b_min: f64) -> Self::Switching;
    /// The width of the layer in which the term is not `±1`, when its parameters fix it (a
    /// boundary layer's `phi`).
    fn given_width(&self) -> Option<f64> {
        None
    }
    /// The width of that layer in a run with sampling period `h`, bound `b_min` and gains
    /// `alpha`; `None` for a term that is `±1` away from `e_i = 0`.
    fn layer_width(&self, _h: f64, _b_min: f64, _alpha: &[f64]) -> Option<f64> {
        self.given_width()
    }
    /// What the term needs beyond every parameter finite and > 0 (checked for every term):
    /// on failure, the parameter's name and the reason.
    fn check(&self) -> Result<(), (&'static str, String)> {
        Ok(())
    }
}

/// A computation generic over the switching term, for [`with`].
pub trait WithSwitching {
    type Out;
    fn call<S: Switching>(self, s: S) -> Self::Out;
}

macro_rules! declare {
    ($(
        $(#[$doc:meta])*
        $kind:ident $file:ident $({ $($field:ident: $ty:ty,)* })?,
    )*) => {
        $(
            pub mod $file;

            $(#[$doc])*
            #[derive(Debug, Clone, Copy, PartialEq)]
            pub struct $kind {
                $($(pub $field: $ty,)*)?
            }
        )*

        /// Calls `v` with the switching term of `spec` for a run with sampling period `h` and
        /// bound `b_min`, statically dispatched (the step loop is compiled once per term).
        pub fn with<V: WithSwitching>(spec: &SwitchingSpec, h: f64, b_min: f64, v: V) -> V::Out {
            match *spec {
                $(SwitchingSpec::$kind $({ $($field,)* })? => {
                    v.call(Term::switching(&$kind { $($($field,)*)? }, h, b_min))
                })*
            }
        }

        /// Any switching term as the loop runs it, chosen per run at run time: what the
        /// general copies of the step loop run (`sim`, "the compiled axes" in
        /// ARCHITECTURE.md), one `match` per value. The same operations as the term alone,
        /// so the same bits.
        #[derive(Debug, Clone, Copy)]
        pub enum AnySwitching {
            $($kind(<$kind as Term>::Switching),)*
        }

        impl Switching for AnySwitching {
            #[inline(always)]
            fn value<T: Real>(&self, g: &impl GainsOf<T>, i: usize, e: T, sigma: T) -> T {
                match self {
                    $(AnySwitching::$kind(s) => s.value(g, i, e, sigma),)*
                }
            }
        }

        /// The switching term of `spec` for a run with sampling period `h` and bound
        /// `b_min`, chosen at run time ([`AnySwitching`]).
        pub fn any(spec: &SwitchingSpec, h: f64, b_min: f64) -> AnySwitching {
            match *spec {
                $(SwitchingSpec::$kind $({ $($field,)* })? => {
                    AnySwitching::$kind(Term::switching(&$kind { $($($field,)*)? }, h, b_min))
                })*
            }
        }

        impl SwitchingSpec {
            /// Every switching term with its file's example parameters ([`Term::EXAMPLE`]), in
            /// the order of the list: what a test that covers every term iterates.
            pub const EXAMPLES: &'static [SwitchingSpec] = &[$({
                let $kind { $($($field,)*)? } = <$kind as Term>::EXAMPLE;
                SwitchingSpec::$kind $({ $($field,)* })?
            },)*];

            /// The theorems are proved with this term ([`Term::THEOREMS`]: only the paper's
            /// `sgn`).
            pub fn theorems(&self) -> bool {
                match self {
                    $(SwitchingSpec::$kind { .. } => <$kind as Term>::THEOREMS,)*
                }
            }

            /// The layer width when the term's parameters fix it: [`Term::given_width`].
            pub fn given_width(&self) -> Option<f64> {
                match *self {
                    $(SwitchingSpec::$kind $({ $($field,)* })? => {
                        Term::given_width(&$kind { $($($field,)*)? })
                    })*
                }
            }

            /// The layer width in a run: [`Term::layer_width`].
            pub fn layer_width(&self, h: f64, b_min: f64, alpha: &[f64]) -> Option<f64> {
                match *self {
                    $(SwitchingSpec::$kind $({ $($field,)* })? => {
                        Term::layer_width(&$kind { $($($field,)*)? }, h, b_min, alpha)
                    })*
                }
            }

            /// Checks the parameters: each finite and > 0, and what the term's file asks
            /// beyond that. On failure, the parameter's name and the reason.
            pub fn check(&self) -> Result<(), (&'static str, String)> {
                for (name, v) in self.parameters() {
                    if !(v.is_finite() && v > 0.0 && v <= crate::spec::MAX_MAGNITUDE) {
                        return Err((
                            name,
                            format!(
                                "must be finite, > 0 and at most {:e}, got {v}",
                                crate::spec::MAX_MAGNITUDE
                            ),
                        ));
                    }
                }
                match *self {
                    $(SwitchingSpec::$kind $({ $($field,)* })? => {
                        Term::check(&$kind { $($($field,)*)? })
                    })*
                }
            }
        }
    };
}

crate::for_each_switching!(declare);
