//! Reference velocity of Theorems 1, 2 and 3, eqs. (r) and (r_new):
//! `r_i = v_r - m tanh(k_i eta_i / m)` (`v_r = 0` for symmetric bounds, Theorem 1).

use super::{Cover, Reference};
use crate::controller::GainsOf;
use crate::fastmath::Math;
use crate::real::Real;

#[derive(Debug, Clone, Copy)]
pub struct Tanh;

impl Reference for Tanh {
    const LYAPUNOV: bool = true;
    fn cover(manipulator: bool, symmetric: bool) -> Cover {
        match (manipulator, symmetric) {
            (false, true) => Cover::proven("Theorem 1 (symmetric bounds)", "(parameter)"),
            (false, false) => Cover::proven("Theorem 2 (asymmetric bounds)", "(parameter_new)"),
            (true, _) => Cover::proven("Theorem 3 (manipulators)", "(parameter_new2)"),
        }
    }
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
