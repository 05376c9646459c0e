//! Ren's bounded consensus laws for double integrators (W. Ren, IEEE TAC 53(6), 2008; Ren &
//! Beard 2008), both scaled so that `|u_i| <= u_max`, centred on `v_r`:
//! - [`Ren2008Bounded`] (eq. 4.21, own velocity only):
//!   `u_i = -c_i [sum_j a_ij tanh(k_r (x_i - x_j)) + tanh(k_v (v_i - v_r))]`, `|.| <= d_i + 1`,
//!   so `c_i = u_max / (d_i + 1)`;
//! - [`Ren2008Relative`] (eq. 4.13, needs neighbours' velocities):
//!   `u_i = -c_i sum_j a_ij [tanh(k_r (x_i - x_j)) + tanh(k_v (v_i - v_j))]`, `|.| <= 2 d_i`,
//!   so `c_i = u_max / (2 d_i)` (an agent without in-neighbours applies 0).

use crate::controller::law::Law;
use crate::fastmath::Math;
use crate::problem::Problem;

#[derive(Debug, Clone, Copy)]
pub struct Ren2008Bounded {
    pub k_r: f64,
    pub k_v: f64,
}

/// `s_i = sum_j a_ij tanh(k_r (x_i - x_j))`.
#[inline(always)]
pub(crate) fn position_sums<M: Math>(p: &Problem, k_r: f64, x: &[f64], s: &mut [f64]) {
    let g = &p.graph;
    let (rp, cols, w) = (g.row_ptr(), g.cols(), g.weights());
    for i in 0..g.n() {
        let mut acc = 0.0;
        for q in rp[i]..rp[i + 1] {
            acc += w[q] * M::tanh(k_r * (x[i] - x[cols[q]]));
        }
        s[i] = acc;
    }
}

/// `u_i = sat(-c_i q)` with `c_i = u_max / (d_i + 1)`, for a `q` bounded by `d_i + 1` (a
/// sum of `a_ij tanh` terms plus one own `tanh` term); `e_i = v_i - v_r`, `r_i = v_r`.
#[inline(always)]
pub(crate) fn scaled_sum(p: &Problem, i: usize, q: f64, v: f64) -> (f64, f64, f64) {
    let (u_max, v_r) = (p.limits.u_max, p.gains.v_r);
    let c = u_max / (p.graph.in_degree(i) + 1.0);
    ((-c * q).clamp(-u_max, u_max), v - v_r, v_r)
}

impl Law for Ren2008Bounded {
    #[inline(always)]
    fn neighbour_sums<M: Math>(&self, p: &Problem, x: &[f64], _v: &[f64], s: &mut [f64]) {
        position_sums::<M>(p, self.k_r, x, s);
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
        let v_r = p.gains.v_r;
        scaled_sum(p, i, s + M::tanh(self.k_v * (v - v_r)), v)
    }
}

#[derive(Debug, Clone, Copy)]
pub struct Ren2008Relative {
    pub k_r: f64,
    pub k_v: f64,
}

impl Law for Ren2008Relative {
    #[inline(always)]
    fn neighbour_sums<M: Math>(&self, p: &Problem, x: &[f64], v: &[f64], s: &mut [f64]) {
        let g = &p.graph;
        let (rp, cols, w) = (g.row_ptr(), g.cols(), g.weights());
        for i in 0..g.n() {
            let mut acc = 0.0;
            for q in rp[i]..rp[i + 1] {
                let j = cols[q];
                acc +=
                    w[q] * (M::tanh(self.k_r * (x[i] - x[j])) + M::tanh(self.k_v * (v[i] - v[j])));
            }
            s[i] = acc;
        }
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
        let (u_max, v_r) = (p.limits.u_max, p.gains.v_r);
        let d = p.graph.in_degree(i);
        let u = if d > 0.0 {
            (-u_max / (2.0 * d) * s).clamp(-u_max, u_max)
        } else {
            0.0
        };
        (u, v - v_r, v_r)
    }
}
