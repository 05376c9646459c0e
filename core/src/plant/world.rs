//! The continuous world: between two samples the controller holds `u`, but the plant sees
//! the uncertainty as it is, `b_i(s)` and `tau_i(s)` for every `s` in the step, not their
//! values at the sample (`docs/effects.md`, The world between samples).
//!
//! - On the double integrator the step is exact: `v += u B1 + T1`, `x += h v + u B2 + T2`
//!   with the moments `B1 = int b`, `B2 = int (h - s) b` of each signal over the step
//!   ([`Signal::moments`]: closed form for constants and sines, piece by piece for switching
//!   levels).
//! - The adversarial disturbance `L sgn(v - c)` follows the continuous velocity: its sign is
//!   held until `v` crosses `c` inside the step, and the crossing is located (exactly for a
//!   constant `b`, by bisection on the exact velocity otherwise). It cannot cross back in the
//!   same step on the double integrator: crossing downwards needs `u b < -L`, after which
//!   `v` keeps falling at `u b - L < 0` (`b > 0`), and the same upwards. A crossing is found
//!   when the velocity under the sample's sign ends on the other side of `c`.
//! - On the manipulator the classical RK4 step evaluates `b` and `tau` at its stage times,
//!   the step is split at every switching time inside it (RK4 is not accurate across a jump),
//!   and an adversarial disturbance's sign is held on each piece until the RK4 velocity
//!   crosses `c`, that crossing located by bisection on the piece's length and the rest of
//!   the piece integrated with the other sign.
//!
//! At a sample where `v = c` exactly the sign is that of the rest of the acceleration (the
//! direction the velocity leaves in), 0 if that is 0 too.

use crate::uncertainty::Signal;

/// `-1`, `0` or `1`.
#[inline]
pub(crate) fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The root in `(0, len)` of `f`, given `f(0)` has sign `s0 != 0` and `f(len)` the other
/// sign: bisection to the last representable midpoint.
pub(crate) fn crossing(len: f64, s0: f64, f: impl Fn(f64) -> f64) -> f64 {
    let (mut lo, mut hi) = (0.0, len);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if f(mid) * s0 > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The moments `(int tau, int (h - s) tau)` over `[t, t + h]` of the adversarial
/// `tau = level sgn(v(s) - centre)` on the double integrator, from `g0 = v(t) - centre`, with
/// `u` held and `b` as it is in the step.
pub(crate) fn outward_moments(
    g0: f64,
    u: f64,
    b: &Signal,
    level: f64,
    t: f64,
    h: f64,
) -> (f64, f64) {
    let s0 = if g0 != 0.0 {
        sign(g0)
    } else {
        sign(u * b.eval(t, 0.0))
    };
    let held = (s0 * level * h, s0 * level * 0.5 * h * h);
    if s0 == 0.0 || level == 0.0 || g0.is_nan() {
        return held;
    }
    let (b1, _) = b.moments(t, h, 0.0);
    let end = g0 + u * b1 + s0 * level * h;
    if end * s0 >= 0.0 {
        return held;
    }
    let s = match *b {
        // g0 + (u b + s0 L) s = 0.
        Signal::Constant(c) => (-g0 / (u * c + s0 * level)).clamp(0.0, h),
        _ => crossing(h, s0, |s| g0 + u * b.moments(t, s, 0.0).0 + s0 * level * s),
    };
    let rest = h - s;
    (
        s0 * level * (s - rest),
        s0 * level * (0.5 * h * h - rest * rest),
    )
}
