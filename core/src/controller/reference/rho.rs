//! Reference velocity of Theorem 4, eq. (r_R2_new): `r_i = v_r - rho_i(eta_i)` with the C^1
//! saturation `rho_i` of eq. (varrho) (`|rho_i| <= m`, `|rho_i'| <= k_i`).

use super::{Cover, GraphNeed, Reference};
use crate::controller::GainsOf;
use crate::fastmath::Math;
use crate::real::Real;

/// eq. (varrho). `m` and `k` are of the same type as `s` (a lane reads its own run's gains); each
/// product is written with its factors either way round, which gives the same bits.
#[inline(always)]
pub fn rho<T: Real>(s: T, m: T, k: T) -> T {
    let a = s.abs();
    let lin = m * 2.0 / (k * 3.0);
    let sat = m * 4.0 / (k * 3.0);
    let quad = a * (k * 2.0) - a * (T::splat(3.0) / (m * 4.0) * k * k) * a - m / 3.0;
    let mag = T::select(a.lt(lin), a * k, T::select(a.lt(sat), quad, m));
    mag.copysign(s)
}

#[derive(Debug, Clone, Copy)]
pub struct Rho;

impl Reference for Rho {
    const GRAPH: GraphNeed = GraphNeed::SpanningTree;
    fn cover(manipulator: bool, _symmetric: bool) -> Cover {
        if manipulator {
            Cover::unproven(
                "Theorem 4 on manipulators (unproven)",
                "(parameter_new2)",
                "the paper proves the rho reference only for eq. (agent); shown with (parameter_new2)",
            )
        } else {
            Cover::proven("Theorem 4 (spanning tree)", "(parameter_new)")
        }
    }
    #[inline(always)]
    fn r<M: Math, T: Real>(&self, g: &impl GainsOf<T>, i: usize, eta: T, _: T, _: T) -> T {
        g.v_r() - rho(eta, g.m(), g.k(i))
    }
}
