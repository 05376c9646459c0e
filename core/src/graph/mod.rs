//! Weighted directed interaction graphs in the paper's convention: `a_ij > 0` iff agent `i`
//! hears agent `j` (edge `j -> i`), in-degree `d_i = sum_j a_ij`, Laplacian `L = D - A`
//! (Section 2.1 of the paper). Stored as CSR over in-neighbours, the layout the step loop reads.

pub mod facts;
pub mod families;
pub mod spectra;
pub mod structure;

use crate::error::FieldError;
use crate::real::Real;

/// A weighted digraph as in-neighbour CSR: the in-neighbours of agent `i` are
/// `cols[row_ptr[i]..row_ptr[i + 1]]` with weights `weights[..]`, in the order the edges were given.
#[derive(Debug, Clone, PartialEq)]
pub struct Digraph {
    n: usize,
    row_ptr: Vec<usize>,
    cols: Vec<usize>,
    /// `cols` as `u32`: what the step loops read (half the bytes in a cache that large graphs
    /// fill).
    cols32: Vec<u32>,
    /// From [`SORTED_FROM`] agents on: the agents in order of in-degree (stable), the order in
    /// which [`Digraph::laplacian_apply`] visits them; empty below.
    by_degree: Vec<u32>,
    weights: Vec<f64>,
    in_degree: Vec<f64>,
}

/// Agents from which [`Digraph::laplacian_apply`] visits them by in-degree. With random
/// in-degrees the loop over an agent's in-neighbours ends at an unpredictable count, and each
/// misprediction stalls the gather of `x_j`; once the positions no longer fit the L1 cache
/// (about 4000 agents) that stall is a cache miss each time. Visiting agents of equal degree
/// together makes the count predictable: at n = 10,000 and five in-edges per agent it took
/// the sums from 13.6 to 7.7 ns per agent; at n = 1000 it cost 4.2 -> 4.7 ns, hence the
/// threshold. Each agent's sum is computed exactly as before (same terms, same order).
pub const SORTED_FROM: usize = 4096;

impl Digraph {
    /// Builds the graph from edges `(j, i, a_ij)` meaning "agent `i` hears agent `j`".
    /// Rejects self loops, out-of-range agents, non-positive or non-finite weights and
    /// repeated edges, naming the edge (`field` is the key path used in messages).
    pub fn from_edges(
        n: usize,
        edges: &[(usize, usize, f64)],
        field: &str,
    ) -> Result<Self, FieldError> {
        if n == 0 {
            return Err(FieldError::new(
                format!("{field}.n"),
                "a graph needs at least one agent",
            ));
        }
        let mut list: Vec<(usize, usize, f64)> = Vec::with_capacity(edges.len());
        for (e, &(j, i, w)) in edges.iter().enumerate() {
            let at = || format!("{field}.edges[{e}]");
            if i >= n || j >= n {
                return Err(FieldError::new(
                    at(),
                    format!("edge {j} -> {i} names an agent outside 0..{n}"),
                ));
            }
            if i == j {
                return Err(FieldError::new(at(), format!("self loop on agent {i}")));
            }
            if !(w.is_finite() && w > 0.0) {
                return Err(FieldError::new(
                    at(),
                    format!("weight {w} of edge {j} -> {i} must be finite and > 0"),
                ));
            }
            list.push((i, j, w));
        }
        // Stable by receiving agent: a row keeps the order its edges were given in, so a
        // scenario can fix the summation order of eta (the peers' canonical order).
        list.sort_by_key(|e| e.0);
        let mut sorted: Vec<(usize, usize)> = list.iter().map(|e| (e.0, e.1)).collect();
        sorted.sort_unstable();
        for pair in sorted.windows(2) {
            if pair[0] == pair[1] {
                return Err(FieldError::new(
                    format!("{field}.edges"),
                    format!("edge {} -> {} is listed twice", pair[0].1, pair[0].0),
                ));
            }
        }
        let mut row_ptr = vec![0usize; n + 1];
        for &(i, _, _) in &list {
            row_ptr[i + 1] += 1;
        }
        for i in 0..n {
            row_ptr[i + 1] += row_ptr[i];
        }
        let cols: Vec<usize> = list.iter().map(|e| e.1).collect();
        let weights: Vec<f64> = list.iter().map(|e| e.2).collect();
        let in_degree = (0..n)
            .map(|i| weights[row_ptr[i]..row_ptr[i + 1]].iter().sum())
            .collect();
        let cols32 = cols
            .iter()
            .map(|&j| u32::try_from(j).map_err(|_| FieldError::new(field, "more than 2^32 agents")))
            .collect::<Result<_, _>>()?;
        let mut by_degree: Vec<u32> = Vec::new();
        if n >= SORTED_FROM {
            by_degree = (0..n as u32).collect();
            by_degree.sort_by_key(|&i| row_ptr[i as usize + 1] - row_ptr[i as usize]);
        }
        Ok(Self {
            n,
            row_ptr,
            cols,
            cols32,
            by_degree,
            weights,
            in_degree,
        })
    }

