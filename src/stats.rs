//! The statistics of the reports: quantiles, medians, a seeded percentile bootstrap, box-plot
//! statistics and ECDF steps; proportions with Wilson intervals ([`wilson`]), means with their
//! standard errors ([`mean_se`]); right-censored times ([`Obs`], [`censor_time`]) with the
//! Kaplan–Meier estimator ([`KaplanMeier`]: Greenwood variance, log-log pointwise band,
//! Brookmeyer–Crowley quantile intervals, restricted mean), a paired comparison of censored
//! times ([`paired_censored`]: restricted-mean difference with a paired bootstrap, sign test on
//! who reached the event first) and the exact sign test ([`sign_test_p`]). The definitions are
//! written out in `docs/statistics.md`; the estimators are checked against published values in
//! `tests/statistics.rs`.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// The 97.5 % point of the standard normal distribution, `z` of every 95 % interval here.
pub const Z95: f64 = 1.959_963_984_540_054;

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
pub(crate) fn quantile_sorted(v: &[f64], q: f64) -> f64 {
    let h = (v.len() - 1) as f64 * q.clamp(0.0, 1.0);
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    v[lo] + (h - lo as f64) * (v[hi] - v[lo])
}

pub fn median(xs: &[f64]) -> Option<f64> {
    quantile(xs, 0.5)
}

/// A sample median with its distribution-free 95 % interval from order statistics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MedianCi {
    /// Finite values.
    pub n: usize,
    /// The median ([`median`], type 7).
    pub median: f64,
    /// `x_(j)` and `x_(n + 1 - j)` of the sorted sample, `j` the largest rank with
    /// `P(B <= j - 1) <= 0.025` for `B ~ Binomial(n, 1/2)`: the interval covers the population
    /// median with probability at least 95 % (`None` for `n < 6`, where no `j >= 1` does).
    pub lo: Option<f64>,
    pub hi: Option<f64>,
}

/// [`MedianCi`] of the finite values of `xs`; `None` if there are none.
///
/// ```
/// use consensus_mc::stats::median_ci;
/// // n = 10: j = 2 (P(B <= 1) = 11/1024 <= 0.025 < P(B <= 2) = 56/1024).
/// let m = median_ci(&[10.0, 1.0, 9.0, 2.0, 8.0, 3.0, 7.0, 4.0, 6.0, 5.0]).unwrap();
/// assert_eq!((m.median, m.lo, m.hi), (5.5, Some(2.0), Some(9.0)));
/// ```
pub fn median_ci(xs: &[f64]) -> Option<MedianCi> {
    let mut v: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    // P(B <= i) for B ~ Binomial(n, 1/2), summed in log space (n may be thousands).
    let ln_half_n = n as f64 * 0.5f64.ln();
    let mut ln_c = 0.0f64; // ln C(n, i)
    let mut cdf = 0.0f64;
    let mut j = 0usize; // the largest rank j with P(B <= j - 1) <= 0.025
    for i in 0..n {
        if i > 0 {
            ln_c += ((n - i + 1) as f64).ln() - (i as f64).ln();
        }
        cdf += (ln_c + ln_half_n).exp();
        if cdf <= 0.025 {
            j = i + 1;
        } else {
            break;
        }
    }
    Some(MedianCi {
        n,
        median: quantile_sorted(&v, 0.5),
        lo: (j >= 1).then(|| v[j - 1]),
        hi: (j >= 1).then(|| v[n - j]),
    })
}

/// Percentile bootstrap 95 % interval of `stat` over `resamples` resamples with replacement,
/// from a ChaCha8 generator seeded with `seed` (so the interval is reproducible).
pub(crate) fn bootstrap_ci(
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

/// A proportion `count / n` with its Wilson score 95 % interval (Wilson 1927; method 3 of
/// Newcombe 1998) and its Monte-Carlo standard error `sqrt(p (1 - p) / n)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rate {
    pub count: usize,
    pub n: usize,
    pub rate: f64,
    /// Wilson 95 % interval, `lo <= rate <= hi`, inside `[0, 1]` (`lo = 0` at `count = 0`,
    /// `hi = 1` at `count = n`).
    pub lo: f64,
    pub hi: f64,
    /// Monte-Carlo standard error of `rate` (0 at `count = 0` or `n`: use the interval there).
    pub se: f64,
}

