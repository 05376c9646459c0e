//! Reference velocity of Theorem 4, eq. (r_R2_new): `r_i = v_r - rho_i(eta_i)` with the C^1
//! saturation `rho_i` of eq. (varrho) (`|rho_i| <= m`, `|rho_i'| <= k_i`).

use super::Reference;
use crate::fastmath::Math;
use crate::problem::Gains;

/// eq. (varrho).
#[inline(always)]
pub fn rho(s: f64, m: f64, k: f64) -> f64 {
    let a = s.abs();
    let lin = 2.0 * m / (3.0 * k);
    let sat = 4.0 * m / (3.0 * k);
    let mag = if a < lin {
        k * a
    } else if a < sat {
        2.0 * k * a - (3.0 / (4.0 * m)) * k * k * a * a - m / 3.0
    } else {
        m
    };
    mag.copysign(s)
}

#[derive(Debug, Clone, Copy)]
pub struct Rho;

impl Reference for Rho {
    #[inline(always)]
    fn r<M: Math>(&self, g: &Gains, i: usize, eta: f64, _: f64, _: f64) -> f64 {
        g.v_r - rho(eta, g.m, g.k[i])
    }
}
