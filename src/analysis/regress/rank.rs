//! The rank correlations of [`super::regress`]: Spearman's coefficient on average ranks, the
//! partial correlation given a third variable, and their seeded percentile bootstrap intervals.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// An estimate with its bootstrap interval.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bootstrapped {
    pub estimate: f64,
    pub ci: (f64, f64),
}

/// The rank correlations over the fitted rows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Association {
    pub x: String,
    pub given: String,
    /// `min(consensus time, horizon)`.
    pub time: &'static str,
    /// Spearman of `x` with the time.
    pub spearman: Bootstrapped,
    /// Spearman of `given` with the time.
    pub spearman_given: Bootstrapped,
    /// Spearman of `x` with `given`.
    pub x_given: Bootstrapped,
    /// Partial Spearman of `x` with the time given `given`.
    pub partial: Bootstrapped,
    pub resamples: usize,
    pub seed: u64,
}

/// Average ranks (1-based; ties share the mean of their ranks).
pub fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|a, b| v[*a].total_cmp(&v[*b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for k in &idx[i..=j] {
            r[*k] = avg;
        }
        i = j + 1;
    }
    r
}

fn pearson(a: &[f64], b: &[f64]) -> Option<f64> {
    let n = a.len() as f64;
    if a.len() < 2 {
        return None;
    }
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    (saa > 0.0 && sbb > 0.0).then(|| sab / (saa * sbb).sqrt())
}

/// Spearman's rank correlation (Pearson's on average ranks); `None` if one side is constant.
pub fn spearman(a: &[f64], b: &[f64]) -> Option<f64> {
    pearson(&ranks(a), &ranks(b))
}

/// The partial correlation of `x` and `y` given `z` from the three pairwise coefficients.
pub fn partial(rxy: f64, rxz: f64, ryz: f64) -> Option<f64> {
    let d = ((1.0 - rxz * rxz) * (1.0 - ryz * ryz)).sqrt();
    (d > 0.0).then(|| (rxy - rxz * ryz) / d)
}

/// (x with y, z with y, x with z, x with y given z), Spearman.
fn four(x: &[f64], z: &[f64], y: &[f64]) -> Option<[f64; 4]> {
    let (rx, rz, ry) = (ranks(x), ranks(z), ranks(y));
    let rxy = pearson(&rx, &ry)?;
    let rzy = pearson(&rz, &ry)?;
    let rxz = pearson(&rx, &rz)?;
    Some([rxy, rzy, rxz, partial(rxy, rxz, rzy)?])
}

pub(super) fn associate(
    x: &[f64],
    z: &[f64],
    y: &[f64],
    resamples: usize,
    seed: u64,
    xn: &str,
    zn: &str,
) -> Association {
    let point = four(x, z, y).unwrap_or([f64::NAN; 4]);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = x.len();
    let mut draws: [Vec<f64>; 4] = Default::default();
    let (mut bx, mut bz, mut by) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for _ in 0..resamples {
        for k in 0..n {
            let i = rng.random_range(0..n);
            bx[k] = x[i];
            bz[k] = z[i];
            by[k] = y[i];
        }
        if let Some(s) = four(&bx, &bz, &by) {
            for (d, v) in draws.iter_mut().zip(s) {
                d.push(v);
            }
        }
    }
    let interval = |k: usize| {
        let mut d = draws[k].clone();
        d.sort_by(f64::total_cmp);
        Bootstrapped {
            estimate: point[k],
            ci: if d.is_empty() {
                (f64::NAN, f64::NAN)
            } else {
                (
                    crate::stats::quantile(&d, 0.025).unwrap(),
                    crate::stats::quantile(&d, 0.975).unwrap(),
                )
            },
        }
    };
    Association {
        x: xn.to_string(),
        given: zn.to_string(),
        time: "min(consensus_time, horizon)",
        spearman: interval(0),
        spearman_given: interval(1),
        x_given: interval(2),
        partial: interval(3),
        resamples,
        seed,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranks_average_ties_and_spearman_reads_monotone_relations() {
        assert_eq!(ranks(&[3.0, 1.0, 3.0, 2.0]), vec![3.5, 1.0, 3.5, 2.0]);
        let a = [1.0, 2.0, 3.0, 4.0, 5.0];
        let b = [1.0, 8.0, 27.0, 64.0, 125.0];
        assert_eq!(spearman(&a, &b), Some(1.0));
        let c: Vec<f64> = b.iter().map(|v| -v).collect();
        assert_eq!(spearman(&a, &c), Some(-1.0));
        assert_eq!(spearman(&a, &[1.0; 5]), None);
        // d^2 = (0, 1, 1, 0, 0)... hand: ranks (1,2,3,4,5) and (1,3,2,4,5): 1 - 6*2/(5*24).
        let r = spearman(&a, &[1.0, 3.0, 2.0, 4.0, 5.0]).unwrap();
        assert!((r - 0.9).abs() < 1e-12, "{r}");
    }

    #[test]
    fn partial_correlation_removes_a_common_cause() {
        // y and x both follow z, x has no effect of its own: the partial correlation is near
        // zero while the plain one is large.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let n = 2000;
        let z: Vec<f64> = (0..n).map(|_| rng.random_range(0.0..1.0)).collect();
        let x: Vec<f64> = z.iter().map(|z| z + rng.random_range(-0.1..0.1)).collect();
        let y: Vec<f64> = z.iter().map(|z| -z + rng.random_range(-0.1..0.1)).collect();
        let a = associate(&x, &z, &y, 200, 3, "x", "z");
        assert!(a.spearman.estimate < -0.8, "{a:?}");
        assert!(a.partial.estimate.abs() < 0.1, "{a:?}");
        assert!(a.partial.ci.0 < a.partial.estimate && a.partial.estimate < a.partial.ci.1);
        // Same seed, same intervals.
        assert_eq!(a, associate(&x, &z, &y, 200, 3, "x", "z"));
        assert_eq!(partial(0.5, 0.0, 0.0), Some(0.5));
    }
}
