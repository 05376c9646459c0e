//! CMA-ES, the covariance matrix adaptation evolution strategy (Hansen & Ostermeier,
//! *Evolutionary Computation* 9(2), 2001; the update equations and default constants of
//! Hansen, "The CMA Evolution Strategy: A Tutorial", arXiv:1604.00772, 2016, Table 1 and
//! Fig. 1 of Sec. C), in the unit cube `[0, 1]^d`, as `consensus-mc tune` uses it
//! (`docs/comparison.md`, *The search*).
//!
//! The strategy only ever **ranks** a generation (it reads no objective value), so the caller
//! ranks with any total order: `tune` compares candidates lexicographically (the velocity
//! constraint, then the objective's terms, then IAE and t100). A sample outside the cube is
//! mirrored back into it (`x -> -x` below 0, `x -> 2 - x` above 1, repeated), and the
//! mirrored point is the one evaluated and the one the update uses. Seeded: the same seed
//! gives the same samples.
//!
//! Written here rather than taken from a crate: the crates that exist take a real-valued
//! objective (a lexicographic rank would have to be folded into one number) and bring a
//! second linear-algebra library; the strategy is about 150 lines over faer, which the
//! project already uses for the graph spectra.

use faer::{Mat, Side};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The state of one search.
#[derive(Debug, Clone)]
pub(crate) struct Cmaes {
    d: usize,
    lambda: usize,
    weights: Vec<f64>,
    mu_eff: f64,
    c_sigma: f64,
    d_sigma: f64,
    c_c: f64,
    c_1: f64,
    c_mu: f64,
    chi_n: f64,
    mean: Vec<f64>,
    sigma: f64,
    /// The covariance matrix, its eigenvectors (columns) and the square roots of its
    /// eigenvalues.
    c: Mat<f64>,
    b: Mat<f64>,
    sqrt_eig: Vec<f64>,
    p_sigma: Vec<f64>,
    p_c: Vec<f64>,
    generation: usize,
    rng: ChaCha8Rng,
    /// The samples of the current generation (mirrored into the cube).
    asked: Vec<Vec<f64>>,
}

/// `x` mirrored into `[0, 1]`.
pub(crate) fn mirror(x: f64) -> f64 {
    if !x.is_finite() {
        return 0.5;
    }
    let r = x.rem_euclid(2.0);
    if r > 1.0 { 2.0 - r } else { r }
}

