//! Decimated time series of one run (t, agent, x, v, u, e, r); `store::trace` writes them as an
//! Arrow IPC file.
//!
//! Every `stride`-th control sample is kept, and with it the *envelope* of the steps it
//! stands for: the minimum and maximum of each quantity over the control samples since the
//! previous kept sample (exclusive) up to this one (inclusive). Decimation alone hides the
//! chattering of `u` and short velocity peaks between samples; the envelope keeps them.

/// The quantities recorded per agent and time, in column order.
pub const QUANTITIES: [&str; 5] = ["x", "v", "u", "e", "r"];

/// Time series at every `stride`-th control sample, long format (one row per agent and time).
#[derive(Debug, Clone, Default)]
pub struct Trace {
    /// Upper bound on the number of recorded time samples.
    pub max_samples: usize,
    pub t: Vec<f64>,
    pub agent: Vec<u32>,
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    pub u: Vec<f64>,
    pub e: Vec<f64>,
    pub r: Vec<f64>,
    /// Per row: the minimum of x, v, u, e, r over the row's window (see the module docs).
    pub lo: Vec<[f64; 5]>,
    /// Per row: the maximum of x, v, u, e, r over the row's window.
    pub hi: Vec<[f64; 5]>,
    /// The open window of each agent: (min, max) since its last kept sample.
    window: Vec<([f64; 5], [f64; 5])>,
}

const EMPTY: ([f64; 5], [f64; 5]) = ([f64::INFINITY; 5], [f64::NEG_INFINITY; 5]);

impl Trace {
    /// A trace that keeps at most `max_samples` time samples (at least 1).
    pub fn new(max_samples: usize) -> Self {
        Self {
            max_samples: max_samples.max(1),
            ..Default::default()
        }
    }

    /// Decimation stride for a run of `steps` control samples.
    pub(crate) fn stride_for(&self, steps: usize) -> usize {
        steps.div_ceil(self.max_samples).max(1)
    }

    /// Widens the open envelope window of every agent by one control sample (called at
    /// every sample, kept or not, before [`Trace::push`]).
    #[inline]
    pub(crate) fn observe(&mut self, x: &[f64], v: &[f64], u: &[f64], e: &[f64], r: &[f64]) {
        if self.window.len() < x.len() {
            self.window.resize(x.len(), EMPTY);
        }
        for (i, w) in self.window.iter_mut().enumerate().take(x.len()) {
            for (q, val) in [x[i], v[i], u[i], e[i], r[i]].into_iter().enumerate() {
                // NaN sticks: a non-finite state shows in the envelope.
                if !w.0[q].is_nan() && (val.is_nan() || val < w.0[q]) {
                    w.0[q] = val;
                }
                if !w.1[q].is_nan() && (val.is_nan() || val > w.1[q]) {
                    w.1[q] = val;
                }
            }
        }
    }

    /// Keeps one sample of one agent, with the envelope of its window (the sample itself if
    /// nothing was observed), and opens the agent's next window.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn push(&mut self, t: f64, agent: usize, x: f64, v: f64, u: f64, e: f64, r: f64) {
        self.t.push(t);
        self.agent.push(agent as u32);
        self.x.push(x);
        self.v.push(v);
        self.u.push(u);
        self.e.push(e);
        self.r.push(r);
        let here = [x, v, u, e, r];
        let (lo, hi) = match self.window.get_mut(agent) {
            Some(w) if !(w.0[0] == f64::INFINITY && w.1[0] == f64::NEG_INFINITY) => {
                std::mem::replace(w, EMPTY)
            }
            _ => (here, here),
        };
        self.lo.push(lo);
        self.hi.push(hi);
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The series of one column for one agent, as `(t, value)` pairs.
    pub fn series<'a>(
        &'a self,
        agent: usize,
        col: &'a [f64],
    ) -> impl Iterator<Item = (f64, f64)> + 'a {
        self.agent
            .iter()
            .zip(self.t.iter().zip(col))
            .filter(move |(a, _)| **a as usize == agent)
            .map(|(_, (t, y))| (*t, *y))
    }
}
