//! Reference velocity of Theorem 4, eq. (r_R2_new): `r_i = v_r - rho_i(eta_i)` with the C^1
//! saturation `rho_i` of eq. (varrho) (`|rho_i| <= m`, `|rho_i'| <= k_i`).

use super::Reference;
use crate::fastmath::Math;
use crate::problem::Gains;
use crate::real::Real;

/// eq. (varrho).
#[inline(always)]
pub fn rho<T: Real>(s: T, m: f64, k: f64) -> T {
    let a = s.abs();
    let lin = 2.0 * m / (3.0 * k);
    let sat = 4.0 * m / (3.0 * k);
    let quad = a * (2.0 * k) - a * ((3.0 / (4.0 * m)) * k * k) * a - m / 3.0;
    let mag = T::select(
        a.lt(T::splat(lin)),
        a * k,
        T::select(a.lt(T::splat(sat)), quad, T::splat(m)),
    );
    mag.copysign(s)
}

#[derive(Debug, Clone, Copy)]
pub struct Rho;

impl Reference for Rho {
    #[inline(always)]
    fn r<M: Math, T: Real>(&self, g: &Gains, i: usize, eta: T, _: T, _: T) -> T {
        T::splat(g.v_r) - rho(eta, g.m, g.k[i])
    }
}
