//! Variance-based sensitivity indices from a Saltelli design (`docs/sensitivity.md`).
//!
//! For `d` factors and `N` base rows, the design evaluates the output `f` at the rows of two
//! independent sample matrices `A`, `B` (`N x d`) and at the `d` matrices `A_B^(i)` (`A` with
//! its column `i` taken from `B`): `f_A`, `f_B` (length `N`) and `f_AB[i]` (length `N` each).
//! The estimators are those of Saltelli et al. (2010), Table 2 (b) for the first-order index
//! and (f), Jansen's, for the total index, written as `scipy.stats.sobol_indices` computes
//! them (SciPy 1.17, `scipy/stats/_sensitivity_analysis.py`, `saltelli_2010`):
//!
//! - every value is centred by the mean of `f_A` and `f_B` together (Sobol' & Levitan 1999);
//! - `V = mean over f_A and f_B together of (f - mean)^2` (2N values, no Bessel correction);
//! - `S_i = mean_j( f_B[j] (f_AB[i][j] - f_A[j]) ) / V`;
//! - `ST_i = mean_j( (f_A[j] - f_AB[i][j])^2 ) / (2 V)`;
//! - a null variance gives null indices (SciPy's convention, so that a constant output reads
//!   as "no factor matters", not as NaN); no base row at all gives NaN.
//!
//! [`bootstrap`] resamples the `N` base rows (each row's `f_A`, `f_B` and every `f_AB[i]`
//! together) with a seeded ChaCha8 generator and takes the percentile 95 % interval.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::stats::quantile;

/// The evaluations of one output on a Saltelli design.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluations {
    pub f_a: Vec<f64>,
    pub f_b: Vec<f64>,
    /// `f_ab[i][j]`: the output at row `j` of `A_B^(i)`.
    pub f_ab: Vec<Vec<f64>>,
}

/// First-order and total indices, one per factor.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Indices {
    pub first: Vec<f64>,
    pub total: Vec<f64>,
    /// `V`, the output's variance over `f_A` and `f_B` (0: a constant output).
    pub variance: f64,
}

/// A percentile interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    pub lo: f64,
    pub hi: f64,
}

fn mean(xs: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for x in xs {
        s += x;
        n += 1;
    }
    s / n as f64
}

impl Evaluations {
    /// Base rows `N`.
    pub fn rows(&self) -> usize {
        self.f_a.len()
    }

    /// The evaluations at the base rows `rows` (a bootstrap resample), in that order.
    pub fn subset(&self, rows: &[usize]) -> Evaluations {
        let pick = |v: &[f64]| rows.iter().map(|&j| v[j]).collect::<Vec<_>>();
        Evaluations {
            f_a: pick(&self.f_a),
            f_b: pick(&self.f_b),
            f_ab: self.f_ab.iter().map(|v| pick(v)).collect(),
        }
    }
}

/// The Saltelli (2010) first-order and Jansen total indices of `e` (see the module's doc).
///
/// ```
/// use consensus_mc::analysis::sensitivity::{Evaluations, indices};
/// // f(x1, x2) = x1 on four base rows: x1 explains everything, x2 nothing.
/// let (a, b) = ([0.1, 0.4, 0.6, 0.9], [0.7, 0.2, 0.8, 0.3]);
/// let e = Evaluations {
///     f_a: a.to_vec(),
///     f_b: b.to_vec(),
///     f_ab: vec![b.to_vec(), a.to_vec()], // A with column 1 from B; with column 2 from B
/// };
/// let s = indices(&e);
/// assert!((s.total[0] - 1.0).abs() < 0.5 && s.total[1] == 0.0 && s.first[1] == 0.0);
/// ```
pub fn indices(e: &Evaluations) -> Indices {
    let n = e.rows();
    if n == 0 {
        let nan = vec![f64::NAN; e.f_ab.len()];
        return Indices {
            first: nan.clone(),
            total: nan,
            variance: f64::NAN,
        };
    }
    let centre = mean(e.f_a.iter().chain(&e.f_b).copied());
    let a: Vec<f64> = e.f_a.iter().map(|x| x - centre).collect();
    let b: Vec<f64> = e.f_b.iter().map(|x| x - centre).collect();
    let m = mean(a.iter().chain(&b).copied());
    let variance = mean(a.iter().chain(&b).map(|x| (x - m) * (x - m)));
    let (mut first, mut total) = (Vec::new(), Vec::new());
    for ab in &e.f_ab {
        let ab: Vec<f64> = ab.iter().map(|x| x - centre).collect();
        let s = mean((0..n).map(|j| b[j] * (ab[j] - a[j]))) / variance;
        let st = 0.5 * mean((0..n).map(|j| (a[j] - ab[j]) * (a[j] - ab[j]))) / variance;
        first.push(if s.is_finite() { s } else { 0.0 });
        total.push(if st.is_finite() { st } else { 0.0 });
    }
    Indices {
        first,
        total,
        variance,
    }
}

/// Percentile 95 % intervals of the first-order and total indices from `resamples`
/// resamples of the base rows (with replacement, ChaCha8 seeded with `seed`); `None` for
/// fewer than two rows or no resample.
pub fn bootstrap(
    e: &Evaluations,
    resamples: usize,
    seed: u64,
) -> Option<(Vec<Interval>, Vec<Interval>)> {
    let (n, d) = (e.rows(), e.f_ab.len());
    if n < 2 || resamples == 0 {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut rows = vec![0usize; n];
    let (mut first, mut total) = (vec![Vec::new(); d], vec![Vec::new(); d]);
    for _ in 0..resamples {
        for r in rows.iter_mut() {
            *r = rng.random_range(0..n);
        }
        let s = indices(&e.subset(&rows));
        for i in 0..d {
            first[i].push(s.first[i]);
            total[i].push(s.total[i]);
        }
    }
    let interval = |xs: &Vec<f64>| Interval {
        lo: quantile(xs, 0.025).unwrap_or(f64::NAN),
        hi: quantile(xs, 0.975).unwrap_or(f64::NAN),
    };
    Some((
        first.iter().map(interval).collect(),
        total.iter().map(interval).collect(),
    ))
}

/// The Ishigami function `sin x1 + a sin^2 x2 + b x3^4 sin x1` (`a = 7`, `b = 0.1`, each `x_i`
/// uniform on `[-pi, pi]`), whose indices are known in closed form: `S = (0.3139, 0.4424, 0)`,
/// `ST = (0.5576, 0.4424, 0.2437)` (Ishigami & Homma 1990; Saltelli et al. 2010). The test
/// function of the estimators.
pub fn ishigami(x: &[f64]) -> f64 {
    let (a, b) = (7.0, 0.1);
    x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
}
