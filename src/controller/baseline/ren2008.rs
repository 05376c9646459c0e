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
use crate::real::Real;

#[derive(Debug, Clone, Copy)]
pub struct Ren2008Bounded {
    pub k_r: f64,
    pub k_v: f64,
}

/// `s_i = sum_j a_ij tanh(k_r (x_i - x_j))`.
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

/// `(u_i, e_i, r_i)` with `u_i = sat(-c_i q)`, `c_i = u_max / (d_i + 1)`, for a `q` bounded by
/// `d_i + 1` (a sum of `a_ij tanh` terms plus one own `tanh` term); `e_i = v_i - v_r`,
/// `r_i = v_r`.
#[inline(always)]
pub(crate) fn scaled_sum<T: Real>(p: &Problem, i: usize, q: T, v: T) -> (T, T, T) {
    let (u_max, v_r) = (p.limits.u_max, p.gains.v_r);
    let c = u_max / (p.graph.in_degree(i) + 1.0);
    (clamp_sym(q * -c, u_max), v - v_r, T::splat(v_r))
}

impl Law for Ren2008Bounded {
    #[inline(always)]
    fn neighbour_sums<M: Math, T: Real>(&self, p: &Problem, x: &[T], _v: &[T], s: &mut [T]) {
        position_sums::<M, T>(p, self.k_r, x, s);
    }
    #[inline(always)]
    fn control<M: Math, T: Real>(
        &self,
        p: &Problem,
        i: usize,
        s: T,
        _: T,
        v: T,
        _: T,
    ) -> (T, T, T) {
        scaled_sum(p, i, s + M::tanh((v - p.gains.v_r) * self.k_v), v)
    }
}

#[derive(Debug, Clone, Copy)]
pub struct Ren2008Relative {
    pub k_r: f64,
    pub k_v: f64,
}

impl Law for Ren2008Relative {
    /// `s_i = sum_j a_ij [tanh(k_r (x_i - x_j)) + tanh(k_v (v_i - v_j))]`.
    #[inline(always)]
    fn neighbour_sums<M: Math, T: Real>(&self, p: &Problem, x: &[T], v: &[T], s: &mut [T]) {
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
    fn control<M: Math, T: Real>(
        &self,
        p: &Problem,
        i: usize,
        s: T,
        _: T,
        v: T,
        _: T,
    ) -> (T, T, T) {
        let (u_max, v_r) = (p.limits.u_max, p.gains.v_r);
        let d = p.graph.in_degree(i);
        let u = if d > 0.0 {
            clamp_sym(s * (-u_max / (2.0 * d)), u_max)
        } else {
            T::splat(0.0)
        };
        (u, v - v_r, T::splat(v_r))
    }
}
