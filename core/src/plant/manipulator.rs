//! eq. (manipulator), single-link arm, written as
//! `dv_i/dt = b_i u_i - phi_i v_i - g_i sin(x_i) + tau_i`, advanced by one classical RK4 step
//! with `u`, `b` and `tau` held over the step and the plant's own terms (damping, gravity)
//! evaluated inside it; in the continuous world with `b` and `tau` evaluated at the stage
//! times, the step split at switching times and at the adversarial disturbance's sign
//! changes ([`super::world`]).

use super::Plant;
use super::world::{crossing, sign};
use crate::real::Real;
use crate::uncertainty::Signal;

#[derive(Debug, Clone, Copy)]
pub struct Manipulator<'a> {
    pub phi: &'a [f64],
    pub g: &'a [f64],
}

/// Arms of eq. (manipulator) whose `phi_i`, `g_i` differ from lane to lane of a group
/// ([`crate::sim::lanes`]):
/// for each agent `i` the values of its `width` lanes, `phi[i * width + l]` (`width` is the
/// number type's [`Real::WIDTH`]). Each lane is the step of its own arm ([`Manipulator`]),
/// bit for bit.
#[derive(Debug, Clone, Copy)]
pub struct LaneArms<'a> {
    pub phi: &'a [f64],
    pub g: &'a [f64],
    pub width: usize,
}

/// One RK4 step of `dv/dt = b u + tau - phi v - g sin x` with `u`, `b`, `tau` held: the
/// plant's own terms with the constants on the right of each product (the same bits either
/// way round: IEEE multiplication commutes); `sin` lane by lane (libm).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn held<T: Real>(x: T, v: T, u: T, b: T, tau: T, h: f64, phi: T, g: T) -> (T, T) {
    let f0 = b * u + tau;
    let acc = |x: T, v: T| f0 - v * phi - x.map(f64::sin) * g;
    let (hh, h6) = (0.5 * h, h / 6.0);
    let (k1x, k1v) = (v, acc(x, v));
    let (k2x, k2v) = (v + k1v * hh, acc(x + k1x * hh, v + k1v * hh));
    let (k3x, k3v) = (v + k2v * hh, acc(x + k2x * hh, v + k2v * hh));
    let (k4x, k4v) = (v + k3v * h, acc(x + k3x * h, v + k3v * h));
    (
        x + (k1x + k2x * 2.0 + k3x * 2.0 + k4x) * h6,
        v + (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * h6,
    )
}

impl Plant for LaneArms<'_> {
    #[inline(always)]
    fn step<T: Real>(&self, i: usize, x: T, v: T, u: T, b: T, tau: T, h: f64, _: f64) -> (T, T) {
        debug_assert_eq!(self.width, T::WIDTH);
        let w = self.width;
        let phi = T::from_lanes(|l| self.phi[i * w + l]);
        let g = T::from_lanes(|l| self.g[i * w + l]);
        held(x, v, u, b, tau, h, phi, g)
    }

    /// The continuous world runs alone, at width one: lane 0's arm.
    fn step_world(
        &self,
        i: usize,
        x: f64,
        v: f64,
        u: f64,
        b: &Signal,
        tau: &Signal,
        t: f64,
        h: f64,
    ) -> (f64, f64) {
        let k = i * self.width;
        let arm = Manipulator {
            phi: std::slice::from_ref(&self.phi[k]),
            g: std::slice::from_ref(&self.g[k]),
        };
        arm.step_world(0, x, v, u, b, tau, t, h)
    }
}

/// Sign changes of an adversarial disturbance located in one piece of a step, at most.
const MAX_CROSSINGS: usize = 8;

