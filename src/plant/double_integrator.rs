//! eq. (agent): `dx/dt = v, dv/dt = b_i(t) u_i + tau_i(t)`, advanced exactly under the
//! zero-order hold: `a = b u + tau; x += h v + h^2 a / 2; v += h a`.

use super::Plant;
use crate::real::{F8, Real};

#[derive(Debug, Clone, Copy)]
pub struct DoubleIntegrator;

impl Plant for DoubleIntegrator {
    #[inline(always)]
    fn step(
        &self,
        _: usize,
        x: f64,
        v: f64,
        u: f64,
        b: f64,
        tau: f64,
        h: f64,
        hh: f64,
    ) -> (f64, f64) {
        zoh(x, v, u, b, tau, h, hh)
    }
    #[inline(always)]
    fn step_lanes(
        &self,
        _: usize,
        x: F8,
        v: F8,
        u: F8,
        b: F8,
        tau: F8,
        h: f64,
        hh: f64,
    ) -> (F8, F8) {
        zoh(x, v, u, b, tau, h, hh)
    }
}

#[inline(always)]
fn zoh<T: Real>(x: T, v: T, u: T, b: T, tau: T, h: f64, hh: f64) -> (T, T) {
    let a = b * u + tau;
    // Evaluation order of the peers' canonical scheme: x <- (x + h v) + hh a.
    (x + v * h + a * hh, v + a * h)
}
