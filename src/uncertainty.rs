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
