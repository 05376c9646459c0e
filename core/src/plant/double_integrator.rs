//! eq. (agent): `dx/dt = v, dv/dt = b_i(t) u_i + tau_i(t)`, advanced exactly under the
//! zero-order hold: `a = b u + tau; x += h v + h^2 a / 2; v += h a`; in the continuous world
//! exactly with the signals' moments over the step ([`super::world`]).

use super::Plant;
use super::world::outward_moments;
use crate::real::Real;
use crate::uncertainty::Signal;

#[derive(Debug, Clone, Copy)]
pub struct DoubleIntegrator;

impl Plant for DoubleIntegrator {
    #[inline(always)]
    fn step<T: Real>(&self, _: usize, x: T, v: T, u: T, b: T, tau: T, h: f64, hh: f64) -> (T, T) {
        let a = b * u + tau;
        // Evaluation order of the peers' canonical scheme: x <- (x + h v) + hh a.
        (x + v * h + a * hh, v + a * h)
    }

    fn step_world(
        &self,
        _: usize,
        x: f64,
        v: f64,
        u: f64,
        b: &Signal,
        tau: &Signal,
        t: f64,
        h: f64,
    ) -> (f64, f64) {
        let (b1, b2) = b.moments(t, h, v);
        let (t1, t2) = match *tau {
            Signal::Outward { level, centre } => outward_moments(v - centre, u, b, level, t, h),
            _ => tau.moments(t, h, v),
        };
        (x + v * h + (u * b2 + t2), v + (u * b1 + t1))
    }
}