/// [`Rate`] of `count` successes in `n` trials; `None` for `n = 0` (no information).
///
/// ```
/// use consensus_mc::stats::wilson;
/// let r = wilson(0, 20).unwrap();
/// assert_eq!(r.lo, 0.0);
/// assert!((r.hi - 0.1611).abs() < 5e-5); // Newcombe (1998), Table I: 0/20 -> 0 to 0.1611
/// ```
pub fn wilson(count: usize, n: usize) -> Option<Rate> {
    if n == 0 {
        return None;
    }
    let count = count.min(n);
    let (k, nf) = (count as f64, n as f64);
    let p = k / nf;
    let z2 = Z95 * Z95;
    let denom = 1.0 + z2 / nf;
    let centre = (p + z2 / (2.0 * nf)) / denom;
    let half = Z95 / denom * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt();
    // At 0 and n the bounds are exactly 0 and 1 (the formula gives them up to rounding).
    let lo = if count == 0 {
        0.0
    } else {
        (centre - half).max(0.0)
    };
    let hi = if count == n {
        1.0
    } else {
        (centre + half).min(1.0)
    };
    Some(Rate {
        count,
        n,
        rate: p,
        lo,
        hi,
        se: (p * (1.0 - p) / nf).sqrt(),
    })
}

/// A sample mean with its standard error `s / sqrt(n)` (`s` with the `n - 1` denominator).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Mean {
    /// Finite values averaged.
    pub n: usize,
    pub mean: f64,
    /// `None` for a single value.
    pub se: Option<f64>,
}

/// [`Mean`] of the finite values of `xs`; `None` if there are none.
pub fn mean_se(xs: &[f64]) -> Option<Mean> {
    let v: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let se = (v.len() > 1).then(|| {
        let ss: f64 = v.iter().map(|x| (x - mean) * (x - mean)).sum();
        (ss / (n - 1.0) / n).sqrt()
    });
    Some(Mean {
        n: v.len(),
        mean,
        se,
    })
}

/// One right-censored observation: the event happened at `time` (`event`), or had not happened
/// by `time` (censored there).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Obs {
    pub time: f64,
    pub event: bool,
}

impl Obs {
    pub fn event(time: f64) -> Obs {
        Obs { time, event: true }
    }
    pub fn censored(time: f64) -> Obs {
        Obs { time, event: false }
    }
}

/// The observation of a time that a simulated run reports only when the event happened within
/// the horizon (consensus time, and any other "first time that ..." metric): a finite time is an
/// event at that time (capped at `horizon`); a missing time is censored at `horizon`. A run that
/// was not simulated (`simulated = false`: invalid scenario, panic) or whose time is negative or
/// not finite gives `None`: it carries no information and is left out (callers count it).
pub fn censor_time(simulated: bool, time: Option<f64>, horizon: f64) -> Option<Obs> {
    if !simulated || !horizon.is_finite() {
        return None;
    }
    match time {
        Some(t) if t.is_finite() && t >= 0.0 => Some(Obs::event(t.min(horizon))),
        Some(_) => None,
        None => Some(Obs::censored(horizon)),
    }
}

/// One distinct time of a Kaplan–Meier fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct KmStep {
    pub time: f64,
    /// Observations with time `>= time` (weighted counts in a bootstrap fit).
    pub at_risk: f64,
    /// Events at `time`.
    pub events: f64,
    /// Observations censored at `time` (still at risk at `time`: events come first at ties).
    pub censored: f64,
    /// `S(time)`, the estimate just after `time`.
    pub survival: f64,
    /// Greenwood's sum `sum_{t_j <= time} d_j / (n_j (n_j - d_j))`; `Var S = S^2 * greenwood`.
    pub greenwood: f64,
}

