//! Fixed-time consensus with disturbance rejection of J. Liu, Q. Wang and Y. Yu, "Fixed-time
//! consensus algorithm for second-order multi-agent systems with bounded disturbances", 2016
//! 31st Youth Academic Annual Conference of Chinese Association of Automation (YAC), Wuhan,
//! doi:10.1109/YAC.2016.7804883 (`docs/laws.md`). For `dx_i/dt = v_i`, `dv_i/dt = u_i + f_i`
//! with `|f_i| <= F_i` (their eq. (1), Assumption 1), with `s_i = sum_j a_ij (x_i - x_j)` and
//! `zeta_i = sum_j a_ij (v_i - v_j)`:
//! - virtual velocity, eq. (2): `v*_i = -c1 sig(s_i)^alpha - c2 sig(s_i)^beta`;
//! - error, eq. (3): `e_i = v_i - v*_i`;
//! - control, eq. (5): `u_i = -c3 sig(e_i)^p - c4 sig(e_i)^q
//!   - (c1 alpha |s_i|^(alpha-1) + c2 beta |s_i|^(beta-1)) zeta_i - F_i sgn(e_i)`,
//!
//! with `sig(y)^a = |y|^a sgn(y)`, `alpha = 1 - 1/gamma2`, `beta = 1 + 1/gamma2`,
//! `p = 1 - 1/gamma1`, `q = 1 + 1/gamma1` (`gamma1, gamma2 > 1`, Theorem 1). The
//! `(c1 alpha |s|^(alpha-1) + ...) zeta` term is `-dv*_i/dt`: it cancels the motion of the
//! virtual velocity, so `de_i/dt = -c3 sig(e)^p - c4 sig(e)^q - F sgn(e) + f_i`, and `e`
//! reaches 0 in fixed time; then `dx/dt = v*` is a fixed-time consensus protocol. Theorem 1,
//! eq. (6), bounds the settling time (undirected connected graph of `M` agents, `lambda_2`
//! the second eigenvalue of `L`) by
//! `pi gamma1 / (2 sqrt(c3 c4 M^((1-q)/2))) + pi gamma2 / (2 lambda_2 sqrt(c1 c2 M^((1-beta)/2)))`.
//!
//! What this crate adds, each said in `docs/laws.md`:
//! - the saturation `u_i = sat_{u_max}(.)`: the source has no input bound;
//! - `|s_i|^(alpha-1) zeta_i` is singular at `s_i = 0` (`alpha < 1`); the source leaves it
//!   undefined there, and this implementation takes the term as 0 when `s_i = 0` exactly;
//! - the velocity the law steers to is `v_r` (`v*_i = v_r - ...`, `e_i = v_i - v*_i`), as
//!   every law here does; for symmetric bounds `v_r = 0`, the source's law;
//! - `F_i` defaults to the scenario's `tau_max`; the source's plant has `b_i = 1`, so with an
//!   uncertain gain `b_i(t)` the lumped disturbance `(b_i - 1) u_i + tau_i` is not bounded by
//!   `tau_max`, and the source's theorem does not cover it;
//! - the graph may be directed (the source assumes undirected): `s_i`, `zeta_i` use the
//!   in-neighbours.
//!
//! Like the other baselines its `e_i` and `r_i` are reported as `v_i - v_r` and `v_r`.

use super::{Baseline, Liu2016FixedTime};
use crate::controller::law::Law;
use crate::controller::{GainsOf, Setting, Topology, clamp_sym, sgn};
use crate::fastmath::{self, Math};
use crate::problem::Problem;
use crate::real::Real;
use crate::spec::{Information, Limits};

