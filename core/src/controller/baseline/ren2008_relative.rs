//! Ren's bounded consensus law for double integrators with relative velocities (W. Ren, IEEE
//! TAC 53(6), 2008; Ren & Beard 2008, eq. 4.13), which needs the neighbours' velocities,
//! scaled so that `|u_i| <= u_max`:
//! `u_i = -c_i sum_j a_ij [tanh(k_r (x_i - x_j)) + tanh(k_v (v_i - v_j))]`, `|.| <= 2 d_i`,
//! so `c_i = u_max / (2 d_i)` (an agent without in-neighbours applies 0). Its `e_i`, `r_i` are
//! `v_i - v_r`, `v_r`, as for every baseline.

use super::{Baseline, Ren2008Relative};
use crate::controller::law::Law;
use crate::controller::{GainsOf, Setting, Topology, clamp_sym};
use crate::fastmath::Math;
use crate::real::Real;
use crate::spec::{Information, Limits};

impl Baseline for Ren2008Relative {
    const INFORMATION: Information = Information::RELATIVE;
    type Law = Self;
    fn law(&self, _: &Limits) -> Self {
        *self
    }
}

impl Law for Ren2008Relative {
    /// `s_i = sum_j a_ij [tanh(k_r (x_i - x_j)) + tanh(k_v (v_i - v_j))]`.
    #[inline(always)]
    fn neighbour_sums<M: Math, T: Real>(&self, p: &impl Setting<T>, x: &[T], v: &[T], s: &mut [T]) {
        let g = p.graph();
        for i in 0..g.n() {
            let (xi, vi) = (x[i], v[i]);
            s[i] = g.edge_sum(
                i,
                #[inline(always)]
                |w, j| {
                    (M::tanh((xi - g.at(j, x)) * self.k_r) + M::tanh((vi - g.at(j, v)) * self.k_v))
                        * w
                },
            );
        }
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
        let (u_max, v_r) = (p.problem().limits.u_max, p.gains().v_r());
        let d = p.graph().in_degree(i);
        // Both sides are computed, the unused one discarded (d = 0 in some lane only).
        let zero = T::splat(0.0);
        let u = T::select(
            d.gt(zero),
            clamp_sym(s * (T::splat(-u_max) / (d * 2.0)), u_max),
            zero,
        );
        (u, v - v_r, v_r)
    }
}