/// A quantile of a censored time with its 95 % interval. `None` means "not reached within the
/// follow-up": the estimate or a bound lies beyond the last observed time (the horizon).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quantile {
    /// Share of the population that has had the event by the quantile (0.5: the median).
    pub p: f64,
    pub estimate: Option<f64>,
    pub lo: Option<f64>,
    pub hi: Option<f64>,
}

/// The restricted mean `int_0^tau S(t) dt` (the mean of `min(T, tau)`) with its standard error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rmst {
    pub tau: f64,
    pub estimate: f64,
    pub se: f64,
}

/// One point of the pointwise 95 % band of `S(t)` (log-log transform), valid on
/// `[time, next time)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BandStep {
    pub time: f64,
    pub survival: f64,
    pub lo: f64,
    pub hi: f64,
}

/// The Kaplan–Meier (product-limit) estimate of a survival function `S(t) = P(T > t)` from
/// right-censored observations (Kaplan & Meier 1958), with Greenwood's variance.
///
/// ```
/// use consensus_mc::stats::{KaplanMeier, Obs};
/// // Events at 1 and 3, one run censored at 2: S = 2/3 after 1, 0 after 3.
/// let km = KaplanMeier::fit(&[Obs::event(1.0), Obs::censored(2.0), Obs::event(3.0)]);
/// assert!((km.survival(1.5) - 2.0 / 3.0).abs() < 1e-15);
/// assert_eq!(km.survival(3.0), 0.0);
/// assert_eq!(km.quantile(0.5).estimate, Some(3.0));
/// ```
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KaplanMeier {
    /// Observations used (finite, non-negative times).
    pub n: usize,
    pub events: usize,
    /// Distinct observed times, ascending.
    pub steps: Vec<KmStep>,
}

/// Observations sorted by time, events before censorings at ties (the product-limit
/// convention), non-finite and negative times dropped.
fn sorted_obs(obs: &[Obs]) -> Vec<Obs> {
    let mut v: Vec<Obs> = obs
        .iter()
        .copied()
        .filter(|o| o.time.is_finite() && o.time >= 0.0)
        .collect();
    v.sort_by(|a, b| a.time.total_cmp(&b.time).then(b.event.cmp(&a.event)));
    v
}

impl KaplanMeier {
    /// Fits the estimate; observations with a non-finite or negative time are ignored.
    pub fn fit(obs: &[Obs]) -> KaplanMeier {
        let v = sorted_obs(obs);
        Self::fit_sorted(&v, |_| 1.0)
    }

    /// The fit of sorted observations `v` (see [`sorted_obs`]) where observation `i` counts
    /// `w(i)` times (a bootstrap resample).
    fn fit_sorted(v: &[Obs], w: impl Fn(usize) -> f64) -> KaplanMeier {
        let mut at_risk: f64 = (0..v.len()).map(&w).sum();
        let (mut s, mut gw) = (1.0f64, 0.0f64);
        let mut steps: Vec<KmStep> = Vec::new();
        let mut events = 0usize;
        let mut i = 0;
        while i < v.len() {
            let t = v[i].time;
            let (mut d, mut c) = (0.0, 0.0);
            while i < v.len() && v[i].time == t {
                let wi = w(i);
                if v[i].event {
                    d += wi;
                    if wi > 0.0 {
                        events += 1;
                    }
                } else {
                    c += wi;
                }
                i += 1;
            }
            if d + c == 0.0 {
                continue;
            }
            if d > 0.0 {
                s *= 1.0 - d / at_risk;
                gw += if at_risk > d {
                    d / (at_risk * (at_risk - d))
                } else {
                    f64::INFINITY
                };
            }
            steps.push(KmStep {
                time: t,
                at_risk,
                events: d,
                censored: c,
                survival: s,
                greenwood: gw,
            });
            at_risk -= d + c;
        }
        KaplanMeier {
            n: v.len(),
            events,
            steps,
        }
    }