impl Baseline for Liu2016FixedTime {
    const INFORMATION: Information = Information::RELATIVE;
    type Law = Liu2016Law;
    /// `F` defaults to the scenario's `tau_max`.
    fn law(&self, limits: &Limits) -> Liu2016Law {
        let c = [self.c1, self.c2, self.c3, self.c4];
        Liu2016Law::new(c, self.gamma1, self.gamma2, self.f.unwrap_or(limits.tau_max))
    }
    /// `gamma1, gamma2 > 1` (Theorem 1 of the source).
    fn check(&self) -> Result<(), (&'static str, String)> {
        for (g, v) in [("gamma1", self.gamma1), ("gamma2", self.gamma2)] {
            if v <= 1.0 {
                return Err((
                    g,
                    format!("must be > 1 (exponents 1 - 1/{g} in (0, 1) and 1 + 1/{g}), got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// The law the step loop runs: the exponents derived from `gamma1`, `gamma2` and `F` resolved.
#[derive(Debug, Clone, Copy)]
pub struct Liu2016Law {
    pub c1: f64,
    pub c2: f64,
    pub c3: f64,
    pub c4: f64,
    /// `alpha = 1 - 1/gamma2`, `beta = 1 + 1/gamma2`.
    pub alpha: f64,
    pub beta: f64,
    /// `p = 1 - 1/gamma1`, `q = 1 + 1/gamma1`.
    pub p: f64,
    pub q: f64,
    /// `F_i` (the same for every agent).
    pub f: f64,
}

impl Liu2016Law {
    /// The law from the source's parameters: gains `c1..c4`, `gamma1` (exponents of `e`),
    /// `gamma2` (exponents of `s`) and `F`.
    pub fn new(c: [f64; 4], gamma1: f64, gamma2: f64, f: f64) -> Self {
        Self {
            c1: c[0],
            c2: c[1],
            c3: c[2],
            c4: c[3],
            alpha: 1.0 - 1.0 / gamma2,
            beta: 1.0 + 1.0 / gamma2,
            p: 1.0 - 1.0 / gamma1,
            q: 1.0 + 1.0 / gamma1,
            f,
        }
    }
}

/// `a^g` for `a >= 0`: `sqrt` for 0.5 and `a sqrt(a)` for 1.5 in fast mode (the exponents of
/// the source's example), libm otherwise. Not `Math::pow`, which a run with every paper
/// `gamma_i = 1.5` specialises to `a sqrt(a)` whatever the exponent.
#[inline(always)]
fn pw<M: Math, T: Real>(a: T, g: f64) -> T {
    if M::FAST && g == 0.5 {
        a.sqrt()
    } else {
        fastmath::pow(a, g, M::FAST)
    }
}

impl Law for Liu2016Law {
    /// `zeta_i = sum_j a_ij (v_i - v_j)` into the auxiliary buffer (the law has no state).
    #[inline(always)]
    fn gather_aux<M: Math, T: Real>(&self, p: &impl Setting<T>, _x: &[T], v: &[T], zeta: &mut [T]) {
        p.graph().laplacian(v, zeta);
    }
    fn init_aux(&self, _: &Problem, aux: &mut [f64]) {
        aux.fill(0.0);
    }
    #[inline(always)]
    fn control<M: Math, T: Real>(
        &self,
        p: &impl Setting<T>,
        _: usize,
        s: T,
        _: T,
        v: T,
        zeta: T,
    ) -> (T, T, T) {
        let (u_max, v_r) = (p.problem().limits.u_max, p.gains().v_r());
        let zero = T::splat(0.0);
        let a = s.abs();
        let (sa, sb) = (pw::<M, T>(a, self.alpha), pw::<M, T>(a, self.beta));
        let sg = sgn(s);
        let v_star = v_r - sa * sg * self.c1 - sb * sg * self.c2;
        let e = v - v_star;
        let ae = e.abs();
        let se = sgn(e);
        // -dv*/dt = (c1 alpha |s|^(alpha-1) + c2 beta |s|^(beta-1)) zeta, with |s|^(g-1)
        // as |s|^g / |s|; 0 at s = 0, where the source leaves it undefined.
        let slope = T::select(
            a.gt(zero),
            (sa * (self.c1 * self.alpha) + sb * (self.c2 * self.beta)) / a,
            zero,
        );
        let u = -(pw::<M, T>(ae, self.p) * se * self.c3)
            - pw::<M, T>(ae, self.q) * se * self.c4
            - slope * zeta
            - se * self.f;
        (clamp_sym(u, u_max), v - v_r, v_r)
    }
}
