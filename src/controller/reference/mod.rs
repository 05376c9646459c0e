//! Reference velocities `r_i` of the paper's variants, one file each, and the linear
//! reference of the ablation (`linear.rs`).

pub mod filtered;
pub mod linear;
pub mod rho;
pub mod tanh;

pub use filtered::Filtered;
pub use linear::Linear;
pub use rho::{Rho, rho};
pub use tanh::Tanh;

use crate::controller::{GainsOf, Setting};
use crate::fastmath::Math;
use crate::real::Real;

/// A reference velocity, chosen once per run (static dispatch in the step loop).
///
/// `r` sees agent `i`'s `eta_i = sum_j a_ij (x_i - x_j)`, its own position and its filter state;
/// `advance` moves the controller's own state (the filter of Corollary 1) by one forward-Euler
/// step at the sample.
pub trait Reference: Copy + Send + Sync {
    fn r<M: Math, T: Real>(&self, g: &impl GainsOf<T>, i: usize, eta: T, x: T, xhat: T) -> T;
    /// `(r_i, ln cosh(k_i eta_i / m))`: the reference and the term of the Lyapunov function
    /// of Theorem 1's proof, which for the tanh reference share their `exp`.
    #[inline(always)]
    fn r_ln_cosh<M: Math, T: Real>(
        &self,
        g: &impl GainsOf<T>,
        i: usize,
        eta: T,
        x: T,
        xhat: T,
    ) -> (T, T) {
        (
            self.r::<M, T>(g, i, eta, x, xhat),
            M::ln_cosh(eta * g.kap(i)),
        )
    }
    /// For one run (`f64`) or lanes of runs ([`crate::real::F8`]). Default: no state.
    #[inline(always)]
    fn advance<M: Math, T: Real>(&self, _p: &impl Setting<T>, _x: &[T], _xhat: &mut [T]) {}
}
