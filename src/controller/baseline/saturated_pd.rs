//! Saturated PD consensus, `u_i = sat_{u_max}(-k_p eta_i - k_d (v_i - v_r))`: what a
//! practitioner tries first, with the same measurements as the paper's law.

use crate::controller::law::Law;
use crate::controller::{GainsOf, Setting, clamp_sym};
use crate::fastmath::Math;
use crate::real::Real;

#[derive(Debug, Clone, Copy)]
pub struct SaturatedPd {
    pub k_p: f64,
    pub k_d: f64,
}

impl Law for SaturatedPd {
    #[inline(always)]
    fn control<M: Math, T: Real>(
        &self,
        p: &impl Setting<T>,
        _: usize,
        eta: T,
        _: T,
        v: T,
        _: T,
    ) -> (T, T, T) {
        let (u_max, v_r) = (p.problem().limits.u_max, p.gains().v_r());
        let e = v - v_r;
        (clamp_sym(eta * -self.k_p - e * self.k_d, u_max), e, v_r)
    }
}