    /// `S(t)`: right-continuous, 1 before the first event.
    pub fn survival(&self, t: f64) -> f64 {
        self.step_at(t).map(|s| s.survival).unwrap_or(1.0)
    }

    /// Greenwood standard error of `S(t)`, `S(t) sqrt(greenwood)` (0 before the first event
    /// and once `S` reached 0).
    pub fn std_err(&self, t: f64) -> f64 {
        match self.step_at(t) {
            Some(s) if s.survival > 0.0 => s.survival * s.greenwood.sqrt(),
            _ => 0.0,
        }
    }

    fn step_at(&self, t: f64) -> Option<&KmStep> {
        let k = self.steps.partition_point(|s| s.time <= t);
        (k > 0).then(|| &self.steps[k - 1])
    }

    /// The pointwise 95 % band of `S` at every step, by the log-log transform: with
    /// `se = sqrt(greenwood) / |ln S|`, the band is `S^exp(+z se)` to `S^exp(-z se)`
    /// (Kalbfleisch & Prentice 1980; R's `conf.type = "log-log"`). Inside `[0, 1]` always;
    /// `[1, 1]` while `S = 1` and `[0, 0]` once `S = 0`.
    pub fn band(&self) -> Vec<BandStep> {
        self.steps
            .iter()
            .map(|st| {
                let (lo, hi) = loglog_band(st.survival, st.greenwood);
                BandStep {
                    time: st.time,
                    survival: st.survival,
                    lo,
                    hi,
                }
            })
            .collect()
    }

    /// The time by which a share `p` of the population has had the event,
    /// `inf { t : S(t) <= 1 - p }`, with the Brookmeyer–Crowley 95 % interval (1982) built from
    /// the log-log band: the interval holds the times whose band contains `1 - p`, so its lower
    /// end is where the band's lower curve first falls to `1 - p` (before it, `S` is
    /// significantly above `1 - p`) and its upper end is where the upper curve does. `None` where the curve (or the band's curve) never falls that far
    /// within the follow-up. (At a curve exactly equal to `1 - p` over an interval this takes
    /// the interval's start; R's `survfit` takes its midpoint.)
    pub fn quantile(&self, p: f64) -> Quantile {
        let level = 1.0 - p;
        // Products of ratios land a few ulps off an exact level such as 0.5.
        let tol = 1e-12;
        let band = self.band();
        let first = |f: &dyn Fn(&BandStep) -> f64| {
            band.iter().find(|b| f(b) <= level + tol).map(|b| b.time)
        };
        Quantile {
            p,
            estimate: first(&|b| b.survival),
            lo: first(&|b| b.lo),
            hi: first(&|b| b.hi),
        }
    }

    /// The restricted mean up to `tau`, `int_0^tau S(t) dt`, and its standard error from
    /// `Var = sum_{t_j <= tau} A_j^2 d_j / (n_j (n_j - d_j))`, `A_j = int_{t_j}^tau S(t) dt`
    /// (Klein & Moeschberger 2003, Section 4.5; the variance of R's `survRM2`).
    pub fn rmst(&self, tau: f64) -> Rmst {
        // Pieces of the step function on [0, tau]: (start, S on [start, next)).
        let mut knots: Vec<(f64, f64)> = vec![(0.0, 1.0)];
        for st in self.steps.iter().filter(|s| s.events > 0.0 && s.time < tau) {
            if st.time <= 0.0 {
                knots[0].1 = st.survival;
            } else {
                knots.push((st.time, st.survival));
            }
        }
        // tail[k] = int_{knots[k].0}^tau S(t) dt.
        let mut tail = vec![0.0f64; knots.len() + 1];
        for j in (0..knots.len()).rev() {
            let end = knots.get(j + 1).map(|x| x.0).unwrap_or(tau);
            tail[j] = tail[j + 1] + knots[j].1 * (end - knots[j].0);
        }
        let estimate = tail[0];
        let mut var = 0.0;
        // Every event time before tau starts a knot (an event at time 0 starts knots[0]).
        let mut k = 0;
        for st in self.steps.iter().filter(|s| s.events > 0.0 && s.time < tau) {
            while k + 1 < knots.len() && knots[k + 1].0 <= st.time {
                k += 1;
            }
            if st.at_risk <= st.events {
                continue; // S falls to 0 here: A_j = 0.
            }
            let a = tail[k];
            var += a * a * st.events / (st.at_risk * (st.at_risk - st.events));
        }
        Rmst {
            tau,
            estimate,
            se: var.sqrt(),
        }
    }
}

