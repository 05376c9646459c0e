//! Reference velocity of Theorems 1, 2 and 3, eqs. (r) and (r_new):
//! `r_i = v_r - m tanh(k_i eta_i / m)` (`v_r = 0` for symmetric bounds, Theorem 1).

use super::Reference;
use crate::fastmath::Math;
use crate::problem::Gains;

#[derive(Debug, Clone, Copy)]
pub struct Tanh;

impl Reference for Tanh {
    #[inline(always)]
    fn r<M: Math>(&self, g: &Gains, i: usize, eta: f64, _: f64, _: f64) -> f64 {
        g.v_r - g.m * M::tanh(g.kap[i] * eta)
    }
}