impl Cmaes {
    /// A search in `d >= 1` dimensions with `lambda >= 2` samples per generation, starting at
    /// `mean` (in the cube) with step size `sigma`, its samples drawn from `rng`.
    pub fn new(mean: Vec<f64>, sigma: f64, lambda: usize, rng: ChaCha8Rng) -> Self {
        let d = mean.len();
        assert!(d >= 1 && lambda >= 2, "CMA-ES needs d >= 1 and lambda >= 2");
        let mu = lambda / 2;
        let raw: Vec<f64> = (1..=mu)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln())
            .collect();
        let sum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let df = d as f64;
        let c_sigma = (mu_eff + 2.0) / (df + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (df + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / df) / (df + 4.0 + 2.0 * mu_eff / df);
        let c_1 = 2.0 / ((df + 1.3).powi(2) + mu_eff);
        let c_mu =
            (1.0 - c_1).min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((df + 2.0).powi(2) + mu_eff));
        let chi_n = df.sqrt() * (1.0 - 1.0 / (4.0 * df) + 1.0 / (21.0 * df * df));
        Self {
            d,
            lambda,
            weights,
            mu_eff,
            c_sigma,
            d_sigma,
            c_c,
            c_1,
            c_mu,
            chi_n,
            mean: mean.into_iter().map(mirror).collect(),
            sigma,
            c: Mat::identity(d, d),
            b: Mat::identity(d, d),
            sqrt_eig: vec![1.0; d],
            p_sigma: vec![0.0; d],
            p_c: vec![0.0; d],
            generation: 0,
            rng,
            asked: Vec::new(),
        }
    }

    /// A search from the cube's centre with step size 0.3 and a seeded generator.
    pub fn centred(d: usize, lambda: usize, seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Self::new(vec![0.5; d], 0.3, lambda, rng)
    }

    /// The next generation's `lambda` samples, mirrored into the cube.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        let (d, lambda) = (self.d, self.lambda);
        self.asked = (0..lambda)
            .map(|_| {
                let z: Vec<f64> = (0..d)
                    .map(|_| StandardNormal.sample(&mut self.rng))
                    .collect();
                (0..d)
                    .map(|i| {
                        let bdz: f64 = (0..d)
                            .map(|j| self.b[(i, j)] * self.sqrt_eig[j] * z[j])
                            .sum();
                        mirror(self.mean[i] + self.sigma * bdz)
                    })
                    .collect()
            })
            .collect();
        self.asked.clone()
    }

    /// Updates the search from the ranking of the last [`Self::ask`]: `order[0]` is the index
    /// of the best sample, `order[1]` the next, ... (at least the best `lambda / 2`).
    pub fn tell(&mut self, order: &[usize]) {
        let d = self.d;
        let mu = self.weights.len();
        assert!(order.len() >= mu, "tell needs the best lambda/2 samples");
        let old = self.mean.clone();
        let ys: Vec<Vec<f64>> = order[..mu]
            .iter()
            .map(|&k| {
                (0..d)
                    .map(|i| (self.asked[k][i] - old[i]) / self.sigma)
                    .collect()
            })
            .collect();
        let yw: Vec<f64> = (0..d)
            .map(|i| self.weights.iter().zip(&ys).map(|(w, y)| w * y[i]).sum())
            .collect();
        for i in 0..d {
            self.mean[i] = old[i] + self.sigma * yw[i];
        }
        // C^{-1/2} y_w = B D^{-1} B^T y_w.
        let bt_y: Vec<f64> = (0..d)
            .map(|j| (0..d).map(|i| self.b[(i, j)] * yw[i]).sum::<f64>() / self.sqrt_eig[j])
            .collect();
        let c_inv_half_y: Vec<f64> = (0..d)
            .map(|i| (0..d).map(|j| self.b[(i, j)] * bt_y[j]).sum())
            .collect();
        let ks = (self.c_sigma * (2.0 - self.c_sigma) * self.mu_eff).sqrt();
        for i in 0..d {
            self.p_sigma[i] = (1.0 - self.c_sigma) * self.p_sigma[i] + ks * c_inv_half_y[i];
        }
        let norm_ps = self.p_sigma.iter().map(|x| x * x).sum::<f64>().sqrt();
        let g = (self.generation + 1) as f64;
        let h_sigma = norm_ps / (1.0 - (1.0 - self.c_sigma).powf(2.0 * g)).sqrt()
            < (1.4 + 2.0 / (d as f64 + 1.0)) * self.chi_n;
        let hs = if h_sigma { 1.0 } else { 0.0 };
        let kc = (self.c_c * (2.0 - self.c_c) * self.mu_eff).sqrt();
        for i in 0..d {
            self.p_c[i] = (1.0 - self.c_c) * self.p_c[i] + hs * kc * yw[i];
        }
        let delta_h = (1.0 - hs) * self.c_c * (2.0 - self.c_c);
        for i in 0..d {
            for j in 0..d {
                let rank_mu: f64 = self
                    .weights
                    .iter()
                    .zip(&ys)
                    .map(|(w, y)| w * y[i] * y[j])
                    .sum();
                self.c[(i, j)] = (1.0 - self.c_1 - self.c_mu) * self.c[(i, j)]
                    + self.c_1 * (self.p_c[i] * self.p_c[j] + delta_h * self.c[(i, j)])
                    + self.c_mu * rank_mu;
            }
        }
        self.sigma *= ((self.c_sigma / self.d_sigma) * (norm_ps / self.chi_n - 1.0)).exp();
        self.generation += 1;
        self.decompose();
    }

    /// `C = B D^2 B^T` (faer's symmetric eigendecomposition); eigenvalues floored at a tiny
    /// positive value so that `D^{-1}` stays finite.
    fn decompose(&mut self) {
        let d = self.d;
        // Symmetrise against rounding.
        let c = Mat::from_fn(d, d, |i, j| 0.5 * (self.c[(i, j)] + self.c[(j, i)]));
        if let Ok(e) = c.self_adjoint_eigen(Side::Lower) {
            let s = e.S();
            let u = e.U();
            self.sqrt_eig = (0..d).map(|j| s[j].max(1e-300).sqrt()).collect();
            self.b = Mat::from_fn(d, d, |i, j| u[(i, j)]);
            self.c = c;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(
        f: impl Fn(&[f64]) -> f64,
        d: usize,
        lambda: usize,
        gens: usize,
        seed: u64,
    ) -> (Vec<f64>, f64) {
        let mut es = Cmaes::centred(d, lambda, seed, 7);
        let mut best = (vec![], f64::INFINITY);
        for _ in 0..gens {
            let xs = es.ask();
            let fs: Vec<f64> = xs.iter().map(|x| f(x)).collect();
            let mut order: Vec<usize> = (0..xs.len()).collect();
            order.sort_by(|&a, &b| fs[a].total_cmp(&fs[b]));
            if fs[order[0]] < best.1 {
                best = (xs[order[0]].clone(), fs[order[0]]);
            }
            es.tell(&order);
        }
        best
    }

    #[test]
    fn finds_the_minimum_of_a_shifted_ellipsoid() {
        // Minimum at (0.3, 0.7, 0.55), condition number 100.
        let c = [0.3, 0.7, 0.55];
        let f = |x: &[f64]| {
            (0..3)
                .map(|i| 10f64.powf(i as f64) * (x[i] - c[i]).powi(2))
                .sum()
        };
        let (x, fx) = run(f, 3, 8, 80, 1);
        assert!(fx < 1e-12, "f = {fx} at {x:?}");
        for i in 0..3 {
            assert!((x[i] - c[i]).abs() < 1e-6);
        }
    }

    #[test]
    fn finds_the_minimum_of_rosenbrock_in_the_cube() {
        // Rosenbrock's valley, scaled into the cube: minimum at (0.75, 0.75).
        let f = |x: &[f64]| {
            let (a, b) = (4.0 * x[0] - 2.0, 4.0 * x[1] - 2.0);
            (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2)
        };
        let (x, fx) = run(f, 2, 8, 150, 3);
        assert!(fx < 1e-8, "f = {fx} at {x:?}");
    }

    #[test]
    fn reaches_an_optimum_on_the_edge_of_the_cube() {
        // Increasing in both coordinates: the best point is the corner (0, 0).
        let f = |x: &[f64]| x[0] + 2.0 * x[1];
        let (x, _) = run(f, 2, 8, 40, 5);
        assert!(x[0] < 0.01 && x[1] < 0.01, "{x:?}");
    }

    #[test]
    fn the_same_seed_gives_the_same_samples_and_every_sample_is_in_the_cube() {
        let mut a = Cmaes::centred(2, 6, 42, 3);
        let mut b = Cmaes::centred(2, 6, 42, 3);
        let mut c = Cmaes::centred(2, 6, 43, 3);
        for _ in 0..5 {
            let (xa, xb, xc) = (a.ask(), b.ask(), c.ask());
            assert_eq!(xa, xb);
            assert_ne!(xa, xc);
            assert!(xa.iter().flatten().all(|v| (0.0..=1.0).contains(v)));
            let order: Vec<usize> = (0..6).collect();
            a.tell(&order);
            b.tell(&order);
            c.tell(&order);
        }
    }

    #[test]
    fn mirroring_folds_every_real_into_the_cube() {
        assert_eq!(mirror(0.25), 0.25);
        assert_eq!(mirror(-0.25), 0.25);
        assert_eq!(mirror(1.25), 0.75);
        assert_eq!(mirror(2.25), 0.25);
        assert_eq!(mirror(-1.75), 0.25);
        assert_eq!(mirror(f64::NAN), 0.5);
    }
}
