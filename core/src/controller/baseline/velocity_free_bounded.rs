//! Velocity-free bounded consensus of the Abdessameud–Tayebi type (SCL 59(12), 2010), as
//! reconstructed in `docs/laws.md` and NOT checked against their paper:
//! `dpsi_i/dt = -a (psi_i + b x_i) - b v_r`, `theta_i = psi_i + b x_i`,
//! `u_i = -c_i [sum_j a_ij tanh(k_r (x_i - x_j)) + tanh(theta_i)]`, `c_i = u_max / (d_i + 1)`.
//!
//! The auxiliary state `psi_i` replaces the velocity: `dtheta_i/dt = -a theta_i + b (v_i -
//! v_r)`, a filtered velocity error. The `- b v_r` term is this crate's extension (with it the
//! law steers to `v_r`, as every law here does); for symmetric bounds `v_r = 0` and it vanishes.
//! `psi_i(0) = -b x_i(0)`, so `theta_i(0) = 0`; `psi` advances by forward Euler at the samples.

use super::ren2008_bounded::{position_sums, scaled_sum};
use super::{Baseline, VelocityFreeBounded};
use crate::controller::law::Law;
use crate::controller::{GainsOf, Setting};
use crate::fastmath::Math;
use crate::problem::Problem;
use crate::real::Real;
use crate::spec::{Information, Limits};

impl Baseline for VelocityFreeBounded {
    /// Neighbours' relative positions only: no velocity at all.
    const INFORMATION: Information = Information {
        own_velocity: false,
        neighbour_positions: true,
        neighbour_velocities: false,
    };
    type Law = Self;
    fn law(&self, _: &Limits) -> Self {
        *self
    }
}

impl Law for VelocityFreeBounded {
    #[inline(always)]
    fn neighbour_sums<M: Math, T: Real>(
        &self,
        p: &impl Setting<T>,
        x: &[T],
        _v: &[T],
        s: &mut [T],
    ) {
        position_sums::<M, T>(p, self.k_r, x, s);
    }
    #[inline(always)]
    fn control<M: Math, T: Real>(
        &self,
        p: &impl Setting<T>,
        i: usize,
        s: T,
        x: T,
        v: T,
        psi: T,
    ) -> (T, T, T) {
        let theta = psi + x * self.b;
        scaled_sum(p, i, s + M::tanh(theta), v)
    }
    fn init_aux(&self, p: &Problem, psi: &mut [f64]) {
        for (q, x) in psi.iter_mut().zip(&p.x0) {
            *q = -self.b * x;
        }
    }
    #[inline(always)]
    fn advance<M: Math, T: Real>(&self, p: &impl Setting<T>, x: &[T], psi: &mut [T]) {
        let (h, v_r) = (p.problem().h, p.gains().v_r());
        for (q, &xi) in psi.iter_mut().zip(x) {
            *q = *q + ((*q + xi * self.b) * -self.a - v_r * self.b) * h;
        }
    }
}
