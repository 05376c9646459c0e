//! The Cox proportional-hazards fit of [`super::regress`]: Efron's partial likelihood for
//! tied times, Newton–Raphson, the observed information, Harrell's concordance, and the normal
//! and chi-square tails its p-values need.

use std::collections::BTreeMap;

use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{Mat, Side};
use serde::Serialize;

/// Two-sided 95 % normal quantile.
const Z95: f64 = 1.959_963_984_540_054;

/// One coefficient of the Cox model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Coefficient {
    pub estimate: f64,
    /// From the observed information.
    pub se: f64,
    pub z: f64,
    /// Two-sided Wald p-value.
    pub p: f64,
    /// Wald 95 % interval.
    pub ci: (f64, f64),
    pub hazard_ratio: f64,
    pub hazard_ratio_ci: (f64, f64),
    /// Mean of the term over the fitted rows.
    pub mean: f64,
}

/// The Cox fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cox {
    pub ties: &'static str,
    pub iterations: usize,
    /// Log partial likelihood at the estimate and at `beta = 0`.
    pub loglik: f64,
    pub loglik_null: f64,
    /// Likelihood-ratio statistic `2 (loglik - loglik_null)`, its degrees of freedom and
    /// chi-square p-value.
    pub lr_stat: f64,
    pub lr_df: usize,
    pub lr_p: f64,
    /// Harrell's concordance index (time-comparable pairs whose earlier consensus has the
    /// larger risk score; ties of the score count one half).
    pub concordance: f64,
    /// By term name (`log(algebraic_connectivity)`, `graph_family=erdos_renyi`).
    pub coefficients: BTreeMap<String, Coefficient>,
    /// The terms in the order of the design, and the covariance matrix in that order.
    pub terms: Vec<String>,
    pub covariance: Vec<Vec<f64>>,
}

/// Log partial likelihood (Efron's ties), its gradient and the observed information at
/// `beta`, over rows sorted by decreasing time (`order`). The design is centred by the caller.
fn efron(
    time: &[f64],
    event: &[bool],
    x: &[f64],
    p: usize,
    order: &[usize],
    beta: &[f64],
) -> (f64, Vec<f64>, Mat<f64>) {
    let eta: Vec<f64> = (0..time.len())
        .map(|i| (0..p).map(|j| x[i * p + j] * beta[j]).sum())
        .collect();
    // Risk scores relative to the largest, so that exp cannot overflow; the shift cancels in
    // every ratio and is added back to the log of each risk-set sum.
    let shift = eta.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let r: Vec<f64> = eta.iter().map(|e| (e - shift).exp()).collect();
    let mut ll = 0.0;
    let mut grad = vec![0.0; p];
    let mut info = Mat::<f64>::zeros(p, p);
    let (mut s0, mut s1, mut s2) = (0.0, vec![0.0; p], vec![0.0; p * p]);
    let mut k = 0;
    while k < order.len() {
        // Every row at this time enters the risk set (censored rows at t are at risk at t).
        let t0 = time[order[k]];
        let mut end = k;
        while end < order.len() && time[order[end]] == t0 {
            end += 1;
        }
        let (mut d0, mut d1, mut d2, mut d) = (0.0, vec![0.0; p], vec![0.0; p * p], 0usize);
        for &i in &order[k..end] {
            let xi = &x[i * p..(i + 1) * p];
            s0 += r[i];
            for a in 0..p {
                s1[a] += r[i] * xi[a];
                for b in 0..p {
                    s2[a * p + b] += r[i] * xi[a] * xi[b];
                }
            }
            if event[i] {
                d += 1;
                ll += eta[i];
                d0 += r[i];
                for a in 0..p {
                    grad[a] += xi[a];
                    d1[a] += r[i] * xi[a];
                    for b in 0..p {
                        d2[a * p + b] += r[i] * xi[a] * xi[b];
                    }
                }
            }
        }
        for l in 0..d {
            let f = l as f64 / d as f64;
            let a0 = s0 - f * d0;
            ll -= a0.ln() + shift;
            for a in 0..p {
                let m_a = (s1[a] - f * d1[a]) / a0;
                grad[a] -= m_a;
                for b in 0..p {
                    let m_b = (s1[b] - f * d1[b]) / a0;
                    info[(a, b)] += (s2[a * p + b] - f * d2[a * p + b]) / a0 - m_a * m_b;
                }
            }
        }
        k = end;
    }
    (ll, grad, info)
}

