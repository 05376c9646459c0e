//! The uncertainty of every agent evaluated at the samples, laid out for the step loop:
//! constants once per run, sinusoids as a flat list of terms, the rest (switching,
//! adversarial) through [`Signal::eval`].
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
    /// Agents evaluated through `Signal::eval` at every sample.
    dynamic: Vec<usize>,
}

impl Bank {
    /// Compiles the signals of a run (reusing the buffers).
    pub fn load(&mut self, signals: &[Signal], h: f64) {
        self.base.clear();
        self.terms.clear();
        self.anchor.clear();
        self.rot.clear();
        self.dynamic.clear();
        for (i, s) in signals.iter().enumerate() {
            match s {
                Signal::Constant(c) => self.base.push(*c),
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
        for &i in &self.dynamic {
            out[i] = signals[i].eval(t, v[i]);
        }
    }
}
