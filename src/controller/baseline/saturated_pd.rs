//! Saturated PD consensus, `u_i = sat_{u_max}(-k_p eta_i - k_d (v_i - v_r))`: what a
//! practitioner tries first, with the same measurements as the paper's law.

use crate::controller::law::Law;
use crate::fastmath::Math;
use crate::problem::Problem;

#[derive(Debug, Clone, Copy)]
pub struct SaturatedPd {
    pub k_p: f64,
    pub k_d: f64,
}

impl Law for SaturatedPd {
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
        let (u_max, v_r) = (p.limits.u_max, p.gains.v_r);
        let u = (-self.k_p * eta - self.k_d * (v - v_r)).clamp(-u_max, u_max);
        (u, v - v_r, v_r)
    }
}
