//! Graph facts the theorems depend on, computed with petgraph's strongly connected components
//! and condensation (Assumption 2: strongly connected; Theorem 4: has a spanning tree), the
//! Perron ordering of the Laplacian (eq. (Perron), used in the proof of Theorem 4), and one
//! flat [`GraphFacts`] row per graph for the Monte-Carlo output.

use super::Digraph;
use super::spectra;
use petgraph::algo::{condensation, toposort};
use petgraph::graph::DiGraph;
use std::ops::Range;

/// The digraph as a petgraph graph with edges `j -> i` (information flows from `j` to `i`).
pub fn to_petgraph(g: &Digraph) -> DiGraph<usize, f64> {
    let mut pg = DiGraph::with_capacity(g.n(), g.edge_count());
    let nodes: Vec<_> = (0..g.n()).map(|i| pg.add_node(i)).collect();
    for (j, i, w) in g.edges() {
        pg.add_edge(nodes[j], nodes[i], w);
    }
    pg
}

/// Connectivity facts of a digraph.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Connectivity {
    /// Assumption 2 of the paper.
    pub strongly_connected: bool,
    /// Some agent reaches every other agent along directed edges (Theorem 4's hypothesis).
    pub has_spanning_tree: bool,
    /// Strongly connected components with no incoming edge from another component.
    /// A spanning tree exists iff there is exactly one.
    pub source_components: usize,
    /// Number of strongly connected components.
    pub components: usize,
}

/// The strongly connected components of a digraph in a topological order of its condensation
/// (every edge between components goes from an earlier block to a later one), each block's
/// agents in increasing order, with a flag for the source blocks (no incoming edge).
struct Condensed {
    /// Agents, block after block.
    order: Vec<usize>,
    /// Block sizes, in the order of `order`.
    block_sizes: Vec<usize>,
    /// `is_source[b]`: block `b` has no incoming edge from another block.
    is_source: Vec<bool>,
}

fn condense(g: &Digraph) -> Condensed {
    // make_acyclic = true drops the edges inside a component, so the condensation is a DAG
    // and `toposort` cannot fail.
    let cond = condensation(to_petgraph(g), true);
    let topo = toposort(&cond, None).expect("the condensation of a digraph is acyclic");
    let mut order = Vec::with_capacity(g.n());
    let mut block_sizes = Vec::with_capacity(topo.len());
    let mut is_source = Vec::with_capacity(topo.len());
    for c in topo {
        let mut members = cond[c].clone();
        members.sort_unstable();
        block_sizes.push(members.len());
        order.extend(members);
        is_source.push(
            cond.neighbors_directed(c, petgraph::Direction::Incoming)
                .next()
                .is_none(),
        );
    }
    Condensed {
        order,
        block_sizes,
        is_source,
    }
}

impl Condensed {
    fn connectivity(&self) -> Connectivity {
        let components = self.block_sizes.len();
        let source_components = self.is_source.iter().filter(|&&s| s).count();
        Connectivity {
            strongly_connected: components == 1,
            has_spanning_tree: source_components == 1,
            source_components,
            components,
        }
    }
}

/// Computes [`Connectivity`] from petgraph's SCC condensation.
///
/// ```
/// use consensus_mc::graph::{Digraph, structure::connectivity};
/// // 0 -> 1 -> 2: agent 0 reaches everyone, nobody reaches 0.
/// let g = Digraph::from_edges(3, &[(0, 1, 1.0), (1, 2, 1.0)], "g").unwrap();
/// let c = connectivity(&g);
/// assert!(c.has_spanning_tree && !c.strongly_connected);
/// assert_eq!((c.source_components, c.components), (1, 3));
/// ```
pub fn connectivity(g: &Digraph) -> Connectivity {
    condense(g).connectivity()
}

