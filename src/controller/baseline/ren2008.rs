//! Ren's bounded consensus laws for double integrators (W. Ren, IEEE TAC 53(6), 2008; Ren &
//! Beard 2008), both scaled so that `|u_i| <= u_max`, centred on `v_r`:
//! - [`Ren2008Bounded`] (eq. 4.21, own velocity only):
//!   `u_i = -c_i [sum_j a_ij tanh(k_r (x_i - x_j)) + tanh(k_v (v_i - v_r))]`, `|.| <= d_i + 1`,
//!   so `c_i = u_max / (d_i + 1)`;
//! - [`Ren2008Relative`] (eq. 4.13, needs neighbours' velocities):
//!   `u_i = -c_i sum_j a_ij [tanh(k_r (x_i - x_j)) + tanh(k_v (v_i - v_j))]`, `|.| <= 2 d_i`,
//!   so `c_i = u_max / (2 d_i)` (an agent without in-neighbours applies 0).

use crate::controller::clamp_sym;
use crate::controller::law::Law;
use crate::fastmath::Math;
use crate::problem::Problem;
use crate::real::{F8, Real};

#[derive(Debug, Clone, Copy)]
pub struct Ren2008Bounded {
    pub k_r: f64,
    pub k_v: f64,
}

/// `s_i = sum_j a_ij tanh(k_r (x_i - x_j))`, for one run or for lanes of runs.
#[inline(always)]
pub(crate) fn position_sums<M: Math, T: Real>(p: &Problem, k_r: f64, x: &[T], s: &mut [T]) {
    let g = &p.graph;
    let (rp, cols, w) = (g.row_ptr(), g.cols32(), g.weights());
    for i in 0..g.n() {
        let mut acc = T::splat(0.0);
        for q in rp[i]..rp[i + 1] {
            acc = acc + M::tanh((x[i] - x[cols[q] as usize]) * k_r) * w[q];
        }
        s[i] = acc;
    }
}

/// `u_i = sat(-c_i q)` with `c_i = u_max / (d_i + 1)`, for a `q` bounded by `d_i + 1` (a
/// sum of `a_ij tanh` terms plus one own `tanh` term); `e_i = v_i - v_r` (and `r_i = v_r`).
#[inline(always)]
pub(crate) fn scaled_sum<T: Real>(p: &Problem, i: usize, q: T, v: T) -> (T, T) {
    let (u_max, v_r) = (p.limits.u_max, p.gains.v_r);
    let c = u_max / (p.graph.in_degree(i) + 1.0);
    (clamp_sym(q * -c, u_max), v - v_r)
}

impl Ren2008Bounded {
    #[inline(always)]
    fn control_in<M: Math, T: Real>(&self, p: &Problem, i: usize, s: T, v: T) -> (T, T) {
        scaled_sum(p, i, s + M::tanh((v - p.gains.v_r) * self.k_v), v)
    }
}

impl Law for Ren2008Bounded {
    const LANES: bool = true;
    #[inline(always)]
    fn neighbour_sums<M: Math>(&self, p: &Problem, x: &[f64], _v: &[f64], s: &mut [f64]) {
        position_sums::<M, f64>(p, self.k_r, x, s);
    }
    #[inline(always)]
    fn neighbour_sums_lanes<M: Math>(&self, p: &Problem, x: &[F8], _v: &[F8], s: &mut [F8]) {
        position_sums::<M, F8>(p, self.k_r, x, s);
    }
    #[inline(always)]
    fn control<M: Math>(
        &self,
        p: &Problem,
        i: usize,
        s: f64,
        _: f64,
        v: f64,
        _: f64,
    ) -> (f64, f64, f64) {
        let (u, e) = self.control_in::<M, f64>(p, i, s, v);
        (u, e, p.gains.v_r)
    }
    #[inline(always)]
    fn control_lanes<M: Math>(
        &self,
        p: &Problem,
        i: usize,
        s: F8,
        _: F8,
        v: F8,
        _: F8,
    ) -> (F8, F8) {
        self.control_in::<M, F8>(p, i, s, v)
    }
}

#[derive(Debug, Clone, Copy)]
pub struct Ren2008Relative {
    pub k_r: f64,
    pub k_v: f64,
}

impl Ren2008Relative {
    /// `s_i = sum_j a_ij [tanh(k_r (x_i - x_j)) + tanh(k_v (v_i - v_j))]`.
    #[inline(always)]
    fn sums<M: Math, T: Real>(&self, p: &Problem, x: &[T], v: &[T], s: &mut [T]) {
        let g = &p.graph;
        let (rp, cols, w) = (g.row_ptr(), g.cols32(), g.weights());
        for i in 0..g.n() {
            let mut acc = T::splat(0.0);
            for q in rp[i]..rp[i + 1] {
                let j = cols[q] as usize;
                acc = acc
                    + (M::tanh((x[i] - x[j]) * self.k_r) + M::tanh((v[i] - v[j]) * self.k_v))
                        * w[q];
            }
            s[i] = acc;
        }
    }

    #[inline(always)]
    fn control_in<T: Real>(&self, p: &Problem, i: usize, s: T, v: T) -> (T, T) {
        let (u_max, v_r) = (p.limits.u_max, p.gains.v_r);
        let d = p.graph.in_degree(i);
        let u = if d > 0.0 {
            clamp_sym(s * (-u_max / (2.0 * d)), u_max)
        } else {
            T::splat(0.0)
        };
        (u, v - v_r)
    }
}

impl Law for Ren2008Relative {
    const LANES: bool = true;
    #[inline(always)]
    fn neighbour_sums<M: Math>(&self, p: &Problem, x: &[f64], v: &[f64], s: &mut [f64]) {
        self.sums::<M, f64>(p, x, v, s);
    }
    #[inline(always)]
    fn neighbour_sums_lanes<M: Math>(&self, p: &Problem, x: &[F8], v: &[F8], s: &mut [F8]) {
        self.sums::<M, F8>(p, x, v, s);
    }
    #[inline(always)]
    fn control<M: Math>(
        &self,
        p: &Problem,
        i: usize,
        s: f64,
        _: f64,
        v: f64,
        _: f64,
    ) -> (f64, f64, f64) {
        let (u, e) = self.control_in(p, i, s, v);
        (u, e, p.gains.v_r)
    }
    #[inline(always)]
    fn control_lanes<M: Math>(
        &self,
        p: &Problem,
        i: usize,
        s: F8,
        _: F8,
        v: F8,
        _: F8,
    ) -> (F8, F8) {
        self.control_in(p, i, s, v)
    }
}
