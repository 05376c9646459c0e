//! The paper's control law, eqs. (u) and (sigma), assembled from a reference velocity
//! ([`reference`]) and a switching term ([`switching`]).
//!
//! Information: an agent of the paper's law reads its own velocity `v_i` and the relative
//! positions `x_i - x_j` of its in-neighbours (its own position too, for the filtered
//! reference), never a neighbour's velocity. [`Information`] states this for every law so that
//! reports can say which measurements each law uses.

pub mod baseline;
pub mod law;
pub mod reference;
pub mod switching;

use crate::problem::Gains;

/// Which measurements a control law uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Information {
    pub own_velocity: bool,
    pub neighbour_positions: bool,
    pub neighbour_velocities: bool,
}

impl Information {
    /// The paper's law: own velocity and in-neighbours' positions.
    pub const PAPER: Information = Information {
        own_velocity: true,
        neighbour_positions: true,
        neighbour_velocities: false,
    };

    /// A short description such as `own velocity + neighbour positions`.
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if self.own_velocity {
            parts.push("own velocity");
        }
        if self.neighbour_positions {
            parts.push("neighbour positions");
        }
        if self.neighbour_velocities {
            parts.push("neighbour velocities");
        }
        parts.join(" + ")
    }
}

/// `sgn` with `sgn(0) = 0`, as in the paper's notation.
#[inline(always)]
pub fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// `sat(x) = max(-1, min(1, x))`.
#[inline(always)]
pub fn sat(x: f64) -> f64 {
    x.clamp(-1.0, 1.0)
}

/// eq. (sigma): `lambda sgn(e)` outside `(-z, z)`, `|e|^gamma sgn(e)` inside.
#[inline(always)]
pub fn sigma(e: f64, z: f64, gamma: f64, lambda: f64) -> f64 {
    sigma_in::<crate::fastmath::Exact>(e, z, gamma, lambda)
}

/// eq. (sigma) with the math of the run (`|e|^1.5` as `|e| sqrt|e|` when fast).
#[inline(always)]
pub fn sigma_in<M: crate::fastmath::Math>(e: f64, z: f64, gamma: f64, lambda: f64) -> f64 {
    let a = e.abs();
    (if a >= z {
        lambda
    } else {
        crate::fastmath::pow(a, gamma, M::FAST)
    }) * sgn(e)
}

/// eq. (u) with the switching value `s` in `[-1, 1]` in place of `sgn(e)`:
/// `u = -((u_max - alpha) sigma + lambda alpha s) / lambda`, i.e. `-(c1 sigma + c2 s) / lambda`.
///
/// Proposition 1 gives `|u| <= u_max`; evaluated in floating point the expression can exceed
/// `u_max` by an ulp at saturation (NOTES.md), so the result is clamped to `[-u_max, u_max]`.
#[inline(always)]
pub fn law(c1: f64, c2: f64, lambda: f64, sig: f64, s: f64, u_max: f64) -> f64 {
    (-(c1 * sig + c2 * s) / lambda).clamp(-u_max, u_max)
}

/// The control `u_i` and tracking error `e_i = v_i - r_i` of agent `i`, given `r_i`.
#[inline(always)]
pub fn control<S: switching::Switching, M: crate::fastmath::Math>(
    sw: &S,
    g: &Gains,
    i: usize,
    v: f64,
    r: f64,
    u_max: f64,
) -> (f64, f64) {
    let e = v - r;
    let sig = sigma_in::<M>(e, g.z[i], g.gamma[i], g.lambda[i]);
    let s = sw.value(g, i, e, sig);
    (law(g.c1[i], g.c2[i], g.lambda[i], sig, s, u_max), e)
}
