//! The switching term of eq. (u): the paper's `sgn(e_i)` and two remedies for its sampled-data
//! chattering (`docs/theory.md`). Each returns a value in `[-1, 1]`, so `|u_i| <= u_max` still holds.

use super::{GainsOf, sat, sgn};
use crate::real::Real;

/// A switching term, chosen once per run (static dispatch in the step loop).
pub trait Switching: Copy + Send + Sync {
    /// The value replacing `sgn(e_i)` for agent `i`, given `e_i` and `sigma(e_i)`.
    fn value<T: Real>(&self, g: &impl GainsOf<T>, i: usize, e: T, sigma: T) -> T;
}

/// The paper's `sgn(e_i)`.
#[derive(Debug, Clone, Copy)]
pub struct Sign;

impl Switching for Sign {
    #[inline(always)]
    fn value<T: Real>(&self, _: &impl GainsOf<T>, _: usize, e: T, _: T) -> T {
        sgn(e)
    }
}

/// Boundary layer `sat(e_i / phi)` of width `phi` (beyond the paper).
#[derive(Debug, Clone, Copy)]
pub struct BoundaryLayer {
    pub inv_phi: f64,
}

impl Switching for BoundaryLayer {
    #[inline(always)]
    fn value<T: Real>(&self, _: &impl GainsOf<T>, _: usize, e: T, _: T) -> T {
        sat(e * self.inv_phi)
    }
}

/// Implicit (consistent) discretisation of `sgn` (Acary & Brogliato 2010, `docs/theory.md`) with the
/// nominal gain `b_min`: the controller predicts the next error without the switching term,
/// `w = e - h b_min (u_max - alpha_i) sigma(e) / lambda_i` (the unknown `tau` and `dr/dt` are
/// left out), and picks `s = sat(w / (h b_min alpha_i))`, the value in `[-1, 1]` that brings
/// the predicted error to 0 in one step when one step can. A boundary layer of width
/// `phi_i = h b_min alpha_i` up to the prediction.
#[derive(Debug, Clone, Copy)]
pub struct Implicit {
    /// `h b_min`
    pub hb: f64,
}

impl Switching for Implicit {
    #[inline(always)]
    fn value<T: Real>(&self, g: &impl GainsOf<T>, i: usize, e: T, sigma: T) -> T {
        // `c1 hb` is `hb c1` (a product is the same either way round).
        let w = e - sigma * (g.c1(i) * self.hb) / g.lambda(i);
        sat(w / (g.alpha(i) * self.hb))
    }
}
