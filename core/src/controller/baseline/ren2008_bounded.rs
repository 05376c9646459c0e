//! Ren's bounded consensus law for double integrators with the agent's own velocity (W. Ren,
//! IEEE TAC 53(6), 2008; Ren & Beard 2008, eq. 4.21), scaled so that `|u_i| <= u_max` and
//! centred on `v_r`:
//! `u_i = -c_i [sum_j a_ij tanh(k_r (x_i - x_j)) + tanh(k_v (v_i - v_r))]`, `|.| <= d_i + 1`,
//! so `c_i = u_max / (d_i + 1)`. Its bounded position sum and scaling are read by the
//! velocity-free law too (`velocity_free_bounded.rs`); the relative-velocity form is
//! `ren2008_relative.rs`.

use super::{Baseline, Ren2008Bounded};
use crate::controller::law::Law;
use crate::controller::{GainsOf, Setting, Topology, clamp_sym};
use crate::fastmath::Math;
use crate::real::Real;
use crate::spec::{Information, Limits};

impl Baseline for Ren2008Bounded {
    const INFORMATION: Information = Information::PAPER;
    type Law = Self;
    fn law(&self, _: &Limits) -> Self {
        *self
    }
}

/// `s_i = sum_j a_ij tanh(k_r (x_i - x_j))`.
#[inline(always)]
pub(crate) fn position_sums<M: Math, T: Real>(p: &impl Setting<T>, k_r: f64, x: &[T], s: &mut [T]) {
    let g = p.graph();
    for i in 0..g.n() {
        let xi = x[i];
        s[i] = g.edge_sum(
            i,
            #[inline(always)]
            |w, j| M::tanh((xi - g.at(j, x)) * k_r) * w,
        );
    }
}

/// `(u_i, e_i, r_i)` with `u_i = sat(-c_i q)`, `c_i = u_max / (d_i + 1)`, for a `q` bounded by
/// `d_i + 1` (a sum of `a_ij tanh` terms plus one own `tanh` term); `e_i = v_i - v_r`,
/// `r_i = v_r`.
#[inline(always)]
pub(crate) fn scaled_sum<T: Real>(p: &impl Setting<T>, i: usize, q: T, v: T) -> (T, T, T) {
    let (u_max, v_r) = (p.problem().limits.u_max, p.gains().v_r());
    let c = T::splat(u_max) / (p.graph().in_degree(i) + 1.0);
    (clamp_sym(q * -c, u_max), v - v_r, v_r)
}

impl Law for Ren2008Bounded {
    #[inline(always)]
    fn neighbour_sums<M: Math, T: Real>(
        &self,
        p: &impl Setting<T>,
        x: &[T],
        _v: &[T],
        s: &mut [T],
    ) {
        position_sums::<M, T>(p, self.k_r, x, s);
    }
    #[inline(always)]
    fn control<M: Math, T: Real>(
        &self,
        p: &impl Setting<T>,
        i: usize,
        s: T,
        _: T,
        v: T,
        _: T,
    ) -> (T, T, T) {
        scaled_sum(p, i, s + M::tanh((v - p.gains().v_r()) * self.k_v), v)
    }
}
