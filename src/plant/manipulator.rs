//! eq. (manipulator), single-link arm, written as
//! `dv_i/dt = b_i u_i - phi_i v_i - g_i sin(x_i) + tau_i`, advanced by one classical RK4 step
//! with `u`, `b` and `tau` held over the step and the plant's own terms (damping, gravity)
//! evaluated inside it.

use super::Plant;

#[derive(Debug, Clone, Copy)]
pub struct Manipulator<'a> {
    pub phi: &'a [f64],
    pub g: &'a [f64],
}

impl Plant for Manipulator<'_> {
    #[inline(always)]
    fn step(
        &self,
        i: usize,
        x: f64,
        v: f64,
        u: f64,
        b: f64,
        tau: f64,
        h: f64,
        _: f64,
    ) -> (f64, f64) {
        let (phi, g) = (self.phi[i], self.g[i]);
        let f0 = b * u + tau;
        let acc = |x: f64, v: f64| f0 - phi * v - g * x.sin();
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        (
            x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x),
            v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
        )
    }
}