/// The log-log 95 % band of a survival estimate `s` with Greenwood sum `gw`.
fn loglog_band(s: f64, gw: f64) -> (f64, f64) {
    if s >= 1.0 {
        return (1.0, 1.0);
    }
    if s <= 0.0 || !gw.is_finite() {
        return (0.0, 0.0);
    }
    let se = gw.sqrt() / s.ln().abs();
    let e = (Z95 * se).exp();
    (s.powf(e), s.powf(1.0 / e))
}

/// The exact two-sided p-value of the sign test: `plus` against `minus` (ties dropped) under
/// `Binomial(plus + minus, 1/2)`, `min(1, 2 P(X <= min(plus, minus)))`; 1 without pairs.
pub fn sign_test_p(plus: usize, minus: usize) -> f64 {
    let n = plus + minus;
    let k = plus.min(minus);
    if n == 0 {
        return 1.0;
    }
    // Terms C(n, i) / 2^n in log space (ln C built up term by term), summed from the largest.
    let ln2n = n as f64 * std::f64::consts::LN_2;
    let mut ln_c = 0.0f64;
    let mut terms = Vec::with_capacity(k + 1);
    for i in 0..=k {
        if i > 0 {
            ln_c += ((n - i + 1) as f64).ln() - (i as f64).ln();
        }
        terms.push((ln_c - ln2n).exp());
    }
    let tail: f64 = terms.iter().rev().sum();
    (2.0 * tail).min(1.0)
}

/// The exact McNemar test of paired binary outcomes: the discordant pairs, `b` (yes on the
/// first side only) against `c` (yes on the second only), under `Binomial(b + c, 1/2)`; the
/// concordant pairs carry no information on the difference. The same computation as the sign
/// test ([`sign_test_p`]), whose two-sided p it returns.
pub fn mcnemar_exact_p(b: usize, c: usize) -> f64 {
    sign_test_p(b, c)
}

/// A difference of two paired rates with its 95 % interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PairedRateDiff {
    /// `p1 - p2 = (b - c) / n`.
    pub diff: f64,
    pub lo: f64,
    pub hi: f64,
}

/// The difference `p1 - p2` of two rates measured on the same `n = a + b + c + d` pairs
/// (`a`: yes on both sides, `b`: first only, `c`: second only, `d`: neither) with the 95 %
/// interval of Newcombe (1998, *Statistics in Medicine* 17:2635, method 10): the Wilson
/// intervals `[l1, u1]` of `p1 = (a + b)/n` and `[l2, u2]` of `p2 = (a + c)/n` combined with
/// the correlation `phi = (a d - b c) / sqrt((a + b)(c + d)(a + c)(b + d))` (0 when a margin
/// is empty; when `a d > b c`, `a d - b c` is first reduced by `n / 2`, floored at 0:
/// Newcombe's `phi*`) as `diff - sqrt((p1 - l1)^2 - 2 phi (p1 - l1)(u2 - p2) + (u2 - p2)^2)` and
/// `diff + sqrt((u1 - p1)^2 - 2 phi (u1 - p1)(p2 - l2) + (p2 - l2)^2)`. `None` without pairs.
pub fn newcombe_paired(a: usize, b: usize, c: usize, d: usize) -> Option<PairedRateDiff> {
    let n = a + b + c + d;
    let r1 = wilson(a + b, n)?;
    let r2 = wilson(a + c, n)?;
    let (p1, p2) = (r1.rate, r2.rate);
    let (af, bf, cf, df) = (a as f64, b as f64, c as f64, d as f64);
    let margins = (af + bf) * (cf + df) * (af + cf) * (bf + df);
    // Newcombe's phi*: a positive correlation reduced by n/2 (so that no discordant pair
    // does not give a zero-width interval), as R's diffdepprop::wilson.phi computes it.
    let phi = if margins > 0.0 {
        let cross = af * df - bf * cf;
        let cross = if cross > 0.0 {
            (cross - n as f64 / 2.0).max(0.0)
        } else {
            cross
        };
        cross / margins.sqrt()
    } else {
        0.0
    };
    let (dl1, du2) = (p1 - r1.lo, r2.hi - p2);
    let (du1, dl2) = (r1.hi - p1, p2 - r2.lo);
    let delta = (dl1 * dl1 - 2.0 * phi * dl1 * du2 + du2 * du2)
        .max(0.0)
        .sqrt();
    let eps = (du1 * du1 - 2.0 * phi * du1 * dl2 + dl2 * dl2)
        .max(0.0)
        .sqrt();
    let diff = (bf - cf) / n as f64;
    Some(PairedRateDiff {
        diff,
        lo: (diff - delta).max(-1.0),
        hi: (diff + eps).min(1.0),
    })
}

