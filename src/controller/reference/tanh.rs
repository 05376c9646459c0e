//! Reference velocity of Theorems 1, 2 and 3, eqs. (r) and (r_new):
//! `r_i = v_r - m tanh(k_i eta_i / m)` (`v_r = 0` for symmetric bounds, Theorem 1).

use super::Reference;
use crate::controller::GainsOf;
use crate::fastmath::Math;
use crate::real::Real;

#[derive(Debug, Clone, Copy)]
pub struct Tanh;

impl Reference for Tanh {
    #[inline(always)]
    fn r<M: Math, T: Real>(&self, g: &impl GainsOf<T>, i: usize, eta: T, _: T, _: T) -> T {
        g.v_r() - M::tanh(eta * g.kap(i)) * g.m()
    }
    #[inline(always)]
    fn r_ln_cosh<M: Math, T: Real>(
        &self,
        g: &impl GainsOf<T>,
        i: usize,
        eta: T,
        _: T,
        _: T,
    ) -> (T, T) {
        let (t, lc) = M::tanh_ln_cosh(eta * g.kap(i));
        (g.v_r() - t * g.m(), lc)
    }
}
