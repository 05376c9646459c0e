//! The number type of the control law's arithmetic: `f64` for one run, [`F8`] for eight runs
//! stepped in lockstep ([`crate::sim::lanes`]). The law, the fast math and the plant are
//! written once, generic over [`Real`]; an `F8` operation is the `f64` operation applied to each
//! lane, so a lane computes bit-for-bit what the scalar loop computes, and the compiler turns
//! each `F8` operation into SIMD instructions.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// `f64` or eight of them, with the operations the law needs. Arithmetic with a plain `f64`
/// applies it to every lane.
pub trait Real:
    Copy
    + std::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// A lane-wise `bool`.
    type Mask: LaneMask;
    /// The number of lanes: 1 for `f64`, [`LANES`] for [`F8`].
    const WIDTH: usize;
    /// An `X` per lane, `[X; WIDTH]` (the step loop's per-lane accumulators: indices, the
    /// disagreement and Lyapunov records).
    type Lanes<X: Copy + std::fmt::Debug>: Copy
        + std::fmt::Debug
        + std::ops::Index<usize, Output = X>
        + std::ops::IndexMut<usize>;
    /// `x` in every lane.
    fn per_lane<X: Copy + std::fmt::Debug>(x: X) -> Self::Lanes<X>;
    fn splat(x: f64) -> Self;
    /// Lane `l` (`l < WIDTH`). By reference: a value indexed by a loop counter would be
    /// copied to the stack first, which keeps the compiler from vectorising the lane loop.
    fn lane(&self, l: usize) -> f64;
    /// Sets lane `l` (`l < WIDTH`) to `x`.
    fn set_lane(&mut self, l: usize, x: f64);
    /// The value whose lane `l` is `f(l)`.
    fn from_lanes(f: impl FnMut(usize) -> f64) -> Self;
    fn abs(self) -> Self;
    fn sqrt(self) -> Self;
    /// `f64::min` lane by lane (a NaN lane takes the other operand).
    fn min(self, o: Self) -> Self;
    /// `f64::max` lane by lane (a NaN lane takes the other operand).
    fn max(self, o: Self) -> Self;
    fn copysign(self, sign: Self) -> Self;
    fn lt(self, o: Self) -> Self::Mask;
    fn gt(self, o: Self) -> Self::Mask;
    fn ge(self, o: Self) -> Self::Mask;
    /// `if m { a } else { b }` lane by lane.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Whether every lane of `m` is set, for code that may skip work no lane needs: always
    /// `false` for `f64`, whose loops vectorise across agents and must stay branch-free; a
    /// caller must give the same bits on either side of the test.
    fn all_lanes(m: Self::Mask) -> bool;
    /// `f` on every lane (the libm calls of exact math).
    fn map(self, f: impl Fn(f64) -> f64) -> Self;
    /// `2^n` where `x = n + 1.5 * 2^52` holds the integer `n` in `[0, 1023)` in its low bits.
    fn exp2_of_magic(self) -> Self;
}

/// A lane-wise `bool` ([`Real::Mask`]): `bool` for `f64`, [`M8`] for [`F8`].
pub trait LaneMask: Copy + std::fmt::Debug {
    fn splat(b: bool) -> Self;
    /// Lane `l`.
    fn get(&self, l: usize) -> bool;
    /// Sets lane `l` to `b`.
    fn set(&mut self, l: usize, b: bool);
    /// Lane-wise `or`.
    fn or(self, o: Self) -> Self;
}

impl LaneMask for bool {
    #[inline(always)]
    fn splat(b: bool) -> Self {
        b
    }
    #[inline(always)]
    fn get(&self, _: usize) -> bool {
        *self
    }
    #[inline(always)]
    fn set(&mut self, _: usize, b: bool) {
        *self = b;
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        self | o
    }
}

impl LaneMask for M8 {
    #[inline(always)]
    fn splat(b: bool) -> Self {
        M8::splat(b)
    }
    #[inline(always)]
    fn get(&self, l: usize) -> bool {
        M8::get(self, l)
    }
    #[inline(always)]
    fn set(&mut self, l: usize, b: bool) {
        M8::set(self, l, b)
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        M8(std::array::from_fn(|l| self.0[l] | o.0[l]))
    }
}

impl Real for f64 {
    type Mask = bool;
    const WIDTH: usize = 1;
    type Lanes<X: Copy + std::fmt::Debug> = [X; 1];
    #[inline(always)]
    fn per_lane<X: Copy + std::fmt::Debug>(x: X) -> [X; 1] {
        [x]
    }
    #[inline(always)]
    fn lane(&self, _: usize) -> f64 {
        *self
    }
    #[inline(always)]
    fn set_lane(&mut self, _: usize, x: f64) {
        *self = x;
    }
    #[inline(always)]
    fn from_lanes(mut f: impl FnMut(usize) -> f64) -> Self {
        f(0)
    }
    #[inline(always)]
    fn all_lanes(_: bool) -> bool {
        false
    }
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        f64::min(self, o)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        f64::max(self, o)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        f64::copysign(self, sign)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn ge(self, o: Self) -> bool {
        self >= o
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        f(self)
    }
    #[inline(always)]
    fn exp2_of_magic(self) -> Self {
        f64::from_bits(((self.to_bits() & 0xffff_ffff) + 1023) << 52)
    }
}

