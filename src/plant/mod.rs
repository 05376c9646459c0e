//! Plants, one file each, advanced over one sampling period under the held input.

pub mod double_integrator;
pub mod manipulator;

pub use double_integrator::DoubleIntegrator;
pub use manipulator::Manipulator;

/// A plant, chosen once per run (static dispatch in the step loop).
pub trait Plant: Copy + Send + Sync {
    /// Advances agent `i` from `(x, v)` over one step `h` with `u`, `b = b_i(t_k)` and
    /// `tau = tau_i(t_k)` held; `hh = h^2 / 2`.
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
}