/// An agent permutation that makes `L` block lower triangular with strongly connected
/// diagonal blocks, eq. (Perron) of the paper:
///
/// ```text
/// P L P^T = [ L_11   0    ...  0    ]
///           [ L_21  L_22  ...  0    ]
///           [ ...               ... ]
///           [ L_p1  L_p2  ... L_pp  ]
/// ```
///
/// Block `l` holds the agents `order[ranges[l]]`; an agent only hears agents of its own or an
/// earlier block. From [`perron_ordering`] the first block is the unique source component
/// (the root of every spanning tree), so `L_11` is the Laplacian of that component alone.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PerronOrdering {
    /// `order[p]` is the agent placed at position `p`.
    pub order: Vec<usize>,
    /// Sizes of the diagonal blocks, first to last; they sum to `n`.
    pub block_sizes: Vec<usize>,
}

impl PerronOrdering {
    /// `position[i]`: where agent `i` sits in `order` (the inverse permutation).
    pub fn position(&self) -> Vec<usize> {
        let mut pos = vec![0; self.order.len()];
        for (p, &i) in self.order.iter().enumerate() {
            pos[i] = p;
        }
        pos
    }
    /// The position range of each block.
    pub fn block_ranges(&self) -> Vec<Range<usize>> {
        let mut start = 0;
        self.block_sizes
            .iter()
            .map(|&s| {
                let r = start..start + s;
                start += s;
                r
            })
            .collect()
    }
    /// The agents of block `l`.
    pub fn block(&self, l: usize) -> &[usize] {
        let start: usize = self.block_sizes[..l].iter().sum();
        &self.order[start..start + self.block_sizes[l]]
    }
}

/// The SCC block ordering of any digraph: blocks are the strongly connected components in a
/// topological order of petgraph's condensation, so `L` permuted by it is block lower
/// triangular (the form of eq. (Perron)). Without a spanning tree there are several source
/// blocks and they need not come first; [`perron_ordering`] is the spanning-tree case.
pub fn block_triangular_ordering(g: &Digraph) -> PerronOrdering {
    let c = condense(g);
    PerronOrdering {
        order: c.order,
        block_sizes: c.block_sizes,
    }
}

/// The Perron ordering, eq. (Perron), of a digraph that has a spanning tree (Theorem 4's
/// hypothesis): block lower triangular `L` with the root (source) strongly connected component
/// first. `None` when there is no spanning tree (several source components).
///
/// ```
/// use consensus_mc::graph::{Digraph, structure::perron_ordering};
/// // 2 <-> 1 is the root component, 0 hears 1.
/// let g = Digraph::from_edges(3, &[(1, 2, 1.0), (2, 1, 1.0), (1, 0, 1.0)], "g").unwrap();
/// let p = perron_ordering(&g).unwrap();
/// assert_eq!(p.block_sizes, vec![2, 1]);
/// assert_eq!(p.block(0), &[1, 2]);
/// ```
pub fn perron_ordering(g: &Digraph) -> Option<PerronOrdering> {
    let c = condense(g);
    if c.connectivity().has_spanning_tree {
        // A topological order starts with a node of in-degree 0 of the condensation, and the
        // unique source component is the only such node.
        debug_assert!(c.is_source[0]);
        Some(PerronOrdering {
            order: c.order,
            block_sizes: c.block_sizes,
        })
    } else {
        None
    }
}

/// Which of the paper's results have their graph hypothesis met.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Theorems {
    /// Theorems 1, 2, 3 and Corollary 1 (Assumption 2: strongly connected).
    pub thm1_2_3_cor1: bool,
    /// Theorem 4 (the digraph has a spanning tree).
    pub thm4: bool,
}

impl Theorems {
    /// The theorems whose graph hypothesis `c` satisfies; none without a spanning tree.
    pub fn of(c: &Connectivity) -> Self {
        Self {
            thm1_2_3_cor1: c.strongly_connected,
            thm4: c.has_spanning_tree,
        }
    }
}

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
/// use consensus_mc::graph::{families::directed_ring, structure::facts};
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
