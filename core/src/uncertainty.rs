//! Concrete realisations of the unknown input gain `b_i(t)` and disturbance `tau_i(t)` of
//! eq. (agent), compiled from [`Realisation`](crate::scenario::Realisation) once per run.

/// A deterministic signal, evaluated at the controller's samples `t_k`.
#[derive(Debug, Clone, PartialEq)]
pub enum Signal {
    Constant(f64),
    /// `offset + sum amplitude sin(frequency t + phase)`, terms as `(amplitude, frequency, phase)`.
    Sines {
        offset: f64,
        terms: Vec<(f64, f64, f64)>,
    },
    /// `levels[0]` before `times[0]`, `levels[k]` on `[times[k-1], times[k])`.
    Switching {
        times: Vec<f64>,
        levels: Vec<f64>,
    },
    /// `level * sgn(v - centre)`: the adversarial disturbance `tau_max sgn(v_i - v_r)`.
    Outward {
        level: f64,
        centre: f64,
    },
}

impl Signal {
    /// Value at time `t` for an agent whose velocity is `v` (only `Outward` reads `v`).
    #[inline]
    pub fn eval(&self, t: f64, v: f64) -> f64 {
        match self {
            Signal::Constant(c) => *c,
            Signal::Sines { offset, terms } => {
                let mut s = *offset;
                for &(a, w, p) in terms {
                    s += a * (w * t + p).sin();
                }
                s
            }
            Signal::Switching { times, levels } => levels[times.partition_point(|&s| s <= t)],
            Signal::Outward { level, centre } => {
                let d = v - centre;
                if d > 0.0 {
                    *level
                } else if d < 0.0 {
                    -*level
                } else {
                    0.0
                }
            }
        }
    }

    /// The range `[lo, hi]` the signal can take over all `t >= 0` (for sines: the offset plus
    /// or minus the sum of amplitudes, which the signal approaches when the frequencies are
    /// incommensurate and reaches exactly with one term).
    pub fn range(&self) -> (f64, f64) {
        match self {
            Signal::Constant(c) => (*c, *c),
            Signal::Sines { offset, terms } => {
                let a: f64 = terms.iter().map(|t| t.0.abs()).sum();
                (offset - a, offset + a)
            }
            Signal::Switching { levels, .. } => levels
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &l| {
                    (lo.min(l), hi.max(l))
                }),
            Signal::Outward { level, .. } => (-level.abs(), level.abs()),
        }
    }

    /// Short name of the realisation kind (a column of Monte-Carlo rows).
    pub fn kind(&self) -> &'static str {
        match self {
            Signal::Constant(_) => "constant",
            Signal::Sines { .. } => "sines",
            Signal::Switching { .. } => "switching",
            Signal::Outward { .. } => "adversarial",
        }
    }
}

/// `(sin(x) / x, 2 sin^2(x/2) / x, 2 sin^2(x/2) / x^2, (x - sin x) / x^2)`: the four
/// integrals of a sinusoid over a step `s` with `x = w s`, divided by `s` or `s^2`, written so
/// that none cancels (the last by its series below `|x| = 0.05`, error below `1e-19`).
fn sine_kernels(x: f64) -> (f64, f64, f64, f64) {
    if x == 0.0 {
        return (1.0, 0.0, 0.5, 0.0);
    }
    let half = (0.5 * x).sin();
    let c1 = 2.0 * half * half;
    let last = if x.abs() < 0.05 {
        let x2 = x * x;
        x * (1.0 / 6.0 - x2 * (1.0 / 120.0 - x2 * (1.0 / 5040.0 - x2 / 362_880.0)))
    } else {
        (x - x.sin()) / (x * x)
    };
    (x.sin() / x, c1 / x, c1 / (x * x), last)
}

impl Signal {
    /// The two moments of the signal over `[t, t + s]` that advance a double integrator
    /// exactly: `(int_0^s f(t + r) dr, int_0^s (s - r) f(t + r) dr)` (for a constant `c`:
    /// `(c s, c s^2 / 2)`). Sums of sines in closed form, switching signals piece by piece.
    /// An adversarial signal depends on the velocity, not on time: its moments are those of
    /// its value at `v`, held (the plants locate its sign changes themselves).
    pub fn moments(&self, t: f64, s: f64, v: f64) -> (f64, f64) {
        let ss = 0.5 * s * s;
        match self {
            Signal::Constant(c) => (c * s, c * ss),
            Signal::Sines { offset, terms } => {
                let (mut m1, mut m2) = (offset * s, offset * ss);
                for &(a, w, p) in terms {
                    let th = w * t + p;
                    let (st, ct) = (th.sin(), th.cos());
                    let (k1, k2, k3, k4) = sine_kernels(w * s);
                    m1 += a * s * (st * k1 + ct * k2);
                    m2 += a * s * s * (st * k3 + ct * k4);
                }
                (m1, m2)
            }
            Signal::Switching { times, levels } => {
                // Pieces of [t, t + s] between the switching times, each at its level.
                let (mut m1, mut m2) = (0.0, 0.0);
                let mut at = times.partition_point(|&r| r <= t);
                let mut a = 0.0;
                while a < s {
                    let end = times.get(at).map_or(s, |&r| (r - t).min(s)).max(a);
                    let level = levels[at];
                    m1 += level * (end - a);
                    m2 += level * 0.5 * ((s - a) * (s - a) - (s - end) * (s - end));
                    a = end;
                    at += 1;
                }
                (m1, m2)
            }
            Signal::Outward { .. } => {
                let c = self.eval(t, v);
                (c * s, c * ss)
            }
        }
    }

    /// Appends the signal's switching times strictly inside `(t0, t1)` to `out`.
    pub fn breaks(&self, t0: f64, t1: f64, out: &mut Vec<f64>) {
        if let Signal::Switching { times, .. } = self {
            let from = times.partition_point(|&r| r <= t0);
            out.extend(times[from..].iter().take_while(|&&r| r < t1));
        }
    }
}
