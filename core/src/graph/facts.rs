//! One flat row of graph facts per graph for the Monte-Carlo output: the structure
//! ([`super::structure`]: components, spanning tree, Perron ordering) and, up to a size
//! limit, the dense spectral facts ([`super::spectra`]: eigenvalues of `L`, Lemma 1's `omega`,
//! Theorem 4's M-matrix blocks). It sits above both, so neither needs the other's caller.

use super::Digraph;
use super::spectra;
use super::structure::{PerronOrdering, Theorems, condense};

/// One row of graph facts for the Monte-Carlo output: every field is a plain number, bool or
/// `Option` of one. Spectral fields are `None` when `spectra_computed` is false (more than the
/// limit of agents, or faer's eigenvalue iteration did not converge) or when they do not apply.
#[derive(Debug, Clone, PartialEq)]
pub struct GraphFacts {
    /// Number of agents.
    pub n: usize,
    /// Number of edges (pairs with `a_ij > 0`).
    pub edges: usize,
    /// Assumption 2.
    pub strongly_connected: bool,
    /// Theorem 4's hypothesis: some agent reaches all others.
    pub has_spanning_tree: bool,
    /// Strongly connected components with no incoming edge (1 iff a spanning tree exists).
    pub source_components: usize,
    /// Strongly connected components.
    pub components: usize,
    /// Size of the root block `L_11` of eq. (Perron), when there is a spanning tree.
    pub root_component_size: Option<usize>,
    /// `max_i d_i`: the k conditions of (parameter) and (parameter_new) scale with `d_i`.
    pub max_in_degree: f64,
    /// `(1/n) sum_i d_i`.
    pub mean_in_degree: f64,
    /// `min_i d_i`.
    pub min_in_degree: f64,
    /// Theorems 1-3 and Corollary 1 apply (strongly connected).
    pub thm1_2_3_cor1: bool,
    /// Theorem 4 applies (spanning tree).
    pub thm4: bool,
    /// Whether the dense spectral facts below were computed.
    pub spectra_computed: bool,
    /// Eigenvalues of `L` counted as zero (see [`spectra::ZERO_REL_TOL`]); equals
    /// `source_components` in exact arithmetic.
    pub zero_eigenvalues: Option<usize>,
    /// `min Re(lambda)` over the non-zero eigenvalues of `L`; `None` if all are zero.
    pub algebraic_connectivity: Option<f64>,
    /// `max |lambda|` over the eigenvalues of `L`.
    pub spectral_radius: Option<f64>,
    /// Smallest entry of the left null vector `omega` of Lemma 1 (`omega L = 0`, sum 1):
    /// positive iff strongly connected, exactly 0 off the root block otherwise.
    pub omega_min: Option<f64>,
    /// Largest entry of `omega`.
    pub omega_max: Option<f64>,
    /// `||omega L||_inf` of the computed `omega`.
    pub omega_residual: Option<f64>,
    /// Theorem 4: every diagonal block `L_ll`, `l >= 2`, of eq. (Perron) is a nonsingular
    /// M-matrix (vacuously true for a strongly connected graph).
    pub thm4_blocks_m_matrix: Option<bool>,
    /// `min Re(lambda)` over the eigenvalues of the blocks `L_ll`, `l >= 2`; `None` if there
    /// is no such block.
    pub thm4_min_block_re: Option<f64>,
}

impl GraphFacts {
    /// The theorems whose graph hypothesis holds.
    pub fn theorems(&self) -> Theorems {
        Theorems {
            thm1_2_3_cor1: self.thm1_2_3_cor1,
            thm4: self.thm4,
        }
    }
}

/// Computes the [`GraphFacts`] of `g`. The dense spectral facts (eigenvalues of `L`, the
/// left null vector `omega` of Lemma 1, Theorem 4's M-matrix blocks) cost `O(n^3)` and are only
/// computed when `g.n() <= spectrum_limit` ([`spectra::DEFAULT_SPECTRUM_LIMIT`] is 500).
///
/// ```
/// use consensus_mc_core::graph::{facts::facts, families::directed_ring};
/// let f = facts(&directed_ring(4, 1.0).unwrap(), 500);
/// assert!(f.strongly_connected && f.thm1_2_3_cor1 && f.spectra_computed);
/// assert!((f.algebraic_connectivity.unwrap() - 1.0).abs() < 1e-12); // 1 - cos(2 pi / 4)
/// assert!((f.omega_min.unwrap() - 0.25).abs() < 1e-12);
/// ```
pub fn facts(g: &Digraph, spectrum_limit: usize) -> GraphFacts {
    let c = condense(g);
    let conn = c.connectivity();
    let d = g.in_degrees();
    let n = g.n();
    let mut f = GraphFacts {
        n,
        edges: g.edge_count(),
        strongly_connected: conn.strongly_connected,
        has_spanning_tree: conn.has_spanning_tree,
        source_components: conn.source_components,
        components: conn.components,
        root_component_size: conn.has_spanning_tree.then(|| c.block_sizes[0]),
        max_in_degree: d.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        mean_in_degree: d.iter().sum::<f64>() / n as f64,
        min_in_degree: d.iter().copied().fold(f64::INFINITY, f64::min),
        thm1_2_3_cor1: conn.strongly_connected,
        thm4: conn.has_spanning_tree,
        spectra_computed: false,
        zero_eigenvalues: None,
        algebraic_connectivity: None,
        spectral_radius: None,
        omega_min: None,
        omega_max: None,
        omega_residual: None,
        thm4_blocks_m_matrix: None,
        thm4_min_block_re: None,
    };
    if n > spectrum_limit {
        return f;
    }
    let ordering = PerronOrdering {
        order: c.order,
        block_sizes: c.block_sizes,
    };
    let Ok(spec) = spectra::spectrum_with(g, &ordering) else {
        return f;
    };
    f.spectra_computed = true;
    f.zero_eigenvalues = Some(spec.zero_eigenvalues);
    f.algebraic_connectivity = spec.algebraic_connectivity;
    f.spectral_radius = Some(spec.spectral_radius);
    if conn.has_spanning_tree {
        let m = spec.thm4_blocks();
        f.thm4_blocks_m_matrix = Some(m.all_nonsingular_m_matrices);
        f.thm4_min_block_re = m.min_re;
        let omega = spectra::left_null_vector_ordered(g, &ordering);
        f.omega_min = Some(omega.omega.iter().copied().fold(f64::INFINITY, f64::min));
        f.omega_max = Some(
            omega
                .omega
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max),
        );
        f.omega_residual = Some(omega.residual);
    }
    f
}
