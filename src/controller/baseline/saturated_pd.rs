//! Saturated PD consensus, `u_i = sat_{u_max}(-k_p eta_i - k_d (v_i - v_r))`: what a
//! practitioner tries first, with the same measurements as the paper's law.

use crate::controller::clamp_sym;
use crate::controller::law::Law;
use crate::fastmath::Math;
use crate::problem::Problem;
use crate::real::{F8, Real};

#[derive(Debug, Clone, Copy)]
pub struct SaturatedPd {
    pub k_p: f64,
    pub k_d: f64,
}

impl SaturatedPd {
    /// `(u_i, e_i)` for one run or for lanes of runs.
    #[inline(always)]
    fn control_in<T: Real>(&self, p: &Problem, eta: T, v: T) -> (T, T) {
        let (u_max, v_r) = (p.limits.u_max, p.gains.v_r);
        let e = v - v_r;
        (clamp_sym(eta * -self.k_p - e * self.k_d, u_max), e)
    }
}

impl Law for SaturatedPd {
    const LANES: bool = true;
    #[inline(always)]
    fn control<M: Math>(
        &self,
        p: &Problem,
        _: usize,
        eta: f64,
        _: f64,
        v: f64,
        _: f64,
    ) -> (f64, f64, f64) {
        let (u, e) = self.control_in(p, eta, v);
        (u, e, p.gains.v_r)
    }
    #[inline(always)]
    fn control_lanes<M: Math>(
        &self,
        p: &Problem,
        _: usize,
        eta: F8,
        _: F8,
        v: F8,
        _: F8,
    ) -> (F8, F8) {
        self.control_in(p, eta, v)
    }
}
