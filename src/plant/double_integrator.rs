//! eq. (agent): `dx/dt = v, dv/dt = b_i(t) u_i + tau_i(t)`, advanced exactly under the
//! zero-order hold: `a = b u + tau; x += h v + h^2 a / 2; v += h a`.

use super::Plant;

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
        let a = b * u + tau;
        // Evaluation order of the peers' canonical scheme: x <- (x + h v) + hh a.
        (x + h * v + hh * a, v + h * a)
    }
}
