//! Reference velocity of Corollary 1, eq. (E1), with graph-free gains:
//! `r_i = v_r - m tanh(k_i (x_i - xhat_i) / m)`,
//! `dxhat_i/dt = v_r - m tanh(sum_j a_ij (xhat_i - x_j))`.
//!
//! For symmetric bounds (`v_r = 0`) this is the paper's (E1). The drift `v_r` of the filter is
//! this project's extension for asymmetric bounds (`docs/theory.md`): without it the filter, moving at most at
//! speed `m`, cannot follow agents drifting at `v_r >= m`. That extension is unproven.

use super::{Cover, Reference};
use crate::controller::{GainsOf, Setting, Topology};
use crate::fastmath::Math;
use crate::real::Real;

#[derive(Debug, Clone, Copy)]
pub struct Filtered;

impl Reference for Filtered {
    const GRAPH_FREE: bool = true;
    const FILTER_STATE: bool = true;
    fn cover(manipulator: bool, symmetric: bool) -> Cover {
        match (manipulator, symmetric) {
            (false, true) => Cover::proven("Corollary 1 (filtered, graph-free gains)", "(E2)"),
            (false, false) => Cover::unproven(
                "Corollary 1, extended to asymmetric bounds (unproven)",
                "(E2)",
                "the filtered reference with asymmetric bounds (drifting filter, docs/theory.md) is not proven; (E2) with v_max - v_min in place of 2 v_max is shown for orientation",
            ),
            (true, _) => Cover::unproven(
                "Corollary 1 on manipulators (unproven)",
                "(E2) with (parameter_new2)'s disturbance",
                "the paper proves the filtered reference only for eq. (agent); shown with (E2) and the manipulator's disturbance bound",
            ),
        }
    }
    #[inline(always)]
    fn r<M: Math, T: Real>(&self, g: &impl GainsOf<T>, i: usize, _: T, x: T, xhat: T) -> T {
        g.v_r() - M::tanh((x - xhat) * g.kap(i)) * g.m()
    }

    /// Forward Euler at the sample: `xhat_i += h (v_r - m tanh(d_i xhat_i - sum_j a_ij x_j))`.
    /// Each update reads only `xhat_i` and neighbours' positions, so it is done in place.
    #[inline(always)]
    fn advance<M: Math, T: Real>(&self, p: &impl Setting<T>, x: &[T], xhat: &mut [T]) {
        let g = p.graph();
        let (h, m, v_r) = (p.problem().h, p.gains().m(), p.gains().v_r());
        for i in 0..g.n() {
            let xi = xhat[i];
            let s = g.edge_sum(
                i,
                #[inline(always)]
                |w, j| (xi - g.at(j, x)) * w,
            );
            xhat[i] = xi + (v_r - M::tanh(s) * m) * h;
        }
    }
}
