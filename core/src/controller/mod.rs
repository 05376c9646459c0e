//! The paper's control law, eqs. (u) and (sigma), assembled from a reference velocity
//! ([`reference`]) and a switching term ([`switching`]).
//!
//! Information: an agent of the paper's law reads its own velocity `v_i` and the relative
//! positions `x_i - x_j` of its in-neighbours (its own position too, for the filtered
//! reference), never a neighbour's velocity. [`Information`] states this for every law so that
//! reports can say which measurements each law uses.

pub mod baseline;
pub mod law;
pub mod reference;
pub mod switching;

use crate::graph::Digraph;
use crate::problem::{Gains, Problem};
use crate::real::Real;
pub use crate::spec::Information;
use crate::spec::{LawSpec, ReferenceKind, SwitchingSpec};

/// The gains of the paper's law as a law reads them: of one run ([`Gains`], `f64`) or of
/// lanes of runs (one value per lane, [`crate::sim::lanes`]). A lane reads its own run's
/// value, so it computes exactly what the scalar loop computes on that run.
pub trait GainsOf<T: Real> {
    fn m(&self) -> T;
    fn v_r(&self) -> T;
    fn alpha(&self, i: usize) -> T;
    fn z(&self, i: usize) -> T;
    fn k(&self, i: usize) -> T;
    fn lambda(&self, i: usize) -> T;
    fn c1(&self, i: usize) -> T;
    fn c2(&self, i: usize) -> T;
    fn kap(&self, i: usize) -> T;
    /// `gamma_i`, the exponent of eq. (sigma): the same in every lane of a group.
    fn gamma(&self, i: usize) -> f64;
}

impl GainsOf<f64> for Gains {
    #[inline(always)]
    fn m(&self) -> f64 {
        self.m
    }
    #[inline(always)]
    fn v_r(&self) -> f64 {
        self.v_r
    }
    #[inline(always)]
    fn alpha(&self, i: usize) -> f64 {
        self.alpha[i]
    }
    #[inline(always)]
    fn z(&self, i: usize) -> f64 {
        self.z[i]
    }
    #[inline(always)]
    fn k(&self, i: usize) -> f64 {
        self.k[i]
    }
    #[inline(always)]
    fn lambda(&self, i: usize) -> f64 {
        self.lambda[i]
    }
    #[inline(always)]
    fn c1(&self, i: usize) -> f64 {
        self.c1[i]
    }
    #[inline(always)]
    fn c2(&self, i: usize) -> f64 {
        self.c2[i]
    }
    #[inline(always)]
    fn kap(&self, i: usize) -> f64 {
        self.kap[i]
    }
    #[inline(always)]
    fn gamma(&self, i: usize) -> f64 {
        self.gamma[i]
    }
}

/// The interaction graph as a law reads it: of one run ([`Digraph`]) or of lanes of runs
/// whose graphs may differ ([`crate::sim::lanes`]).
pub trait Topology<T: Real> {
    /// How an in-neighbour is named (an agent, or one agent per lane).
    type Nb: Copy;
    fn n(&self) -> usize;
    /// `d_i = sum_j a_ij`.
    fn in_degree(&self, i: usize) -> T;
    /// `xs[j]` of in-neighbour `j`.
    fn at(&self, j: Self::Nb, xs: &[T]) -> T;
    /// `s = 0; s = s + f(a_ij, j)` over the in-neighbours of agent `i` in the order of its
    /// CSR row. In lanes, each lane adds exactly its own run's terms in that order.
    fn edge_sum(&self, i: usize, f: impl FnMut(T, Self::Nb) -> T) -> T;
    /// `eta = L x`: `eta_i = sum_j a_ij (x_i - x_j)`.
    #[inline(always)]
    fn laplacian(&self, x: &[T], out: &mut [T]) {
        for i in 0..self.n() {
            let xi = x[i];
            out[i] = self.edge_sum(
                i,
                #[inline(always)]
                |w, j| (xi - self.at(j, x)) * w,
            );
        }
    }
}

impl Topology<f64> for Digraph {
    type Nb = usize;
    #[inline(always)]
    fn n(&self) -> usize {
        Digraph::n(self)
    }
    #[inline(always)]
    fn in_degree(&self, i: usize) -> f64 {
        Digraph::in_degree(self, i)
    }
    #[inline(always)]
    fn at(&self, j: usize, xs: &[f64]) -> f64 {
        xs[j]
    }
    #[inline(always)]
    fn edge_sum(&self, i: usize, mut f: impl FnMut(f64, usize) -> f64) -> f64 {
        let (rp, cols, w) = (self.row_ptr(), self.cols32(), self.weights());
        let mut s = 0.0;
        for p in rp[i]..rp[i + 1] {
            s += f(w[p], cols[p] as usize);
        }
        s
    }
    #[inline(always)]
    fn laplacian(&self, x: &[f64], out: &mut [f64]) {
        self.laplacian_apply(x, out);
    }
}

