//! Plants, one file each, advanced over one sampling period under the held input.

pub mod double_integrator;
pub mod manipulator;

pub use double_integrator::DoubleIntegrator;
pub use manipulator::Manipulator;

use crate::real::Real;

/// A plant, chosen once per run (static dispatch in the step loop). Written once over
/// [`Real`]: `f64` for one run, [`crate::real::F8`] for agent `i` of eight runs in lockstep
/// ([`crate::sim::lanes`]), each lane the same operations as the run alone.
pub trait Plant: Copy + Send + Sync {
    /// Advances agent `i` from `(x, v)` over one step `h` with `u`, `b = b_i(t_k)` and
    /// `tau = tau_i(t_k)` held; `hh = h^2 / 2`.
    #[allow(clippy::too_many_arguments)]
    fn step<T: Real>(&self, i: usize, x: T, v: T, u: T, b: T, tau: T, h: f64, hh: f64) -> (T, T);
}