/// Lanes per [`F8`].
pub const LANES: usize = 8;

/// Eight `f64` lanes (one AVX-512 register, two AVX2 registers).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C, align(64))]
pub struct F8(pub [f64; LANES]);

impl F8 {
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let mut r = self;
        for l in 0..LANES {
            r.0[l] = f(self.0[l], o.0[l]);
        }
        r
    }
    #[inline(always)]
    fn test(self, o: Self, f: impl Fn(f64, f64) -> bool) -> M8 {
        let mut r = M8([0; LANES]);
        for l in 0..LANES {
            r.0[l] = (f(self.0[l], o.0[l]) as u64).wrapping_neg();
        }
        r
    }
}

/// A lane-wise `bool` of [`F8`], as a SIMD comparison leaves it: every bit of a lane set where
/// it holds, none where not. [`Real::select`] on it is a bitwise blend, which the compiler
/// keeps in vector registers (a `[bool; 8]` would be unpacked lane by lane).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C, align(64))]
pub struct M8(pub [u64; LANES]);

impl Default for M8 {
    fn default() -> Self {
        M8::splat(false)
    }
}

impl M8 {
    /// `b` in every lane.
    #[inline(always)]
    pub const fn splat(b: bool) -> M8 {
        M8([(b as u64).wrapping_neg(); LANES])
    }
    /// Lane `l`.
    #[inline(always)]
    pub fn get(&self, l: usize) -> bool {
        self.0[l] != 0
    }
    /// Sets lane `l` to `b`.
    #[inline(always)]
    pub fn set(&mut self, l: usize, b: bool) {
        self.0[l] = (b as u64).wrapping_neg();
    }
}

macro_rules! lane_ops {
    ($($tr:ident $f:ident $op:tt),*) => {$(
        impl $tr for F8 {
            type Output = F8;
            #[inline(always)]
            fn $f(self, o: F8) -> F8 {
                self.zip(o, |a, b| a $op b)
            }
        }
        impl $tr<f64> for F8 {
            type Output = F8;
            #[inline(always)]
            fn $f(self, o: f64) -> F8 {
                self.zip(F8::splat(o), |a, b| a $op b)
            }
        }
    )*};
}
lane_ops!(Add add +, Sub sub -, Mul mul *, Div div /);

impl Neg for F8 {
    type Output = F8;
    #[inline(always)]
    fn neg(self) -> F8 {
        self.map(|a| -a)
    }
}

impl Real for F8 {
    type Mask = M8;
    const WIDTH: usize = LANES;
    type Lanes<X: Copy + std::fmt::Debug> = [X; LANES];
    #[inline(always)]
    fn per_lane<X: Copy + std::fmt::Debug>(x: X) -> [X; LANES] {
        [x; LANES]
    }
    #[inline(always)]
    fn lane(&self, l: usize) -> f64 {
        self.0[l]
    }
    #[inline(always)]
    fn set_lane(&mut self, l: usize, x: f64) {
        self.0[l] = x;
    }
    #[inline(always)]
    fn from_lanes(f: impl FnMut(usize) -> f64) -> Self {
        F8(std::array::from_fn(f))
    }
    #[inline(always)]
    fn all_lanes(m: M8) -> bool {
        m.0.iter().fold(!0u64, |a, &b| a & b) != 0
    }
    #[inline(always)]
    fn splat(x: f64) -> Self {
        F8([x; LANES])
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(f64::abs)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        self.zip(o, f64::min)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        self.zip(o, f64::max)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        self.zip(sign, f64::copysign)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self::Mask {
        self.test(o, |a, b| a < b)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Self::Mask {
        self.test(o, |a, b| a > b)
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Self::Mask {
        self.test(o, |a, b| a >= b)
    }
    #[inline(always)]
    fn select(m: Self::Mask, a: Self, b: Self) -> Self {
        let mut r = b;
        for l in 0..LANES {
            let (a, b, m) = (a.0[l].to_bits(), b.0[l].to_bits(), m.0[l]);
            r.0[l] = f64::from_bits((a & m) | (b & !m));
        }
        r
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let mut r = self;
        for l in 0..LANES {
            r.0[l] = f(self.0[l]);
        }
        r
    }
    #[inline(always)]
    fn exp2_of_magic(self) -> Self {
        self.map(<f64 as Real>::exp2_of_magic)
    }
}
