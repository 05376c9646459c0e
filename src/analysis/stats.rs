//! Small statistics used by the reports: quantiles, medians, a seeded percentile bootstrap,
//! box-plot statistics and ECDF steps.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Quantile `q` in `[0, 1]` by linear interpolation between order statistics (Hyndman & Fan
/// type 7, the default of NumPy and R); `None` for an empty sample.
pub fn quantile(xs: &[f64], q: f64) -> Option<f64> {
    if xs.is_empty() {
        return None;
    }
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    Some(quantile_sorted(&v, q))
}

/// [`quantile`] of an already sorted sample.
pub fn quantile_sorted(v: &[f64], q: f64) -> f64 {
    let h = (v.len() - 1) as f64 * q.clamp(0.0, 1.0);
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    v[lo] + (h - lo as f64) * (v[hi] - v[lo])
}

pub fn median(xs: &[f64]) -> Option<f64> {
    quantile(xs, 0.5)
}

/// Percentile bootstrap 95 % interval of `stat` over `resamples` resamples with replacement,
/// from a ChaCha8 generator seeded with `seed` (so the interval is reproducible).
pub fn bootstrap_ci(
    xs: &[f64],
    stat: impl Fn(&[f64]) -> Option<f64>,
    resamples: usize,
    seed: u64,
) -> Option<(f64, f64)> {
    if xs.is_empty() {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut buf = vec![0.0; xs.len()];
    let mut stats = Vec::with_capacity(resamples);
    for _ in 0..resamples {
        for b in buf.iter_mut() {
            *b = xs[rng.random_range(0..xs.len())];
        }
        if let Some(s) = stat(&buf) {
            stats.push(s);
        }
    }
    stats.sort_by(f64::total_cmp);
    if stats.is_empty() {
        return None;
    }
    Some((
        quantile_sorted(&stats, 0.025),
        quantile_sorted(&stats, 0.975),
    ))
}

/// Quartiles, median and Tukey whiskers (the most extreme values within 1.5 IQR of the box)
/// of a sample, by the same type-7 quantiles as `summarize`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxStats {
    /// Finite values in the sample.
    pub n: usize,
    pub lo: f64,
    pub q1: f64,
    pub median: f64,
    pub q3: f64,
    pub hi: f64,
}

impl BoxStats {
    /// Statistics of the finite values of `xs`; `None` if there are none.
    pub fn of(xs: &[f64]) -> Option<BoxStats> {
        let mut v: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let (q1, median, q3) = (
            quantile_sorted(&v, 0.25),
            quantile_sorted(&v, 0.5),
            quantile_sorted(&v, 0.75),
        );
        let fence = 1.5 * (q3 - q1);
        let lo = v.iter().copied().find(|&x| x >= q1 - fence).unwrap_or(q1);
        let hi = v
            .iter()
            .rev()
            .copied()
            .find(|&x| x <= q3 + fence)
            .unwrap_or(q3);
        Some(BoxStats {
            n: v.len(),
            lo,
            q1,
            median,
            q3,
            hi,
        })
    }

    /// Every statistic through `f` (a monotone map onto plot coordinates).
    pub fn map(&self, f: impl Fn(f64) -> f64) -> BoxStats {
        BoxStats {
            n: self.n,
            lo: f(self.lo),
            q1: f(self.q1),
            median: f(self.median),
            q3: f(self.q3),
            hi: f(self.hi),
        }
    }
}

/// The jumps of the empirical distribution function of `times` as a share of `total` runs:
/// `(t, share of runs with time <= t)` at every distinct finite time, ascending. Runs without
/// a time (not converged) count in `total` only, so the last share is below 1 when some runs
/// never converged.
pub fn ecdf(times: &[f64], total: usize) -> Vec<(f64, f64)> {
    let mut v: Vec<f64> = times.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let total = total.max(v.len()).max(1) as f64;
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (k, &t) in v.iter().enumerate() {
        let share = (k + 1) as f64 / total;
        match out.last_mut() {
            Some(last) if last.0 == t => last.1 = share,
            _ => out.push((t, share)),
        }
    }
    out
}