/// Newton–Raphson on Efron's partial likelihood from `beta = 0`, halving a step that lowers
/// the likelihood; stops when the step and the change of the log-likelihood are negligible.
pub(super) fn fit_cox(
    time: &[f64],
    event: &[bool],
    x_raw: &[f64],
    p: usize,
    names: &[String],
) -> Result<Cox, String> {
    let n = time.len();
    let means: Vec<f64> = (0..p)
        .map(|j| (0..n).map(|i| x_raw[i * p + j]).sum::<f64>() / n as f64)
        .collect();
    let x: Vec<f64> = (0..n * p).map(|k| x_raw[k] - means[k % p]).collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|a, b| time[*b].total_cmp(&time[*a]).then(a.cmp(b)));
    let mut beta = vec![0.0; p];
    let (ll0, _, _) = efron(time, event, &x, p, &order, &beta);
    let (mut ll, mut grad, mut info) = efron(time, event, &x, p, &order, &beta);
    let mut iterations = 0;
    let singular = || {
        "the information matrix is singular at the estimate (collinear terms, or a term that \
         separates the events): the model cannot be fitted"
            .to_string()
    };
    loop {
        let llt = info.llt(Side::Lower).map_err(|_| singular())?;
        let g = Mat::from_fn(p, 1, |i, _| grad[i]);
        let step = llt.solve(&g);
        let mut scale = 1.0;
        let mut accepted = None;
        for _ in 0..30 {
            let trial: Vec<f64> = (0..p).map(|j| beta[j] + scale * step[(j, 0)]).collect();
            let (ll_t, g_t, i_t) = efron(time, event, &x, p, &order, &trial);
            if ll_t.is_finite() && ll_t >= ll - 1e-12 * ll.abs().max(1.0) {
                accepted = Some((trial, ll_t, g_t, i_t));
                break;
            }
            scale *= 0.5;
        }
        let Some((trial, ll_t, g_t, i_t)) = accepted else {
            return Err("Newton–Raphson found no step that raises the partial likelihood".into());
        };
        let moved = (0..p)
            .map(|j| (trial[j] - beta[j]).abs())
            .fold(0.0, f64::max);
        let gained = ll_t - ll;
        beta = trial;
        ll = ll_t;
        grad = g_t;
        info = i_t;
        iterations += 1;
        if moved < 1e-10 && gained.abs() < 1e-12 * ll.abs().max(1.0) {
            break;
        }
        if iterations >= 100 {
            return Err(
                "Newton–Raphson did not converge in 100 iterations (a term that separates the \
                 runs that reached consensus from the others drives its coefficient to infinity)"
                    .into(),
            );
        }
        if beta.iter().any(|b| !b.is_finite() || b.abs() > 1e3) {
            return Err(
                "a coefficient diverges (a term separates the runs that converged): the \
                 model cannot be fitted"
                    .into(),
            );
        }
    }
    let cov = info.llt(Side::Lower).map_err(|_| singular())?.inverse();
    let mut coefficients = BTreeMap::new();
    for j in 0..p {
        let (b, se) = (beta[j], cov[(j, j)].sqrt());
        let z = b / se;
        coefficients.insert(
            names[j].clone(),
            Coefficient {
                estimate: b,
                se,
                z,
                p: erfc(z.abs() / std::f64::consts::SQRT_2),
                ci: (b - Z95 * se, b + Z95 * se),
                hazard_ratio: b.exp(),
                hazard_ratio_ci: ((b - Z95 * se).exp(), (b + Z95 * se).exp()),
                mean: means[j],
            },
        );
    }
    let lr_stat = 2.0 * (ll - ll0);
    let score: Vec<f64> = (0..n)
        .map(|i| (0..p).map(|j| x[i * p + j] * beta[j]).sum())
        .collect();
    Ok(Cox {
        ties: "efron",
        iterations,
        loglik: ll,
        loglik_null: ll0,
        lr_stat,
        lr_df: p,
        lr_p: chi2_sf(lr_stat.max(0.0), p),
        concordance: concordance(time, event, &score),
        coefficients,
        terms: names.to_vec(),
        covariance: (0..p)
            .map(|a| (0..p).map(|b| cov[(a, b)]).collect())
            .collect(),
    })
}