    /// Number of agents.
    pub fn n(&self) -> usize {
        self.n
    }
    /// Number of edges.
    pub fn edge_count(&self) -> usize {
        self.cols.len()
    }
    /// In-degree `d_i = sum_j a_ij`.
    pub fn in_degree(&self, i: usize) -> f64 {
        self.in_degree[i]
    }
    /// All in-degrees.
    pub fn in_degrees(&self) -> &[f64] {
        &self.in_degree
    }
    /// CSR row pointer (length `n + 1`).
    pub fn row_ptr(&self) -> &[usize] {
        &self.row_ptr
    }
    /// [`Digraph::cols`] as `u32`.
    pub fn cols32(&self) -> &[u32] {
        &self.cols32
    }
    /// CSR neighbour indices.
    pub fn cols(&self) -> &[usize] {
        &self.cols
    }
    /// CSR weights `a_ij`.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }
    /// In-neighbours of `i` with weights.
    pub fn in_neighbours(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.row_ptr[i]..self.row_ptr[i + 1];
        self.cols[r.clone()]
            .iter()
            .copied()
            .zip(self.weights[r].iter().copied())
    }
    /// Edges as `(j, i, a_ij)`.
    pub fn edges(&self) -> Vec<(usize, usize, f64)> {
        (0..self.n)
            .flat_map(|i| self.in_neighbours(i).map(move |(j, w)| (j, i, w)))
            .collect()
    }
    /// `eta_i = sum_j a_ij (x_i - x_j)` for every agent (the paper's `eta`), written into `out`:
    /// for one run (`f64`) or lanes of runs ([`crate::real::F8`]), the same sums. Always
    /// inlined, so that it is compiled for the instruction set of the step loop calling it.
    #[inline(always)]
    pub fn laplacian_apply<T: Real>(&self, x: &[T], out: &mut [T]) {
        if self.by_degree.is_empty() {
            for i in 0..self.n {
                out[i] = self.edge_sum(x, i);
            }
        } else {
            for &i in &self.by_degree {
                out[i as usize] = self.edge_sum(x, i as usize);
            }
        }
    }
    /// `sum_j a_ij (x_i - x_j)` of agent `i`, in the order of its CSR row.
    #[inline(always)]
    fn edge_sum<T: Real>(&self, x: &[T], i: usize) -> T {
        let (rp, cols, w) = (&self.row_ptr[..], &self.cols32[..], &self.weights[..]);
        let xi = x[i];
        let mut s = T::splat(0.0);
        for p in rp[i]..rp[i + 1] {
            s = s + (xi - x[cols[p] as usize]) * w[p];
        }
        s
    }
    /// The same graph with every weight multiplied by `factor`.
    pub fn scaled(&self, factor: f64) -> Self {
        let mut g = self.clone();
        g.weights.iter_mut().for_each(|w| *w *= factor);
        g.in_degree.iter_mut().for_each(|d| *d *= factor);
        g
    }
}
