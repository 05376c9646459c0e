//! What the runs of a lane group read side by side: their graphs ([`LaneGraph`]: every lane
//! adds its own neighbour terms in its own CSR order, the missing ones masked) and their
//! gains ([`LaneGains`]), shared by the ideal lanes ([`super::lanes`]) and the lanes with
//! effects ([`super::lane_effects`]).

use crate::controller::{GainsOf, Topology};
use crate::graph::Digraph;
use crate::problem::Gains;
use crate::real::{F8, LANES, M8, Real};

/// The graphs of a group, agent by agent: agent `i`'s in-neighbour slots `rp[i]..rp[i + 1]`,
/// as many as its largest in-degree over the lanes; slot `q` holds lane `l`'s `q`-th
/// in-neighbour (in its CSR order) and weight, or is masked off in lane `l` when that lane's
/// agent has fewer. A masked slot leaves the lane's sum untouched (a select, not an added
/// zero: `-0.0 + 0.0` would be `+0.0`), so every lane adds exactly its own terms in its own
/// order. When every lane has the same graph the slots are that graph's CSR and the
/// neighbours' values are loaded as whole vectors.
#[derive(Debug, Clone, Default)]
pub struct LaneGraph {
    pub(super) n: usize,
    shared: bool,
    pub(super) rp: Vec<usize>,
    cols: Vec<[u32; LANES]>,
    pub(super) w: Vec<F8>,
    mask: Vec<M8>,
    pub(super) deg: Vec<F8>,
}

impl LaneGraph {
    pub(super) fn load(&mut self, gs: &[&Digraph; LANES]) {
        let n = gs[0].n();
        assert!(gs.iter().all(|g| g.n() == n), "lanes of one graph size");
        self.n = n;
        self.shared = gs.iter().all(|g| *g == gs[0]);
        self.rp.clear();
        self.cols.clear();
        self.w.clear();
        self.mask.clear();
        self.deg.clear();
        self.rp.push(0);
        for i in 0..n {
            let row = |l: usize| gs[l].row_ptr()[i]..gs[l].row_ptr()[i + 1];
            let most = (0..LANES).map(|l| row(l).len()).max().unwrap_or(0);
            for q in 0..most {
                let (mut c, mut w, mut m) = ([i as u32; LANES], F8::splat(0.0), M8::splat(false));
                for l in 0..LANES {
                    let r = row(l);
                    if q < r.len() {
                        c[l] = gs[l].cols32()[r.start + q];
                        // `at` reads `xs[c[l]]` without a check of its own.
                        assert!((c[l] as usize) < n, "in-neighbour outside the graph");
                        w.0[l] = gs[l].weights()[r.start + q];
                        m.set(l, true);
                    }
                }
                self.cols.push(c);
                self.w.push(w);
                self.mask.push(m);
            }
            self.rp.push(self.cols.len());
            self.deg
                .push(F8(std::array::from_fn(|l| gs[l].in_degree(i))));
        }
    }
}

impl Topology<F8> for LaneGraph {
    type Nb = [u32; LANES];
    #[inline(always)]
    fn n(&self) -> usize {
        self.n
    }
    #[inline(always)]
    fn in_degree(&self, i: usize) -> F8 {
        self.deg[i]
    }
    #[inline(always)]
    fn at(&self, j: [u32; LANES], xs: &[F8]) -> F8 {
        if self.shared {
            xs[j[0] as usize]
        } else {
            // One check for the eight loads: every slot's agent is below `n` (`load`).
            assert!(xs.len() >= self.n);
            let flat = xs.as_ptr().cast::<f64>();
            F8(std::array::from_fn(
                #[inline(always)]
                |l| {
                    // SAFETY: `j[l] < n <= xs.len()` and `l < LANES`, so the element is
                    // inside `xs` (an `F8` is `LANES` contiguous `f64`s, `repr(C)`).
                    unsafe { *flat.add(j[l] as usize * LANES + l) }
                },
            ))
        }
    }
    #[inline(always)]
    fn edge_sum(&self, i: usize, mut f: impl FnMut(F8, [u32; LANES]) -> F8) -> F8 {
        let mut s = F8::splat(0.0);
        let r = self.rp[i]..self.rp[i + 1];
        let (cols, w, mask) = (&self.cols[r.clone()], &self.w[r.clone()], &self.mask[r]);
        if self.shared {
            for (&c, &w) in cols.iter().zip(w) {
                s = s + f(w, c);
            }
        } else {
            for ((&c, &w), &m) in cols.iter().zip(w).zip(mask) {
                s = F8::select(m, s + f(w, c), s);
            }
        }
        s
    }
}

/// The gains of a group, one value per lane.
#[derive(Debug, Clone, Default)]
pub struct LaneGains {
    m: F8,
    v_r: F8,
    alpha: Vec<F8>,
    z: Vec<F8>,
    k: Vec<F8>,
    lambda: Vec<F8>,
    c1: Vec<F8>,
    c2: Vec<F8>,
    kap: Vec<F8>,
    gamma: Vec<f64>,
}

impl LaneGains {
    pub(super) fn load(&mut self, gs: &[&Gains; LANES]) {
        let lanes = |of: fn(&Gains) -> f64| F8(std::array::from_fn(|l| of(gs[l])));
        self.m = lanes(|g| g.m);
        self.v_r = lanes(|g| g.v_r);
        let n = gs[0].z.len();
        for (buf, of) in [
            (&mut self.alpha, (|g| &g.alpha) as fn(&Gains) -> &Vec<f64>),
            (&mut self.z, |g| &g.z),
            (&mut self.k, |g| &g.k),
            (&mut self.lambda, |g| &g.lambda),
            (&mut self.c1, |g| &g.c1),
            (&mut self.c2, |g| &g.c2),
            (&mut self.kap, |g| &g.kap),
        ] {
            buf.clear();
            buf.extend((0..n).map(|i| F8(std::array::from_fn(|l| of(gs[l])[i]))));
        }
        self.gamma.clear();
        self.gamma.extend_from_slice(&gs[0].gamma);
    }
}

impl GainsOf<F8> for LaneGains {
    #[inline(always)]
    fn m(&self) -> F8 {
        self.m
    }
    #[inline(always)]
    fn v_r(&self) -> F8 {
        self.v_r
    }
    #[inline(always)]
    fn alpha(&self, i: usize) -> F8 {
        self.alpha[i]
    }
    #[inline(always)]
    fn z(&self, i: usize) -> F8 {
        self.z[i]
    }
    #[inline(always)]
    fn k(&self, i: usize) -> F8 {
        self.k[i]
    }
    #[inline(always)]
    fn lambda(&self, i: usize) -> F8 {
        self.lambda[i]
    }
    #[inline(always)]
    fn c1(&self, i: usize) -> F8 {
        self.c1[i]
    }
    #[inline(always)]
    fn c2(&self, i: usize) -> F8 {
        self.c2[i]
    }
    #[inline(always)]
    fn kap(&self, i: usize) -> F8 {
        self.kap[i]
    }
    #[inline(always)]
    fn gamma(&self, i: usize) -> f64 {
        self.gamma[i]
    }
}
