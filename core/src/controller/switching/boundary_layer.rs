//! A boundary layer `sat(e_i / phi)` of width `phi` (beyond the paper): `e_i` settles in the
//! layer instead of at 0, so no theorem covers it as stated.

use super::{BoundaryLayer, Switching, Term};
use crate::controller::{GainsOf, sat};
use crate::real::Real;

/// The boundary layer as the loop runs it: `1 / phi` computed once per run.
#[derive(Debug, Clone, Copy)]
pub struct BoundaryLayerTerm {
    pub inv_phi: f64,
}

impl Term for BoundaryLayer {
    const EXAMPLE: Self = BoundaryLayer { phi: 0.01 };
    type Switching = BoundaryLayerTerm;
    fn switching(&self, _: f64, _: f64) -> BoundaryLayerTerm {
        BoundaryLayerTerm {
            inv_phi: 1.0 / self.phi,
        }
    }
    fn given_width(&self) -> Option<f64> {
        Some(self.phi)
    }
}

impl Switching for BoundaryLayerTerm {
    #[inline(always)]
    fn value<T: Real>(&self, _: &impl GainsOf<T>, _: usize, e: T, _: T) -> T {
        sat(e * self.inv_phi)
    }
}
