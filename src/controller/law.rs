//! The interface between a control law and the step loop, and the paper's law on it.
//!
//! A law sees, per agent, only what its [`Information`](super::Information) allows: the step
//! loop hands it a per-agent neighbour quantity it computed itself from the graph (for the
//! paper's law `eta_i = sum_j a_ij (x_i - x_j)`: neighbours' positions only), the agent's
//! own position and velocity, and its own auxiliary state.

use super::reference::Reference;
use super::switching::Switching;
use crate::fastmath::Math;
use crate::problem::Problem;

/// A control law, chosen once per run (static dispatch in the step loop).
pub trait Law: Copy + Send + Sync {
    /// What agent `i` gathers from its in-neighbours at the sample, into `s[i]`. Default:
    /// `eta = L x` (relative positions).
    #[inline(always)]
    fn neighbour_sums<M: Math>(&self, p: &Problem, x: &[f64], _v: &[f64], s: &mut [f64]) {
        p.graph.laplacian_apply(x, s);
    }
    /// `(u_i, e_i, r_i)` from agent `i`'s neighbour sum, position, velocity and auxiliary
    /// state; `|u_i| <= u_max` always.
    fn control<M: Math>(
        &self,
        p: &Problem,
        i: usize,
        s: f64,
        x: f64,
        v: f64,
        aux: f64,
    ) -> (f64, f64, f64);
    /// Initial auxiliary state (default: `xhat_i(0)`).
    fn init_aux(&self, p: &Problem, aux: &mut [f64]) {
        aux.copy_from_slice(&p.xhat0);
    }
    /// Advances the auxiliary state by one forward-Euler step at the sample, reading `x_k`.
    #[inline(always)]
    fn advance<M: Math>(&self, _p: &Problem, _x: &[f64], _aux: &mut [f64]) {}
}

/// The paper's law, eqs. (u) and (sigma), with a reference velocity and a switching term.
#[derive(Debug, Clone, Copy)]
pub struct PaperLaw<R, S> {
    pub reference: R,
    pub switching: S,
}

impl<R: Reference, S: Switching> Law for PaperLaw<R, S> {
    #[inline(always)]
    fn control<M: Math>(
        &self,
        p: &Problem,
        i: usize,
        eta: f64,
        x: f64,
        v: f64,
        xhat: f64,
    ) -> (f64, f64, f64) {
        let g = &p.gains;
        let r = self.reference.r::<M>(g, i, eta, x, xhat);
        let (u, e) = super::control::<S, M>(&self.switching, g, i, v, r, p.limits.u_max);
        (u, e, r)
    }
    #[inline(always)]
    fn advance<M: Math>(&self, p: &Problem, x: &[f64], xhat: &mut [f64]) {
        self.reference.advance::<M>(p, x, xhat);
    }
}
