//! Vectorisable replacements for the math-library calls of the step loop, and the setting
//! that chooses between them and libm ([`MathMode`]).
//!
//! - [`tanh`]: Cephes' algorithm (S. Moshier): a rational approximation for `|x| < 0.625`,
//!   `1 - 2 / (exp(2|x|) + 1)` beyond, with a branch-free `exp` (Cody–Waite reduction, Padé
//!   form of Cephes `exp`) and the exponent built from bits. No call, no table, no branch the
//!   compiler cannot turn into a select, so loops over agents vectorise. Maximum error against
//!   glibc over the whole range: see `tests/fastmath.rs` (measured, stated in the README).
//! - `|e|^1.5` as `|e| sqrt(|e|)` and `|e|^2` as `e e` (correctly rounded `sqrt`).
//! - Sinusoidal uncertainty by the exact angle-addition recurrence
//!   `sin(w t_{k+1} + p) = sin(w t_k + p) cos(w h) + cos(w t_k + p) sin(w h)`, re-anchored on
//!   libm every [`REANCHOR`] steps so that rounding cannot accumulate.

use serde::{Deserialize, Serialize};

/// Which implementation of tanh, pow and the sinusoidal uncertainties the step loop uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MathMode {
    /// The vectorisable functions of this module (default).
    #[default]
    Fast,
    /// libm (`f64::tanh`, `f64::powf`, `f64::sin`) at every call.
    Exact,
}

impl MathMode {
    pub fn is_fast(&self) -> bool {
        matches!(self, MathMode::Fast)
    }
}

/// Steps between exact re-evaluations of the sine recurrence.
pub const REANCHOR: usize = 256;

const LOG2E: f64 = std::f64::consts::LOG2_E;
// Cody–Waite split of ln 2 (Cephes).
const C1: f64 = 6.93145751953125e-1;
const C2: f64 = 1.42860682030941723212e-6;
const EP: [f64; 3] = [
    1.26177193074810590878e-4,
    3.02994407707441961300e-2,
    9.99999999999999999910e-1,
];
const EQ: [f64; 4] = [
    3.00198505138664455042e-6,
    2.52448340349684104192e-3,
    2.27265548208155028766e-1,
    2.00000000000000000009e0,
];

/// `exp(x)` for `x` in `[0, 40]` (the range `tanh` needs), branch-free.
#[inline(always)]
fn exp_small(x: f64) -> f64 {
    // n = round(x log2 e) by the 1.5 * 2^52 trick (no call to floor, vectorises): the low
    // bits of `big` hold n as an integer.
    const MAGIC: f64 = 6755399441055744.0;
    let big = x * LOG2E + MAGIC;
    let n = big - MAGIC;
    let r = x - n * C1 - n * C2;
    let rr = r * r;
    let p = r * ((EP[0] * rr + EP[1]) * rr + EP[2]);
    let q = ((EQ[0] * rr + EQ[1]) * rr + EQ[2]) * rr + EQ[3];
    let e = 1.0 + 2.0 * p / (q - p);
    // 2^n from the exponent bits; n is in [0, 58] here.
    e * f64::from_bits(((big.to_bits() & 0xffff_ffff) + 1023) << 52)
}

const TP: [f64; 3] = [
    -9.64399179425052238628e-1,
    -9.92877231001918586564e1,
    -1.61468768441708447952e3,
];
const TQ: [f64; 3] = [
    1.12811678491632931402e2,
    2.23548839060100448583e3,
    4.84406305325125486048e3,
];

/// `tanh(x)`, branch-free (Cephes). Returns NaN for NaN.
#[inline(always)]
pub fn tanh(x: f64) -> f64 {
    let a = x.abs();
    // |x| < 0.625: x + x^3 P(x^2) / Q(x^2).
    let s = x * x;
    let p = (TP[0] * s + TP[1]) * s + TP[2];
    let q = ((s + TQ[0]) * s + TQ[1]) * s + TQ[2];
    let small = x + x * s * (p / q);
    // |x| >= 0.625: 1 - 2 / (exp(2|x|) + 1), the argument clamped where tanh = 1 in f64.
    // (`if` rather than `min`, which would turn NaN into 40).
    let y = 2.0 * a;
    let e = exp_small(if y > 40.0 { 40.0 } else { y });
    let big = (1.0 - 2.0 / (e + 1.0)).copysign(x);
    if a < 0.625 { small } else { big }
}

/// `a^gamma` for `a >= 0` in the given mode (`gamma = 1.5` and `2` specialised when fast).
#[inline(always)]
pub fn pow(a: f64, gamma: f64, mode_fast: bool) -> f64 {
    if mode_fast && gamma == 1.5 {
        a * a.sqrt()
    } else if mode_fast && gamma == 2.0 {
        a * a
    } else {
        a.powf(gamma)
    }
}

/// The math of one run, chosen once per run (static dispatch in the step loop).
pub trait Math: Copy + Send + Sync {
    const FAST: bool;
    fn tanh(x: f64) -> f64;
}

/// [`MathMode::Fast`].
#[derive(Debug, Clone, Copy)]
pub struct Fast;
/// [`MathMode::Exact`].
#[derive(Debug, Clone, Copy)]
pub struct Exact;

impl Math for Fast {
    const FAST: bool = true;
    #[inline(always)]
    fn tanh(x: f64) -> f64 {
        tanh(x)
    }
}

impl Math for Exact {
    const FAST: bool = false;
    #[inline(always)]
    fn tanh(x: f64) -> f64 {
        x.tanh()
    }
}

/// `ln cosh(y)` as `|y| - ln 2 + ln(1 + e^{-2|y|})`, branch-free: `e^{-2|y|}` from the
/// `exp` above, `ln(1 + z) = 2 atanh(z / (2 + z))` by its series (`z <= 1`, so the argument is
/// at most 1/3 and 19 terms reach double precision). Absolute error a few 1e-16: the value
/// is summed into the Lyapunov function, where only absolute error matters.
#[inline(always)]
pub fn ln_cosh(y: f64) -> f64 {
    let a = y.abs();
    let t = 2.0 * a;
    let z = 1.0 / exp_small(if t > 40.0 { 40.0 } else { t });
    let w = z / (2.0 + z);
    let w2 = w * w;
    let mut s = 1.0 / 37.0;
    for k in (0..18).rev() {
        s = s * w2 + 1.0 / (2 * k + 1) as f64;
    }
    a - std::f64::consts::LN_2 + 2.0 * w * s
}
