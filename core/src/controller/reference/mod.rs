//! Reference velocities `r_i` of the paper's variants, and the linear reference of the
//! ablation: one file each, holding the law, the result that covers it on each plant and
//! bound shape ([`Reference::cover`]) and the conditions that result asks for (graph,
//! graph-free gains, filter state). The list of references is
//! [`crate::for_each_reference`] (`spec.rs`); [`with`] and [`facts`] read it, so nothing
//! else names a reference.

macro_rules! declare {
    ($($kind:ident $file:ident,)*) => {
        $(
            pub mod $file;
            pub use $file::$kind;
        )*

        /// Calls `v` with the reference of `kind`, statically dispatched (the step loop is
        /// compiled once per reference).
        pub fn with<V: WithReference>(kind: ReferenceKind, v: V) -> V::Out {
            match kind {
                $(ReferenceKind::$kind => v.call($kind),)*
            }
        }
    };
}

crate::for_each_reference!(declare);

pub use rho::rho;

use crate::controller::{GainsOf, Setting};
use crate::fastmath::Math;
use crate::real::Real;
use crate::spec::ReferenceKind;

/// A reference velocity, chosen once per run (static dispatch in the step loop).
///
/// `r` sees agent `i`'s `eta_i = sum_j a_ij (x_i - x_j)`, its own position and its filter state;
/// `advance` moves the controller's own state (the filter of Corollary 1) by one forward-Euler
/// step at the sample.
pub trait Reference: Copy + Send + Sync {
    /// The graph the covering result asks for.
    const GRAPH: GraphNeed = GraphNeed::StronglyConnected;
    /// Gains chosen without the graph: the covering result asks for (E2) in place of the k
    /// condition, and a design places `k` without in-degrees.
    const GRAPH_FREE: bool = false;
    /// The controller keeps a filter state `xhat_i` (set by `initial.xhat`).
    const FILTER_STATE: bool = false;
    /// The run tracks the Lyapunov function of Theorem 1's proof (`sim::lyapunov`), which is
    /// written for this reference.
    const LYAPUNOV: bool = false;
    /// The result that covers the reference on a manipulator (`manipulator`) or on eq.
    /// (agent), with symmetric or asymmetric velocity bounds.
    fn cover(manipulator: bool, symmetric: bool) -> Cover;
    fn r<M: Math, T: Real>(&self, g: &impl GainsOf<T>, i: usize, eta: T, x: T, xhat: T) -> T;
    /// `(r_i, ln cosh(k_i eta_i / m))`: the reference and the term of the Lyapunov function
    /// of Theorem 1's proof, which for the tanh reference share their `exp`.
    #[inline(always)]
    fn r_ln_cosh<M: Math, T: Real>(
        &self,
        g: &impl GainsOf<T>,
        i: usize,
        eta: T,
        x: T,
        xhat: T,
    ) -> (T, T) {
        (
            self.r::<M, T>(g, i, eta, x, xhat),
            M::ln_cosh(eta * g.kap(i)),
        )
    }
    /// For one run (`f64`) or lanes of runs ([`crate::real::F8`]). Default: no state.
    #[inline(always)]
    fn advance<M: Math, T: Real>(&self, _p: &impl Setting<T>, _x: &[T], _xhat: &mut [T]) {}
}

/// What covers a reference on one plant and bound shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cover {
    /// The result, as `conditions` names it.
    pub result: &'static str,
    /// The equations of its parameter conditions.
    pub equations: &'static str,
    /// The paper proves it (with `sgn` switching).
    pub proven: bool,
    /// A theorem's conditions apply (and a velocity bound and fixed-time bound are claimed);
    /// `false` for an ablation that no theorem covers.
    pub theorem: bool,
    /// What a reader must know (an extension beyond the paper, an ablation).
    pub note: Option<&'static str>,
}

impl Cover {
    /// A result the paper proves.
    pub const fn proven(result: &'static str, equations: &'static str) -> Self {
        Self {
            result,
            equations,
            proven: true,
            theorem: true,
            note: None,
        }
    }

    /// A result extended beyond what the paper proves, shown for orientation.
    pub const fn unproven(
        result: &'static str,
        equations: &'static str,
        note: &'static str,
    ) -> Self {
        Self {
            result,
            equations,
            proven: false,
            theorem: true,
            note: Some(note),
        }
    }
}

/// The graph a result asks for: strongly connected (Assumption 2, Theorems 1-3, Corollary
/// 1) or containing a directed spanning tree (Theorem 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GraphNeed {
    StronglyConnected,
    SpanningTree,
}

impl GraphNeed {
    pub fn describe(self) -> &'static str {
        match self {
            GraphNeed::StronglyConnected => "strongly connected",
            GraphNeed::SpanningTree => "has a spanning tree",
        }
    }
}

/// A computation generic over the reference, for [`with`].
pub trait WithReference {
    type Out;
    fn call<R: Reference>(self, r: R) -> Self::Out;
}

/// The facts of one reference, for code that needs them without its law.
#[derive(Debug, Clone, Copy)]
pub struct Facts {
    pub kind: ReferenceKind,
    pub graph: GraphNeed,
    pub graph_free: bool,
    pub filter_state: bool,
    pub lyapunov: bool,
    cover: fn(bool, bool) -> Cover,
}

impl Facts {
    /// [`Reference::cover`].
    pub fn cover(&self, manipulator: bool, symmetric: bool) -> Cover {
        (self.cover)(manipulator, symmetric)
    }

    /// A theorem's conditions apply on some plant (the velocity bound is claimed).
    pub fn theorem(&self) -> bool {
        self.cover(false, true).theorem
    }
}

/// The facts of the reference `kind`.
pub fn facts(kind: ReferenceKind) -> Facts {
    struct Of(ReferenceKind);
    impl WithReference for Of {
        type Out = Facts;
        fn call<R: Reference>(self, _: R) -> Facts {
            Facts {
                kind: self.0,
                graph: R::GRAPH,
                graph_free: R::GRAPH_FREE,
                filter_state: R::FILTER_STATE,
                lyapunov: R::LYAPUNOV,
                cover: R::cover,
            }
        }
    }
    with(kind, Of(kind))
}
