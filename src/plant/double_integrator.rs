//! eq. (agent): `dx/dt = v, dv/dt = b_i(t) u_i + tau_i(t)`, advanced exactly under the
//! zero-order hold: `a = b u + tau; x += h v + h^2 a / 2; v += h a`.

use super::Plant;
use crate::real::Real;

#[derive(Debug, Clone, Copy)]
pub struct DoubleIntegrator;

impl Plant for DoubleIntegrator {
    #[inline(always)]
    fn step<T: Real>(&self, _: usize, x: T, v: T, u: T, b: T, tau: T, h: f64, hh: f64) -> (T, T) {
        let a = b * u + tau;
        // Evaluation order of the peers' canonical scheme: x <- (x + h v) + hh a.
        (x + v * h + a * hh, v + a * h)
    }
}