/// Harrell's C: over pairs where the earlier time is an event, the share in which the earlier
/// one has the larger score (ties of the score count one half; a hazard model's higher score
/// means earlier consensus).
fn concordance(time: &[f64], event: &[bool], score: &[f64]) -> f64 {
    let (mut agree, mut pairs) = (0.0, 0.0);
    for i in 0..time.len() {
        if !event[i] {
            continue;
        }
        for j in 0..time.len() {
            if time[j] > time[i] || (time[j] == time[i] && !event[j]) {
                pairs += 1.0;
                agree += if score[i] > score[j] {
                    1.0
                } else if score[i] == score[j] {
                    0.5
                } else {
                    0.0
                };
            }
        }
    }
    if pairs > 0.0 { agree / pairs } else { f64::NAN }
}

/// The complementary error function (W. J. Cody's rational Chebyshev approximations as in
/// Numerical Recipes' `erfc`, fractional error below 1.2e-7): enough for a p-value.
fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t
        * (-z * z - 1.265_512_23
            + t * (1.000_023_68
                + t * (0.374_091_96
                    + t * (0.096_784_18
                        + t * (-0.186_288_06
                            + t * (0.278_868_07
                                + t * (-1.135_203_98
                                    + t * (1.488_515_87
                                        + t * (-0.822_152_23 + t * 0.170_872_77)))))))))
            .exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

