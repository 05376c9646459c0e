//! Plants, one file each, advanced over one sampling period under the held input.

pub mod double_integrator;
pub mod manipulator;

pub use double_integrator::DoubleIntegrator;
pub use manipulator::Manipulator;

use crate::real::{F8, LANES};

/// A plant, chosen once per run (static dispatch in the step loop).
pub trait Plant: Copy + Send + Sync {
    /// Advances agent `i` from `(x, v)` over one step `h` with `u`, `b = b_i(t_k)` and
    /// `tau = tau_i(t_k)` held; `hh = h^2 / 2`.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &self,
        i: usize,
        x: f64,
        v: f64,
        u: f64,
        b: f64,
        tau: f64,
        h: f64,
        hh: f64,
    ) -> (f64, f64);
    /// [`Plant::step`] for agent `i` of eight runs in lockstep ([`crate::sim::lanes`]).
    /// Default: `step` lane by lane.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn step_lanes(
        &self,
        i: usize,
        x: F8,
        v: F8,
        u: F8,
        b: F8,
        tau: F8,
        h: f64,
        hh: f64,
    ) -> (F8, F8) {
        let (mut xn, mut vn) = (F8::default(), F8::default());
        for l in 0..LANES {
            (xn.0[l], vn.0[l]) = self.step(i, x.0[l], v.0[l], u.0[l], b.0[l], tau.0[l], h, hh);
        }
        (xn, vn)
    }
}
