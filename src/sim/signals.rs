//! The uncertainty of every agent evaluated at the samples, laid out for the step loop:
//! constants once per run, sinusoids as a flat list of terms, switching signals with a cursor
//! (the level [`Signal::eval`] picks, found by walking forward as `t` grows instead of a
//! binary search at every sample), adversarial signals without branches.
//!
//! Exact mode evaluates `offset + sum a sin(w t_k + p)` with libm at every sample, exactly as
//! [`Signal::eval`]. Fast mode advances each term by the angle-addition recurrence
//! `(s, c) <- (s cos(w h) + c sin(w h), c cos(w h) - s sin(w h))` and re-anchors it on libm
//! every [`REANCHOR`] steps (rounding grows by about one ulp per step in between).

use crate::fastmath::REANCHOR;
use crate::uncertainty::Signal;

/// What the recurrence reads and writes at every step (the frequency and phase, read only when
/// re-anchoring, are kept apart in `anchor` so that large runs keep less in cache).
#[derive(Debug, Clone, Copy)]
struct Term {
    agent: u32,
    amp: f64,
    s: f64,
    c: f64,
}

/// One of `b` or `tau` for every agent.
#[derive(Debug, Clone, Default)]
pub struct Bank {
    /// Constant part of every agent (a constant's value, a sum of sines' offset).
    base: Vec<f64>,
    terms: Vec<Term>,
    /// `(w, phase)` per term.
    anchor: Vec<(f64, f64)>,
    /// `(cos(w h), sin(w h))` per term.
    rot: Vec<(f64, f64)>,
    /// Switching signals with their cursors.
    switches: Vec<Switch>,
    /// Adversarial signals `(agent, level, centre)`: `level sgn(v - centre)`, as
    /// [`Signal::eval`] (0 where `v - centre` is 0 or NaN), without branches.
    outward: Vec<(u32, f64, f64)>,
    /// Agents evaluated through `Signal::eval` at every sample.
    dynamic: Vec<usize>,
}

/// A switching signal `levels[#{s in times : s <= t}]` (sorted times, no NaN) with its cursor:
/// `at` switching times are `<= t` at the last sample, the next one is `next` (infinite after
/// the last), and the level is `levels[at]`. Samples come in increasing `t`, so the cursor
/// only moves forward: the same level as `Signal::eval`'s `partition_point`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Switch {
    pub agent: u32,
    pub at: u32,
    pub next: f64,
    pub level: f64,
}

impl Switch {
    /// A cursor before the first sample, or `None` if `signal` is not a switching signal the
    /// cursor reproduces (unsorted or NaN times, too few levels: left to `Signal::eval`).
    pub(crate) fn new(agent: usize, signal: &Signal) -> Option<Switch> {
        let Signal::Switching { times, levels } = signal else {
            return None;
        };
        let ok = times.windows(2).all(|w| w[0] <= w[1])
            && times.iter().all(|s| !s.is_nan())
            && levels.len() > times.len()
            && times.len() < u32::MAX as usize;
        ok.then(|| Switch {
            agent: agent as u32,
            at: 0,
            next: times.first().copied().unwrap_or(f64::INFINITY),
            level: levels[0],
        })
    }

    /// The level at time `t` (not earlier than the last call's).
    #[inline(always)]
    pub(crate) fn at_time(&mut self, signal: &Signal, t: f64) -> f64 {
        if self.next <= t {
            self.advance(signal, t);
        }
        self.level
    }

    #[cold]
    fn advance(&mut self, signal: &Signal, t: f64) {
        if let Signal::Switching { times, levels } = signal {
            let mut at = self.at as usize;
            while at < times.len() && times[at] <= t {
                at += 1;
            }
            self.at = at as u32;
            self.next = times.get(at).copied().unwrap_or(f64::INFINITY);
            self.level = levels[at];
        }
    }
}

impl Bank {
    /// Compiles the signals of a run (reusing the buffers).
    pub fn load(&mut self, signals: &[Signal], h: f64) {
        self.base.clear();
        self.terms.clear();
        self.anchor.clear();
        self.rot.clear();
        self.switches.clear();
        self.outward.clear();
        self.dynamic.clear();
        for (i, s) in signals.iter().enumerate() {
            if let Some(sw) = Switch::new(i, s) {
                self.base.push(0.0);
                self.switches.push(sw);
                continue;
            }
            match s {
                Signal::Constant(c) => self.base.push(*c),
                Signal::Outward { level, centre } => {
                    self.base.push(0.0);
                    self.outward.push((i as u32, *level, *centre));
                }
                Signal::Sines { offset, terms } => {
                    self.base.push(*offset);
                    for &(amp, w, phase) in terms {
                        self.terms.push(Term {
                            agent: i as u32,
                            amp,
                            s: phase.sin(),
                            c: phase.cos(),
                        });
                        self.anchor.push((w, phase));
                        self.rot.push(((w * h).cos(), (w * h).sin()));
                    }
                }
                _ => {
                    self.base.push(0.0);
                    self.dynamic.push(i);
                }
            }
        }
    }

    /// Writes the value of every agent at sample `k` (time `t = k h`) into `out`.
    #[inline(always)]
    pub fn fill(
        &mut self,
        fast: bool,
        signals: &[Signal],
        k: usize,
        t: f64,
        v: &[f64],
        out: &mut [f64],
    ) {
        out.copy_from_slice(&self.base);
        if fast {
            if k.is_multiple_of(REANCHOR) {
                for (term, &(w, phase)) in self.terms.iter_mut().zip(&self.anchor) {
                    let arg = w * t + phase;
                    (term.s, term.c) = (arg.sin(), arg.cos());
                }
            }
            for (term, &(cw, sw)) in self.terms.iter_mut().zip(&self.rot) {
                out[term.agent as usize] += term.amp * term.s;
                (term.s, term.c) = (term.s * cw + term.c * sw, term.c * cw - term.s * sw);
            }
        } else {
            for (term, &(w, phase)) in self.terms.iter().zip(&self.anchor) {
                out[term.agent as usize] += term.amp * (w * t + phase).sin();
            }
        }
        for sw in self.switches.iter_mut() {
            let i = sw.agent as usize;
            out[i] = sw.at_time(&signals[i], t);
        }
        for &(i, level, centre) in &self.outward {
            let d = v[i as usize] - centre;
            let s = if d < 0.0 { -level } else { 0.0 };
            out[i as usize] = if d > 0.0 { level } else { s };
        }
        for &i in &self.dynamic {
            out[i] = signals[i].eval(t, v[i]);
        }
    }
}