/// Upper tail of the chi-square distribution with `k` degrees of freedom: the regularised
/// upper incomplete gamma `Q(k/2, x/2)` by its series or continued fraction.
fn chi2_sf(x: f64, k: usize) -> f64 {
    let a = k as f64 / 2.0;
    let x = x / 2.0;
    if x <= 0.0 {
        return 1.0;
    }
    let lga = ln_gamma(a);
    if x < a + 1.0 {
        let (mut sum, mut del, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..1000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        1.0 - sum * (-x + a * x.ln() - lga).exp()
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (-x + a * x.ln() - lga).exp() * h
    }
}

/// Lanczos' approximation of `ln Gamma(a)`, `a > 0`.
fn ln_gamma(a: f64) -> f64 {
    const G: [f64; 6] = [
        76.180_091_729_471_46,
        -86.505_320_329_416_77,
        24.014_098_240_830_91,
        -1.231_739_572_450_155,
        0.120_865_097_386_617_9e-2,
        -0.539_523_938_495_3e-5,
    ];
    let mut y = a;
    let tmp = a + 5.5;
    let tmp = tmp - (a + 0.5) * tmp.ln();
    let mut ser = 1.000_000_000_190_015;
    for g in G {
        y += 1.0;
        ser += g / y;
    }
    -tmp + (2.506_628_274_631_000_5 * ser / a).ln()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The `aml` data (Miller 1981; R's `survival::aml`): weeks to relapse of acute myelogenous
    /// leukaemia, maintained chemotherapy (x = 0) or not (x = 1); `false` marks a censored time.
    fn aml() -> (Vec<f64>, Vec<bool>, Vec<f64>) {
        let maintained = [
            (9.0, true),
            (13.0, true),
            (13.0, false),
            (18.0, true),
            (23.0, true),
            (28.0, false),
            (31.0, true),
            (34.0, true),
            (45.0, false),
            (48.0, true),
            (161.0, false),
        ];
        let not = [
            (5.0, true),
            (5.0, true),
            (8.0, true),
            (8.0, true),
            (12.0, true),
            (16.0, false),
            (23.0, true),
            (27.0, true),
            (30.0, true),
            (33.0, true),
            (43.0, true),
            (45.0, true),
        ];
        let mut t = vec![];
        let mut e = vec![];
        let mut x = vec![];
        for (g, rows) in [(0.0, &maintained[..]), (1.0, &not[..])] {
            for (ti, ei) in rows {
                t.push(*ti);
                e.push(*ei);
                x.push(g);
            }
        }
        (t, e, x)
    }

    #[test]
    fn cox_reproduces_the_published_aml_fit() {
        // R: coxph(Surv(time, status) ~ x, data = aml) (Efron): coef 0.9155, se 0.5119,
        // likelihood-ratio test 3.38 on 1 df (Therneau & Grambsch's example; printed in the
        // survival package's documentation).
        let (t, e, x) = aml();
        let c = fit_cox(&t, &e, &x, 1, &["x".into()]).unwrap();
        let b = &c.coefficients["x"];
        assert!((b.estimate - 0.9155).abs() < 5e-4, "{}", b.estimate);
        assert!((b.se - 0.5119).abs() < 5e-4, "{}", b.se);
        assert!((c.lr_stat - 3.38).abs() < 5e-3, "{}", c.lr_stat);
        assert!((c.lr_p - 0.0658).abs() < 5e-4, "{}", c.lr_p);
    }

    #[test]
    fn one_covariate_two_rows_solves_by_hand() {
        // Two events at 1 and 2, x = 1 then 0: the partial likelihood is
        // e^b / (e^b + 1) * 1, maximised at b = +inf: the fit must refuse it, not report it.
        let r = fit_cox(&[1.0, 2.0], &[true, true], &[1.0, 0.0], 1, &["x".into()]);
        assert!(r.is_err());
        // Three rows: events at 1 (x = 1), 2 (x = 0), 3 (x = 1): L(b) = e^b/(2e^b+1) *
        // 1/(1+e^b); d/db log L = 0 at e^b = 1/sqrt(2), b = -ln 2 / 2.
        let c = fit_cox(
            &[1.0, 2.0, 3.0],
            &[true, true, true],
            &[1.0, 0.0, 1.0],
            1,
            &["x".into()],
        )
        .unwrap();
        let b = c.coefficients["x"].estimate;
        assert!((b + std::f64::consts::LN_2 / 2.0).abs() < 1e-9, "{b}");
    }

    #[test]
    fn cox_recovers_the_effects_of_a_simulated_model() {
        // Exponential times with hazard exp(0.7 x1 - 0.4 x2), x1, x2 standard normal-ish,
        // administrative censoring at t = 1.5: the estimates lie within 4 SE of the truth and
        // have the truth's signs.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let n = 3000;
        let (mut t, mut e, mut x) = (vec![], vec![], vec![]);
        for _ in 0..n {
            let x1: f64 = rng.random_range(-1.5..1.5);
            let x2: f64 = rng.random_range(-1.5..1.5);
            let u: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
            let ti = -u.ln() / (0.7 * x1 - 0.4 * x2).exp();
            t.push(ti.min(1.5));
            e.push(ti < 1.5);
            x.extend([x1, x2]);
        }
        let c = fit_cox(&t, &e, &x, 2, &["x1".into(), "x2".into()]).unwrap();
        let (b1, b2) = (&c.coefficients["x1"], &c.coefficients["x2"]);
        assert!(b1.estimate > 0.0 && b2.estimate < 0.0);
        assert!((b1.estimate - 0.7).abs() < 4.0 * b1.se, "{b1:?}");
        assert!((b2.estimate + 0.4).abs() < 4.0 * b2.se, "{b2:?}");
        assert!(b1.ci.0 > 0.0 && b2.ci.1 < 0.0);
        assert!(c.concordance > 0.6);
    }

    #[test]
    fn the_tails_match_known_values() {
        assert!((erfc(1.959_963_984_540_054 / std::f64::consts::SQRT_2) - 0.05).abs() < 1e-7);
        assert!((chi2_sf(3.841_458_820_694_124, 1) - 0.05).abs() < 1e-9);
        assert!((chi2_sf(5.991_464_547_107_979, 2) - 0.05).abs() < 1e-9);
        assert!((chi2_sf(0.5, 3) - 0.918_891_411_654_676_4).abs() < 1e-9);
    }
}
