//! eq. (manipulator), single-link arm, written as
//! `dv_i/dt = b_i u_i - phi_i v_i - g_i sin(x_i) + tau_i`, advanced by one classical RK4 step
//! with `u`, `b` and `tau` held over the step and the plant's own terms (damping, gravity)
//! evaluated inside it.

use super::Plant;
use crate::real::Real;

#[derive(Debug, Clone, Copy)]
pub struct Manipulator<'a> {
    pub phi: &'a [f64],
    pub g: &'a [f64],
}

impl Plant for Manipulator<'_> {
    #[inline(always)]
    fn step<T: Real>(&self, i: usize, x: T, v: T, u: T, b: T, tau: T, h: f64, _: f64) -> (T, T) {
        let (phi, g) = (self.phi[i], self.g[i]);
        let f0 = b * u + tau;
        // `f0 - phi v - g sin x`, with the constants on the right of each product (the same
        // bits: IEEE multiplication commutes); `sin` lane by lane (libm).
        let acc = |x: T, v: T| f0 - v * phi - x.map(f64::sin) * g;
        let (hh, h6) = (0.5 * h, h / 6.0);
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + k1v * hh, acc(x + k1x * hh, v + k1v * hh));
        let (k3x, k3v) = (v + k2v * hh, acc(x + k2x * hh, v + k2v * hh));
        let (k4x, k4v) = (v + k3v * h, acc(x + k3x * h, v + k3v * h));
        (
            x + (k1x + k2x * 2.0 + k3x * 2.0 + k4x) * h6,
            v + (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * h6,
        )
    }
}