/// Holm's step-down adjustment of a family of p-values (Holm 1979): sorted ascending,
/// `p_(i)` becomes `max_{j <= i} min(1, (m - j + 1) p_(j))`, `m` the number of p-values
/// given; a `None` (no test) stays `None` and is not counted in `m`. Controls the
/// family-wise error rate under any dependence between the tests.
pub fn holm(ps: &[Option<f64>]) -> Vec<Option<f64>> {
    let mut idx: Vec<usize> = (0..ps.len()).filter(|&i| ps[i].is_some()).collect();
    idx.sort_by(|&i, &j| ps[i].unwrap().total_cmp(&ps[j].unwrap()).then(i.cmp(&j)));
    let m = idx.len();
    let mut out = vec![None; ps.len()];
    let mut running = 0.0f64;
    for (rank, &i) in idx.iter().enumerate() {
        let adj = ((m - rank) as f64 * ps[i].unwrap()).min(1.0);
        running = running.max(adj);
        out[i] = Some(running);
    }
    out
}

/// Paired censored times of a variant `a` and a baseline `b` on the same runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PairedCensored {
    pub pairs: usize,
    /// Restricted means up to `tau` of each side (Kaplan–Meier on the paired runs).
    pub rmst_a: Rmst,
    pub rmst_b: Rmst,
    /// `rmst_a - rmst_b`, with the standard deviation of its paired bootstrap replicates and
    /// their 2.5 % and 97.5 % percentiles.
    pub diff: f64,
    pub diff_se: Option<f64>,
    pub diff_ci: Option<(f64, f64)>,
    /// Pairs where `a` had the event first (including `b` censored later or at the same
    /// time), where `b` did, and where neither can be said to be first (equal times, both
    /// censored, or one censored before the other's event).
    pub a_first: usize,
    pub b_first: usize,
    pub ties: usize,
    /// Exact two-sided sign test of `a_first` against `b_first`.
    pub sign_p: f64,
}

