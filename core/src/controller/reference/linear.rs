//! The ablation of the paper's reference velocity: `r_i = v_r - k_i eta_i`, eq. (r_new) with
//! its saturation `m tanh(. / m)` removed (`docs/laws.md`, "Ablation").
//!
//! It is the tanh reference where `tanh` is linear (`|k_i eta_i / m|` small: the two differ
//! by `m (y - tanh y)`, `y = k_i eta_i / m`, at most `m |y|^3 / 3`), and it keeps the gains
//! `m, alpha_i, z_i, k_i, gamma_i` of the paper's design. No theorem covers it: `|r_i - v_r|`
//! is not bounded by `m`, so the argument of Proposition 1 (at `v_i = v_max` the error is at
//! least `z_i`, so `u_i = -u_max`) holds only while `k_i |eta_i| <= m`, and on a large
//! disagreement the velocity follows the reference past its bound (`tests/ablation.rs`).

use super::{Cover, Reference};
use crate::controller::GainsOf;
use crate::fastmath::Math;
use crate::real::Real;

#[derive(Debug, Clone, Copy)]
pub struct Linear;

impl Reference for Linear {
    fn cover(_manipulator: bool, _symmetric: bool) -> Cover {
        Cover {
            result: "ablation: linear reference v_r - k_i eta_i (no theorem)",
            equations: "none; (parameter_new) / (parameter_new2) shown for orientation",
            proven: false,
            theorem: false,
            note: Some(
                "the ablation: eq. (u) with the unsaturated reference v_r - k_i eta_i. No theorem covers it and the velocity bound is not promised: |r_i - v_r| = k_i |eta_i| is unbounded, so Proposition 1's argument holds only while k_i |eta_i| <= m. The conditions of the tanh reference, whose gains it keeps, are shown for orientation, with k_i |eta_i(0)| <= m at the first sample (necessary for that argument at t = 0, not sufficient later)",
            ),
        }
    }
    #[inline(always)]
    fn r<M: Math, T: Real>(&self, g: &impl GainsOf<T>, i: usize, eta: T, _: T, _: T) -> T {
        g.v_r() - eta * g.k(i)
    }
}
