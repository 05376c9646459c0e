//! Saturated PD consensus, `u_i = sat_{u_max}(-k_p eta_i - k_d (v_i - v_r))`: what a
//! practitioner tries first, with the same measurements as the paper's law.

use super::{Baseline, SaturatedPd};
use crate::controller::law::Law;
use crate::controller::{GainsOf, Setting, clamp_sym};
use crate::fastmath::Math;
use crate::real::Real;
use crate::spec::{Information, Limits};

impl Baseline for SaturatedPd {
    const INFORMATION: Information = Information::PAPER;
    type Law = Self;
    fn law(&self, _: &Limits) -> Self {
        *self
    }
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