/// What a law reads of its run: the problem (its parts common to every lane of a group: `h`,
/// the limits, the plant), the gains and the graph. A [`Problem`] for one run; a lane
/// group's setting for lanes.
pub trait Setting<T: Real> {
    type Gains: GainsOf<T>;
    type Graph: Topology<T>;
    fn problem(&self) -> &Problem;
    fn gains(&self) -> &Self::Gains;
    fn graph(&self) -> &Self::Graph;
}

impl Setting<f64> for Problem {
    type Gains = Gains;
    type Graph = Digraph;
    #[inline(always)]
    fn problem(&self) -> &Problem {
        self
    }
    #[inline(always)]
    fn gains(&self) -> &Gains {
        &self.gains
    }
    #[inline(always)]
    fn graph(&self) -> &Digraph {
        &self.graph
    }
}

/// Every law of the crate as the tests that cover them all iterate it: the paper's law with
/// every reference ([`ReferenceKind::ALL`]) and every switching term's example
/// ([`SwitchingSpec::EXAMPLES`]), then every baseline with its default gains
/// ([`baseline::defaults`]; with the tanh reference and `sgn`, which a baseline does not
/// read). Made from the three lists, so a new reference, switching term or baseline is in
/// every such test with no edit to the tests.
pub fn every_law() -> Vec<(LawSpec, ReferenceKind, SwitchingSpec)> {
    let paper = ReferenceKind::ALL.iter().flat_map(|&r| {
        SwitchingSpec::EXAMPLES
            .iter()
            .map(move |&s| (LawSpec::Paper, r, s))
    });
    let baselines = baseline::defaults()
        .into_iter()
        .map(|b| (b, ReferenceKind::Tanh, SwitchingSpec::default()));
    paper.chain(baselines).collect()
}

/// `sgn` with `sgn(0) = 0`, as in the paper's notation.
#[inline(always)]
pub fn sgn<T: Real>(x: T) -> T {
    let zero = T::splat(0.0);
    T::select(
        x.gt(zero),
        T::splat(1.0),
        T::select(x.lt(zero), T::splat(-1.0), zero),
    )
}

/// `sat(x) = max(-1, min(1, x))`.
#[inline(always)]
pub fn sat<T: Real>(x: T) -> T {
    clamp_sym(x, 1.0)
}

/// eq. (sigma): `lambda sgn(e)` outside `(-z, z)`, `|e|^gamma sgn(e)` inside.
#[inline(always)]
pub fn sigma(e: f64, z: f64, gamma: f64, lambda: f64) -> f64 {
    sigma_in::<crate::fastmath::Exact, f64>(e, z, gamma, lambda)
}

/// eq. (sigma) with the math of the run (`|e|^1.5` as `|e| sqrt|e|` when fast).
#[inline(always)]
pub(crate) fn sigma_in<M: crate::fastmath::Math, T: Real>(e: T, z: T, gamma: f64, lambda: T) -> T {
    let a = e.abs();
    T::select(a.ge(z), lambda, M::pow(a, gamma)) * sgn(e)
}

/// eq. (u) with the switching value `s` in `[-1, 1]` in place of `sgn(e)`:
/// `u = -((u_max - alpha) sigma + lambda alpha s) / lambda`, i.e. `-(c1 sigma + c2 s) / lambda`.
///
/// Proposition 1 gives `|u| <= u_max`; evaluated in floating point the expression can exceed
/// `u_max` by an ulp at saturation (`docs/theory.md`), so the result is clamped to `[-u_max, u_max]`.
#[inline(always)]
pub fn law<T: Real>(c1: T, c2: T, lambda: T, sig: T, s: T, u_max: f64) -> T {
    clamp_sym(-(sig * c1 + s * c2) / lambda, u_max)
}

/// `x.clamp(-c, c)` (NaN stays NaN) as two selects, without `clamp`'s check of its bounds.
#[inline(always)]
pub fn clamp_sym<T: Real>(x: T, c: f64) -> T {
    let x = T::select(x.lt(T::splat(-c)), T::splat(-c), x);
    T::select(x.gt(T::splat(c)), T::splat(c), x)
}

/// The control `u_i` and tracking error `e_i = v_i - r_i` of agent `i`, given `r_i`.
#[inline(always)]
pub fn control<S: switching::Switching, M: crate::fastmath::Math, T: Real>(
    sw: &S,
    g: &impl GainsOf<T>,
    i: usize,
    v: T,
    r: T,
    u_max: f64,
) -> (T, T) {
    let e = v - r;
    let sig = sigma_in::<M, T>(e, g.z(i), g.gamma(i), g.lambda(i));
    let s = sw.value(g, i, e, sig);
    (law(g.c1(i), g.c2(i), g.lambda(i), sig, s, u_max), e)
}
