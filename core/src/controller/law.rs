//! The interface between a control law and the step loop, and the paper's law on it.
//!
//! A law sees, per agent, only what its [`Information`](super::Information) allows: the step
//! loop hands it a per-agent neighbour quantity it computed itself from the graph (for the
//! paper's law `eta_i = sum_j a_ij (x_i - x_j)`: neighbours' positions only), the agent's
//! own position and velocity, and its own auxiliary state.

use super::reference::Reference;
use super::switching::Switching;
use super::{GainsOf, Setting, Topology};
use crate::fastmath::Math;
use crate::problem::Problem;
use crate::real::Real;

/// A control law, chosen once per run (static dispatch in the step loop).
///
/// Every method is written once over [`Real`]: `f64` for one run, [`crate::real::F8`] for
/// eight runs in lockstep ([`crate::sim::lanes`]), so each lane computes exactly what the run alone
/// computes and every law can be stepped in lanes.
pub trait Law: Copy + Send + Sync {
    /// What agent `i` gathers from its in-neighbours at the sample, into `s[i]`. Default:
    /// `eta = L x` (relative positions).
    #[inline(always)]
    fn neighbour_sums<M: Math, T: Real>(
        &self,
        p: &impl Setting<T>,
        x: &[T],
        _v: &[T],
        s: &mut [T],
    ) {
        p.graph().laplacian(x, s);
    }
    /// A second per-agent quantity gathered from the in-neighbours at the sample, into the
    /// auxiliary buffer that [`Law::control`] reads as `aux`. Only for a law without
    /// controller state (its `aux` is then free); called right after
    /// [`Law::neighbour_sums`]. Default: nothing.
    #[inline(always)]
    fn gather_aux<M: Math, T: Real>(
        &self,
        _p: &impl Setting<T>,
        _x: &[T],
        _v: &[T],
        _aux: &mut [T],
    ) {
    }
    /// `(u_i, e_i, r_i)` from agent `i`'s neighbour sum, position, velocity and auxiliary
    /// state; `|u_i| <= u_max` always.
    fn control<M: Math, T: Real>(
        &self,
        p: &impl Setting<T>,
        i: usize,
        s: T,
        x: T,
        v: T,
        aux: T,
    ) -> (T, T, T);
    /// `(u_i, e_i)` of [`Law::control`] and `ln cosh(k_i eta_i / m)` (the Lyapunov term) of
    /// each lane.
    #[inline(always)]
    fn control_ln_cosh<M: Math, T: Real>(
        &self,
        p: &impl Setting<T>,
        i: usize,
        s: T,
        x: T,
        v: T,
        aux: T,
    ) -> (T, T, T) {
        let (u, e, _) = self.control::<M, T>(p, i, s, x, v, aux);
        (u, e, M::ln_cosh(s * p.gains().kap(i)))
    }
    /// Initial auxiliary state (default: `xhat_i(0)`).
    fn init_aux(&self, p: &Problem, aux: &mut [f64]) {
        aux.copy_from_slice(&p.xhat0);
    }
    /// Advances the auxiliary state by one forward-Euler step at the sample, reading `x_k`.
    #[inline(always)]
    fn advance<M: Math, T: Real>(&self, _p: &impl Setting<T>, _x: &[T], _aux: &mut [T]) {}
}

/// The paper's law, eqs. (u) and (sigma), with a reference velocity and a switching term.
#[derive(Debug, Clone, Copy)]
pub struct PaperLaw<R, S> {
    pub reference: R,
    pub switching: S,
}

impl<R: Reference, S: Switching> Law for PaperLaw<R, S> {
    #[inline(always)]
    fn control<M: Math, T: Real>(
        &self,
        p: &impl Setting<T>,
        i: usize,
        eta: T,
        x: T,
        v: T,
        xhat: T,
    ) -> (T, T, T) {
        let g = p.gains();
        let r = self.reference.r::<M, T>(g, i, eta, x, xhat);
        let u_max = p.problem().limits.u_max;
        let (u, e) = super::control::<S, M, T>(&self.switching, g, i, v, r, u_max);
        (u, e, r)
    }
    /// The tanh of the reference and the ln cosh of V share their `exp`.
    #[inline(always)]
    fn control_ln_cosh<M: Math, T: Real>(
        &self,
        p: &impl Setting<T>,
        i: usize,
        s: T,
        x: T,
        v: T,
        xhat: T,
    ) -> (T, T, T) {
        let g = p.gains();
        let (r, lc) = self.reference.r_ln_cosh::<M, T>(g, i, s, x, xhat);
        let u_max = p.problem().limits.u_max;
        let (u, e) = super::control::<S, M, T>(&self.switching, g, i, v, r, u_max);
        (u, e, lc)
    }
    #[inline(always)]
    fn advance<M: Math, T: Real>(&self, p: &impl Setting<T>, x: &[T], xhat: &mut [T]) {
        self.reference.advance::<M, T>(p, x, xhat);
    }
}