/// Compares paired censored times: `a[r]` and `b[r]` are the same run. The restricted-mean
/// difference keeps every pair, censored or not; its interval resamples pairs (the whole run)
/// with replacement `resamples` times from a ChaCha8 generator seeded with `seed`. `None`
/// without pairs.
pub fn paired_censored(
    a: &[Obs],
    b: &[Obs],
    tau: f64,
    resamples: usize,
    seed: u64,
) -> Option<PairedCensored> {
    let pairs: Vec<(Obs, Obs)> = a
        .iter()
        .zip(b)
        .filter(|(x, y)| [x, y].iter().all(|o| o.time.is_finite() && o.time >= 0.0))
        .map(|(x, y)| (*x, *y))
        .collect();
    if pairs.is_empty() || !tau.is_finite() {
        return None;
    }
    let (sa, sb): (Vec<Obs>, Vec<Obs>) = pairs.iter().copied().unzip();
    let rmst_a = KaplanMeier::fit(&sa).rmst(tau);
    let rmst_b = KaplanMeier::fit(&sb).rmst(tau);
    // Sorted once, with each sorted position's pair index, so a resample only reweights.
    let order = |side: &[Obs]| -> (Vec<Obs>, Vec<usize>) {
        let mut idx: Vec<usize> = (0..side.len()).collect();
        idx.sort_by(|&i, &j| {
            side[i]
                .time
                .total_cmp(&side[j].time)
                .then(side[j].event.cmp(&side[i].event))
        });
        (idx.iter().map(|&i| side[i]).collect(), idx)
    };
    let ((va, ia), (vb, ib)) = (order(&sa), order(&sb));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut counts = vec![0.0f64; pairs.len()];
    let mut reps = Vec::with_capacity(resamples);
    for _ in 0..resamples {
        counts.iter_mut().for_each(|c| *c = 0.0);
        for _ in 0..pairs.len() {
            counts[rng.random_range(0..pairs.len())] += 1.0;
        }
        let ra = KaplanMeier::fit_sorted(&va, |i| counts[ia[i]]).rmst(tau);
        let rb = KaplanMeier::fit_sorted(&vb, |i| counts[ib[i]]).rmst(tau);
        reps.push(ra.estimate - rb.estimate);
    }
    reps.sort_by(f64::total_cmp);
    let diff_ci =
        (!reps.is_empty()).then(|| (quantile_sorted(&reps, 0.025), quantile_sorted(&reps, 0.975)));
    let diff_se = mean_se(&reps).and_then(|m| m.se.map(|se| se * (m.n as f64).sqrt()));
    let (mut a_first, mut b_first) = (0, 0);
    for (x, y) in &pairs {
        let first = |p: &Obs, q: &Obs| p.event && (p.time < q.time || !q.event && p.time <= q.time);
        if first(x, y) {
            a_first += 1;
        } else if first(y, x) {
            b_first += 1;
        }
    }
    Some(PairedCensored {
        pairs: pairs.len(),
        rmst_a,
        rmst_b,
        diff: rmst_a.estimate - rmst_b.estimate,
        diff_se,
        diff_ci,
        a_first,
        b_first,
        ties: pairs.len() - a_first - b_first,
        sign_p: sign_test_p(a_first, b_first),
    })
}

/// What the tables report of a censored time: the Kaplan–Meier median and quartiles with their
/// 95 % intervals and the restricted mean up to `horizon`, with the counts behind them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CensoredSummary {
    /// The restriction (and censoring) time; `None` when the group has no observation.
    pub horizon: Option<f64>,
    /// Observations used, events among them, observations censored.
    pub n: usize,
    pub events: usize,
    pub censored: usize,
    /// Rows left out (not simulated, or an event without a valid time).
    pub excluded: usize,
    /// Time by which 25 %, 50 % and 75 % of the runs had the event (the quartiles of the
    /// time), each with its Brookmeyer–Crowley 95 % interval; `None`: beyond the horizon.
    pub q1: Quantile,
    pub median: Quantile,
    pub q3: Quantile,
    /// `int_0^horizon S(t) dt` with its standard error.
    pub rmst: Option<Rmst>,
}

impl CensoredSummary {
    /// The summary of `obs` restricted to `horizon`; `excluded` rows are only counted.
    pub fn of(obs: &[Obs], horizon: Option<f64>, excluded: usize) -> CensoredSummary {
        let km = KaplanMeier::fit(obs);
        let horizon = horizon.filter(|h| h.is_finite() && *h >= 0.0 && km.n > 0);
        CensoredSummary {
            horizon,
            n: km.n,
            events: km.events,
            censored: km.n - km.events,
            excluded,
            q1: km.quantile(0.25),
            median: km.quantile(0.5),
            q3: km.quantile(0.75),
            rmst: horizon.map(|h| km.rmst(h)),
        }
    }
}