impl Manipulator<'_> {
    /// One RK4 step of length `len` from `(x, v)` with the input part of the acceleration
    /// `f0(stage time offset)`.
    #[inline]
    fn rk4(&self, i: usize, x: f64, v: f64, len: f64, f0: impl Fn(f64) -> f64) -> (f64, f64) {
        let (phi, g) = (self.phi[i], self.g[i]);
        let acc = |s: f64, x: f64, v: f64| f0(s) - v * phi - x.sin() * g;
        let (hh, h6) = (0.5 * len, len / 6.0);
        let (k1x, k1v) = (v, acc(0.0, x, v));
        let (k2x, k2v) = (v + k1v * hh, acc(hh, x + k1x * hh, v + k1v * hh));
        let (k3x, k3v) = (v + k2v * hh, acc(hh, x + k2x * hh, v + k2v * hh));
        let (k4x, k4v) = (v + k3v * len, acc(len, x + k3x * len, v + k3v * len));
        (
            x + (k1x + k2x * 2.0 + k3x * 2.0 + k4x) * h6,
            v + (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * h6,
        )
    }

    /// Advances over the piece `[a, a + len]`, inside which no signal switches.
    #[allow(clippy::too_many_arguments)]
    fn piece(
        &self,
        i: usize,
        mut x: f64,
        mut v: f64,
        u: f64,
        b: &Signal,
        tau: &Signal,
        mut a: f64,
        mut len: f64,
    ) -> (f64, f64) {
        // A switching signal has one level on the piece: read at its middle (a stage at the
        // piece's end would read the next level).
        let mid = a + 0.5 * len;
        let at = move |sig: &Signal, s: f64| match sig {
            Signal::Switching { .. } => sig.eval(mid, 0.0),
            _ => sig.eval(s, 0.0),
        };
        let Signal::Outward { level, centre } = *tau else {
            return self.rk4(i, x, v, len, |s| at(b, a + s) * u + at(tau, a + s));
        };
        let mut s0 = sign(v - centre);
        if s0 == 0.0 {
            let (phi, g) = (self.phi[i], self.g[i]);
            s0 = sign(at(b, a) * u - v * phi - x.sin() * g);
        }
        for _ in 0..MAX_CROSSINGS {
            let f0 = |s: f64| at(b, a + s) * u + s0 * level;
            let (xe, ve) = self.rk4(i, x, v, len, f0);
            if s0 == 0.0 || level == 0.0 || (ve - centre) * s0 >= 0.0 || !ve.is_finite() {
                return (xe, ve);
            }
            let s = crossing(len, s0, |s| self.rk4(i, x, v, s, f0).1 - centre);
            (x, v) = self.rk4(i, x, v, s, f0);
            a += s;
            len -= s;
            s0 = -s0;
            if len <= 0.0 {
                return (x, v);
            }
        }
        // More sign changes than MAX_CROSSINGS in one piece: the rest at the last sign.
        self.rk4(i, x, v, len, |s| at(b, a + s) * u + s0 * level)
    }
}

impl Plant for Manipulator<'_> {
    #[inline(always)]
    fn step<T: Real>(&self, i: usize, x: T, v: T, u: T, b: T, tau: T, h: f64, _: f64) -> (T, T) {
        held(
            x,
            v,
            u,
            b,
            tau,
            h,
            T::splat(self.phi[i]),
            T::splat(self.g[i]),
        )
    }

    fn step_world(
        &self,
        i: usize,
        x: f64,
        v: f64,
        u: f64,
        b: &Signal,
        tau: &Signal,
        t: f64,
        h: f64,
    ) -> (f64, f64) {
        let mut cuts = Vec::new();
        b.breaks(t, t + h, &mut cuts);
        tau.breaks(t, t + h, &mut cuts);
        if cuts.is_empty() {
            return self.piece(i, x, v, u, b, tau, t, h);
        }
        cuts.sort_by(f64::total_cmp);
        cuts.dedup();
        let (mut x, mut v, mut a) = (x, v, t);
        for end in cuts.into_iter().chain([t + h]) {
            if end > a {
                (x, v) = self.piece(i, x, v, u, b, tau, a, end - a);
                a = end;
            }
        }
        (x, v)
    }
}
