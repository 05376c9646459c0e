//! The paper's `sgn(e_i)`: the term the theorems are proved with.

use super::{Sign, Switching, Term};
use crate::controller::{GainsOf, sgn};
use crate::real::Real;

impl Term for Sign {
    const EXAMPLE: Self = Sign {};
    const THEOREMS: bool = true;
    type Switching = Self;
    fn switching(&self, _: f64, _: f64) -> Self {
        *self
    }
}

impl Switching for Sign {
    #[inline(always)]
    fn value<T: Real>(&self, _: &impl GainsOf<T>, _: usize, e: T, _: T) -> T {
        sgn(e)
    }
}
