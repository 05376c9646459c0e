//! Implicit (consistent) discretisation of `sgn` (Acary & Brogliato 2010, `docs/theory.md`)
//! with the nominal gain `b_min`: the controller predicts the next error without the
//! switching term, `w = e - h b_min (u_max - alpha_i) sigma(e) / lambda_i` (the unknown `tau`
//! and `dr/dt` are left out), and picks `s = sat(w / (h b_min alpha_i))`, the value in
//! `[-1, 1]` that brings the predicted error to 0 in one step when one step can. A boundary
//! layer of width `phi_i = h b_min alpha_i` up to the prediction (beyond the paper).

use super::{Implicit, Switching, Term};
use crate::controller::{GainsOf, sat};
use crate::real::Real;

/// The implicit term as the loop runs it.
#[derive(Debug, Clone, Copy)]
pub struct ImplicitTerm {
    /// `h b_min`
    pub hb: f64,
}

impl Term for Implicit {
    const EXAMPLE: Self = Implicit {};
    type Switching = ImplicitTerm;
    fn switching(&self, h: f64, b_min: f64) -> ImplicitTerm {
        ImplicitTerm { hb: h * b_min }
    }
    /// `h b_min max_i alpha_i`: the largest error one predicted step can cancel.
    fn layer_width(&self, h: f64, b_min: f64, alpha: &[f64]) -> Option<f64> {
        Some(h * b_min * alpha.iter().cloned().fold(0.0, f64::max))
    }
}

impl Switching for ImplicitTerm {
    #[inline(always)]
    fn value<T: Real>(&self, g: &impl GainsOf<T>, i: usize, e: T, sigma: T) -> T {
        // `c1 hb` is `hb c1` (a product is the same either way round).
        let w = e - sigma * (g.c1(i) * self.hb) / g.lambda(i);
        sat(w / (g.alpha(i) * self.hb))
    }
}
