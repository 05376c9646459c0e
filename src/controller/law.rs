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
use crate::real::{F8, LANES, Real};

/// A control law, chosen once per run (static dispatch in the step loop).
pub trait Law: Copy + Send + Sync {
    /// The law can be stepped in lanes of runs ([`crate::sim::lanes`]): its
    /// [`Law::neighbour_sums_lanes`], [`Law::control_lanes`] and [`Law::advance`] over `F8`
    /// compute in each lane what the scalar methods compute.
    const LANES: bool = false;
    /// What agent `i` gathers from its in-neighbours at the sample, into `s[i]`. Default:
    /// `eta = L x` (relative positions).
    #[inline(always)]
    fn neighbour_sums<M: Math>(&self, p: &Problem, x: &[f64], _v: &[f64], s: &mut [f64]) {
        p.graph.laplacian_apply(x, s);
    }
    /// [`Law::neighbour_sums`] for eight runs in lockstep, each lane's sums with the scalar
    /// operations in the scalar order. Default: `eta = L x`.
    #[inline(always)]
    fn neighbour_sums_lanes<M: Math>(&self, p: &Problem, x: &[F8], _v: &[F8], s: &mut [F8]) {
        let g = &p.graph;
        let (rp, cols, w) = (g.row_ptr(), g.cols32(), g.weights());
        for i in 0..g.n() {
            let xi = x[i];
            let mut acc = F8::splat(0.0);
            for q in rp[i]..rp[i + 1] {
                acc = acc + (xi - x[cols[q] as usize]) * w[q];
            }
            s[i] = acc;
        }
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
    /// [`Law::control`] for agent `i` of eight runs in lockstep ([`crate::sim::lanes`], only for
    /// laws with [`Law::LANES`]); `(u_i, e_i)` per lane. Default: `control` lane by lane.
    #[inline(always)]
    fn control_lanes<M: Math>(
        &self,
        p: &Problem,
        i: usize,
        s: F8,
        x: F8,
        v: F8,
        aux: F8,
    ) -> (F8, F8) {
        let (mut u, mut e) = (F8::default(), F8::default());
        for l in 0..LANES {
            (u.0[l], e.0[l], _) = self.control::<M>(p, i, s.0[l], x.0[l], v.0[l], aux.0[l]);
        }
        (u, e)
    }
    /// [`Law::control_lanes`] and `ln cosh(k_i eta_i / m)` (the Lyapunov term) of each lane.
    #[inline(always)]
    fn control_lanes_ln_cosh<M: Math>(
        &self,
        p: &Problem,
        i: usize,
        s: F8,
        x: F8,
        v: F8,
        aux: F8,
    ) -> (F8, F8, F8) {
        let (u, e) = self.control_lanes::<M>(p, i, s, x, v, aux);
        (u, e, M::ln_cosh(s * p.gains.kap[i]))
    }
    /// Initial auxiliary state (default: `xhat_i(0)`).
    fn init_aux(&self, p: &Problem, aux: &mut [f64]) {
        aux.copy_from_slice(&p.xhat0);
    }
    /// Advances the auxiliary state by one forward-Euler step at the sample, reading `x_k`: for
    /// one run (`f64`) or lanes of runs ([`F8`]), the same operations.
    #[inline(always)]
    fn advance<M: Math, T: Real>(&self, _p: &Problem, _x: &[T], _aux: &mut [T]) {}
}

/// The paper's law, eqs. (u) and (sigma), with a reference velocity and a switching term.
#[derive(Debug, Clone, Copy)]
pub struct PaperLaw<R, S> {
    pub reference: R,
    pub switching: S,
}

impl<R: Reference, S: Switching> PaperLaw<R, S> {
    /// `(u_i, e_i, r_i)`, for one run (`f64`) or for lanes of runs ([`F8`]): one code, so the
    /// lanes compute exactly what the scalar loop computes.
    #[inline(always)]
    fn control_in<M: Math, T: Real>(
        &self,
        p: &Problem,
        i: usize,
        eta: T,
        x: T,
        v: T,
        xhat: T,
    ) -> (T, T, T) {
        let g = &p.gains;
        let r = self.reference.r::<M, T>(g, i, eta, x, xhat);
        let (u, e) = super::control::<S, M, T>(&self.switching, g, i, v, r, p.limits.u_max);
        (u, e, r)
    }
}

impl<R: Reference, S: Switching> Law for PaperLaw<R, S> {
    const LANES: bool = true;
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
        self.control_in::<M, f64>(p, i, eta, x, v, xhat)
    }
    #[inline(always)]
    fn control_lanes<M: Math>(
        &self,
        p: &Problem,
        i: usize,
        s: F8,
        x: F8,
        v: F8,
        xhat: F8,
    ) -> (F8, F8) {
        let (u, e, _) = self.control_in::<M, F8>(p, i, s, x, v, xhat);
        (u, e)
    }
    #[inline(always)]
    fn control_lanes_ln_cosh<M: Math>(
        &self,
        p: &Problem,
        i: usize,
        s: F8,
        x: F8,
        v: F8,
        xhat: F8,
    ) -> (F8, F8, F8) {
        let g = &p.gains;
        let (r, lc) = self.reference.r_ln_cosh::<M, F8>(g, i, s, x, xhat);
        let (u, e) = super::control::<S, M, F8>(&self.switching, g, i, v, r, p.limits.u_max);
        (u, e, lc)
    }
    #[inline(always)]
    fn advance<M: Math, T: Real>(&self, p: &Problem, x: &[T], xhat: &mut [T]) {
        self.reference.advance::<M, T>(p, x, xhat);
    }
}
